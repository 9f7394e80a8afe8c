"""QP backends behind one interface (knot-ipm, PIQP, ProxSuite, Clarabel), chosen by name."""

from .base import QpBackend, QpProblem, QpSolution
from .registry import BACKENDS, get_backend

__all__ = [
    "BACKENDS",
    "QpBackend",
    "QpProblem",
    "QpSolution",
    "get_backend",
]
