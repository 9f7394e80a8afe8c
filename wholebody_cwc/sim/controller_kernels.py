"""Compiled assembly of :class:`~.controller.ControllerQP`'s problem (numba, cached on disk).

One call a control step turns Pinocchio's terms (the sole and torso Jacobians, velocities and
drifts, the CRBA mass matrix, the non-linear effects) and the reference into the QP's Hessian,
gradient, torque rows and bounds, with the base rows of the dynamics eliminated (the module
docstring of :mod:`.controller`). Plain loops and small matrix products: no Python-level
per-row work, ~10 small numpy calls replaced by one.

Units: SI (m, s, kg, N, N m); forces in the QP are scaled by the weight m|g|.
"""

import numba as nb
import numpy as np

_JIT = {"cache": True, "error_model": "numpy", "nogil": True}

#: Order of the gains vector passed to :func:`assemble` (see ``ControllerGains``).
GAIN_NAMES = ("com_kp", "com_kd", "momentum_kp", "foot_kp", "foot_kd", "contact_kp",
              "contact_kd", "torso_kp", "torso_kd", "posture_kp", "posture_kd", "w_com",
              "w_momentum", "w_contact", "w_swing", "w_torso", "w_posture", "w_force",
              "w_torque", "torque_scale", "w_regularization", "limit_horizon", "limit_margin",
              "friction_facets", "friction_safety", "min_normal_force")


@nb.njit(**_JIT)
def log3(R):
    """The rotation vector ``w`` with ``exp([w]x) = R`` (3,) [rad] (as ``pinocchio.log3``)."""
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    cosine = min(max(0.5 * (trace - 1.0), -1.0), 1.0)
    theta = np.arccos(cosine)
    w = np.empty(3)
    w[0] = R[2, 1] - R[1, 2]
    w[1] = R[0, 2] - R[2, 0]
    w[2] = R[1, 0] - R[0, 1]
    if theta < 1e-4:  # sin θ / θ ~ 1 - θ²/6
        return 0.5 * (1.0 + theta * theta / 6.0) * w
    if np.pi - theta < 1e-3:  # near π: from the symmetric part, sign from the skew part
        out = np.empty(3)
        for i in range(3):
            out[i] = theta * np.sqrt(max((R[i, i] - cosine) / (1.0 - cosine), 0.0))
            if w[i] < 0.0:
                out[i] = -out[i]
        return out
    return (0.5 * theta / np.sin(theta)) * w


