"""twolink_pin.session.trial_io: measured trials to and from CSV and .npz."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.session.trial_io import MeasuredTrial, read_trial, write_trial

NAMES = ("shoulder", "elbow", "wrist")


def _trial(with_v: bool = True, with_tau: bool = True, K: int = 20) -> MeasuredTrial:
    rng = np.random.default_rng(3)
    t = np.arange(K) * 0.002 + 0.1
    signal = lambda: rng.normal(size=(K, 3))  # noqa: E731
    return MeasuredTrial(
        t, signal(), NAMES, signal() if with_v else None, signal() if with_tau else None
    )


def _same(a: MeasuredTrial, b: MeasuredTrial) -> None:
    assert a.joint_names == b.joint_names
    for name in ("t", "q", "v", "tau"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert np.array_equal(x, y), name  # bit for bit


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
@pytest.mark.parametrize(("with_v", "with_tau"), [(True, True), (False, False), (False, True)])
def test_round_trip_is_exact(tmp_path: Path, suffix: str, with_v: bool, with_tau: bool) -> None:
    trial = _trial(with_v, with_tau)
    path = write_trial(tmp_path / f"log{suffix}", trial)
    _same(read_trial(path, NAMES), trial)
    _same(read_trial(path, None), trial)
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"log{suffix}"]


def test_format_argument_overrides_the_suffix(tmp_path: Path) -> None:
    path = write_trial(tmp_path / "log.dat", _trial(), format="npz")
    assert path.read_bytes()[:2] == b"PK"  # a zip archive
    with pytest.raises(InputError, match=r"format: expected 'csv' or 'npz', got the suffix"):
        write_trial(tmp_path / "log.dat", _trial())


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_joints_are_mapped_by_name(tmp_path: Path, suffix: str) -> None:
    trial = _trial()
    path = write_trial(tmp_path / f"log{suffix}", trial)
    order = ("wrist", "shoulder", "elbow")
    back = read_trial(path, order)
    assert back.joint_names == order
    assert np.array_equal(back.q[:, 0], trial.q[:, 2])
    assert back.v is not None and trial.v is not None
    assert np.array_equal(back.v[:, 1], trial.v[:, 0])


def test_csv_columns_in_any_order_comments_and_blank_lines(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    path.write_text(
        "# from the robot, 2 joints\n"
        "q:b, tau:a ,t,q:a,tau:b\n"
        "0.2,5,0.0,0.1,6\n"
        "\n"
        "0.25,5.5,0.002,0.15,6.5\n",
        encoding="utf-8",
    )
    trial = read_trial(path, ["a", "b"])
    assert np.array_equal(trial.t, [0.0, 0.002])
    assert np.array_equal(trial.q, [[0.1, 0.2], [0.15, 0.25]])
    assert trial.tau is not None and np.array_equal(trial.tau, [[5, 6], [5.5, 6.5]])
    assert trial.v is None


def _csv(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.csv"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("text", "match", "column", "sample"),
    [
        ("q:a,q:b\n1,2\n", r"expected a column 't' \(time \[s\]\)", "t", None),
        (
            "t,q:a,q:b,speed\n0,1,2,3\n",
            r"unexpected column 'speed'; expected t, q:<joint>",
            "speed",
            None,
        ),
        ("t,q:a\n0,1\n", r"missing joints b; the robot's joints are a, b", "q:b", None),
        ("t,q:a,q:b,q:c\n0,1,2,3\n", r"extra joints c \(not joints of the robot\)", "q:c", None),
        (
            "t,q:a,q:b,v:a\n0,1,2,3\n",
            r"v:b: columns v:<joint> are missing for joints b",
            "v:b",
            None,
        ),
        (
            "t,q:a,q:b\n0,1,2\n0.1,1,x\n",
            r"q:b: expected a number at sample 1 \(line 3\), got 'x'",
            "q:b",
            1,
        ),
        ("t,q:a,q:b\n0,1,2\n0.1,1\n", r"line 3 \(sample 1\) has 2 fields, expected 3", None, 1),
        ("t,q:a,q:a\n0,1,2\n", r"column 'q:a' appears twice", "q:a", None),
        ("# nothing\n\n", r"expected a header line of column names, got none", None, None),
    ],
)
def test_bad_csv_files_are_refused_with_their_own_message(
    tmp_path: Path, text: str, match: str, column: str | None, sample: int | None
) -> None:
    with pytest.raises(TrialLogError, match=match) as info:
        read_trial(_csv(tmp_path, text), ["a", "b"])
    assert (info.value.column, info.value.sample, info.value.argument) == (column, sample, "path")


def test_bad_npz_files_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "bad.npz"
    np.savez(path, t=np.zeros(3), q=np.zeros((3, 2)), joint_names=np.array(["a", "b"]), x=1)
    with pytest.raises(TrialLogError, match=r"unexpected arrays x; expected only t, q, v, tau"):
        read_trial(path, ["a", "b"])
    np.savez(path, t=np.zeros(3), joint_names=np.array(["a", "b"]))
    with pytest.raises(TrialLogError, match=r"expected an array 'q'"):
        read_trial(path, ["a", "b"])
    np.savez(path, t=np.zeros(3), q=np.zeros((4, 2)), joint_names=np.array(["a", "b"]))
    with pytest.raises(TrialLogError, match=r"q: expected shape \(3, 2\) \(samples, joints\)"):
        read_trial(path, ["a", "b"])
    path.write_bytes(b"not a zip")
    with pytest.raises(TrialLogError, match=r"path: cannot read .* as \.npz"):
        read_trial(path, ["a", "b"])


def test_unknown_suffix_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(TrialLogError, match=r"path: expected a \.csv, \.npz or ROS 2 bag"):
        read_trial(tmp_path / "log.txt", NAMES)
    with pytest.raises(TrialLogError, match=r"path: .*missing\.csv. is missing"):
        read_trial(tmp_path / "missing.csv", NAMES)
    with pytest.raises(InputError, match=r"topic: only a ROS 2 bag has topics"):
        read_trial(tmp_path / "log.csv", NAMES, topic="/joint_states")


def test_record_checks_shapes_and_names() -> None:
    with pytest.raises(TrialLogError, match=r"q: expected shape \(3, 2\) \(samples, joints\)"):
        MeasuredTrial(np.zeros(3), np.zeros((3, 3)), ("a", "b"))
    with pytest.raises(InputError, match=r"joint_names: expected distinct names"):
        MeasuredTrial(np.zeros(3), np.zeros((3, 2)), ("a", "a"))
    with pytest.raises(InputError, match=r"joint_names: expected a sequence of non-empty"):
        MeasuredTrial(np.zeros(3), np.zeros((3, 2)), "ab")  # type: ignore[arg-type]
    trial = MeasuredTrial(np.zeros(3), np.zeros((3, 2)), ("a", "b"))
    assert (trial.n_samples, trial.n_joints) == (3, 2)
    assert not trial.q.flags.writeable


def test_failed_write_leaves_neither_file_nor_temporary(tmp_path: Path) -> None:
    dest = tmp_path / "log.csv"
    dest.write_text("old", encoding="utf-8")
    with pytest.raises(IsADirectoryError):
        write_trial(tmp_path, _trial(), format="csv")
    with pytest.raises(FileNotFoundError):
        write_trial(tmp_path / "missing" / "log.csv", _trial())
    assert dest.read_text(encoding="utf-8") == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["log.csv"]
