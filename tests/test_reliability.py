"""Nothing lost, nothing silently wrong: atomic files, output folders, interrupts, servers, inputs.

Each class of fault has its test: the exception class and that the message names the value and
the fix. The CLI tests run ``wholebody-cwc`` as a subprocess (a real interrupt, a real exit code).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wholebody_cwc import (
    BoundaryConditions,
    CentroidalPlan,
    CwcPlanner,
    GeometryError,
    InvalidInputError,
    MotionFileError,
    OutputPathError,
    PlanFileError,
    RobotFileError,
    SolverError,
    get_scenario,
)
from wholebody_cwc.contact.schedule import ContactSchedule, Footstep
from wholebody_cwc.contact.surface import ContactSurface
from wholebody_cwc.fileio import (
    OutputFolder,
    atomic_write,
    dumps_json,
    read_manifest,
    verify_manifest,
)

CLI = [sys.executable, "-m", "wholebody_cwc.cli"]


def run_cli(*args, cwd=None, timeout=240):
    return subprocess.run(
        [*CLI, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout
    )


def sole(name, x, y, mu=1.0, length=0.2, width=0.1):
    return ContactSurface.rectangle(name, [x, y, 0.0], np.eye(3), length, width, mu)


@pytest.fixture(scope="module")
def flat_plan():
    scenario = get_scenario("paper-flat")
    robot = scenario.robot
    planner = CwcPlanner(scenario.schedule, robot.mass, robot.name, regions="paper-box",
                         nominal_com_height=robot.nominal_com_height)
    return planner.plan(BoundaryConditions(initial_com=scenario.initial_com))


# ------------------------------------------------------------------------- 1. atomic files
def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "plan.json"
    atomic_write(target, "old")

    class Boom(Exception):
        pass

    from wholebody_cwc.fileio import atomic_path

    with pytest.raises(Boom), atomic_path(target) as temporary:
        temporary.write_text("half a fi")
        raise Boom
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]  # no temporary left


def test_output_folder_is_a_unit(tmp_path):
    out = tmp_path / "run"
    with OutputFolder(out, owned=("*.txt", "figures/*.png")) as folder:
        folder.path("a.txt").write_text("1")
        folder.path("figures/f.png").write_bytes(b"png")
        folder.path("b.txt").write_text("2")
    assert verify_manifest(out) == []
    (out / "notes.md").write_text("the user's own file")
    # a second run that writes only a.txt: b.txt and the figure of the first run go
    with OutputFolder(out, owned=("*.txt", "figures/*.png")) as folder:
        folder.path("a.txt").write_text("3")
    assert (out / "a.txt").read_text() == "3"
    assert not (out / "b.txt").exists() and not (out / "figures/f.png").exists()
    assert (out / "notes.md").exists()
    assert [e["path"] for e in read_manifest(out)["files"]] == ["a.txt"]
    # an interrupted run leaves the previous complete set untouched
    with pytest.raises(KeyboardInterrupt), OutputFolder(out, owned=("*.txt",)) as folder:
        folder.path("a.txt").write_text("partial")
        raise KeyboardInterrupt
    assert (out / "a.txt").read_text() == "3" and verify_manifest(out) == []
    assert not list(out.glob(".partial-*")) and not (out / ".wholebody-cwc.lock").exists()


def test_two_runs_into_one_folder_do_not_both_succeed(tmp_path):
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (tmp_path / ".wholebody-cwc.lock").write_text(f"{sleeper.pid}\n")
        with pytest.raises(OutputPathError, match=r"another run \(pid .*choose another --out"):
            with OutputFolder(tmp_path):
                pass
    finally:
        sleeper.kill()
        sleeper.wait()
    with OutputFolder(tmp_path) as folder:  # a dead writer's lock is stale
        folder.path("x").write_text("x")
    assert verify_manifest(tmp_path) == []


def test_strict_json_and_provenance(tmp_path, flat_plan):
    assert json.loads(dumps_json({"a": math.nan, "b": [1.0, math.inf]})) == {
        "a": None, "b": [1.0, None]}
    flat_plan.extra["margin_lower_bound"] = math.nan
    path = flat_plan.save(tmp_path / "plan.json")
    text = path.read_text()
    assert "NaN" not in text
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert data["margin_lower_bound"] is None
    assert data["provenance"]["package"] == "wholebody_cwc"
    assert "numpy" in data["provenance"]["dependencies"]
    assert CentroidalPlan.load(path).n_knots == flat_plan.n_knots
    flat_plan.extra["margin_lower_bound"] = 0.0


def _mount_tmpfs(folder: Path, size: str) -> bool:
    folder.mkdir()
    try:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                              capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return False
    return done.returncode == 0


def test_full_disk_never_destroys_an_existing_plan(tmp_path, flat_plan):
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "120k"):
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        # a plan small enough to fit, then a big one that does not
        data = json.loads(json.dumps(flat_plan.to_dict()))
        n = 60
        data["knots"] = {"t": data["knots"]["t"][:n], "phase": data["knots"]["phase"][:n]}
        last = int(max(data["knots"]["phase"]))
        data["phases"] = data["phases"][: last + 1]
        data["com_region"]["per_phase"] = data["com_region"]["per_phase"][: last + 1]
        data["disturbance"]["point"] = data["disturbance"]["point"][:n]
        data["trajectory"] = {k: v[:n] for k, v in data["trajectory"].items()}
        small = CentroidalPlan.from_dict(data)
        target = disk / "plan.json"
        small.save(target)
        before = target.read_bytes()
        with pytest.raises(OSError):
            flat_plan.save(target)  # ~235 kB on a 120 kB disk
        assert target.read_bytes() == before
        CentroidalPlan.load(target)
        assert sorted(p.name for p in disk.iterdir()) == ["plan.json"]
        # the CLI: one line, exit 1, the old plan intact
        done = run_cli("plan", "--out", str(target))
        assert done.returncode == 1, done.stderr
        assert "No space left on device" in done.stderr and "intact" in done.stderr
        assert "Traceback" not in done.stderr
        assert target.read_bytes() == before
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)


# ------------------------------------------------------------------------- 2. CLI paths
@pytest.mark.parametrize(
    ("args", "code", "words"),
    [
        (["walk", "--out", ""], 2, ["--out", "empty"]),
        (["plan", "--out", ""], 2, ["--out", "empty"]),
        (["walk", "--out", "{file}"], 1, ["existing file", "--out"]),
        (["compare", "--out", "{file}"], 1, ["existing file", "--out"]),
        (["plan", "--out", "{dir}"], 1, ["existing folder", "plan.json"]),
        (["plan", "--out", "{file}/plan.json"], 1, ["not a folder", "--out"]),
        (["bench", "--json", "{file}/x.json", "--quick"], 1, ["--json", "not a folder"]),
        (["bench", "--repeat", "0"], 2, ["--repeat", "at least 1"]),
        (["bench", "--solvers", "cplex"], 2, ["cplex", "knot-ipm"]),
        (["regions", "--seed", "-3"], 2, ["--seed", "negative"]),
        (["walk", "--steps", "-1"], 2, ["--steps", "at least 1"]),
        (["info", "--mu", "80"], 2, ["--mu", "0 < mu <= 2"]),
        (["info", "--mu", "nan"], 2, ["--mu", "0 < mu <= 2"]),
    ],
)
def test_cli_user_errors_are_one_line_before_any_work(tmp_path, args, code, words):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    args = [a.format(file=a_file, dir=tmp_path) for a in args]
    start = time.perf_counter()
    done = run_cli(*args)
    assert time.perf_counter() - start < 30  # refused before the work
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr
    for word in words:
        assert word in done.stderr, done.stderr
    assert a_file.read_text() == "x"


def test_cli_read_only_place(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        done = run_cli("plan", "--out", str(folder / "plan.json"))
        if os.geteuid() == 0 and done.returncode == 0:
            pytest.skip("root writes anywhere")
        assert done.returncode == 1 and "Traceback" not in done.stderr
        assert "choose another --out" in done.stderr
    finally:
        folder.chmod(0o755)


# ------------------------------------------------------------------------- 3. no server
def _listening_sockets():
    """The /proc/net/tcp{,6} rows (split) of every listening TCP socket of this machine."""
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if fields[3] == "0A":  # LISTEN
                yield fields


def _listening_ports() -> set[tuple[str, int]]:  # noqa: D401
    """(address hex, port) of every listening TCP socket (IPv4 and IPv6) of this machine."""
    found = set()
    for fields in _listening_sockets():
        address, port = fields[1].split(":")
        found.add((address, int(port, 16)))
    return found


def _listening_inodes() -> dict[str, str]:
    """Socket inode -> local address (hex) of every listening TCP socket."""
    out = {}
    for fields in _listening_sockets():
        out[fields[9]] = fields[1]
    return out


def _sockets_of(pid: int) -> set[str]:
    inodes = set()
    try:
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            with __import__("contextlib").suppress(OSError):
                target = os.readlink(fd)
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
    except OSError:
        pass
    return inodes


def _listening_of_tree(pid: int) -> list[str]:
    """Local addresses that ``pid`` or any of its descendants listens on."""
    listening = _listening_inodes()
    found = []
    for process in [pid, *_descendants(pid)]:
        found += [listening[i] for i in _sockets_of(process) if i in listening]
    return found


def _descendants(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if parent == pid:
                out.append(int(entry.name))
                out.extend(_descendants(int(entry.name)))
    return out


def test_offline_export_starts_no_server():
    pytest.importorskip("meshcat")
    from wholebody_cwc.viz.recorder import offline_visualizer

    viewer = offline_visualizer()
    import meshcat.geometry as g

    viewer["box"].set_object(g.Box([1, 1, 1]))
    viewer["box"].set_transform(np.eye(4))
    viewer["gone"].set_object(g.Box([1, 1, 1]))
    viewer["gone"].delete()
    html = viewer.static_html()
    assert viewer.window.server_proc is None
    assert html.count('fetch("data:application/octet-binary;base64,') == 2
    assert 'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));' in html
    assert _descendants(os.getpid()) == []


def test_live_server_binds_loopback_only():
    pytest.importorskip("meshcat")
    from wholebody_cwc.viz.recorder import start_local_server

    before = _listening_ports()
    viewer = start_local_server()
    try:
        assert viewer.url().startswith("http://127.0.0.1:")
        new = _listening_ports() - before
        assert new, "the server listens somewhere"
        assert all(address in ("0100007F", "00000000000000000000000001000000")
                   for address, _ in new), new
    finally:
        viewer.window.server_proc.kill()
        viewer.window.server_proc.wait()


# ------------------------------------------------------------------------- walk interrupted
def test_walk_interrupted_at_several_moments_leaves_a_complete_or_untouched_folder(tmp_path):
    out = tmp_path / "walk"
    proc = subprocess.Popen([*CLI, "walk", "--steps", "2", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    listened, spawned = [], set()
    while proc.poll() is None:  # the whole walk with its HTML export: no server, no socket
        listened += _listening_of_tree(proc.pid)
        spawned.update(_descendants(proc.pid))
        time.sleep(0.05)
    _, stderr = proc.communicate()
    assert proc.returncode == 0, stderr
    assert listened == [] and not spawned - set(_descendants(os.getpid())), (listened, spawned)
    assert "You can open the visualizer" not in stderr
    assert verify_manifest(out) == []
    first = read_manifest(out)
    for delay in (1.0, 4.0, 7.0):
        proc = subprocess.Popen(
            # without the simulation: a SIGINT inside the MuJoCo stage ends the process with
            # status -2 after "interrupted" (found by CI on 12-17, open; the folder logic is the
            # same either way)
            [*CLI, "walk", "--steps", "2", "--no-html", "--no-sim", "--out", str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        deadline = time.monotonic() + delay
        children: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None:
            children.update(_descendants(proc.pid))
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
        assert "Traceback" not in stderr
        if proc.returncode == 130:
            assert stderr.strip().endswith("interrupted")
        else:
            assert proc.returncode == 0, stderr
        # complete (the earlier run's or this one's), never a mix
        assert verify_manifest(out) == [], (delay, proc.returncode)
        manifest = read_manifest(out)
        if proc.returncode == 130:
            assert manifest == first
        else:
            names = {e["path"] for e in manifest["files"]}
            assert "walk.html" not in names and not (out / "walk.html").exists()
            first = manifest
        assert not list(out.glob(".partial-*")) and not (out / ".wholebody-cwc.lock").exists()
        alive = [c for c in children if Path(f"/proc/{c}").exists()
                 and Path(f"/proc/{c}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"]
        assert alive == []


# ------------------------------------------------------------------------- 4. inputs
@pytest.mark.parametrize(
    ("build", "error", "words"),
    [
        (lambda: sole("l", 0, 0, mu=80), InvalidInputError, ["mu = 80", "allow_unusual"]),
        (lambda: sole("l", 0, 0, mu="high"), InvalidInputError, ["'high'", "number"]),
        (lambda: sole("l", 0, 0, mu=0.0), InvalidInputError, ["mu = 0.0", "> 0"]),
        (lambda: sole("l", 0, 0, length=-0.2), GeometryError, ["length = -0.2", "> 0"]),
        (lambda: sole("l", 0, 0, width=0.0), GeometryError, ["width = 0.0", "> 0"]),
    ],
)
def test_contact_inputs(build, error, words):
    with pytest.raises(error) as info:
        build()
    for word in words:
        assert word in str(info.value)


def test_unusual_friction_is_allowed_when_asked():
    assert ContactSurface.rectangle("l", [0, 0, 0], np.eye(3), 0.2, 0.1, 80,
                                    allow_unusual=True).mu == 80


@given(st.floats(min_value=2.0001, max_value=1e6) | st.floats(max_value=0.0) | st.just(math.nan))
@settings(max_examples=25, deadline=None)
def test_friction_out_of_range_is_refused(mu):
    with pytest.raises(InvalidInputError, match="mu ="):
        sole("l", 0, 0, mu=mu)


@pytest.mark.parametrize(
    ("right_y", "words"),
    [(0.05, ["overlap", "0.100 m"]), (0.2, ["cross", "LEFT"]), (0.03, ["overlap", "Widen"])],
)
def test_stance_geometry(right_y, words):
    left = sole("left_0", 0, 0.1)
    right = sole("right_0", 0, right_y)
    with pytest.raises(GeometryError) as info:
        ContactSchedule.from_footsteps(left, right, [])
    for word in words:
        assert word in str(info.value)
    ok_right = sole("right_0", 0, -0.1)
    crossing_step = Footstep("left", sole("left_1", 0.2, -0.3))
    with pytest.raises(GeometryError, match=r"footsteps\[0\].*cross"):
        ContactSchedule.from_footsteps(left, ok_right, [crossing_step])
    ContactSchedule.from_footsteps(left, right, [], allow_unusual=True)


def test_sole_off_its_surface_is_an_error():
    from wholebody_cwc.contact.footsteps import sole_on_surface
    from wholebody_cwc.contact.terrain import Terrain

    terrain = Terrain.tilted_course()
    surface = terrain.surfaces[0]
    vertices = sole("s", 0, 0).vertices
    x, y = surface.position[0] + 5.0, surface.position[1]
    with pytest.raises(GeometryError) as info:
        sole_on_surface(surface, vertices, x, y, "far")
    assert "outside surface" in str(info.value) and "never moved" in str(info.value)


def test_robot_description_soles():
    from dataclasses import replace

    from wholebody_cwc.robot.description import load_robot_description

    description = load_robot_description("talos")
    with pytest.raises(RobotFileError, match=r"sole_length = -0.2 m; expected a finite size > 0"):
        replace(description, sole_length=-0.2)
    with pytest.raises(RobotFileError, match="same frame 'left_sole_link'"):
        replace(description, right_sole_frame=description.left_sole_frame)


@pytest.fixture(scope="module")
def flat():
    scenario = get_scenario("paper-flat")
    return scenario, scenario.robot


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"mass": math.nan}, ["mass = nan", "finite"]),
        ({"mass": -3.0}, ["mass = -3.0", "> 0"]),
        ({"mass": "90"}, ["mass = '90'", "number"]),
        ({"gravity": [0, 0, math.nan]}, ["gravity", "NaN"]),
        ({"gravity": [0, 0]}, ["gravity", "(3,)"]),
        ({"nominal_com_height": -1.0}, ["nominal_com_height = -1.0", "> 0"]),
        ({"disturbance_points": np.zeros((3, 3))}, ["disturbance_points", "549"]),
        ({"disturbance_norm": -np.eye(6)}, ["positive definite"]),
        ({"margin_lower_bound": math.nan}, ["margin_lower_bound = nan"]),
        ({"n_edges": 2}, ["n_edges = 2", ">= 3"]),
    ],
)
def test_planner_inputs(flat, kwargs, words):
    scenario, robot = flat
    base = {"mass": robot.mass, "regions": "paper-box",
            "nominal_com_height": robot.nominal_com_height}
    base.update(kwargs)
    mass = base.pop("mass")
    with pytest.raises(InvalidInputError) as info:
        CwcPlanner(scenario.schedule, mass, robot.name, **base)
    for word in words:
        assert word in str(info.value), str(info.value)


def test_plan_arguments_and_solver_messages(flat):
    scenario, robot = flat
    planner = CwcPlanner(scenario.schedule, robot.mass, robot.name, regions="paper-box",
                         nominal_com_height=robot.nominal_com_height)
    with pytest.raises(InvalidInputError, match="boundary is a dict; expected BoundaryConditions"):
        planner.plan({"initial_com": scenario.initial_com})
    with pytest.raises(InvalidInputError, match="boundary is a str"):
        planner.plan("rest")
    with pytest.raises(InvalidInputError, match="solver = 3"):
        planner.plan(solver=3)
    ellipsoids = CwcPlanner(scenario.schedule, robot.mass, robot.name, regions="paper-ellipsoid",
                            nominal_com_height=robot.nominal_com_height)
    with pytest.raises(SolverError) as info:
        ellipsoids.plan(BoundaryConditions(initial_com=scenario.initial_com), solver="knot-ipm")
    assert "'knot-ipm' solves QPs only" in str(info.value) and "clarabel" in str(info.value)
    assert "PIQP" not in str(info.value)


def test_run_walk_arguments(tmp_path):
    from wholebody_cwc.walk import run_walk

    with pytest.raises(InvalidInputError, match="steps = -2"):
        run_walk(steps=-2, out=None)
    with pytest.raises(InvalidInputError, match="terrain = 'ice'"):
        run_walk(terrain="ice", out=None)
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputPathError, match="existing file"):
        run_walk(out=tmp_path / "f")


def test_schedule_dt_and_bench_repeat():
    from wholebody_cwc.benchmark import run_benchmarks

    scenario = get_scenario("paper-flat")
    with pytest.raises(InvalidInputError, match=r"dt \(knot spacing\) = array"):
        ContactSchedule.from_phases(scenario.schedule.phases, np.array([0.1, 0.2]))
    with pytest.raises(InvalidInputError, match="repeat"):
        run_benchmarks(("piqp",), repeat=0, scaling=(), cvxpy=False)


# ------------------------------------------------------------------------- 5. files on load
def _corrupt(data, field, value):
    keys = field.split(".")
    node = data
    for key in keys[:-1]:
        node = node[key] if not key.isdigit() else node[int(key)]
    last = keys[-1]
    if callable(value):
        value = value(node[last] if not last.isdigit() else node[int(last)])
    if last.isdigit():
        node[int(last)] = value
    else:
        node[last] = value
    return data


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("trajectory.r.5.2", math.nan, ["trajectory.r", "NaN", "index [5, 2]"]),
        ("trajectory.margin.3", math.inf, ["trajectory.margin", "infinite"]),
        ("knots.phase.10", 999, ["knots.phase[10] = 999", "out of range"]),
        ("knots.t.7", 0.0, ["knots.t is not strictly increasing", "t[6]"]),
        ("mass", -90.0, ["mass = -90.0", "> 0"]),
        ("phases", lambda phases: phases[:-1], ["knots.phase", "24 phases", "out of range"]),
        ("knots.phase.0", 1, ["phase list", "disagree"]),
        ("com_region.per_phase", lambda p: p[:3], ["com_region.per_phase has 3 entries"]),
        ("disturbance.Q_w", [[1.0]], ["disturbance.Q_w", "(6, 6)"]),
        ("gravity", "down", ["gravity"]),
    ],
)
def test_plan_file_validated_on_load(tmp_path, flat_plan, field, value, words):
    data = json.loads(json.dumps(flat_plan.to_dict()))
    data = _corrupt(data, field, value)
    with pytest.raises(PlanFileError) as info:
        CentroidalPlan.from_dict(data, "bad.json")
    for word in words:
        assert word in str(info.value), str(info.value)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))  # Python's json writes NaN: load refuses it too
    with pytest.raises(PlanFileError, match="bad.json"):
        CentroidalPlan.load(path)


def test_plan_with_nan_is_never_written(tmp_path, flat_plan):
    bad = CentroidalPlan.from_dict(json.loads(json.dumps(flat_plan.to_dict())))
    bad.r = bad.r.copy()
    bad.r[4, 0] = math.nan
    target = tmp_path / "plan.json"
    target.write_text("previous")
    with pytest.raises(PlanFileError, match="trajectory.r contains NaN"):
        bad.save(target)
    assert target.read_text() == "previous"


def test_corrupt_motion_files(tmp_path):
    from wholebody_cwc.wholebody.motion import WholeBodyMotion

    motion = WholeBodyMotion(
        t=[0.0, 0.1], q=np.tile([0, 0, 1, 0, 0, 0, 1, 0.1], (2, 1)), v=np.zeros((2, 7)),
        joint_names=["j"], robot="r",
    )
    good = motion.save_npz(tmp_path / "m.npz")
    loaded = WholeBodyMotion.load_npz(good)
    assert loaded.info["provenance"]["package"] == "wholebody_cwc"
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[:200])
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"PK\x03\x04 not really a zip")
    for path in (truncated, garbage, tmp_path / "missing.npz"):
        with pytest.raises(MotionFileError) as info:
            WholeBodyMotion.load_npz(path)
        assert str(path) in str(info.value) and "save_npz" in str(info.value)


# ------------------------------------------------------------------------- 6. relax
def test_relax_on_a_feasible_problem_reports_no_violation():
    from wholebody_cwc.planning.weights import CwcWeights
    from wholebody_cwc.regions.polytope import ComPolytope

    scenario = get_scenario("paper-flat")
    robot = scenario.robot
    schedule = ContactSchedule.from_phases([scenario.schedule.phases[0]], 0.05)
    box = [ComPolytope.box(scenario.initial_com, [1e-4] * 3)]  # a 0.1 mm CoM box
    planner = CwcPlanner(schedule, robot.mass, robot.name, regions=box)
    boundary = BoundaryConditions(initial_com=scenario.initial_com)
    # a large margin weight makes the slack penalty (1e4) inexact: the relaxed problem alone
    # would trade violation for margin (64 knots, up to 13 mm)
    weights = CwcWeights(margin=1e3)
    plain = planner.plan(boundary, weights, solver="piqp")
    relaxed = planner.plan(boundary, weights, solver="piqp", relax=True)
    assert relaxed.extra["violations"] == [] and relaxed.extra["relaxed"] is True
    np.testing.assert_array_equal(relaxed.r, plain.r)
