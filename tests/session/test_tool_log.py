"""A tool sensor's readings in a session's log: ``x``, ``y``, ``z`` columns at their own rate
(blank rows between readings), checked, put on the ILC grid like the joints, stored with the
trial, and the tool error in mm reported by ``session status --json``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from twolink_pin import ILCSetup, LearningSession
from twolink_pin.cli import main
from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.experiments.task_setup import tool_path
from twolink_pin.session.learning_session import ALIGNED
from twolink_pin.session.measured import MeasuredTrial
from twolink_pin.session.resample import align_trial
from twolink_pin.session.stand_in import StandInRobot
from twolink_pin.session.trial_io import read_trial, read_trial_csv, write_trial
from twolink_pin.task.ik import tool_positions

SETUP = ILCSetup(robot="ur5_robot", tool="tool0", path="circle:radius=0.005,speed=0.05",
                 q_start=(0.0, -1.2, 1.5, -1.9, -1.57, 0.0), horizon=1.0, dt=0.002,
                 true_params={"payload@tool0": 1.0})  # fmt: skip
EVERY = 5  # the sensor reads every 5th joint sample: 100 Hz beside 500 Hz


def _log(directory: Path) -> tuple[MeasuredTrial, object]:
    """The session's first trial on the stand-in, its tool read at 100 Hz (link side, ideal)
    and at the last sample, so that the readings cover the grid."""
    with LearningSession.open(directory, writable=False) as session:
        robot = StandInRobot.for_session(session, tool=None)
        measured = robot.run(session.next_input(), 1)
    true = SETUP.arms()[0]
    rows = np.r_[np.arange(0, measured.n_samples - 1, EVERY), measured.n_samples - 1]
    tool = tool_positions(true.model, "tool0", measured.q[rows])
    trial = MeasuredTrial(measured.t, measured.q, measured.joint_names, measured.v,
                          measured.tau, "robot", tool, measured.t[rows], "tool0")  # fmt: skip
    return trial, true


def test_tool_columns_at_another_rate_are_resampled_stored_and_reported(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    directory = tmp_path / "s"
    LearningSession.create(directory, SETUP).close()
    trial, true = _log(directory)
    log = write_trial(tmp_path / "log.csv", trial)
    lines = log.read_text().splitlines()
    assert lines[0].endswith(",x:tool0,y:tool0,z:tool0") and lines[2].endswith(",,,")
    again = read_trial(log)
    np.testing.assert_array_equal(again.tool_t, trial.tool_t)
    np.testing.assert_array_equal(again.tool, trial.tool)

    assert main(["session", "record", str(directory), str(log)]) == 0
    with LearningSession.open(directory, writable=False) as session:
        record = session.store.trials[1]
        with np.load(record.file(ALIGNED)) as npz:
            q, tool = npz["q"], npz["tool"]
    # the readings interpolated from 100 Hz match the tool at the joints' angles on the grid
    # (to the cubic spline's error on the first trial's sag under the payload: < 1 um)
    np.testing.assert_allclose(tool, tool_positions(true.model, "tool0", q), rtol=0, atol=2e-6)
    dist = np.linalg.norm(tool - tool_path(SETUP).position[: q.shape[0]], axis=1) * 1e3
    assert record.meta["tool_rms_mm"] == pytest.approx(np.sqrt(np.mean(dist**2)), rel=1e-9)
    assert record.meta["tool_max_mm"] == pytest.approx(dist.max(), rel=1e-9)
    assert record.meta["tool_rms_mm"] > 0.01  # the unknown payload: a real error to report

    capsys.readouterr()
    assert main(["session", "status", str(directory), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)["trials"][0]
    assert info["tool_from_log"] is True and info["tool_frame"] == "tool0"
    assert info["tool_rms_mm"] == pytest.approx(record.meta["tool_rms_mm"], rel=1e-12)
    assert main(["session", "status", str(directory)]) == 0
    assert f"tool rms {record.meta['tool_rms_mm']:.4f} mm" in capsys.readouterr().out


def test_simulate_with_a_tool_frame_logs_the_tool(tmp_path: Path) -> None:
    directory = tmp_path / "s"
    LearningSession.create(directory, SETUP).close()
    assert main(["session", "simulate", str(directory), "--log", str(tmp_path / "l.csv")]) == 0
    header = (tmp_path / "l.csv").read_text().splitlines()[0].split(",")
    assert header[-3:] == ["x:tool0", "y:tool0", "z:tool0"]
    with LearningSession.open(directory, writable=False) as session:
        meta = session.store.trials[1].meta
        history = session.history
    dist = np.linalg.norm(
        tool_positions(SETUP.arms()[0].model, "tool0", history.outputs[0])
        - tool_path(SETUP).position[: SETUP.n_samples], axis=1,
    )  # fmt: skip
    # the sensor reads the true q, the history keeps the encoders' (noise-free here: the same)
    assert meta["tool_rms_mm"] == pytest.approx(np.sqrt(np.mean(dist**2)) * 1e3, rel=1e-6)


def test_a_log_of_another_frame_is_refused(tmp_path: Path) -> None:
    directory = tmp_path / "s"
    LearningSession.create(directory, SETUP).close()
    trial, _ = _log(directory)
    other = MeasuredTrial(trial.t, trial.q, trial.joint_names, trial.v, trial.tau, "robot",
                          trial.tool, trial.tool_t, "wrist_3_link")  # fmt: skip
    with LearningSession.open(directory) as session:
        with pytest.raises(TrialLogError, match=r"x:wrist_3_link: the log's tool sensor reads"):
            session.record(other)
        assert session.n_trials == 0


def test_a_log_without_a_tool_path_stores_the_readings_only(tmp_path: Path) -> None:
    setup = ILCSetup(horizon=0.2, dt=0.002)
    with LearningSession.create(tmp_path / "s", setup) as session:
        measured = StandInRobot.for_session(session).run(session.next_input(), 1)
        tool = np.column_stack([measured.q, measured.q[:, :1]])
        session.record(MeasuredTrial(measured.t, measured.q, measured.joint_names,
                                     tool=tool))  # fmt: skip
        meta = session.store.trials[1].meta
        assert meta["tool_from_log"] is True and "tool_rms_mm" not in meta


HEAD, XYZ = "t,q:joint1,q:joint2", "x:tcp,y:tcp,z:tcp"
BAD_TOOL_COLUMNS = [
    (XYZ, ["0,0,0,1,2,3", "0.1,0,0,nan,2,3"], r"x:tcp: non-finite value 'nan' at sample 1",
     "x:tcp"),
    (XYZ, ["0,0,0,1,2,inf"], r"z:tcp: non-finite value 'inf' at sample 0", "z:tcp"),
    ("x:tcp,y:tcp", ["0,0,0,1,2"], r"z:tcp: a tool sensor's log has columns x:tcp, y:tcp", "z:tcp"),
    (XYZ, ["0,0,0,1,a lot,3"], r"y:tcp: expected a number at sample 0", "y:tcp"),
    (XYZ, ["0,0,0,1,2,"], r"z:tcp: blank at sample 0 where the row's other tool", "z:tcp"),
    ("x,y,z", ["0,0,0,1,2,3"], r"x: expected a tool column x:<frame>", "x"),
    ("x:a,y:a,z:a,x:b", ["0,0,0,1,2,3,4"], r"x:b: tool columns of two frames", "x:b"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("columns", "rows", "match", "column"),
    BAD_TOOL_COLUMNS,
    ids=["nan", "inf", "only-x-and-y", "text", "partly-blank", "no-frame", "two-frames"],
)
def test_bad_tool_columns_are_refused_naming_the_column(
    tmp_path: Path, columns: str, rows: list[str], match: str, column: str
) -> None:
    path = tmp_path / "log.csv"
    path.write_text("\n".join([f"{HEAD},{columns}", *rows]) + "\n")
    with pytest.raises(TrialLogError, match=match) as info:
        read_trial_csv(path)
    assert info.value.column == column


def test_bad_tool_readings_are_refused_on_alignment() -> None:
    t = np.arange(50) * 0.01
    q = np.zeros((50, 2))
    tool = np.zeros((10, 3))
    tool[4, 1] = np.nan
    bad = MeasuredTrial(t, q, ("a", "b"), tool=tool, tool_t=t[::5])
    with pytest.raises(TrialLogError, match=r"y:tool: non-finite value nan at tool reading 4"):
        align_trial(bad, 0.01, 50)
    short = MeasuredTrial(t, q, ("a", "b"), tool=np.zeros((5, 3)), tool_t=t[:25:5])
    with pytest.raises(TrialLogError, match=r"x:tool: the tool readings cover t=0 to 0.2 s"):
        align_trial(short, 0.01, 50)
    with pytest.raises(TrialLogError, match=r"tool: expected shape \(M, 3\)"):
        MeasuredTrial(t, q, ("a", "b"), tool=np.zeros((50, 2)))
    with pytest.raises(TrialLogError, match=r"tool_t: given without tool readings"):
        MeasuredTrial(t, q, ("a", "b"), tool_t=t)


def test_readings_between_the_joints_samples_go_to_npz_not_csv(tmp_path: Path) -> None:
    t = np.arange(40) * 0.01
    q = np.column_stack([np.sin(t), np.cos(t)])
    tool_t = t[::4] + 0.003
    tool = np.column_stack([tool_t, 2 * tool_t, np.ones_like(tool_t)])
    trial = MeasuredTrial(t, q, ("a", "b"), tool=tool, tool_t=tool_t)
    again = read_trial(write_trial(tmp_path / "log.npz", trial))
    np.testing.assert_array_equal(again.tool, tool)
    np.testing.assert_array_equal(again.tool_t, tool_t)
    with pytest.raises(InputError, match=r"format: a CSV log holds tool readings only at"):
        write_trial(tmp_path / "log.csv", trial)
    # linear in time: the grid's readings are exact, whatever the interpolation
    aligned = align_trial(again, 0.01, 36, t0=0.003)
    np.testing.assert_allclose(aligned.tool[:, 1], 2 * (0.003 + aligned.t), rtol=0, atol=1e-12)
