"""The controller's input for the next trial: the :class:`Feedforward` record and its files.

This is the "next input" file of a learning session: everything a robot controller needs to
run one trial, on the ILC grid ``t_k = k dt``:

- ``t`` [s], shape ``(N,)``: the grid times;
- ``tau_ff`` [N m], shape ``(N, n)``: the feedforward torque, held over each sample
  (``tau_ff[k]`` applies on ``[t_k, t_k + dt)``);
- ``q_ref`` [rad] and ``v_ref`` [rad/s], shape ``(N, n)``: the PD loop's reference.

CSV (``.csv``): a header ``t``, ``tau_ff:<joint>``, ``q_ref:<joint>``, ``v_ref:<joint>``
(the URDF's joint names; columns in any order when read), then one line per sample. ``.npz``:
arrays ``t``, ``tau_ff``, ``q_ref``, ``v_ref`` and ``joint_names``. Writes are atomic.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin._validation import as_matrix, check_finite
from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.session._table import (
    as_path,
    check_joints,
    file_format,
    joint_columns,
    read_csv_table,
    read_npz,
    write_signals,
)

FloatArray = NDArray[np.float64]

__all__ = ["Feedforward", "read_feedforward", "write_feedforward"]

_KINDS = ("tau_ff", "q_ref", "v_ref")


@dataclass(frozen=True, eq=False)
class Feedforward:
    """The input of one trial on the ILC grid.

    Attributes:
        t: grid times [s], shape ``(N,)``, increasing.
        tau_ff: feedforward torques [N m], shape ``(N, n)``, held over each sample.
        q_ref: the PD loop's reference angles [rad], shape ``(N, n)``.
        v_ref: the PD loop's reference velocities [rad/s], shape ``(N, n)``.
        joint_names: the ``n`` joint names (the URDF's), the columns' order.
    """

    t: FloatArray
    tau_ff: FloatArray
    q_ref: FloatArray
    v_ref: FloatArray
    joint_names: tuple[str, ...]

    def __post_init__(self) -> None:
        names = self.joint_names
        if isinstance(names, str) or not all(isinstance(j, str) and j for j in names):
            raise InputError(
                f"joint_names: expected a sequence of non-empty strings, got {names!r}",
                "joint_names",
            )
        names = tuple(names)
        if len(set(names)) != len(names):
            raise InputError(
                f"joint_names: expected distinct names, got {list(names)}", "joint_names"
            )
        t = np.array(self.t, dtype=np.float64)
        if t.ndim != 1 or t.size == 0:
            raise InputError(f"t: expected shape (N,) with N >= 1, got shape {t.shape}", "t")
        check_finite("t", t)
        steps = np.diff(t)
        if (steps <= 0).any():
            k = int(np.argmax(steps <= 0)) + 1
            raise InputError(f"t: expected increasing times, got t[{k}] <= t[{k - 1}]", "t")
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "t", _frozen(t))
        for name in _KINDS:
            arr = _as_signal(name, getattr(self, name), (t.size, len(names)))
            object.__setattr__(self, name, arr)

    @property
    def dt(self) -> float:
        """The grid's sample time [s] (``t[1] - t[0]``; ``0.0`` for a single sample)."""
        return float(self.t[1] - self.t[0]) if self.t.size > 1 else 0.0


def _frozen(arr: FloatArray) -> FloatArray:
    arr.flags.writeable = False
    return arr


def _as_signal(name: str, x: ArrayLike, shape: tuple[int, int]) -> FloatArray:
    arr = np.array(as_matrix(name, x, shape), dtype=np.float64)  # a copy, then frozen
    return _frozen(arr)


def write_feedforward(
    path: str | os.PathLike[str],
    ff: Feedforward,
    *,
    format: Literal["csv", "npz"] | None = None,
) -> Path:
    """Write the next trial's input as CSV or ``.npz``, atomically.

    Args:
        path: destination file; its directory must exist.
        ff: the input.
        format: ``"csv"`` or ``"npz"``; ``None`` takes it from the suffix of ``path``.

    Returns:
        The destination as a :class:`~pathlib.Path`.

    Raises:
        InputError: no format given and the suffix is neither ``.csv`` nor ``.npz``.
        OSError: the directory is missing or not writable (nothing is left behind).
    """
    signals = [(kind, getattr(ff, kind)) for kind in _KINDS]
    return write_signals(as_path(path), format, ff.t, signals, ff.joint_names)


def read_feedforward(
    path: str | os.PathLike[str], joint_names: Sequence[str] | None = None
) -> Feedforward:
    """Read a feedforward file written by :func:`write_feedforward` (or by hand).

    Args:
        path: a ``.csv`` or ``.npz`` file.
        joint_names: the robot's joints, in the order wanted; ``None`` takes the file's.

    Returns:
        The input, its columns in ``joint_names`` order.

    Raises:
        TrialLogError: the file cannot be read, lacks a column or array (named), has unknown
            ones, or misses joints or has extra ones (listed).
        InputError: non-finite values or times that do not increase.
    """
    p = as_path(path)
    try:
        return _read(p, joint_names)
    except TrialLogError:
        raise
    except InputError as exc:
        raise TrialLogError(f"{p}: {exc}", "path", column=exc.argument) from None


def _read(p: Path, joint_names: Sequence[str] | None) -> Feedforward:
    if file_format(p, None) == "npz":
        arrays = read_npz(p, ("t", *_KINDS, "joint_names"))
        for key in ("t", *_KINDS, "joint_names"):
            if key not in arrays:
                raise TrialLogError(
                    f"{p}: expected an array {key!r}, got {sorted(arrays)}", "path", column=key
                )
        names = tuple(str(j) for j in np.atleast_1d(arrays["joint_names"]))
        ff = Feedforward(arrays["t"], arrays["tau_ff"], arrays["q_ref"], arrays["v_ref"], names)
        if joint_names is None:
            return ff
        want = tuple(joint_names)
        check_joints(str(p), "tau_ff", names, want, "path")
        order = [names.index(j) for j in want]
        return Feedforward(ff.t, ff.tau_ff[:, order], ff.q_ref[:, order], ff.v_ref[:, order], want)
    header, data = read_csv_table(p)
    if "t" not in header:
        raise TrialLogError(
            f"{p}: expected a column 't' (time [s]), got {header}", "path", column="t"
        )
    keep = [i for i, name in enumerate(header) if name != "t"]
    names, cols = joint_columns(p, [header[i] for i in keep], _KINDS, joint_names)
    signals: dict[str, FloatArray] = {}
    for kind, c in cols.items():
        if c is None:
            raise TrialLogError(
                f"{p}: expected columns {kind}:<joint> for every joint, got none",
                "path",
                column=f"{kind}:{names[0] if names else '?'}",
            )
        signals[kind] = data[:, [keep[i] for i in c]]
    t = data[:, header.index("t")]
    return Feedforward(t, signals["tau_ff"], signals["q_ref"], signals["v_ref"], names)
