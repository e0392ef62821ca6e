"""Shared argument checks: one toolkit for every public function of :mod:`twolink_pin`.

Bad input raises the same kind of error everywhere: an :class:`~twolink_pin.exceptions.
InputError` (a :class:`ValueError`) whose message names the argument, what was expected and
what was given, e.g. ``q: expected shape (2,), got shape (3,)`` or
``v: expected finite values of shape (2,), got [nan, 0.1] (non-finite at index 0)``, and whose
:attr:`~twolink_pin.exceptions.InputError.argument` is the argument's name.

Every helper takes the argument's name first, then its value; the signatures are stable and
other modules import them:

- :func:`as_vector` ``(name, x, n)``: a float 1-D array of shape ``(n,)``.
- :func:`as_matrix` ``(name, x, shape)``: a float 2-D array; ``None`` in ``shape`` is "any".
- :func:`check_finite` ``(name, arr)``: raises if ``arr`` has NaN or inf.
- :func:`as_scalar` ``(name, x, ...)``: a finite float, optionally bounded below.
- :func:`as_int` ``(name, x, minimum=...)``: an integer (not a bool), optionally ``>= minimum``.
- :func:`as_index` ``(name, x, n)``: an index into ``n`` items, negative counting from the end.
- :func:`as_choice` ``(name, x, choices)``: one of a few options (the message lists them).
- :func:`as_seed` ``(name, x)``: a random seed, an integer >= 0 or ``None`` (with
  ``streams=True`` also a ``numpy.random.SeedSequence`` or ``Generator``).
- :func:`as_weight` ``(name, x, n=None, definite=...)``: a quadratic-cost weight as a
  symmetric positive (semi-)definite matrix.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin.exceptions import InputError, ModelError

FloatArray = NDArray[np.float64]

_NUMERIC_KINDS = frozenset("iuf")

_T = TypeVar("_T")
#: a noise seed as :func:`numpy.random.default_rng` takes it
Seed = int | np.random.SeedSequence | np.random.Generator | None


def _describe(x: Any) -> str:
    """A short description of what was given, for error messages."""
    arr = np.asarray(x) if not isinstance(x, np.ndarray) else x
    if arr.ndim == 1 and arr.size <= 8 and arr.dtype.kind in _NUMERIC_KINDS:
        return "[" + ", ".join(f"{float(v):g}" for v in arr) + "]"
    if arr.size <= 8:
        return np.array2string(arr, separator=", ", threshold=8)
    return f"an array of shape {arr.shape}"


def holds_text_or_bool(x: Any) -> bool:
    """Whether ``x`` is, or (in a list, tuple or array) holds, text or a boolean: NumPy would
    turn ``"5"`` into 5.0 and ``True`` into 1.0, which an argument of numbers must refuse."""
    if isinstance(x, (str, bytes, bool, np.bool_)):
        return True
    if isinstance(x, np.ndarray):
        if x.dtype.kind == "O":
            return any(holds_text_or_bool(v) for v in x.ravel())
        return x.dtype.kind in "USb"
    if isinstance(x, (list, tuple)):
        return any(holds_text_or_bool(v) for v in x)
    return False


def plain_array(name: str, x: Any) -> Any:
    """``x`` with a :class:`numpy.matrix` made a plain array; a masked array refused (its mask
    would be dropped silently)."""
    if isinstance(x, np.ma.MaskedArray):
        raise InputError(
            f"{name}: expected a plain array, got a masked array (fill it first, e.g. "
            "x.filled(0.0), or drop the masked samples)",
            name,
        )
    return np.asarray(x).view(np.ndarray) if isinstance(x, np.matrix) else x


def _to_float_array(name: str, x: ArrayLike, expected: str) -> FloatArray:
    if isinstance(x, np.ndarray) and x.dtype == np.float64 and type(x) is np.ndarray:
        return x
    x = plain_array(name, x)
    if holds_text_or_bool(x):
        try:
            dtype = f"dtype {np.asarray(x).dtype}"
        except ValueError:  # ragged
            dtype = "text or booleans"
        raise InputError(
            f"{name}: expected real numbers of {expected}, got {dtype} ({_short(x)})", name
        )
    try:
        arr = np.asarray(x)
    except (ValueError, TypeError) as exc:  # ragged nested lists
        raise InputError(f"{name}: expected {expected}, got {x!r} ({exc})", name) from None
    if arr.dtype.kind not in _NUMERIC_KINDS:
        raise InputError(
            f"{name}: expected real numbers of {expected}, got dtype {arr.dtype} ({_short(x)})",
            name,
        )
    return arr.astype(np.float64, copy=False)


def _short(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 60 else text[:57] + "..."


def check_finite(name: str, arr: NDArray[Any]) -> None:
    """Raise :class:`InputError` if ``arr`` holds NaN or inf.

    Args:
        name: the argument's name, used in the message.
        arr: a NumPy array of any shape.

    Raises:
        InputError: naming the argument, its shape, the values and the first bad index.
    """
    finite = np.isfinite(arr)
    if not finite.all():
        bad = np.argwhere(~finite)[0]
        index = int(bad[0]) if arr.ndim == 1 else tuple(int(i) for i in bad)
        raise InputError(
            f"{name}: expected finite values of shape {arr.shape}, got {_describe(arr)} "
            f"(non-finite at index {index})",
            name,
        )


def as_vector(name: str, x: ArrayLike, n: int) -> FloatArray:
    """``x`` as a finite float 1-D array of shape ``(n,)``.

    A float64 array of the right shape is returned as is (not copied).

    Args:
        name: the argument's name, used in error messages.
        x: array-like of ``n`` real numbers.
        n: expected length.

    Returns:
        A float64 array of shape ``(n,)``.

    Raises:
        InputError: wrong shape, non-numeric, or non-finite values.
    """
    arr = _to_float_array(name, x, f"shape ({n},)")
    if arr.shape != (n,):
        raise InputError(
            f"{name}: expected shape ({n},), got shape {arr.shape} ({_describe(arr)})", name
        )
    check_finite(name, arr)
    return arr


def as_matrix(name: str, x: ArrayLike, shape: tuple[int | None, int | None]) -> FloatArray:
    """``x`` as a finite float 2-D array; ``None`` in ``shape`` accepts any size on that axis.

    Args:
        name: the argument's name, used in error messages.
        x: array-like, 2-D.
        shape: expected ``(rows, cols)``; e.g. ``(None, 2)`` for a trial signal of 2 outputs.

    Returns:
        A float64 array of shape ``shape``.

    Raises:
        InputError: wrong shape, non-numeric, or non-finite values.
    """
    wanted = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
    arr = _to_float_array(name, x, f"shape {wanted}")
    ok = arr.ndim == 2 and all(s is None or s == a for s, a in zip(shape, arr.shape, strict=True))
    if not ok:
        raise InputError(f"{name}: expected shape {wanted}, got shape {arr.shape}", name)
    check_finite(name, arr)
    return arr


def as_scalar(
    name: str,
    x: Any,
    *,
    low: float | None = None,
    strict: bool = False,
    error: type[InputError] | type[ModelError] = InputError,
) -> float:
    """``x`` as a finite float, optionally bounded below.

    Args:
        name: the argument's name, used in error messages and as the error's ``argument``.
        x: a real number.
        low: lower bound, or ``None`` for none.
        strict: if true, ``x`` must be greater than ``low``; otherwise at least ``low``.
        error: the exception class to raise (``ModelError`` for model parameters).

    Returns:
        ``float(x)``.

    Raises:
        error: ``x`` not a real number, not finite, or below the bound.
    """
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise error(f"{name}: expected a real number, got {_short(x)}", argument=name)
    value = float(x)
    if not np.isfinite(value):
        raise error(f"{name}: expected a finite number, got {value}", argument=name)
    if low is not None:
        if strict and not value > low:
            raise error(f"{name}: expected a value > {low:g}, got {value:g}", argument=name)
        if not strict and not value >= low:
            raise error(f"{name}: expected a value >= {low:g}, got {value:g}", argument=name)
    return value


def _is_int(x: Any) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


def as_int(name: str, x: Any, *, minimum: int | None = None) -> int:
    """``x`` as an ``int``: a Python or NumPy integer (not a bool, not a float), ``>= minimum``.

    Args:
        name: the argument's name, used in the message and as the error's ``argument``.
        x: the value to check.
        minimum: smallest accepted value, or ``None`` for no bound.

    Returns:
        ``int(x)``.

    Raises:
        InputError: ``x`` is not an integer, or is below ``minimum``, e.g.
            ``substeps: expected an integer >= 1, got 0``.
    """
    if not _is_int(x) or (minimum is not None and x < minimum):
        bound = "" if minimum is None else f" >= {minimum}"
        raise InputError(f"{name}: expected an integer{bound}, got {x!r}", name)
    return int(x)


def as_index(name: str, x: Any, n: int) -> int:
    """``x`` as an index into ``n`` items: an integer in ``[-n, n)``, negative from the end.

    Args:
        name: the argument's name, used in the message and as the error's ``argument``.
        x: the index.
        n: the number of items, >= 1.

    Returns:
        The index in ``[0, n)``.

    Raises:
        InputError: ``x`` not an integer (``expected an integer index``) or out of range
            (``expected an index in [-n, n - 1]``).
    """
    if not _is_int(x):
        raise InputError(f"{name}: expected an integer index, got {x!r}", name)
    if not -n <= x < n:
        raise InputError(f"{name}: expected an index in [{-n}, {n - 1}], got {x}", name)
    return int(x) % n


def _options(choices: Sequence[Any]) -> str:
    """``'a', 'b' or 'c'``."""
    names = [repr(c) for c in choices]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


def as_choice(name: str, x: Any, choices: Sequence[_T]) -> _T:
    """``x`` if it is one of ``choices``; else an error that lists them all.

    Args:
        name: the argument's name, used in the message and as the error's ``argument``.
        x: the value to check.
        choices: the valid options (strings, as a rule).

    Returns:
        The matching option.

    Raises:
        InputError: e.g. ``method: expected 'riccati' or 'lifted', got 'dense'``.
    """
    for choice in choices:
        if isinstance(x, type(choice)) and x == choice:
            return choice
    raise InputError(f"{name}: expected {_options(choices)}, got {x!r}", name)


def as_seed(name: str, x: Any, *, streams: bool = False) -> Seed:
    """``x`` as a random seed: ``None`` or an integer >= 0 (a recordable, replayable seed).

    With ``streams=True`` a ready ``numpy.random.SeedSequence`` or ``numpy.random.Generator``
    is accepted as well (what a rollout's noise may be drawn from; it cannot be written to a
    results file, so a sweep, which records its seed, takes integers only).

    Args:
        name: the argument's name, used in the message and as the error's ``argument``.
        x: the seed.
        streams: also accept ``SeedSequence`` and ``Generator`` objects (returned as given).

    Returns:
        ``None``, ``int(x)``, or the given stream.

    Raises:
        InputError: anything else, e.g. ``seed: expected an integer >= 0 or None, got -1``.
    """
    if x is None:
        return None
    if streams and isinstance(x, (np.random.SeedSequence, np.random.Generator)):
        return x
    if not _is_int(x) or x < 0:
        expected = (
            "an integer >= 0, None, a SeedSequence or a Generator"
            if streams
            else ("an integer >= 0 or None")
        )
        raise InputError(f"{name}: expected {expected}, got {x!r}", name)
    return int(x)


def as_weight(name: str, x: ArrayLike, n: int | None = None, *, definite: bool) -> FloatArray:
    r"""``x`` as the symmetric weight matrix :math:`W` of a quadratic cost :math:`z^\top W z`:
    the one rule of :func:`ilc._validate.as_weight` (a positive scalar means :math:`x I`, a
    vector a diagonal, a square matrix must be symmetric), its error raised as an
    :class:`InputError` naming ``name``.

    Args:
        name: the argument's name, used in the message and as the error's ``argument``.
        x: a scalar, a ``(n,)`` diagonal or an ``(n, n)`` matrix.
        n: the size the weight must have; ``None`` when it is not known yet (checked then
            as far as it can be: a scalar, a vector or a square matrix).
        definite: require positive definite (else positive semi-definite).

    Returns:
        The ``(n, n)`` matrix (with ``n=None``: the value as given, checked).

    Raises:
        InputError: not numbers, a wrong shape, non-finite values, an asymmetric matrix, or
            not positive (semi-)definite, e.g. ``r_weight: expected a positive weight, got 0.0``.
    """
    from ilc._validate import as_weight as ilc_weight
    from ilc.exceptions import ILCError

    try:
        return np.asarray(ilc_weight(name, x, n, definite=definite), dtype=float)
    except ILCError as exc:
        raise InputError(str(exc), name) from None
