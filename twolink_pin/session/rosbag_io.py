"""Measured trials from ROS 2 bags: ``sensor_msgs/msg/JointState`` messages via ``rosbags``.

``rosbags`` is an optional extra (``pip install 'twolink-ilc[ros]'``), imported only when a
bag is read. One message is one sample:

- time: the message's ``header.stamp`` [s]; if every stamp in the topic is zero (a driver that
  leaves the header empty), the time the bag recorded the message instead. Times are stored
  relative to the first message (integer nanoseconds are subtracted before the conversion to
  seconds, so no precision is lost to epoch-sized stamps).
- ``position`` -> ``q`` [rad], ``velocity`` -> ``v`` [rad/s], ``effort`` -> ``tau`` [N m],
  mapped by ``name``: the message's joint order may differ from the URDF's, and from one
  message to the next. An empty ``velocity`` (or ``effort``) in every message means "not
  logged"; empty in some messages only is refused.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from twolink_pin.exceptions import TrialLogError
from twolink_pin.session._table import check_joints
from twolink_pin.session.measured import MeasuredTrial

__all__ = ["BAG_SUFFIXES", "JOINT_STATE", "read_trial_bag"]

#: the message type read
JOINT_STATE = "sensor_msgs/msg/JointState"
#: suffixes read as ROS 2 bags (a bag is a directory holding one of these and metadata.yaml)
BAG_SUFFIXES = (".db3", ".mcap")


def _rosbags() -> Any:
    """The ``rosbags`` modules needed, or an :class:`ImportError` that says what to install."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise ImportError(
            "reading a ROS 2 bag needs the rosbags library, which is not installed: "
            "pip install 'twolink-ilc[ros]' (or pip install rosbags)"
        ) from exc
    return AnyReader, get_typestore(Stores.ROS2_HUMBLE)


def _bag_dir(path: Path) -> Path:
    """The bag directory: ``path`` itself, or the directory of a ``.db3``/``.mcap`` file."""
    if path.suffix.lower() in BAG_SUFFIXES and path.is_file():
        return path.parent
    return path


def read_trial_bag(
    path: str | os.PathLike[str],
    joint_names: Sequence[str] | None = None,
    *,
    topic: str | None = None,
) -> MeasuredTrial:
    """Read a measured trial from the ``JointState`` messages of a ROS 2 bag.

    Args:
        path: the bag directory (with its ``metadata.yaml``), or its ``.db3``/``.mcap`` file.
        joint_names: the robot's joints, in the order wanted; ``None`` takes the first
            message's order.
        topic: the ``sensor_msgs/msg/JointState`` topic; ``None`` takes the only one.

    Returns:
        The trial, times relative to the first message, columns in ``joint_names`` order.

    Raises:
        ImportError: ``rosbags`` is not installed (the message says to install the ``ros``
            extra).
        TrialLogError: the bag cannot be read; no or several ``JointState`` topics and none
            (or an unknown one) chosen, listing the topics; a message whose joints differ
            from the robot's (listed) or from the first message's; a message whose
            ``position``, ``velocity`` or ``effort`` has the wrong length.
    """
    any_reader, typestore = _rosbags()
    bag = _bag_dir(Path(path))
    try:
        with any_reader([bag], default_typestore=typestore) as reader:
            return _read(reader, bag, joint_names, topic)
    except TrialLogError:
        raise
    except Exception as exc:  # rosbags raises its own error types, and OSError
        raise TrialLogError(f"path: cannot read {str(bag)!r} as a ROS bag: {exc}", "path") from None


def _choose(reader: Any, bag: Path, topic: str | None) -> list[Any]:
    """The connections of the chosen ``JointState`` topic."""
    connections = list(reader.connections)
    states = sorted({c.topic for c in connections if c.msgtype == JOINT_STATE})
    listing = ", ".join(f"{c.topic} ({c.msgtype})" for c in connections) or "none"
    if topic is None:
        if len(states) != 1:
            what = "no" if not states else f"{len(states)}"
            raise TrialLogError(
                f"{bag}: found {what} {JOINT_STATE} topics, choose one with topic=; "
                f"the bag's topics: {listing}",
                "topic",
            )
        topic = states[0]
    elif topic not in states:
        raise TrialLogError(
            f"topic: {topic!r} is not a {JOINT_STATE} topic of {bag}; the bag's topics: {listing}",
            "topic",
        )
    return [c for c in connections if c.topic == topic]


def _read(
    reader: Any, bag: Path, joint_names: Sequence[str] | None, topic: str | None
) -> MeasuredTrial:
    conns = _choose(reader, bag, topic)
    where = f"{bag} [{conns[0].topic}]"
    stamps: list[int] = []
    received: list[int] = []
    rows: dict[str, list[Any]] = {"q": [], "v": [], "tau": []}
    names: tuple[str, ...] | None = None if joint_names is None else tuple(joint_names)
    order_cache: dict[tuple[str, ...], list[int]] = {}
    for sample, (conn, timestamp, raw) in enumerate(reader.messages(connections=conns)):
        msg = reader.deserialize(raw, conn.msgtype)
        found = tuple(msg.name)
        if names is None:
            names = found
        order = order_cache.get(found)
        if order is None:
            try:
                check_joints(f"{where} message {sample}", "q", found, names, "path")
            except TrialLogError as exc:
                raise TrialLogError(str(exc), "path", exc.column, sample) from None
            order = order_cache[found] = [found.index(j) for j in names]
        for kind, values in (("q", msg.position), ("v", msg.velocity), ("tau", msg.effort)):
            arr = np.asarray(values, dtype=np.float64)
            if kind != "q" and arr.size == 0:
                rows[kind].append(None)
                continue
            if arr.shape != (len(found),):
                field = {"q": "position", "v": "velocity", "tau": "effort"}[kind]
                raise TrialLogError(
                    f"{where}: message {sample} has {arr.size} {field} values for "
                    f"{len(found)} joint names",
                    "path",
                    column=f"{kind}:{found[0] if found else '?'}",
                    sample=sample,
                )
            rows[kind].append(arr[order])
        stamps.append(int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec))
        received.append(int(timestamp))
    if names is None:
        raise TrialLogError(f"{where}: the topic holds no messages", "path", column="t")
    ns = np.array(stamps if any(stamps) else received, dtype=np.int64)
    t = (ns - ns[0]).astype(np.float64) / 1e9  # correctly rounded from exact integers
    signals: dict[str, Any] = {"q": np.array(rows["q"]).reshape(len(t), len(names))}
    for kind in ("v", "tau"):
        present = [r is not None for r in rows[kind]]
        if not any(present):
            signals[kind] = None
        elif not all(present):
            sample = present.index(not present[0])
            raise TrialLogError(
                f"{where}: {kind}:{names[0]}: message {sample} "
                f"{'lacks' if present[0] else 'has'} {'velocity' if kind == 'v' else 'effort'} "
                f"values that message 0 {'has' if present[0] else 'lacks'}",
                "path",
                column=f"{kind}:{names[0]}",
                sample=sample,
            )
        else:
            signals[kind] = np.array(rows[kind])
    return MeasuredTrial(t, signals["q"], names, signals["v"], signals["tau"], where)
