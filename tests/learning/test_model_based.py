"""The model-based law: Riccati == lifted, convergence with model mismatch (issue 5's done-when)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import ilc
from twolink_pin import Arm, ArmPlant, PDFeedback, RolloutOptions, quintic_reference
from twolink_pin.exceptions import InputError
from twolink_pin.experiments.setup import ILCSetup, LawSpec
from twolink_pin.learning.model_based import ModelBasedILC, ltv_norm_optimal_step, trial_ltv

MISMATCH: dict[str, Any] = {"m1": 1.3, "m2": 1.3, "payload": 0.2}


def _short_plant(
    n: int = 150, dt: float = 4e-3, mode: str = "sampled", substeps: int = 1
) -> ArmPlant:
    q0 = np.array([-np.pi / 2, 0.0])
    ref = quintic_reference(q0, [0.0, 1.0], N=n, dt=dt)
    fb = PDFeedback(kp=[50.0, 20.0], kd=[5.0, 2.0], mode=mode)  # type: ignore[arg-type]
    arm = Arm.from_params(**MISMATCH, damping=(0.1, 0.05))
    options = RolloutOptions(substeps=substeps)
    return ArmPlant(arm, dt, n, q0=q0, feedback=fb, reference=ref, options=options)


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_riccati_step_equals_the_lifted_step(mode: str) -> None:
    plant = _short_plant(mode=mode)
    y = plant.simulate(np.zeros((plant.n_samples, 2)))
    ltv = trial_ltv(Arm.paper(), plant)
    e = plant.output_reference - y
    mask = ilc.influence_mask(plant)
    weights: list[tuple[Any, Any]] = [(1.0, 1e-8), ([1.0, 3.0], [1e-6, 2e-7])]
    for q_w, r_w in weights:
        du_r = ltv_norm_optimal_step(ltv, e, q_w, r_w, mask=mask, method="riccati")
        du_l = ltv_norm_optimal_step(ltv, e, q_w, r_w, mask=mask, method="lifted")
        assert np.abs(du_r - du_l).max() <= 1e-8 * np.abs(du_l).max()


@pytest.mark.parametrize(("mode", "substeps"), [("sampled", 1), ("continuous", 1), ("sampled", 3)])
def test_the_ltv_model_predicts_the_true_arm_when_it_is_the_model(mode: str, substeps: int) -> None:
    plant = _short_plant(mode=mode, substeps=substeps)
    u = np.zeros((plant.n_samples, 2))
    y0 = plant.simulate(u)
    ltv = trial_ltv(plant.arm, plant)
    du = 1e-3 * np.random.default_rng(0).normal(size=u.shape)
    dy = plant.simulate(u + du) - y0
    pred = ltv.response(du)
    # the Jacobians are frozen over each 4 ms sample: an O(dt) relative error, not rounding
    assert np.abs(dy - pred).max() <= 1e-2 * np.abs(dy).max()


def test_without_mismatch_the_error_contracts_every_trial() -> None:
    plant = _short_plant()
    law = ModelBasedILC(plant.arm, r_weight=1e-10)
    res = ilc.run(plant, plant.output_reference, law, max_trials=4, tol=1e-14, stop="rms")
    assert np.all(np.diff(res.rms_error) < 0)
    assert res.rms_error[-1] < 1e-5 * res.rms_error[0]


def test_bad_set_ups_are_named() -> None:
    with pytest.raises(InputError, match="model_arm: expected an Arm"):
        ModelBasedILC("paper")
    with pytest.raises(InputError, match=r"step: expected a number in \(0, 1\]"):
        ModelBasedILC(Arm.paper(), step=1.5)
    with pytest.raises(InputError, match="method: expected 'auto', 'numba', 'riccati' or 'lifted'"):
        ModelBasedILC(Arm.paper(), method="dense")  # type: ignore[arg-type]
    lin = ilc.LinearPlant(np.eye(2) * 0.5, np.eye(2), np.eye(2), 0.1, 10, discrete=True)
    with pytest.raises(InputError, match="plant: the model-based law needs an arm plant"):
        ModelBasedILC(Arm.paper()).setup(lin, np.zeros((10, 2)))
    q0 = np.array([-np.pi / 2, 0.0])
    shifted = ArmPlant(Arm.paper(), 0.01, 20, q0=q0, offset=1)
    with pytest.raises(InputError, match=r"model-based law needs outputs y_j = q\(t_j\)"):
        ModelBasedILC(Arm.paper()).setup(shifted, np.zeros((20, 2)))
    plant = _short_plant()
    with pytest.raises(InputError, match="plant: no trial recorded yet"):
        trial_ltv(Arm.paper(), plant)
    plant.simulate(np.zeros((plant.n_samples, 2)))
    ltv = trial_ltv(Arm.paper(), plant)
    e = np.zeros((plant.n_samples, 2))
    with pytest.raises(InputError, match="r_weight: expected a positive weight"):
        ltv_norm_optimal_step(ltv, e, 1.0, 0.0)
    with pytest.raises(InputError, match=r"q_weight: expected a scalar, shape \(2,\) or \(2, 2\)"):
        ltv_norm_optimal_step(ltv, e, np.ones(3))
    with pytest.raises(InputError, match=r"e: expected finite values of shape \(150, 2\)"):
        ltv_norm_optimal_step(ltv, e[:-1])


# --- issue 5, "Done when": 8 s at 1 ms, quintic reference, PD feedback, model Arm.paper(),
# --- plant Arm.from_params(m1=1.3, m2=1.3, payload=0.2)


def test_model_based_cuts_the_rms_error_1000x_within_10_trials() -> None:
    setup = ILCSetup(law=LawSpec("model-based"), true_params=MISMATCH, trials=10, tol=1e-12)
    assert (setup.horizon, setup.dt, setup.reference, setup.feedback) == (
        8.0,
        1e-3,
        "quintic",
        True,
    )
    res = setup.run()
    assert res.status != "diverged"
    assert len(res.rms_error) <= 10
    assert res.rms_error.min() <= res.rms_error[0] / 1000


def test_pd_with_q_filter_cuts_the_rms_error_30x_within_30_trials_without_diverging() -> None:
    setup = ILCSetup(law=LawSpec("pd", q_cutoff=2.0), true_params=MISMATCH, trials=30, tol=1e-12)
    res = setup.run()
    assert res.status == "max_trials"
    assert len(res.rms_error) == 30
    assert res.rms_error.min() <= res.rms_error[0] / 30
    # no divergence: the error stays bounded at the end
    assert res.rms_error[-1] <= res.rms_error[0] / 30


def test_compiled_riccati_equals_ilc_riccati() -> None:
    plant = _short_plant(n=80)
    y = plant.simulate(np.zeros((80, 2)))
    ltv = trial_ltv(Arm.paper(), plant)
    e = plant.output_reference - y
    mask = ilc.influence_mask(plant)
    mask[40, 1] = False
    q, r = np.diag([1.0, 2.0]), np.diag([1e-7, 3e-7])
    c_t = mask[:, :, None] * ltv.C[None]
    expected = ilc.norm_optimal_step(ltv.A, ltv.B, c_t, q, r, e * mask, method="riccati")
    got = ilc.norm_optimal_step(ltv.A, ltv.B, ltv.C, q, r, e, mask=mask, method="numba")
    assert np.abs(got - expected).max() <= 1e-9 * np.abs(expected).max()


def test_model_inverse_dynamics_as_first_input_tracks_the_exact_arm_to_o_dt() -> None:
    errors = []
    for dt in (4e-3, 2e-3):
        setup = ILCSetup(horizon=1.0, dt=dt, trials=1, u0="model")
        errors.append(setup.run().rms_error[0])
    cold = ILCSetup(horizon=1.0, dt=2e-3, trials=1).run().rms_error[0]
    assert errors[1] < 1e-2 * cold  # the zero-input trial is PD tracking alone
    assert 1.6 < errors[0] / errors[1] < 2.5  # first order: ZOH of the computed torque
    with pytest.raises(InputError, match="u0: expected 'zero' or"):
        ILCSetup(plant="linear", u0="model")


def test_ltv_step_is_exported_under_its_own_name() -> None:
    import twolink_pin

    assert twolink_pin.ltv_norm_optimal_step is ltv_norm_optimal_step
    assert not hasattr(twolink_pin, "norm_optimal_step")  # ilc.norm_optimal_step is another one


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"r_weight": -1.0}, "r_weight: expected a positive weight, got -1.0"),
        ({"r_weight": 0.0}, "r_weight: expected a positive weight"),
        ({"r_weight": float("nan")}, "r_weight: expected finite values"),
        ({"q_weight": [1.0, -1.0]}, "q_weight: expected non-negative diagonal entries"),
        ({"q_weight": np.ones((2, 3))}, "q_weight: expected a scalar, a vector or a square matrix"),
    ],
)
def test_bad_weights_fail_at_construction(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(InputError, match=message):
        ModelBasedILC(Arm.paper(), **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"gain": float("nan")}, "gain: expected a finite number >= 0, got nan"),
        ({"kd": -1.0}, "kd: expected a finite number >= 0, got -1.0"),
        ({"r_weight": -1.0}, "r_weight: expected a finite number > 0, got -1.0"),
    ],
)
def test_law_spec_checks_its_numbers(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(InputError, match=message):
        LawSpec("pd", **kwargs)


@pytest.mark.parametrize("method", ["auto", "riccati", "lifted"])
def test_an_overflowing_step_is_nan_so_the_run_diverges(method: str) -> None:
    from twolink_pin.learning.ltv import LTVModel

    n = 6
    ltv = LTVModel(np.full((n, 2, 2), 1e200), np.full((n, 2, 1), 1e200), np.eye(2), 1e-3)
    du = ltv_norm_optimal_step(ltv, np.ones((n, 2)), 1.0, 1.0, method=method)  # type: ignore[arg-type]
    assert du.shape == (n, 1)
    assert np.all(np.isnan(du))
