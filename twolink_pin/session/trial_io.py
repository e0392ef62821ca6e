"""Measured trials: the :class:`MeasuredTrial` record and its CSV, ``.npz`` and ROS 2 bag files.

A measured trial is what the robot logged while it ran one trial: sample times ``t`` [s],
joint angles ``q`` [rad], and optionally joint velocities ``v`` [rad/s] and the total applied
joint torques ``tau`` [N m]. The record holds the log as it was (any rate, any start time);
:func:`twolink_pin.session.resample.align_trial` checks its values and puts it on the ILC grid.

Files (docs/sessions.md has examples):

- CSV (``.csv``): a header ``t``, ``q:<joint>``, optional ``v:<joint>``, optional
  ``tau:<joint>`` with the URDF's joint names, columns in any order, then one line per sample.
- ``.npz``: arrays ``t`` ``(K,)``, ``q`` ``(K, n)``, optional ``v``, ``tau`` ``(K, n)``, and
  ``joint_names`` ``(n,)`` (strings), the columns in that order.
- ROS 2 bag (a bag directory, or its ``.db3``/``.mcap`` file): ``sensor_msgs/msg/JointState``
  messages, read with the optional ``rosbags`` library (``pip install 'twolink-ilc[ros]'``);
  see :mod:`twolink_pin.session.rosbag_io`.

Writes are atomic (a temporary file in the same directory, fsynced, then renamed).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.session._table import (
    check_joints,
    joint_columns,
    read_csv_table,
    read_npz,
    write_csv_table,
    write_npz,
)

FloatArray = NDArray[np.float64]

__all__ = ["MeasuredTrial", "read_trial", "read_trial_csv", "read_trial_npz", "write_trial"]

#: suffixes read as ROS 2 bags (a bag is a directory holding one of these and metadata.yaml)
BAG_SUFFIXES = (".db3", ".mcap")
_KINDS = ("q", "v", "tau")


def _signal(name: str, x: ArrayLike | None, shape: tuple[int, int]) -> FloatArray | None:
    if x is None:
        return None
    try:
        arr = np.array(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TrialLogError(
            f"{name}: expected real numbers, got {exc}", name, column=name
        ) from None
    if arr.shape != shape:
        raise TrialLogError(
            f"{name}: expected shape ({shape[0]}, {shape[1]}) (samples, joints), "
            f"got shape {arr.shape}",
            name,
            column=name,
        )
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class MeasuredTrial:
    """One trial as the robot logged it.

    The values are not checked here (a log with NaN is representable, so that the check can
    say where the NaN is): :func:`~twolink_pin.session.resample.validate_trial` does that.

    Attributes:
        t: sample times [s], shape ``(K,)``.
        q: joint angles [rad], shape ``(K, n)``, columns in ``joint_names`` order.
        joint_names: the ``n`` joint names (the URDF's).
        v: joint velocities [rad/s], shape ``(K, n)``, or ``None`` when not logged.
        tau: total applied joint torques [N m], shape ``(K, n)``, or ``None``.
        source: where the log came from (a file name), used in error messages.
    """

    t: FloatArray
    q: FloatArray
    joint_names: tuple[str, ...]
    v: FloatArray | None = None
    tau: FloatArray | None = None
    source: str = ""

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
        if t.ndim != 1:
            raise TrialLogError(f"t: expected shape (K,), got shape {t.shape}", "t", column="t")
        t.flags.writeable = False
        shape = (t.shape[0], len(names))
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "t", t)
        if self.q is None:
            raise TrialLogError(
                "q: expected joint angles of shape (K, n), got None", "q", column="q"
            )
        object.__setattr__(self, "q", _signal("q", self.q, shape))
        object.__setattr__(self, "v", _signal("v", self.v, shape))
        object.__setattr__(self, "tau", _signal("tau", self.tau, shape))

    @property
    def n_samples(self) -> int:
        """Number of logged samples ``K``."""
        return int(self.t.shape[0])

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return len(self.joint_names)

    def reordered(self, joint_names: Sequence[str]) -> MeasuredTrial:
        """The same log with its columns in the order of ``joint_names``.

        Args:
            joint_names: the robot's joints.

        Returns:
            A new record (or ``self`` when the order already matches).

        Raises:
            TrialLogError: the log misses some of the joints or has others (each listed).
        """
        names = tuple(joint_names)
        check_joints(self.source or "trial", "q", self.joint_names, names, "trial")
        if names == self.joint_names:
            return self
        order = [self.joint_names.index(j) for j in names]

        def pick(a: FloatArray | None) -> FloatArray | None:
            return None if a is None else a[:, order]

        return MeasuredTrial(
            self.t, self.q[:, order], names, pick(self.v), pick(self.tau), self.source
        )


def _as_path(path: str | os.PathLike[str]) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise InputError(f"path: expected a file path, got {path!r}", "path")
    return Path(path)


def read_trial_csv(
    path: str | os.PathLike[str], joint_names: Sequence[str] | None = None
) -> MeasuredTrial:
    """Read a measured trial from a CSV file (see the module docstring for the columns).

    Args:
        path: the CSV file.
        joint_names: the robot's joints, in the order wanted; ``None`` takes the file's.

    Returns:
        The trial, its columns in ``joint_names`` order.

    Raises:
        TrialLogError: the file cannot be read, or has no ``t`` column, unknown columns,
            missing or extra joints, or a field that is not a number.
    """
    p = _as_path(path)
    header, data = read_csv_table(p)
    if "t" not in header:
        raise TrialLogError(
            f"{p}: expected a column 't' (time [s]), got {header}", "path", column="t"
        )
    others = [name for name in header if name != "t"]
    index = [header.index(name) for name in others]
    names, cols = joint_columns(p, others, _KINDS, joint_names)
    arrays: dict[str, Any] = {
        kind: None if c is None else data[:, [index[i] for i in c]] for kind, c in cols.items()
    }
    return MeasuredTrial(
        data[:, header.index("t")], arrays["q"], names, arrays["v"], arrays["tau"], str(p)
    )


def read_trial_npz(
    path: str | os.PathLike[str], joint_names: Sequence[str] | None = None
) -> MeasuredTrial:
    """Read a measured trial from an ``.npz`` file (keys ``t``, ``q``, ``v``, ``tau``,
    ``joint_names``; ``v`` and ``tau`` optional).

    Args:
        path: the ``.npz`` file.
        joint_names: the robot's joints, in the order wanted; ``None`` takes the file's.

    Returns:
        The trial, its columns in ``joint_names`` order.

    Raises:
        TrialLogError: the file cannot be read, lacks ``t``, ``q`` or ``joint_names``, holds
            other keys, arrays of the wrong shape, or missing or extra joints.
    """
    p = _as_path(path)
    arrays = read_npz(p, ("t", "q", "v", "tau", "joint_names"))
    for key in ("t", "q", "joint_names"):
        if key not in arrays:
            raise TrialLogError(
                f"{p}: expected an array {key!r}, got {sorted(arrays)}", "path", column=key
            )
    names = arrays["joint_names"]
    if names.ndim != 1 or names.dtype.kind != "U":
        raise TrialLogError(
            f"{p}: joint_names: expected a 1-D array of strings", "path", column="joint_names"
        )
    try:
        trial = MeasuredTrial(
            arrays["t"],
            arrays["q"],
            tuple(str(j) for j in names),
            arrays.get("v"),
            arrays.get("tau"),
            str(p),
        )
    except TrialLogError as exc:
        raise TrialLogError(f"{p}: {exc}", "path", column=exc.column) from None
    return trial if joint_names is None else trial.reordered(joint_names)


def read_trial(
    path: str | os.PathLike[str],
    joint_names: Sequence[str] | None = None,
    *,
    topic: str | None = None,
) -> MeasuredTrial:
    """Read a measured trial, choosing the format by the path.

    ``.csv`` is read by :func:`read_trial_csv`, ``.npz`` by :func:`read_trial_npz`, and a
    directory or a ``.db3``/``.mcap`` file as a ROS 2 bag by
    :func:`twolink_pin.session.rosbag_io.read_trial_bag`.

    Args:
        path: the log file (or bag directory).
        joint_names: the robot's joints, in the order wanted; ``None`` takes the file's.
        topic: for a bag, the ``sensor_msgs/msg/JointState`` topic (default: the only one).

    Returns:
        The trial, its columns in ``joint_names`` order.

    Raises:
        TrialLogError: as the reader of the format; also an unknown suffix.
        ImportError: a bag, and the ``rosbags`` library is not installed.
    """
    p = _as_path(path)
    suffix = p.suffix.lower()
    if p.is_dir() or suffix in BAG_SUFFIXES:
        from twolink_pin.session.rosbag_io import read_trial_bag

        return read_trial_bag(p, joint_names, topic=topic)
    if topic is not None:
        raise InputError(f"topic: only a ROS 2 bag has topics, got the file {str(p)!r}", "topic")
    if suffix == ".csv":
        return read_trial_csv(p, joint_names)
    if suffix == ".npz":
        return read_trial_npz(p, joint_names)
    raise TrialLogError(
        f"path: expected a .csv, .npz or ROS 2 bag (a directory, .db3 or .mcap), got {str(p)!r}",
        "path",
    )


def write_trial(
    path: str | os.PathLike[str],
    trial: MeasuredTrial,
    *,
    format: Literal["csv", "npz"] | None = None,
) -> Path:
    """Write a measured trial as CSV or ``.npz``, atomically.

    Args:
        path: destination file; its directory must exist.
        trial: the trial.
        format: ``"csv"`` or ``"npz"``; ``None`` takes it from the suffix of ``path``.

    Returns:
        The destination as a :class:`~pathlib.Path`.

    Raises:
        InputError: no format given and the suffix is neither ``.csv`` nor ``.npz``.
        OSError: the directory is missing or not writable (nothing is left behind).
    """
    p = _as_path(path)
    fmt = _format(p, format)
    signals = [("q", trial.q), ("v", trial.v), ("tau", trial.tau)]
    present = [(kind, arr) for kind, arr in signals if arr is not None]
    if fmt == "npz":
        arrays: dict[str, NDArray[Any]] = {"t": trial.t, **dict(present)}
        arrays["joint_names"] = np.array(trial.joint_names, dtype=np.str_)
        return write_npz(p, arrays)
    header = ["t"] + [f"{kind}:{j}" for kind, _ in present for j in trial.joint_names]
    data = np.column_stack([trial.t, *[arr for _, arr in present]])
    return write_csv_table(p, header, data)


def _format(path: Path, format: str | None) -> str:
    """The file format: ``format`` if given, else from the suffix of ``path``."""
    fmt = path.suffix.lower().lstrip(".") if format is None else format
    if fmt not in ("csv", "npz"):
        what = f"the suffix of {str(path)!r}" if format is None else repr(format)
        raise InputError(f"format: expected 'csv' or 'npz', got {what}", "format")
    return fmt
