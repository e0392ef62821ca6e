"""Argument checks shared by the :mod:`ilc` modules (private): the package's one toolkit.

Each check raises an :mod:`ilc.exceptions` error whose message names the argument, the expected
and the given value, and whose ``.argument`` is the argument's name (for ``"plant.dt"``, the
argument ``"plant"``). Every helper takes ``(name, value, ...)``:

- arrays: :func:`finite_array`, :func:`trajectory`, :func:`matrix` (real dtypes only: complex,
  bool, string and object arrays are refused, never cast);
- gains and weights: :func:`gain_value`, :func:`gain`, :func:`as_weight`;
- scalars: :func:`as_real`, :func:`positive`, :func:`as_int`, :func:`as_seed`, :func:`as_flag`;
- options and objects: :func:`as_choice`, :func:`as_instance`, :func:`as_callable`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from typing import Any

import numpy as np

from ilc.exceptions import ILCValueError, NonFiniteError, ShapeError

_REAL_KINDS = "iuf"  # signed, unsigned, float: complex, bool, str, object are refused


def argument_of(name: str) -> str:
    """The argument a (possibly dotted) name belongs to: ``"plant.dt"`` -> ``"plant"``."""
    return name.partition(".")[0]


def short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, for messages."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def real_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array (a copy); non-real dtypes refused instead of cast."""
    try:
        arr = value if isinstance(value, np.ndarray) else np.asarray(value)
    except (TypeError, ValueError, OverflowError) as exc:  # ragged lists, huge ints
        raise ILCValueError(
            f"{name}: expected a real numeric array, got {type(value).__name__}",
            argument_of(name),
        ) from exc
    if arr.dtype.kind not in _REAL_KINDS:
        given = (
            "complex values (the imaginary part would be lost)"
            if arr.dtype.kind == "c"
            else f"{type(value).__name__} of dtype {arr.dtype}"
        )
        raise ILCValueError(
            f"{name}: expected a real numeric array, got {given}", argument_of(name)
        )
    return np.array(arr, dtype=float)


