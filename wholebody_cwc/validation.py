"""Input checks shared by the package's constructors (messages name the value and the fix)."""

from __future__ import annotations

import numpy as np

from .exceptions import InvalidInputError


def finite_array(name: str, value, shape: tuple[int, ...],
                 error: type[Exception] = InvalidInputError) -> np.ndarray:
    """``value`` as a float array of ``shape`` with finite entries, else ``error``.

    Args:
        name: How the value is named in the message (e.g. ``"ContactSurface 'l' position"``).
        value: Anything ``numpy.array`` converts.
        shape: Expected shape.
        error: Exception class to raise (a :class:`~wholebody_cwc.WholeBodyCwcError`).
    """
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} = {value!r}; expected numbers of shape {shape}.") from exc
    if array.shape != shape:
        raise error(f"{name} has shape {array.shape}; expected {shape}.")
    if not np.all(np.isfinite(array)):
        raise error(
            f"{name} = {array.tolist()} contains NaN or infinite values; expected finite numbers."
        )
    return array


def finite_scalar(name: str, value, unit: str = "", positive: bool = False,
                  error: type[Exception] = InvalidInputError) -> float:
    """``value`` as a finite float (``> 0`` if ``positive``), else ``error`` naming it.

    Strings, dicts, arrays and booleans are refused (a number is expected).
    """
    import numbers

    units = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(f"{name} = {value!r} (a {type(value).__name__}); expected a number{units}.")
    number = float(value)
    if not np.isfinite(number):
        raise error(f"{name} = {number}{units}; expected a finite number.")
    if positive and number <= 0:
        raise error(f"{name} = {number}{units}; expected a value > 0.")
    return number
