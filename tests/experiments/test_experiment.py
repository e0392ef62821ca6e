"""An experiment is worked out once (issue 17): :meth:`ILCSetup.resolve` builds every part once,
a reference file is read once, an :class:`Arm` may be the robot, and an :class:`Experiment` can
be made from arms directly with the same default law as the CLI's."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from twolink_pin import Arm, ILCSetup, LawSpec, ModelBasedILC
from twolink_pin.cli import main
from twolink_pin.exceptions import InputError
from twolink_pin.experiments.experiment import Experiment
from twolink_pin.learning.model_based import default_r_weight

_OPENED: list[str] = []
_WATCHING: list[bool] = [False]


def _audit(event: str, args: tuple[object, ...]) -> None:
    if _WATCHING[0] and event == "open" and isinstance(args[0], str | Path):
        _OPENED.append(str(args[0]))


sys.addaudithook(_audit)  # an audit hook cannot be removed: it records only while watching


@pytest.fixture
def opened() -> Iterator[list[str]]:
    """The paths opened (any way: ``open``, ``np.loadtxt``, ``np.load``) while the test runs."""
    _OPENED.clear()
    _WATCHING[0] = True
    try:
        yield _OPENED
    finally:
        _WATCHING[0] = False


def _waypoints(path: Path) -> Path:
    path.write_text("t,q:joint1,q:joint2\n0,-1.5708,0\n0.2,-1.2,0.4\n0.4,-1.0,0.6\n")
    return path


def test_run_with_a_reference_file_opens_it_once(tmp_path: Path, opened: list[str]) -> None:
    ref = _waypoints(tmp_path / "ref.csv")
    opened.clear()  # its writing
    rc = main([
        "run", "--law", "pd", "--reference-file", str(ref), "--horizon", "0.4", "--dt", "0.004",
        "--trials", "2", "--fb-wn", "10", "--out", str(tmp_path / "out"), "--quiet",
        "--html", str(tmp_path / "out" / "replay.html"),
    ])  # fmt: skip
    assert rc == 0
    assert [p for p in opened if Path(p).name == "ref.csv"] == [str(ref)]


def test_resolve_builds_each_part_once_and_runs_as_the_set_up_did() -> None:
    setup = ILCSetup(law=LawSpec("pd"), horizon=0.4, dt=0.004, trials=3)
    experiment = setup.resolve()
    assert experiment.setup is setup and experiment.n_samples == setup.n_samples
    assert np.array_equal(experiment.kp, [50.0, 20.0]) and np.array_equal(experiment.kd, [5, 2])
    assert np.array_equal(experiment.start, experiment.reference.q[0])
    a, b = experiment.run(), setup.run()
    assert np.array_equal(a.rms_error, b.rms_error)  # the same parts, built once or again


def test_an_arm_carrying_a_payload_is_a_robot(tmp_path: Path) -> None:
    arm = Arm.paper().with_payload(0.3, "tip")
    setup = ILCSetup(robot=arm, law=LawSpec("model-based"), horizon=0.5, dt=0.002, trials=3)
    experiment = setup.resolve()
    assert experiment.true_arm is not arm  # a copy: the experiment never edits the user's arm
    assert experiment.true_arm.model.inertias[2].mass == pytest.approx(arm.model.inertias[2].mass)
    result = experiment.run()
    assert result.rms_error[-1] < 0.05 * result.rms_error[0]  # it learns on the payload arm
    assert setup.to_dict()["robot"] == repr(arm)
    edited = ILCSetup(robot=arm, true_params={"payload@tip": 0.5}, horizon=0.5, dt=0.002)
    assert edited.true_arm().model.inertias[2].mass > arm.model.inertias[2].mass
    with pytest.raises(InputError, match="true_params: 'm1' is a parameter of the paper arm"):
        ILCSetup(robot=arm, true_params={"m1": 1.2}).true_arm()
    with pytest.raises(InputError, match="locked_joints: an Arm given as the robot"):
        ILCSetup(robot=arm, locked_joints=("joint1",)).model_arm()
    with pytest.raises(InputError, match="robot: expected a name, a URDF path or an Arm"):
        ILCSetup(robot=3)  # type: ignore[arg-type]
    from twolink_pin.session.learning_session import LearningSession

    with pytest.raises(InputError, match="a session's configuration names its robot"):
        LearningSession.create(tmp_path / "session", setup)


def test_an_experiment_from_arms_equals_the_set_up_it_matches() -> None:
    setup = ILCSetup(law=LawSpec("model-based"), true_params={"m2": 1.2}, horizon=0.4, dt=0.002,
                     trials=3)  # fmt: skip
    resolved = setup.resolve()
    direct = Experiment.from_arms(
        resolved.true_arm, resolved.model_arm, reference=resolved.reference, kp=(50, 20),
        kd=(5, 2), trials=3,
    )  # fmt: skip
    assert np.array_equal(direct.run().rms_error, resolved.run().rms_error)
    ur5 = ILCSetup(robot="ur5_robot").model_arm()
    with pytest.raises(InputError, match="model_arm: expected the true arm's joints"):
        Experiment.from_arms(resolved.true_arm, ur5, reference=resolved.reference)


def test_model_based_ilc_built_directly_takes_the_scaled_weight_the_cli_uses() -> None:
    setup = ILCSetup(robot="ur5_robot", law=LawSpec("model-based"), horizon=0.2, dt=0.004,
                     true_params={"payload@tool0": 1.0}, trials=2)  # fmt: skip
    experiment = setup.resolve()
    direct = ModelBasedILC(experiment.model_arm)
    assert direct.r_weight is None  # until it is set up on a plant
    direct.setup(experiment.plant, experiment.target)
    expected = default_r_weight(experiment.model_arm, experiment.start)
    assert direct.r_weight == pytest.approx(expected, rel=1e-12)
    assert expected < 1e-10  # a UR5 is heavier than the paper's arm: far below the old 1e-8
    cli_law = experiment.law
    cli_law.setup(experiment.plant, experiment.target)
    assert cli_law.r_weight == pytest.approx(expected, rel=1e-12)  # type: ignore[attr-defined]
