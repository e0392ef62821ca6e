"""``ArmPlant``: the ilc plant protocol on the nonlinear arm, its output convention, divergence."""

from __future__ import annotations

import numpy as np
import pytest

import ilc
from twolink_pin import (
    Arm,
    ArmPlant,
    InputError,
    Noise,
    PDFeedback,
    Reference,
    RolloutOptions,
    SimulationError,
    quintic_reference,
    simulate,
)
from twolink_pin.paper.plants import PINOCCHIO_Q

N, DT = 400, 2e-3
HANG = np.array(PINOCCHIO_Q)  # hanging down: the paper's operating point


@pytest.fixture(scope="module")
def arm() -> Arm:
    return Arm.from_params(m1=1.3, m2=1.3, payload=0.2)


@pytest.fixture(scope="module")
def ref() -> Reference:
    return quintic_reference(HANG, HANG + np.array([0.6, 0.4]), N=N, dt=DT)


FB = PDFeedback([12.0, 6.0], [0.6, 0.3])


def test_protocol_and_output_convention(arm: Arm, ref: Reference) -> None:
    plant = ArmPlant(arm, DT, N, feedback=FB, reference=ref)
    assert isinstance(plant, ilc.Plant)
    assert (plant.n_samples, plant.n_inputs, plant.n_outputs, plant.dt) == (N, 2, 2, DT)
    assert plant.relative_degree == 1 and plant.last_result is None
    u = np.random.default_rng(0).normal(0.0, 0.3, (N, 2))
    y = plant.simulate(u)
    direct = simulate(arm, u, DT, HANG, None, FB, ref)
    assert y.shape == (N, 2)
    np.testing.assert_array_equal(y, direct.q[:N])  # y_j = q(t_j)
    np.testing.assert_array_equal(y[0], HANG)
    np.testing.assert_array_equal(plant.initial_output(), HANG)  # type: ignore[misc]
    assert plant.last_result is not None and plant.trials_run == 1
    np.testing.assert_array_equal(plant.last_result.tau, direct.tau)
    np.testing.assert_array_equal(plant.output_reference, ref.q[:N])


def test_offset_one_takes_the_state_after_each_input(arm: Arm, ref: Reference) -> None:
    plant = ArmPlant(arm, DT, N, feedback=FB, reference=ref, offset=1)
    u = np.full((N, 2), 0.1)
    y = plant.simulate(u)
    assert plant.last_result is not None
    np.testing.assert_array_equal(y, plant.last_result.q[1:])
    assert plant.relative_degree == 0 and plant.initial_output is None
    np.testing.assert_array_equal(plant.output_reference, ref.q[1:])


def test_the_last_input_has_no_effect_with_offset_zero(arm: Arm) -> None:
    plant = ArmPlant(arm, DT, N, q0=HANG)
    u = np.zeros((N, 2))
    y0 = plant.simulate(u)
    u[-1] = 5.0
    np.testing.assert_array_equal(plant.simulate(u), y0)
    u[-2] = 5.0
    assert not np.array_equal(plant.simulate(u), y0)


def test_fresh_noise_every_trial_reproducible_by_seed(arm: Arm, ref: Reference) -> None:
    noise = RolloutOptions(noise=Noise(process=0.02, position=1e-3))
    a = ArmPlant(arm, DT, N, feedback=FB, reference=ref, options=noise, seed=5)
    b = ArmPlant(arm, DT, N, feedback=FB, reference=ref, options=noise, seed=5)
    u = np.zeros((N, 2))
    first, second = a.simulate(u), a.simulate(u)
    assert np.max(np.abs(first - second)) > 1e-4
    np.testing.assert_array_equal(b.simulate(u), first)
    np.testing.assert_array_equal(b.simulate(u), second)


def test_ilc_run_learns_on_the_nonlinear_arm(arm: Arm, ref: Reference) -> None:
    plant = ArmPlant(arm, DT, N, feedback=FB, reference=ref)
    law = ilc.PType(gain=np.diag([12.0, 6.0]))
    result = ilc.run(plant, plant.output_reference, law, max_trials=3, tol=1e-6, stop="rms")
    assert result.status == "max_trials" and result.n_trials == 3
    assert result.rms_error[1] < 0.7 * result.rms_error[0]  # the first update helps


def test_divergence_becomes_an_ilc_diverged_status(arm: Arm) -> None:
    guard = RolloutOptions(max_speed=20.0)
    plant = ArmPlant(arm, DT, N, q0=HANG, options=guard)
    u = np.full((N, 2), 300.0)
    y = plant.simulate(u)
    assert plant.last_result is not None and plant.last_result.status == "diverged"
    at = plant.last_result.diverged_at
    assert isinstance(at, int)
    assert np.all(np.isfinite(y[:at])) and np.all(np.isnan(y[at:]))
    assert np.all(np.isfinite(plant.last_result.q))
    result = ilc.run(
        plant, np.tile(HANG, (N, 1)), ilc.PType(gain=1.0), u0=u, max_trials=3, stop="max"
    )
    assert result.status == "diverged" and result.n_trials == 0
    raising = ArmPlant(arm, DT, N, q0=HANG, options=guard, on_divergence="raise")
    with pytest.raises(SimulationError, match=r"ArmPlant: trial 1 diverged at sample"):
        raising.simulate(u)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"N": 1}, r"N: expected an integer >= 2, got 1"),
        ({"dt": 0.0}, r"dt: expected a value > 0"),
        ({"offset": 2}, r"offset: expected 0 or 1, got 2"),
        ({"on_divergence": "drop"}, r"on_divergence: expected 'nan' or 'raise', got"),
        ({"seed": -1}, r"seed: expected an integer >= 0"),
        ({"reference": np.zeros((N, 2))}, r"reference: expected shape \(401, 2\) \(N\+1 samples\)"),
        ({"feedback": FB}, r"reference: required with feedback"),
    ],
)
def test_bad_construction(arm: Arm, kwargs: dict, match: str) -> None:
    args = {"arm": arm, "dt": DT, "N": N, **kwargs}
    with pytest.raises(InputError, match=match):
        ArmPlant(**args)


def test_bad_input_and_missing_reference(arm: Arm) -> None:
    plant = ArmPlant(arm, DT, N)
    with pytest.raises(InputError, match=r"u: expected shape \(400, 2\), got shape \(400, 3\)"):
        plant.simulate(np.zeros((N, 3)))
    with pytest.raises(InputError, match=r"reference: this plant was built without a reference"):
        _ = plant.output_reference


def test_no_feedback_on_an_arm_that_gravity_moves_warns_that_it_will_fall() -> None:
    import warnings

    from twolink_pin.exceptions import ModelWarning

    with pytest.warns(ModelWarning, match=r"feedback: none, .* the first trial will fall"):
        ArmPlant(Arm.paper(), 1e-3, 50, q0=[0.0, 0.0])  # horizontal: gravity pulls it down
    with warnings.catch_warnings():
        warnings.simplefilter("error", ModelWarning)
        ArmPlant(Arm.paper(), 1e-3, 50, q0=[-np.pi / 2, 0.0])  # hanging at rest: no fall
        ref = np.zeros((51, 2))
        ArmPlant(Arm.paper(), 1e-3, 50, feedback=PDFeedback([50, 20], [5, 2]), reference=ref)
