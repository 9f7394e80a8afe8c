"""One exception hierarchy for the whole package.

Every error raised on bad user input derives from :class:`WholeBodyCwcError`; subclasses also derive
from the matching builtin (``ValueError``, ``KeyError``, ...) so generic handlers keep working.
Messages name the offending value, what was expected, and how to fix it.
"""

from __future__ import annotations


class WholeBodyCwcError(Exception):
    """Base class of every exception raised by wholebody_cwc."""


class InvalidInputError(WholeBodyCwcError, ValueError):
    """A user-supplied value is malformed (NaN, wrong shape, out of range, ...)."""


class RobotNotFoundError(WholeBodyCwcError, KeyError):
    """A robot name is not in the registry."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class FrameNotFoundError(WholeBodyCwcError, KeyError):
    """A frame name is not in the robot model."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class RobotFileError(WholeBodyCwcError, ValueError):
    """A robot description file (``robots/*.toml``) is malformed or points to missing files."""


class GeometryError(WholeBodyCwcError, ValueError):
    """A contact polygon or a region is degenerate, non-convex or empty."""


class PlanningError(WholeBodyCwcError, RuntimeError):
    """The planning problem is infeasible or the solver failed.

    Attributes:
        phase: Index of the first phase that cannot be satisfied, if known.
        knot: Index of the first knot that cannot be satisfied, if known.
        cause: Human-readable likely cause.
    """

    def __init__(
        self,
        message: str,
        phase: int | None = None,
        knot: int | None = None,
        cause: str | None = None,
    ):
        super().__init__(message)
        self.phase = phase
        self.knot = knot
        self.cause = cause


class SolverError(WholeBodyCwcError, RuntimeError):
    """A QP backend is unknown, not installed, or failed to return a solution."""


class PlanFileError(WholeBodyCwcError, ValueError):
    """A plan file is malformed or has an unsupported format version."""


class OutputPathError(WholeBodyCwcError, OSError):
    """An output path cannot be written; raised before any work.

    Empty, a folder where a file is meant (or the reverse), not writable, or locked by another
    run.
    """

    def __str__(self) -> str:  # OSError would prefix an errno
        return str(self.args[0]) if self.args else ""


class MotionFileError(InvalidInputError):
    """A whole-body motion file (``.npz``) is unreadable, corrupt or inconsistent."""


class SimulationError(WholeBodyCwcError, RuntimeError):
    """A physics simulation cannot run.

    A folder that is not a walk's output, a model MuJoCo cannot build, or a controller QP
    without a solution.
    """


class SweepError(WholeBodyCwcError, RuntimeError):
    """A distributed sweep cannot run (no Dask scheduler at the given address)."""
