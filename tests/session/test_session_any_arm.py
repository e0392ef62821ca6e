"""Learning sessions on any arm: UR5 through the CLI learns as ilc.run on the same set-up with an
unknown payload; set-ups round-trip through config.json (PD design, locked joints, reference
files, which a session pins)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from twolink_pin import ILCSetup, LearningSession, SessionStoreError
from twolink_pin.cli import main
from twolink_pin.session.setup_config import setup_from_dict, setup_to_dict

Q_START = "0,-1.2,1.0,-1.4,-1.57,0"
Q_GOAL = "0.3,-1.0,0.8,-1.2,-1.3,0.3"


def _numbers(text: str) -> tuple[float, ...]:
    return tuple(float(x) for x in text.split(","))


def test_ur5_session_through_the_cli_learns_as_ilc_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    directory = tmp_path / "ur5"
    new = ["session", "new", str(directory), "--robot", "ur5_robot", "--law", "model-based",
           "--q-start", Q_START, "--q-goal", Q_GOAL,
           "--horizon", "0.4", "--dt", "0.002"]  # fmt: skip
    assert main(new) == 0
    assert "robot ur5_robot, law model-based, 6 joints, N=200" in capsys.readouterr().out
    for _ in range(3):
        assert main(["session", "simulate", str(directory), "--true", "payload=1.0@tool0"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    rms = [float(line.split("rms ")[1].split(" ")[0]) for line in lines]
    setup = ILCSetup(
        robot="ur5_robot", horizon=0.4, dt=0.002, q_start=_numbers(Q_START),
        q_goal=_numbers(Q_GOAL), true_params={"payload@tool0": 1.0}, trials=3, tol=1e-12,
    )  # fmt: skip
    expected = setup.run()
    np.testing.assert_allclose(rms, expected.rms_error, rtol=2e-3)  # printed to 4 digits
    with LearningSession.open(directory, writable=False) as session:
        assert session.joint_names[0] == "shoulder_pan_joint"
        np.testing.assert_allclose(session.history.rms_error, expected.rms_error, rtol=0, atol=1e-9)
        np.testing.assert_allclose(session.history.inputs[:3], expected.u, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "setup",
    [
        ILCSetup(robot="ur5_robot", horizon=0.2, dt=0.002, wn=8.0, zeta=0.9),
        ILCSetup(robot="ur5_robot", horizon=0.2, dt=0.002, kp=(100.0,) * 6, kd=(10.0,) * 6),
        ILCSetup(horizon=0.2, dt=0.002, model_params={"m1": 1.1}, reference="step"),
        ILCSetup(robot="panda", horizon=0.2, dt=0.002, true_params={"payload@panda_link8": 0.5}),
    ],
    ids=["pd-design", "gains", "paper-step", "panda"],
)
def test_setups_round_trip_through_the_configuration(setup: ILCSetup) -> None:
    data = setup_to_dict(setup)
    again = setup_from_dict(data)
    assert setup_to_dict(again) == data
    np.testing.assert_array_equal(
        np.asarray(again.feedback_gains(again.model_arm())),
        np.asarray(setup.feedback_gains(setup.model_arm())),
    )
    np.testing.assert_array_equal(again.make_reference().q, setup.make_reference().q)


def test_a_session_pins_its_reference_file(tmp_path: Path) -> None:
    path = tmp_path / "waypoints.csv"
    path.write_text("t,q:joint1,q:joint2\n0,-1.5707963267948966,0\n0.1,-1.2,0.3\n0.2,-1.0,0.5\n")
    setup = ILCSetup(horizon=0.2, dt=0.002, reference_file=str(path))
    with LearningSession.create(tmp_path / "s", setup) as session:
        assert Path(session.setup.reference_file).is_absolute()  # type: ignore[arg-type]
    path.write_text(path.read_text().replace("0.5", "0.6"))
    with pytest.raises(SessionStoreError, match=r"reference file .* changed since the session"):
        LearningSession.open(tmp_path / "s")
