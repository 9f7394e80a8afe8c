"""QP backends by name: ``knot-ipm`` (default), ``piqp``, ``proxsuite``, ``clarabel``.

Each backend is imported when first asked for, so importing the registry is cheap.
"""

from __future__ import annotations

from ..exceptions import SolverError
from .base import QpBackend
from .clarabel_ import ClarabelBackend
from .piqp_ import PiqpBackend


def _proxsuite_backend() -> type[QpBackend]:
    from .proxsuite_ import ProxsuiteBackend

    return ProxsuiteBackend


def _knot_ipm_backend() -> type[QpBackend]:
    from .knot_ipm import KnotIpmBackend

    return KnotIpmBackend


#: Backend classes by name (ProxSuite's adapter lives in :mod:`wholebody_cwc.solvers.proxsuite_`,
#: the structure-exploiting interior point in :mod:`wholebody_cwc.solvers.knot_ipm`).
BACKENDS = {
    "knot-ipm": _knot_ipm_backend,
    "piqp": lambda: PiqpBackend,
    "proxsuite": _proxsuite_backend,
    "clarabel": lambda: ClarabelBackend,
}


def get_backend(name: str | QpBackend, **options) -> QpBackend:
    """Backend instance by name (``"piqp"``, ``"proxsuite"``, ``"clarabel"``) or pass-through.

    Raises:
        SolverError: unknown name (the message lists the valid ones) or backend not installed.
    """
    if isinstance(name, QpBackend):
        return name
    if name not in BACKENDS:
        raise SolverError(f"unknown solver {name!r}; choose one of {', '.join(BACKENDS)}.")
    module = {"knot-ipm": "numba", "piqp": "piqp", "proxsuite": "proxsuite",
              "clarabel": "clarabel"}[name]
    try:
        __import__(module)
    except ImportError as error:
        raise SolverError(
            f"solver {name!r} is not installed; install it with `pip install {module}`."
        ) from error
    return BACKENDS[name]()(**options)