def finite_array(name: str, value: Any, ndim: int | None = None) -> np.ndarray:
    """``value`` as a float array, checked finite (and of ``ndim`` dimensions when given)."""
    arr = real_array(name, value)
    if ndim is not None and arr.ndim != ndim:
        raise ShapeError(
            f"{name}: expected a {ndim}-D array, got shape {arr.shape}", argument_of(name)
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise NonFiniteError(
            f"{name}: expected finite values, got {bad} NaN/inf of {arr.size}", argument_of(name)
        )
    return arr


def trajectory(name: str, value: Any, n_samples: int, width: int) -> np.ndarray:
    """A trial signal as a finite ``(n_samples, width)`` array; 1-D accepted when width is 1."""
    arr = finite_array(name, value)
    if arr.ndim == 1 and width == 1:
        arr = arr.reshape(-1, 1)
    if arr.shape != (n_samples, width):
        raise ShapeError(
            f"{name}: expected shape ({n_samples}, {width}) (n_samples, width), got {arr.shape}",
            argument_of(name),
        )
    return arr


def matrix(name: str, value: Any, shape: tuple[int, int]) -> np.ndarray:
    """A finite matrix of exactly ``shape``."""
    arr = finite_array(name, value)
    if arr.shape != shape:
        raise ShapeError(f"{name}: expected shape {shape}, got {arr.shape}", argument_of(name))
    return arr


def gain(name: str, value: Any, rows: int, cols: int) -> np.ndarray:
    """A learning gain: a scalar (times identity, only when square) or a ``(rows, cols)`` matrix."""
    arr = finite_array(name, value)
    if arr.ndim == 0:
        if float(arr) == 0.0:
            return np.zeros((rows, cols))
        if rows != cols:
            raise ShapeError(
                f"{name}: expected a ({rows}, {cols}) matrix (a scalar needs n_inputs == "
                f"n_outputs), got a scalar",
                argument_of(name),
            )
        return float(arr) * np.eye(rows)
    if arr.shape != (rows, cols):
        raise ShapeError(
            f"{name}: expected a scalar or shape ({rows}, {cols}) (n_inputs, n_outputs), "
            f"got {arr.shape}",
            argument_of(name),
        )
    return arr


def gain_value(name: str, value: Any) -> np.ndarray:
    """A gain checked as far as it can be without the plant: finite, a scalar or a matrix."""
    arr = finite_array(name, value)
    if arr.ndim not in (0, 2):
        raise ShapeError(
            f"{name}: expected a scalar or an (n_inputs, n_outputs) matrix, got shape {arr.shape}",
            argument_of(name),
        )
    return arr


def _definiteness(arr: np.ndarray) -> tuple[bool, float]:
    """Whether a square matrix is symmetric, and the smallest eigenvalue of its symmetric part.

    Scaled by the largest entry first, so that entries near 1e308 neither overflow nor make
    LAPACK fail.
    """
    scale = float(np.abs(arr).max())
    if scale == 0.0:
        return True, 0.0
    s = arr / scale
    return bool(np.allclose(s, s.T)), scale * float(np.linalg.eigvalsh(0.5 * s + 0.5 * s.T).min())


def as_weight(
    name: str, value: Any, size: int | None = None, *, definite: bool = True
) -> np.ndarray:
    """A weight: a positive scalar, a ``(k,)`` positive diagonal or a symmetric PD ``(k, k)``.

    Args:
        name: the argument's name.
        value: the weight.
        size: k; None checks only what can be checked without it (at a law's construction)
            and returns the value as given (0-, 1- or 2-D); else the ``(size, size)`` matrix
            (a scalar times identity, a diagonal, or the symmetric part of the matrix).
        definite: positive definite (default); False allows semi-definite (zero entries).

    Returns:
        The checked weight (see ``size``).
    """
    arr = finite_array(name, value)
    sign = "positive" if definite else "non-negative"
    if arr.ndim == 0:
        if not (float(arr) > 0.0 if definite else float(arr) >= 0.0):
            raise ILCValueError(
                f"{name}: expected a {sign} weight, got {float(arr)!r}", argument_of(name)
            )
    elif arr.ndim == 1:
        if arr.size == 0 or not np.all(arr > 0.0 if definite else arr >= 0.0):
            raise ILCValueError(
                f"{name}: expected {sign} diagonal entries, got {short(arr.tolist())}",
                argument_of(name),
            )
    elif arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.size == 0:
        raise ShapeError(
            f"{name}: expected a scalar, a vector or a square matrix, got shape {arr.shape}",
            argument_of(name),
        )
    else:
        symmetric, low = _definiteness(arr)
        if not symmetric or (low <= 0.0 if definite else low < -1e-12 * np.abs(arr).max()):
            kind = "positive-definite" if definite else "positive semi-definite"
            raise ILCValueError(
                f"{name}: expected a symmetric {kind} matrix, got "
                + ("an asymmetric one" if not symmetric else f"smallest eigenvalue {low:.3g}"),
                argument_of(name),
            )
    if size is None:
        return arr
    if arr.ndim == 0:
        return float(arr) * np.eye(size)
    given = arr.shape
    if arr.ndim == 1:
        arr = np.diag(arr)
    if arr.shape != (size, size):
        raise ShapeError(
            f"{name}: expected a scalar, shape ({size},) or ({size}, {size}), got {given}",
            argument_of(name),
        )
    return 0.5 * arr + 0.5 * arr.T  # = 0.5 (arr + arr^T), without overflow near 1e308


def _real_scalar(value: Any) -> float | None:
    """``value`` as a float when it is a real scalar (bool, complex, str, arrays: None)."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.number)):
        return None
    if isinstance(value, np.complexfloating):
        return None
    try:
        return float(value)
    except OverflowError:  # an int beyond the float range
        return math.inf


def as_real(name: str, value: Any) -> float:
    """A finite real number (bools, complex numbers, strings and arrays refused)."""
    x = _real_scalar(value)
    if x is None:
        raise ILCValueError(
            f"{name}: expected a real number, got {short(value)}", argument_of(name)
        )
    if not math.isfinite(x):
        raise ILCValueError(
            f"{name}: expected a finite real number, got {short(value)}", argument_of(name)
        )
    return x


def positive(name: str, value: Any) -> float:
    """A finite real number > 0."""
    x = _real_scalar(value)
    if x is None:
        raise ILCValueError(
            f"{name}: expected a positive number, got {short(value)}", argument_of(name)
        )
    if not (math.isfinite(x) and x > 0.0):
        raise ILCValueError(
            f"{name}: expected a finite number > 0, got {short(value)}", argument_of(name)
        )
    return x


def as_int(name: str, value: Any, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """An integer (a Python or NumPy int, not a bool or a float) in ``[minimum, maximum]``."""
    if minimum is not None and maximum is not None:
        expected = f"an integer in [{minimum}, {maximum}]"
    elif minimum is not None:
        expected = f"an integer >= {minimum}"
    else:
        expected = "an integer" if maximum is None else f"an integer <= {maximum}"
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iu":
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ILCValueError(f"{name}: expected {expected}, got {short(value)}", argument_of(name))
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise ILCValueError(f"{name}: expected {expected}, got {short(value)}", argument_of(name))
    return int(value)


def as_seed(name: str, value: Any) -> int | None:
    """A random seed: None (fresh entropy) or an integer >= 0."""
    return None if value is None else as_int(name, value, minimum=0)


def as_flag(name: str, value: Any) -> bool:
    """A switch: True or False (NumPy bools and the ints 0 and 1 accepted)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise ILCValueError(f"{name}: expected True or False, got {short(value)}", argument_of(name))


def as_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """One of the strings ``choices``."""
    if not (isinstance(value, str) and value in choices):
        raise ILCValueError(
            f"{name}: expected one of {choices}, got {short(value)}", argument_of(name)
        )
    return value


def as_instance(name: str, value: Any, cls: type[object], hint: str = "") -> Any:
    """``value`` when it is an instance of ``cls``; ``hint`` adds what such an object is."""
    if not isinstance(value, cls):
        raise ILCValueError(
            f"{name}: expected a {cls.__name__}, got {type(value).__name__}{hint}",
            argument_of(name),
        )
    return value


def as_callable(name: str, value: Any, signature: str) -> Callable[..., Any]:
    """``value`` when it is callable; ``signature`` says how it is called, for the message."""
    if not callable(value):
        raise ILCValueError(
            f"{name}: expected a callable {signature} or None, got {type(value).__name__}",
            argument_of(name),
        )
    return value