@nb.njit(**_JIT)
def _matvec3(R, x):
    """``R x`` for a 3x3 R (plain loops: no BLAS call for 9 products)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = R[i, 0] * x[0] + R[i, 1] * x[1] + R[i, 2] * x[2]
    return out


@nb.njit(**_JIT)
def _rotation_error(R, target):
    """``R log3(Rᵀ target)``: the world-axes rotation from R to target (3,) [rad]."""
    relative = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            relative[i, j] = (R[0, i] * target[0, j] + R[1, i] * target[1, j]
                              + R[2, i] * target[2, j])
    return _matvec3(R, log3(relative))


@nb.njit(**_JIT)
def assemble(gains, mass, weight, gravity, jacobians, velocities, drifts, rotations,
             positions, active, anchor_positions, anchor_rotations, ref_positions,
             ref_rotations, ref_velocities, ref_accelerations, torso_rotation, torso_velocity,
             torso_acceleration, mass_matrix, bias,
             root_rotation, root_position, q_joints, v, ref_joint_q, ref_joint_v, ref_joint_a,
             ref_com, ref_com_velocity, ref_com_acceleration, ref_k_g, ref_k_g_rate, tau_ff,
             forces_ff, vertices, effort, q_lower, q_upper, normals, tangents, mu,
             max_normal_force, K, rhs, H, g, A, b, C, lower, upper, out_vectors):
    """The QP of one control step, in place (shapes below; nv, na = nv - 6, nf = 6 K, n).

    Args:
        gains: The gains, in :data:`GAIN_NAMES` order.
        mass: Robot mass [kg].
        weight: m|g| [N] (the forces' scale in x).
        gravity: Gravity (3,) [m/s^2].
        jacobians: Task Jacobians (15, nv): left sole 6, right sole 6 (world-aligned, linear
            then angular), torso angular 3.
        velocities: Their velocities (15,).
        drifts: Their drifts ``J̇ v`` (15,).
        rotations: Left sole, right sole, torso rotations (3, 3, 3).
        positions: The soles' positions (2, 3) [m].
        active: Stance flags (2,) (1.0 / 0.0).
        anchor_positions: Stance anchors' positions (2, 3) [m].
        anchor_rotations: ... and rotations (2, 3, 3).
        ref_positions: The soles' reference positions (2, 3) [m].
        ref_rotations: ... rotations (2, 3, 3).
        ref_velocities: ... spatial velocities (2, 6).
        ref_accelerations: ... classical accelerations (2, 6).
        torso_rotation: The torso's reference rotation (3, 3).
        torso_velocity: ... angular velocity (3,) [rad/s].
        torso_acceleration: ... angular acceleration (3,) [rad/s^2].
        mass_matrix: CRBA's M (nv, nv), upper triangle (symmetrized here, in place).
        bias: Non-linear effects h (nv,).
        root_rotation: The root joint's rotation (3, 3).
        root_position: ... and position (3,) [m].
        q_joints: Measured joint angles (na,) [rad].
        v: Measured velocity (nv,).
        ref_joint_q: Reference joint angles (na,) [rad].
        ref_joint_v: ... rates (na,).
        ref_joint_a: ... accelerations (na,).
        ref_com: The plan's CoM r (3,) [m].
        ref_com_velocity: ṙ (3,).
        ref_com_acceleration: r̈ (3,).
        ref_k_g: k_G (3,) [kg m^2/s].
        ref_k_g_rate: k̇_G (3,) [N m].
        tau_ff: Feed-forward torques (na,) [N m].
        forces_ff: Feed-forward corner forces (nf,) [N].
        vertices: Sole corners in the sole frame (K, 3) [m].
        effort: Torque limits (na,) [N m].
        q_lower: Joint ranges' lower ends (na,) [rad].
        q_upper: ... upper ends (na,).
        normals: Each foot's surface normal (2, 3).
        tangents: ... tangents (2, 2, 3).
        mu: ... friction coefficient (2,).
        max_normal_force: Upper bound of each corner's normal force (2,) [N] (1e20: none).
        K: Work space: the stacked least-squares rows (15 + 6 + na, n).
        rhs: ... their targets.
        H: Out: Hessian (n, n).
        g: Out: gradient (n,).
        A: Out: the base rows of the dynamics ``M_b a - J_b^T f = -h_b`` (6, n).
        b: Out: their right-hand side (6,).
        C: Out: the inequality rows (torques ``τ = C x + h_j``, the joint ranges' identity
            set by the caller, the corners' friction pyramids and normals).
        lower: Out: their lower bounds.
        upper: Out: their upper bounds.
        out_vectors: Out: (2, 6) rows: the CoM (3), the momentum (6).
    """
    (com_kp, com_kd, momentum_kp, foot_kp, foot_kd, contact_kp, contact_kd, torso_kp,
     torso_kd, posture_kp, posture_kd, w_com, w_momentum, w_contact, w_swing, w_torso,
     w_posture, w_force, w_torque, torque_scale, w_regularization, horizon,
     margin) = gains[:23]
    nv = mass_matrix.shape[0]
    na = nv - 6
    k = vertices.shape[0]
    nf = 6 * k
    n = nv + nf
    for i in range(nv):
        for j in range(i):
            mass_matrix[i, j] = mass_matrix[j, i]
    M = mass_matrix
    # ---- the CoM and centroidal momentum from the base rows (composite inertia at the root)
    local_com = np.array([M[5, 1], M[3, 2], M[4, 0]]) / mass
    com = root_position + _matvec3(root_rotation, local_com)
    spatial = np.zeros(6)
    for r in range(6):
        for c in range(nv):
            spatial[r] += M[r, c] * v[c]
    linear = _matvec3(root_rotation, spatial[:3])
    lever = root_position - com
    angular = _matvec3(root_rotation, spatial[3:])
    angular[0] += lever[1] * linear[2] - lever[2] * linear[1]
    angular[1] += lever[2] * linear[0] - lever[0] * linear[2]
    angular[2] += lever[0] * linear[1] - lever[1] * linear[0]
    # ---- corners, the generalized force of the corner forces J_f (nv, nf), centroidal wrench
    force_map = np.empty((nv, nf))
    wrench = np.zeros((6, nf))
    for i in range(2):
        J = jacobians[6 * i:6 * i + 6]
        for c in range(k):
            lever = _matvec3(rotations[i], vertices[c])
            corner = positions[i] + lever - com
            column = 3 * (k * i + c)
            for a in range(nv):
                # J_lin^T + J_ang^T [r]x
                force_map[a, column] = J[0, a] + J[4, a] * lever[2] - J[5, a] * lever[1]
                force_map[a, column + 1] = J[1, a] + J[5, a] * lever[0] - J[3, a] * lever[2]
                force_map[a, column + 2] = J[2, a] + J[3, a] * lever[1] - J[4, a] * lever[0]
            for d in range(3):
                wrench[d, column + d] = 1.0
            # [p - r]x
            wrench[3, column + 1] = -corner[2]
            wrench[3, column + 2] = corner[1]
            wrench[4, column] = corner[2]
            wrench[4, column + 2] = -corner[0]
            wrench[5, column] = -corner[1]
            wrench[5, column + 1] = corner[0]
    # ---- the task targets (PD on the measured state)
    target = np.empty(15)
    sqrt_weight = np.empty(15)
    for i in range(2):
        R = rotations[i]
        if active[i] > 0.5:
            error = anchor_positions[i] - positions[i]
            rotation_error = _rotation_error(R, anchor_rotations[i])
            for d in range(3):
                target[6 * i + d] = contact_kp * error[d] - contact_kd * velocities[6 * i + d]
                target[6 * i + 3 + d] = (contact_kp * rotation_error[d]
                                         - contact_kd * velocities[6 * i + 3 + d])
            w = np.sqrt(w_contact)
        else:
            error = ref_positions[i] - positions[i]
            rotation_error = _rotation_error(R, ref_rotations[i])
            for d in range(3):
                target[6 * i + d] = (ref_accelerations[i, d] + foot_kp * error[d]
                                     + foot_kd * (ref_velocities[i, d] - velocities[6 * i + d]))
                target[6 * i + 3 + d] = (
                    ref_accelerations[i, 3 + d] + foot_kp * rotation_error[d]
                    + foot_kd * (ref_velocities[i, 3 + d] - velocities[6 * i + 3 + d]))
            w = np.sqrt(w_swing)
        for d in range(6):
            sqrt_weight[6 * i + d] = w
    torso_error = _rotation_error(rotations[2], torso_rotation)
    for d in range(3):
        target[12 + d] = (torso_acceleration[d] + torso_kp * torso_error[d]
                          + torso_kd * (torso_velocity[d] - velocities[12 + d]))
        sqrt_weight[12 + d] = np.sqrt(w_torso)
    for r in range(15):
        target[r] -= drifts[r]
    # ---- the stacked least-squares rows K x ~ rhs
    for r in range(15):
        for c in range(nv):
            K[r, c] = sqrt_weight[r] * jacobians[r, c]
        for c in range(nf):
            K[r, nv + c] = 0.0
        rhs[r] = sqrt_weight[r] * target[r]
    # centroidal momentum on the forces: (Σ f + m g) / m = r̈*, (Σ (p - r) x f) / m = k̇_G* / m
    rdd = (ref_com_acceleration + com_kp * (ref_com - com)
           + com_kd * (ref_com_velocity - linear / mass))
    kdot = ref_k_g_rate + momentum_kp * (ref_k_g - angular)
    for d in range(6):
        w = np.sqrt(w_com if d < 3 else w_momentum) / mass
        for c in range(nv):
            K[15 + d, c] = 0.0
        for c in range(nf):
            K[15 + d, nv + c] = w * weight * wrench[d, c]
        rhs[15 + d] = w * (mass * (rdd[d] - gravity[d]) if d < 3 else kdot[d - 3])
    # torques τ = C x + τ_0 (τ_0 = h_j), the base rows A x = b (Newton–Euler of the base)
    scale = np.sqrt(w_torque) / torque_scale
    for r in range(6):
        for c in range(nv):
            A[r, c] = M[r, c]
        for c in range(nf):
            A[r, nv + c] = -weight * force_map[r, c]
        b[r] = -bias[r]
    for r in range(na):
        for c in range(nv):
            C[r, c] = M[6 + r, c]
            K[21 + r, c] = scale * M[6 + r, c]
        for c in range(nf):
            value = -weight * force_map[6 + r, c]
            C[r, nv + c] = value
            K[21 + r, nv + c] = scale * value
        rhs[21 + r] = scale * (tau_ff[r] - bias[6 + r])
    # ---- the cost
    # H = KᵀK over the rows' nonzero column ranges (tasks: a; centroidal: f̂; torques: all),
    # plain loops (a BLAS product costs most of the kernel's compile time)
    for c in range(n):
        for d in range(n):
            H[c, d] = 0.0
        g[c] = 0.0
    for r in range(K.shape[0]):
        first, last = (0, nv) if r < 15 else ((nv, n) if r < 21 else (0, n))
        for c in range(first, last):
            value = K[r, c]
            if value == 0.0:
                continue
            g[c] -= value * rhs[r]
            for d in range(first, c + 1):
                H[c, d] += value * K[r, d]
    for c in range(n):
        for d in range(c):
            H[d, c] = H[c, d]
    for c in range(6):
        H[c, c] += w_regularization
    for c in range(na):
        H[6 + c, 6 + c] += w_posture + w_regularization
        g[6 + c] -= w_posture * (ref_joint_a[c] + posture_kp * (ref_joint_q[c] - q_joints[c])
                             + posture_kd * (ref_joint_v[c] - v[6 + c]))
    for c in range(nf):
        H[nv + c, nv + c] += w_force
        g[nv + c] -= w_force * forces_ff[c] / weight
    # ---- bounds of the torque and joint-range rows
    for r in range(na):
        lower[r] = -effort[r] - bias[6 + r]
        upper[r] = effort[r] - bias[6 + r]
        ahead = q_joints[r] + v[6 + r] * horizon
        lower[na + r] = 2.0 * (q_lower[r] + margin - ahead) / horizon**2
        upper[na + r] = 2.0 * (q_upper[r] - margin - ahead) / horizon**2
    # ---- the corners' friction pyramids (n facets inscribed in the cone, eq. 1) and normals
    facets = int(gains[23])
    inradius = gains[24] * np.cos(np.pi / facets)
    minimum = gains[25] / weight
    per_point = facets + 1
    for i in range(2):
        block = np.empty((per_point, 3))
        for f in range(facets):
            angle = 2.0 * np.pi * f / facets
            for d in range(3):
                block[f, d] = (np.cos(angle) * tangents[i, 0, d] + np.sin(angle) * tangents[i, 1, d]
                               - inradius * mu[i] * normals[i, d])
        block[facets] = normals[i]
        for c in range(k):
            row = 2 * na + (i * k + c) * per_point
            column = nv + (i * k + c) * 3
            for r in range(per_point):
                for cc in range(n):
                    C[row + r, cc] = 0.0
                for d in range(3):
                    C[row + r, column + d] = block[r, d]
                lower[row + r] = -1e20
                upper[row + r] = 0.0
            normal_row = row + facets
            if active[i] > 0.5:
                lower[normal_row] = minimum
                upper[normal_row] = (1e20 if max_normal_force[i] >= 1e20
                                     else max_normal_force[i] / weight)
            else:
                lower[normal_row] = 0.0
    out_vectors[0, :3] = com
    out_vectors[1, :3] = linear
    out_vectors[1, 3:6] = angular


def kernel_cached() -> bool | None:
    """Whether numba's on-disk cache holds :func:`assemble` compiled (None: cannot tell).

    Reads the cache index through numba's (private) cache API, as
    :func:`wholebody_cwc.solvers.knot_ipm.kernels_cached` does.
    """
    try:
        return bool(assemble._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - a numba without this API: no notice, nothing else
        return None
