"""twolink_pin.session.rosbag_io: JointState messages of a ROS 2 bag, written offline here with
rosbags' own writer, come back mapped by joint name."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

# test extra: a required dependency of the suite, never skipped
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from twolink_pin.exceptions import TrialLogError
from twolink_pin.session.trial_io import read_trial

TS = get_typestore(Stores.ROS2_HUMBLE)
URDF = ("shoulder", "elbow", "wrist")
EPOCH_NS = 1_700_000_000_123_456_789  # a wall-clock stamp: float seconds would lose the ns


def _state(ns: int, names: list[str], pos: list[float], vel: list[float], eff: list[float]) -> Any:
    JointState = TS.types["sensor_msgs/msg/JointState"]
    Header = TS.types["std_msgs/msg/Header"]
    Time = TS.types["builtin_interfaces/msg/Time"]
    stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
    arr = lambda x: np.array(x, dtype=np.float64)  # noqa: E731
    return JointState(Header(stamp=stamp, frame_id=""), names, arr(pos), arr(vel), arr(eff))


def _write_bag(path: Path, topics: dict[str, list[Any]], extra_topic: bool = False) -> Path:
    with Writer(path, version=8) as writer:
        for topic, msgs in topics.items():
            conn = writer.add_connection(topic, "sensor_msgs/msg/JointState", typestore=TS)
            for i, msg in enumerate(msgs):
                writer.write(conn, 1000 + i, TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
        if extra_topic:
            conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=TS)
            msg = TS.types["std_msgs/msg/String"](data="hi")
            writer.write(conn, 5, TS.serialize_cdr(msg, "std_msgs/msg/String"))
    return path


def _messages(K: int = 30, with_effort: bool = True) -> tuple[list[Any], np.ndarray]:
    rng = np.random.default_rng(4)
    q = rng.normal(size=(K, 3)) * 0.1
    msgs = []
    for k in range(K):
        order = [2, 0, 1] if k % 2 else [1, 2, 0]  # the driver's order, changing
        names = [URDF[j] for j in order]
        eff = list(q[k, order] * 10) if with_effort else []
        msgs.append(
            _state(EPOCH_NS + k * 2_000_000, names, list(q[k, order]), list(q[k, order] * 2), eff)
        )
    return msgs, q


def test_bag_is_read_back_by_joint_name(tmp_path: Path) -> None:
    msgs, q = _messages()
    bag = _write_bag(tmp_path / "bag", {"/joint_states": msgs}, extra_topic=True)
    trial = read_trial(bag, URDF)
    assert trial.joint_names == URDF
    assert np.array_equal(trial.t, np.arange(30) * 2_000_000 / 1e9)  # from the first stamp, in ns
    assert np.array_equal(trial.q, q)
    assert trial.v is not None and np.array_equal(trial.v, 2 * q)
    assert trial.tau is not None and np.array_equal(trial.tau, 10 * q)
    (db3,) = bag.glob("*.db3")  # the storage file names the same bag
    assert np.array_equal(read_trial(db3, URDF).q, q)


def test_empty_effort_means_not_logged(tmp_path: Path) -> None:
    msgs, _ = _messages(with_effort=False)
    trial = read_trial(_write_bag(tmp_path / "bag", {"/js": msgs}), URDF)
    assert trial.tau is None and trial.v is not None


def test_topic_choice(tmp_path: Path) -> None:
    msgs, q = _messages()
    bag = _write_bag(
        tmp_path / "bag", {"/left/joint_states": msgs, "/right/joint_states": msgs[:5]}
    )
    with pytest.raises(
        TrialLogError,
        match=r"found 2 sensor_msgs/msg/JointState topics, choose one with topic=; "
        r"the bag's topics: /left/joint_states \(sensor_msgs/msg/JointState\), /right",
    ):
        read_trial(bag, URDF)
    assert np.array_equal(read_trial(bag, URDF, topic="/left/joint_states").q, q)
    with pytest.raises(
        TrialLogError, match=r"topic: '/nope' is not a sensor_msgs/msg/JointState topic"
    ):
        read_trial(bag, URDF, topic="/nope")


def test_joint_mismatch_names_the_message(tmp_path: Path) -> None:
    msgs, _ = _messages()
    msgs[7] = _state(EPOCH_NS + 7 * 2_000_000, ["shoulder", "elbow", "gripper"], [0, 0, 0], [], [])
    with pytest.raises(
        TrialLogError, match=r"message 7: missing joints wrist; extra joints gripper"
    ) as info:
        read_trial(_write_bag(tmp_path / "bag", {"/js": msgs}), URDF)
    assert (info.value.column, info.value.sample) == ("q:wrist", 7)


def test_velocity_in_some_messages_only_is_refused(tmp_path: Path) -> None:
    msgs, _ = _messages()
    msgs[4] = _state(EPOCH_NS + 4 * 2_000_000, list(URDF), [0, 0, 0], [], [1, 2, 3])
    with pytest.raises(
        TrialLogError, match=r"v:shoulder: message 4 lacks velocity values that message 0 has"
    ):
        read_trial(_write_bag(tmp_path / "bag", {"/js": msgs}), URDF)


def test_missing_rosbags_says_which_extra_to_install(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for name in [m for m in sys.modules if m == "rosbags" or m.startswith("rosbags.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "rosbags", None)  # import rosbags -> ImportError
    with pytest.raises(
        ImportError,
        match=r"needs the rosbags library, which is not installed: pip install 'twolink-ilc\[ros\]",
    ):
        read_trial(tmp_path, URDF)
