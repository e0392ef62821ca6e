"""Measured-trial files: reading and writing :class:`MeasuredTrial` as CSV, ``.npz`` and ROS 2 bags.

A measured trial (:mod:`twolink_pin.session.measured`, re-exported here) is what the robot
logged while it ran one trial: times ``t`` [s], angles ``q`` [rad], optionally velocities ``v``
[rad/s] and total applied torques ``tau`` [N m].

Files (docs/sessions.md has examples):

- CSV (``.csv``): a header ``t``, ``q:<joint>``, optional ``v:<joint>``, optional
  ``tau:<joint>`` with the URDF's joint names, optional ``x:<frame>``, ``y:<frame>``,
  ``z:<frame>`` (a tool sensor's readings [m], blank on the rows without one:
  :mod:`~twolink_pin.session.tool_log`), columns
  in any order, then one line per sample.
- ``.npz``: arrays ``t`` ``(K,)``, ``q`` ``(K, n)``, optional ``v``, ``tau`` ``(K, n)``, and
  ``joint_names`` ``(n,)`` (strings), the columns in that order; optional ``tool`` ``(M, 3)``,
  ``tool_t`` ``(M,)`` and ``tool_frame``.
- ROS 2 bag (a bag directory, or its ``.db3``/``.mcap`` file): ``sensor_msgs/msg/JointState``
  messages, read with the optional ``rosbags`` library (``pip install 'twolink-ilc[ros]'``);
  see :mod:`twolink_pin.session.rosbag_io`.

Writes are atomic (a temporary file in the same directory, fsynced, then renamed).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.session._table import (
    as_path,
    file_format,
    joint_columns,
    read_csv_table,
    read_npz,
    write_npz,
    write_signals,
)
from twolink_pin.session.measured import MeasuredTrial
from twolink_pin.session.rosbag_io import BAG_SUFFIXES, read_trial_bag
from twolink_pin.session.tool_log import (
    csv_with_tool,
    is_tool_column,
    split_tool_columns,
    write_csv_text,
)

__all__ = ["MeasuredTrial", "read_trial", "read_trial_csv", "read_trial_npz", "write_trial"]

_KINDS = ("q", "v", "tau")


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
    p = as_path(path)
    header, data = read_csv_table(p, blank=is_tool_column)
    if "t" not in header:
        raise TrialLogError(
            f"{p}: expected a column 't' (time [s]), got {header}", "path", column="t"
        )
    tool, tool_t, frame = split_tool_columns(p, header, data[:, header.index("t")], data)
    others = [name for name in header if name != "t" and not is_tool_column(name)]
    index = [header.index(name) for name in others]
    names, cols = joint_columns(p, others, _KINDS, joint_names)
    arrays: dict[str, Any] = {
        kind: None if c is None else data[:, [index[i] for i in c]] for kind, c in cols.items()
    }
    return MeasuredTrial(
        data[:, header.index("t")], arrays["q"], names, arrays["v"], arrays["tau"], str(p),
        tool, tool_t, frame,
    )  # fmt: skip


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
    p = as_path(path)
    arrays = read_npz(p, ("t", "q", "v", "tau", "joint_names", "tool", "tool_t", "tool_frame"))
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
            arrays.get("tool"),
            arrays.get("tool_t"),
            None if "tool_frame" not in arrays else str(arrays["tool_frame"]),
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
    p = as_path(path)
    suffix = p.suffix.lower()
    if p.is_dir() or suffix in BAG_SUFFIXES:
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
    signals = [("q", trial.q), ("v", trial.v), ("tau", trial.tau)]
    present = [(kind, arr) for kind, arr in signals if arr is not None]
    p = as_path(path)
    if trial.tool is None or trial.tool_t is None:
        return write_signals(p, format, trial.t, present, trial.joint_names)
    if file_format(p, format) == "npz":
        arrays: dict[str, Any] = {"t": trial.t, **dict(present), "tool": trial.tool,
                                  "tool_t": trial.tool_t}  # fmt: skip
        if trial.tool_frame is not None:
            arrays["tool_frame"] = np.array(trial.tool_frame, dtype=np.str_)
        arrays["joint_names"] = np.array(trial.joint_names, dtype=np.str_)
        return write_npz(p, arrays)
    header = ["t"] + [f"{kind}:{j}" for kind, _ in present for j in trial.joint_names]
    data = np.column_stack([trial.t, *[arr for _, arr in present]])
    return write_csv_text(p, csv_with_tool(header, data, trial))
