"""A robot that compensates gravity itself: ``ILCSetup(gravity_compensated=True)`` and
``session new --gravity-compensated`` learn, simulate and feed forward with the arm without
gravity, and a gravity-compensating robot (``SimulatedRunner``) is that arm."""

from __future__ import annotations

import json

import numpy as np
import pytest

from twolink_pin import Arm, ILCSetup, LawSpec
from twolink_pin.cli import main
from twolink_pin.robots import SimulatedRunner
from twolink_pin.session.learning_session import LearningSession
from twolink_pin.session.stand_in import StandInRobot

Q = np.array([0.4, -0.7])


@pytest.mark.parametrize("robot", ["paper", "arm"])
def test_both_arms_lose_gravity_and_nothing_else(robot: str) -> None:
    name: str | Arm = Arm.paper() if robot == "arm" else "paper"
    plain = ILCSetup(robot=name)
    setup = ILCSetup(robot=name, gravity_compensated=True)
    for arm, ref in zip(setup.arms(), plain.arms(), strict=True):
        assert np.allclose(arm.gravity(Q), 0.0, atol=1e-12)
        assert np.linalg.norm(ref.gravity(Q)) > 1.0
        assert np.allclose(arm.mass_matrix(Q), ref.mass_matrix(Q), rtol=1e-12, atol=1e-14)
        v = np.array([0.3, -0.2])
        assert np.allclose(arm.coriolis(Q, v), ref.coriolis(Q, v), rtol=1e-12, atol=1e-14)
    experiment = setup.resolve()
    assert np.allclose(experiment.true_arm.gravity(Q), 0.0, atol=1e-12)
    assert np.allclose(experiment.model_arm.gravity(Q), 0.0, atol=1e-12)


def test_the_model_feedforward_is_the_inverse_dynamics_without_gravity() -> None:
    plain = ILCSetup(u0="model", horizon=0.5, dt=0.005)
    setup = ILCSetup(u0="model", horizon=0.5, dt=0.005, gravity_compensated=True)
    arm = plain.model_arm()
    r = plain.make_reference(arm).q[: plain.n_samples]
    gravity = np.array([arm.gravity(q) for q in r])
    u_plain = plain.inverse_dynamics(arm)
    u_comp = setup.inverse_dynamics(setup.model_arm())
    assert np.allclose(u_plain - u_comp, gravity, rtol=1e-9, atol=1e-9)


def test_a_session_keeps_the_option_and_old_configurations_read_as_before(tmp_path) -> None:
    assert "gravity_compensated" not in ILCSetup().to_dict()  # as before the option existed
    code = main(["session", "new", str(tmp_path / "s"), "--horizon", "0.4", "--dt", "0.005",
                 "--gravity-compensated"])  # fmt: skip
    assert code == 0
    config = json.loads((tmp_path / "s" / "config.json").read_text())
    assert config["setup"]["gravity_compensated"] is True
    with LearningSession.open(tmp_path / "s", writable=False) as session:
        assert session.setup.gravity_compensated
        assert np.allclose(session.plan.model_arm.gravity(Q), 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="gravity_compensated: expected True or False"):
        ILCSetup(gravity_compensated="yes")  # type: ignore[arg-type]


def test_a_gravity_compensating_robot_runs_as_the_stand_in_of_the_gravity_free_arm(
    tmp_path,
) -> None:
    """The same trial on the stand-in (the session's gravity-free true arm, sampled PD) and on
    a SimulatedRunner (the arm *with* gravity, G(q) added to every command, as a Franka does)
    gives the same angles: both RK4 with the command held over each 5 ms sample."""
    setup = ILCSetup(law=LawSpec("p"), horizon=0.6, dt=0.005, gravity_compensated=True)
    with LearningSession.create(tmp_path / "s", setup) as session:
        ff = session.next_input()
        ff = type(ff)(ff.t, np.full_like(ff.tau_ff, 0.3), ff.q_ref, ff.v_ref, ff.joint_names)
        stand_in = StandInRobot.for_session(session).run(ff)
        kp, kd = session.plan.gains
    with_gravity = Arm.paper()
    assert with_gravity.gravity_constant > 0
    runner = SimulatedRunner(
        with_gravity, kp, kd, q0=ff.q_ref[0], cycle=0.005,
        limits=None,
    )  # fmt: skip
    runner.limits = type(runner.limits)(tracking_error=1.0)
    measured = runner.run(ff)
    assert measured.q.shape == stand_in.q.shape
    assert np.max(np.abs(measured.q - stand_in.q)) < 1e-9
