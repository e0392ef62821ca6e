"""On a simulated arm with friction and an actuator lag, the fit recovers both from trials
that have not converged, and the prediction starts a new move far closer than computed torque."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin import Arm, quintic_reference
from twolink_pin.learning.arm_plant import ArmPlant
from twolink_pin.sim.effects import ActuatorLag, Effects, Friction
from twolink_pin.sim.options import RolloutOptions
from twolink_pin.sim.records import PDFeedback
from twolink_pin.transfer import FeedforwardModel, TransferTrial
from twolink_pin.transfer.basis import inverse_dynamics

DT, N = 1e-3, 1500
COULOMB, LAG = 0.3, 0.01
START = np.array([-np.pi / 2, 0.0])
EFFECTS = Effects(friction=Friction(coulomb=COULOMB), lag=ActuatorLag(LAG))


def trial(arm: Arm, goal: np.ndarray) -> tuple[TransferTrial, float]:
    """One trial from the rigid arm's computed torque: the record and its RMS error [rad]."""
    ref = quintic_reference(START, goal, N=N, dt=DT, duration=1.2)
    plant = ArmPlant(arm, DT, N, q0=START, feedback=PDFeedback((50.0, 20.0), (5.0, 2.0)),
                     reference=ref, options=RolloutOptions(effects=EFFECTS))  # fmt: skip
    u = inverse_dynamics(arm, ref.q, ref.v, ref.a)[:-1]
    y = plant.simulate(u)
    res = plant.last_result
    assert res is not None
    rec = TransferTrial("paper", tuple(arm.joint_names), DT, ref.q, ref.v, ref.a, u, y,
                        tau=np.asarray(res.tau)[:N],
                        tau_cmd=np.asarray(res.tau_cmd)[:N])  # fmt: skip
    return rec, float(np.sqrt(np.mean((plant.output_reference - y) ** 2)))


@pytest.mark.slow
def test_friction_and_lag_are_recovered_from_unconverged_trials() -> None:
    arm = Arm.paper()
    rng = np.random.default_rng(3)
    records = [trial(arm, START + rng.uniform(-1.0, 1.0, 2))[0] for _ in range(3)]
    model = FeedforwardModel.fit(arm, records, ())
    coef = model.coefficients
    assert np.allclose(coef[:, 0], COULOMB, rtol=0.05)
    # the command leads the actuators' torque by the lag held over a sample: dt / (1 - e^-dt/T)
    assert model.actuator_lag is not None
    assert np.allclose(model.actuator_lag, DT / (1 - np.exp(-DT / LAG)), rtol=0.02)
    assert np.all(np.isfinite(model.report.regularization))
    goal = START + np.array([0.8, -0.6])
    new = quintic_reference(START, goal, N=N, dt=DT, duration=1.2)
    plant = ArmPlant(arm, DT, N, q0=START, feedback=PDFeedback((50.0, 20.0), (5.0, 2.0)),
                     reference=new, options=RolloutOptions(effects=EFFECTS))  # fmt: skip
    e_model = trial(arm, goal)[1]
    y = plant.simulate(model.predict(new))
    e_transfer = float(np.sqrt(np.mean((plant.output_reference - y) ** 2)))
    assert e_transfer < e_model / 10
