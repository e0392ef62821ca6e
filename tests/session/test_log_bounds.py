"""Bad logs refused before they are parsed, with a clear message: too wide, too long a field or
line, too large a file, a FIFO, no header; a time column in milliseconds or microseconds; the
same log recorded twice."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from blocking import alarm

from twolink_pin import ILCSetup, LearningSession
from twolink_pin.cli import main
from twolink_pin.exceptions import TrialLogError
from twolink_pin.session.feedforward_io import write_feedforward
from twolink_pin.session.stand_in import StandInRobot
from twolink_pin.session.trial_io import read_trial, read_trial_csv, write_trial

SETUP = ILCSetup(horizon=0.1, dt=2e-3, trials=5, true_params={"m1": 1.3})


def test_table_bounds_are_checked_before_parsing(tmp_path: Path) -> None:
    wide = tmp_path / "wide.csv"
    wide.write_text(",".join(f"c{i}" for i in range(100_000)) + "\n" + "0," * 99_999 + "0\n")
    with pytest.raises(TrialLogError, match=r"the header has 100000 columns, more than the 4096"):
        read_trial_csv(wide, ("joint1", "joint2"))
    field = tmp_path / "field.csv"
    field.write_text('t,q:joint1\n0,"' + "1" * 200_000 + '"\n')
    with pytest.raises(TrialLogError, match=r"field\.csv: not a CSV table: field larger"):
        read_trial_csv(field, ("joint1",))
    line = tmp_path / "line.csv"
    line.write_text("t,q:joint1\n0," + "1" * (1 << 21) + "\n")
    with pytest.raises(TrialLogError, match=r"line 2 has 2097154 characters, more than the"):
        read_trial_csv(line, ("joint1",))
    sparse = tmp_path / "sparse.csv"
    with open(sparse, "wb") as fh:
        fh.truncate(2 << 30)
    with pytest.raises(TrialLogError, match=r"is 2147483648 bytes, more than the 1073741824"):
        read_trial(sparse, ("joint1",))
    bare = tmp_path / "bare.csv"
    bare.write_text("0.0,1.0,2.0\n0.002,1.0,2.0\n")
    with pytest.raises(TrialLogError, match=r"got a line of numbers .*: the log has no header"):
        read_trial_csv(bare, ("joint1", "joint2"))


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_a_fifo_or_a_device_is_refused_not_read(tmp_path: Path, suffix: str) -> None:
    fifo = tmp_path / f"log{suffix}"
    os.mkfifo(fifo)
    with alarm(30), pytest.raises(TrialLogError, match=r"is a FIFO, not a regular file"):
        read_trial(fifo, ("joint1",))
    zero = tmp_path / f"zero{suffix}"
    zero.symlink_to("/dev/zero")
    with alarm(30), pytest.raises(TrialLogError, match=r"is a character device, not a regular"):
        read_trial(zero, ("joint1",))


@pytest.fixture(scope="module")
def session_and_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("logs")
    with LearningSession.create(root / "s", SETUP) as session:
        robot = StandInRobot.for_session(session)
        u = write_feedforward(root / "u.csv", session.next_input())
    log = robot.run_file(u, root / "log.csv", trial=1)
    return root / "s", log


@pytest.mark.parametrize(("factor", "unit"), [(1e3, "milliseconds"), (1e6, "microseconds")])
def test_a_time_column_in_ms_or_us_is_refused_naming_the_unit(
    session_and_log: tuple[Path, Path], tmp_path: Path, factor: float, unit: str
) -> None:
    directory, log = session_and_log
    trial = read_trial(log)
    scaled = tmp_path / "scaled.csv"
    write_trial(scaled, type(trial)(trial.t * factor, trial.q, trial.joint_names, trial.v,
                                    trial.tau))  # fmt: skip
    with LearningSession.open(directory) as session:
        with pytest.raises(TrialLogError, match=rf"the time column looks like {unit}, not sec"):
            session.record(scaled)
        assert session.n_trials == 0


def test_the_same_log_twice_is_refused_unless_allowed(
    session_and_log: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    directory, log = session_and_log
    work = tmp_path / "s"
    import shutil

    shutil.copytree(directory, work)
    assert main(["session", "record", str(work), str(log)]) == 0
    capsys.readouterr()
    assert main(["session", "record", str(work), str(log)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "is byte for byte the log of trial 1 (same SHA-256)" in err
    assert "--allow-repeat" in err
    assert main(["session", "record", str(work), str(log), "--allow-repeat"]) == 0
    with LearningSession.open(work, writable=False) as session:
        assert session.n_trials == 2
        assert np.all(np.isfinite(session.history.rms_error))


@pytest.mark.parametrize(
    "t", [np.array(["0", "1", "2", "3"]), ["0", "1", "2", "3"], [0, 1, 2, 3 + 1j], [0, 1, 2, True]]
)
def test_measured_times_must_be_real_numbers(t: object) -> None:
    from twolink_pin.session.measured import MeasuredTrial

    with pytest.raises(TrialLogError, match=r"^t: expected real numbers \[s\]") as info:
        MeasuredTrial(t, np.zeros((4, 2)), ("joint1", "joint2"))  # type: ignore[arg-type]
    assert info.value.argument == "t" and info.value.column == "t"
