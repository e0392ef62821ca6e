"""Every law on the paper's eq. 8 plant (t = 0..8 s at 0.1 s, N = 81), unit step on both links.

The paper's stop rule is ``max |e| < 0.05`` [rad], taken over the samples the input can
influence (t >= 0.1 s: y(0) = 0 is fixed by x0 = 0 while r(0) = 1). Each case checks the run
against the analysis' prediction (same tol, trial cap and divergence bound).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
import pytest

import ilc
from twolink_pin import paper

N = paper.N_SAMPLES
STEP = np.ones((N, 2))


def eq8() -> ilc.LinearPlant:
    a, b, c, _ = paper.state_space()
    return ilc.LinearPlant(a, b, c, paper.DT_S, N)


def decoupled(scale: float) -> np.ndarray:
    """``scale * dt * (C B_d)^{-1}``: diagonal blocks of the D-type error map = (1 - scale) I."""
    return scale * paper.DT_S * np.linalg.inv(eq8().markov_parameters(2)[1])


def run_and_predict(
    law: Callable[[], ilc.LearningLaw], max_trials: int = 100, divergence_factor: float = 1e6
) -> tuple[ilc.ILCResult, ilc.Analysis]:
    kw = {"max_trials": max_trials, "tol": paper.TOL, "divergence_factor": divergence_factor}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ilc.InitialOutputWarning)
        res = ilc.run(eq8(), STEP, law(), **kw, stop="max")  # type: ignore[arg-type]
    an = ilc.analyze(eq8(), law(), STEP, **kw)  # type: ignore[arg-type]
    assert res.status == an.predicted_status
    assert res.trials_to_converge == an.predicted_trials
    return res, an


@pytest.mark.parametrize(
    ("law", "max_trials"),
    [
        (lambda: ilc.NormOptimal(), 10),
        (lambda: ilc.ModelInverse(), 2),
        (lambda: ilc.ModelInverse(beta=0.5), 10),
    ],
    ids=["norm-optimal", "model-inverse", "model-inverse-half"],
)
def test_model_based_laws_meet_the_paper_rule(
    law: Callable[[], ilc.LearningLaw], max_trials: int
) -> None:
    res, an = run_and_predict(law)
    assert res.converged and res.n_trials <= max_trials
    assert an.monotonic and an.trials_bound is not None and res.n_trials <= an.trials_bound


@pytest.mark.parametrize(
    "law", [lambda: ilc.Gradient(), lambda: ilc.ModelFree()], ids=["gradient", "model-free"]
)
def test_gradient_is_monotonic_but_far_too_slow(law: Callable[[], ilc.LearningLaw]) -> None:
    res, an = run_and_predict(law)
    assert res.status == "max_trials"
    assert (
        an.monotonic_norm <= 1.0 and an.spectral_radius > 1 - 1e-6
    )  # sigma_min / sigma_max ~ 4e-5


def test_paper_literal_dtype_never_learns() -> None:
    """lead 0 and e(0) kept: error map unit lower triangular, and de/dt of a constant is 0."""
    res, an = run_and_predict(lambda: ilc.DType(0.1, lead=0, exclude_uninfluenceable=False))
    assert an.spectral_radius == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_array_equal(res.u, 0.0)
    np.testing.assert_allclose(res.max_error, 1.0)


def test_dtype_keeping_the_initial_error_converges_to_it() -> None:
    """lead 1 but e(0) = 1 kept: the fixed point is e(t) = e(0) everywhere, i.e. y -> 0."""
    _, an = run_and_predict(lambda: ilc.DType(0.1, exclude_uninfluenceable=False))
    assert an.converges
    assert an.fixed_point_error == pytest.approx(1.0, abs=1e-9)


def test_default_dtype_converges_but_not_within_100_trials() -> None:
    res, an = run_and_predict(lambda: ilc.DType(0.1))
    assert an.converges and not an.monotonic and an.fixed_point_error == pytest.approx(0, abs=1e-9)
    assert res.status == "max_trials"


def test_decoupled_dtype_transient_trips_the_divergence_bound() -> None:
    res, an = run_and_predict(lambda: ilc.DType(decoupled(0.5)))
    assert an.spectral_radius == pytest.approx(0.5)
    assert an.monotonic_norm > 10
    assert res.status == "diverged" and np.all(np.isfinite(res.e))


@pytest.mark.slow
def test_decoupled_dtype_converges_at_the_predicted_trial_past_a_huge_transient() -> None:
    res, _ = run_and_predict(
        lambda: ilc.DType(decoupled(0.5)), max_trials=1000, divergence_factor=1e300
    )
    assert res.converged and res.max_error.max() > 1e9


def test_no_monotonic_p_gain_on_eq8_but_a_d_gain_exists() -> None:
    with pytest.raises(ilc.NoMonotonicGainError, match="P-type"):
        ilc.pick_gain(eq8(), "P")
    choice = ilc.pick_gain(eq8(), "D")
    assert choice.monotonic
    _, an = run_and_predict(lambda: ilc.DType(choice.kd))
    assert an.trials_bound is not None and an.trials_bound > 100_000


def test_qfilter_converges_to_a_nonzero_error_floor() -> None:
    res, an = run_and_predict(lambda: ilc.QFilter(ilc.NormOptimal(), cutoff=1.0), max_trials=20)
    assert an.converges and an.fixed_point_error is not None and an.fixed_point_error > paper.TOL
    assert res.status == "max_trials"
