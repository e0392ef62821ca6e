"""A known actuator lag and delay in the LTV model: it predicts what the simulation does, and
the model-based law that knows them keeps converging where the rigid model's law diverges."""

from __future__ import annotations

import numpy as np
import pytest

import ilc
from twolink_pin import (
    ActuatorLag,
    Arm,
    ArmPlant,
    Effects,
    InputError,
    ModelBasedILC,
    PDFeedback,
    RolloutOptions,
    linearize_trial,
    quintic_reference,
)
from twolink_pin.learning.ltv import feedback_matrix
from twolink_pin.learning.model_based import trial_ltv

DT, N = 2e-3, 300
HANG = np.array([-np.pi / 2, 0.0])
FB = PDFeedback([50.0, 20.0], [5.0, 2.0])
LAG, DELAY = np.array([5e-3, 3e-3]), 1  # a longer delay destabilises the PD loop at 2 ms


def _plant(effects: Effects | None) -> ArmPlant:
    ref = quintic_reference(HANG, HANG + np.array([0.6, 0.4]), N=N, dt=DT)
    options = RolloutOptions(effects=effects)
    return ArmPlant.from_reference(Arm.paper(), ref, feedback=FB, options=options)


def test_the_extended_model_predicts_the_response_of_the_arm_with_lag_and_delay() -> None:
    plant = _plant(Effects(lag=ActuatorLag(LAG), delay=DELAY))
    u = np.zeros((N, 2))
    y0 = plant.simulate(u)
    known = trial_ltv(Arm.paper(), plant, lag=LAG, delay=DELAY)
    rigid = trial_ltv(Arm.paper(), plant)
    assert known.nx == 4 + 2 + DELAY * 2 and rigid.nx == 4
    du = np.zeros((N, 2))
    du[40:60] = [1e-3, -5e-4]
    measured = plant.simulate(u + du) - y0
    scale = np.max(np.abs(measured))
    assert np.max(np.abs(known.response(du) - measured)) < 5e-3 * scale  # nonlinearity
    assert np.max(np.abs(rigid.response(du) - measured)) > 5e-2 * scale
    pulse = np.zeros((N, 2))
    pulse[40] = 1.0
    shows = np.nonzero(np.abs(known.response(pulse)[:, 0]) > 0)[0][0]
    assert shows == 40 + 1 + DELAY  # the delay shifts the first effect by its samples


def test_without_lag_or_delay_the_model_is_the_rigid_one() -> None:
    plant = _plant(None)
    plant.simulate(np.zeros((N, 2)))
    plain = trial_ltv(Arm.paper(), plant)
    none = trial_ltv(Arm.paper(), plant, lag=0.0, delay=0)
    np.testing.assert_array_equal(plain.A, none.A)
    np.testing.assert_array_equal(plain.B, none.B)


def test_bad_lag_and_delay_are_named() -> None:
    q, v, tau = np.zeros((5, 2)), np.zeros((5, 2)), np.zeros((5, 2))
    k = feedback_matrix(1.0, 0.1, 2)
    with pytest.raises(InputError, match=r"delay: a delayed command needs feedback_mode='s"):
        linearize_trial(Arm.paper(), q, v, tau, DT, feedback=k, feedback_mode="continuous", delay=1)
    with pytest.raises(InputError, match=r"lag: expected a scalar or \(2,\) of time constants"):
        linearize_trial(Arm.paper(), q, v, tau, DT, lag=[1e-3, -1.0])
    with pytest.raises(InputError, match=r"delay: expected an integer >= 0 \[samples\]"):
        ModelBasedILC(Arm.paper(), delay=-1)
    with pytest.raises(InputError, match=r"lag: expected a scalar or \(2,\)"):
        ModelBasedILC(Arm.paper(), lag=[1e-3, 1e-3, 1e-3])


def test_the_law_that_knows_lag_and_delay_keeps_converging() -> None:
    effects = Effects(lag=ActuatorLag(LAG), delay=DELAY)
    rms = {}
    for name, law in {
        "rigid": ModelBasedILC(Arm.paper()),
        "known": ModelBasedILC(Arm.paper(), lag=LAG, delay=DELAY),
    }.items():
        plant = _plant(effects)
        result = ilc.run(plant, plant.output_reference, law, max_trials=6, tol=1e-12, stop="rms")
        rms[name] = result.rms_error
    assert rms["rigid"][-1] > rms["rigid"][1]  # the rigid model's law diverges here
    assert rms["known"][-1] < 1e-3 * rms["known"][0]
    assert np.all(np.diff(rms["known"]) < 0)
