"""Checks of user input: each returns the value in the form the solver uses, or raises a
``ValueError`` that names the parameter and the allowed range. Booleans, strings and bytes are
never numbers here."""
from __future__ import annotations

import math
import numbers

import numpy as np


def shown(value, width: int = 100) -> str:
    """``repr(value)`` for a message: one line of at most ``width`` characters (an array of
    more than 8 values by its shape and dtype: numpy's repr spans lines)."""
    if isinstance(value, np.ndarray) and (value.ndim > 1 or value.size > 8):
        return f"an array of shape {value.shape} ({value.dtype})"
    text = repr(value)
    if "\n" in text:
        text = " ".join(text.split())
    return text if len(text) <= width else text[:width - 3] + "..."


def choice(name, value, allowed):
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name} must be one of {sorted(allowed)}, got {shown(value)}")
    return value


def finite_number(name, value, *, low=None, low_open=True, high=None):
    """``value`` as a float, or a ``ValueError`` naming ``name`` and the allowed range."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {shown(value)}")
    value = float(value)
    if low is not None and (value <= low if low_open else value < low):
        raise ValueError(f"{name} must be {'>' if low_open else '>='} {low}, got {shown(value)}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high}, got {shown(value)}")
    return value


def integer(name, value, *, low=None, high=None):
    """``value`` as an int (not a bool, not a float), within ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {shown(value)}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        bound = (f"in [{low}, {high}]" if low is not None and high is not None else
                 f">= {low}" if low is not None else f"<= {high}")
        raise ValueError(f"{name} must be an integer {bound}, got {value}")
    return value


def magnitude_limit(g: float, dtype: str = "f64") -> float:
    """The largest depth, discharge or length a problem parameter (or profile value) may have:
    ``(max float / 1e6)^(1/3) / g``. The solver's pair fluxes multiply a wave speed
    ``sqrt(g h)`` by ``g h^2`` (about ``g^1.5 h^2.5``); beyond this bound they overflow."""
    big = float(np.finfo(np.float64 if dtype == "f64" else np.float32).max)
    return (big / 1e6) ** (1.0 / 3.0) / max(float(g), 1.0)


def is_number(value) -> bool:
    """A real number (Python or numpy), not a bool, a string or bytes."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def real_array(name, value, what):
    """``value`` (a number or a nested sequence/array of them) as a float64 array; a
    ``ValueError`` naming ``name`` for booleans, strings, bytes, objects or complex values
    (numpy would read ``"1.0"``, ``b"1"`` and ``True`` as 1)."""
    if isinstance(value, np.ndarray):
        arr = value
    elif is_number(value):
        return np.asarray(float(value))
    elif isinstance(value, (str, bytes, bool, np.bool_)) or value is None:
        raise ValueError(f"{name} must be {what}, got {shown(value)}")
    elif isinstance(value, numbers.Complex):
        raise ValueError(f"{name} must be real, got {shown(value)}")
    else:        # a sequence: each element looked at (numpy would turn [1, True] into [1, 1])
        try:
            arr = np.asarray(value, dtype=object)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be {what}") from None
        if arr.size and not all(is_number(v) for v in arr.flat):
            bad = next(v for v in arr.flat if not is_number(v))
            raise ValueError(f"{name} must be {what}, got an element {shown(bad)}")
    if np.iscomplexobj(arr):
        raise ValueError(f"{name} must be real, got complex values")
    if arr.dtype.kind == "O" and arr.size and all(is_number(v) for v in arr.flat):
        arr = arr.astype(np.float64)
    if arr.dtype.kind not in "iuf":
        kinds = {"b": "booleans", "U": "strings", "S": "bytes", "O": "objects"}
        raise ValueError(f"{name} must be {what}, got {kinds.get(arr.dtype.kind, arr.dtype)}"
                         + (f" ({arr.flat[0]!r}...)" if arr.size else ""))
    return arr.astype(np.float64, copy=False)


def profile(name, value, x, *, nonnegative=False, limit=None):
    """A number, a callable of x, or an array of length n (numbers: booleans, strings and
    bytes are refused), as a finite float64 array."""
    what = f"a number, a callable of x, or an array of length {x.size}"
    if callable(value):
        try:
            arr = value(x.copy())
        except Exception as exc:  # a user callable failing is a bad parameter
            raise ValueError(f"{name}: calling it on the particle positions failed: {exc}") from exc
        what = "numbers (what its callable returns)"
    else:
        arr = value
    arr = real_array(name, arr, what)
    if arr.ndim == 0:
        arr = np.full(x.size, float(arr))
    if arr.shape != x.shape:
        raise ValueError(f"{name} must have length n={x.size}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite everywhere (found NaN or Inf)")
    if nonnegative and np.any(arr < 0.0):
        raise ValueError(f"{name} must be >= 0 everywhere (min {arr.min():.3g})")
    if limit is not None and arr.size:
        within_limit(name, float(np.abs(arr).max()), limit)
    return arr


def within_limit(name, peak, limit, at=""):
    """A ``ValueError`` unless ``peak <= limit``, the largest magnitude the pair fluxes take
    without overflow (``magnitude_limit``); ``at``: where it was met (e.g. `` at t=2``)."""
    if peak > limit:
        raise ValueError(f"{name} must be within +-{limit:.3g} (the fluxes overflow beyond), "
                         f"got {peak:.3g}{at}")


def plane_profile(name, value, X, Y, *, low=None, limit=None) -> np.ndarray:
    """A number, a callable ``f(x, y)`` of the particles' positions (copies) or an array that
    broadcasts to ``(nx, ny)`` -> a finite ``(nx, ny)`` float64 array (at least ``low``, within
    ``+-limit``); its entries checked as the 1D profiles' are (``real_array``: no
    booleans, strings or complex values); a ``ValueError`` names it."""
    what = f"a number, a callable f(x, y) or an array of shape {X.shape}"
    if callable(value):
        try:
            value = value(X.copy(), Y.copy())
        except Exception as exc:       # the user's function: say which one failed
            raise ValueError(f"{name}(x, y) raised {type(exc).__name__}: {exc}") from None
    arr = real_array(name, value, what)
    try:
        arr = np.broadcast_to(arr, X.shape).astype(np.float64)
    except ValueError:
        raise ValueError(f"{name} must be {what}, got shape {arr.shape}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite everywhere")
    if low is not None and np.any(arr < low):
        raise ValueError(f"{name} must be >= {low}, got {arr.min():g}")
    if limit is not None and arr.size:
        within_limit(name, float(np.abs(arr).max()), limit)
    return arr
