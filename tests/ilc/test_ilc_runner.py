"""The trial runner: statuses, stop rules, sample sets, divergence, warnings, callbacks."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import ilc


def first_order(N: int = 30, a: float = 0.5, x0: float = 0.0) -> ilc.LinearPlant:
    return ilc.LinearPlant([[a]], [[1.0]], [[1.0]], 0.1, N, x0=[x0], discrete=True)


class TanhPlant:
    """A nonlinear plant satisfying the protocol without lifted(): y = tanh(G u)."""

    def __init__(self, N: int = 30) -> None:
        self.lin = first_order(N)
        self.n_samples, self.n_inputs, self.n_outputs, self.dt = N, 1, 1, 0.1

    def simulate(self, u: np.ndarray) -> np.ndarray:
        return np.tanh(self.lin.simulate(u))


class NaNPlant(TanhPlant):
    def __init__(self, N: int = 30, bad_trial: int = 2) -> None:
        super().__init__(N)
        self.calls, self.bad_trial = 0, bad_trial

    def simulate(self, u: np.ndarray) -> np.ndarray:
        self.calls += 1
        y = super().simulate(u)
        if self.calls > self.bad_trial:
            y[5] = np.nan
        return y


class RaisingPlant(TanhPlant):
    def simulate(self, u: np.ndarray) -> np.ndarray:
        if np.abs(u).max() > 0:
            raise FloatingPointError("blew up")
        return super().simulate(u)


def test_result_shapes_and_convergence() -> None:
    plant = first_order()
    r = 0.5 * np.ones((30, 1))
    seen: list[int] = []
    res = ilc.run(
        plant,
        r,
        ilc.PType(0.5),
        max_trials=100,
        tol=1e-3,
        callback=lambda trial, mx, rms: seen.append(trial.index),
        warn_initial=False,
        stop="max",
    )
    k = res.n_trials
    assert res.status == "converged" and res.converged
    assert res.u.shape == (k, 30, 1) and res.y.shape == (k, 30, 1) and res.e.shape == (k, 30, 1)
    assert res.max_error.shape == (k,) and res.rms_error.shape == (k,)
    assert seen == list(range(k))
    assert res.max_error[-1] < 1e-3 <= res.max_error[-2]
    assert res.trials_to(1e-3) == k == res.trials_to_converge
    np.testing.assert_allclose(res.e, r[None] - res.y)
    assert "tol" in res.reason


def test_max_trials_status() -> None:
    res = ilc.run(
        first_order(),
        np.ones((30, 1)),
        ilc.PType(0.1),
        max_trials=3,
        tol=1e-9,
        warn_initial=False,
        stop="max",
    )
    assert res.status == "max_trials" and res.n_trials == 3
    assert res.trials_to_converge is None and "3 trials" in res.reason


def test_rms_stop_rule_stops_no_later_than_max() -> None:
    r = np.ones((30, 1))
    by_max = ilc.run(
        first_order(), r, ilc.PType(0.3), max_trials=200, tol=1e-2, warn_initial=False, stop="max"
    )
    by_rms = ilc.run(
        first_order(), r, ilc.PType(0.3), max_trials=200, tol=1e-2, stop="rms", warn_initial=False
    )
    assert by_rms.converged and by_rms.n_trials <= by_max.n_trials
    assert by_rms.rms_error[-1] < 1e-2


def test_uninfluenceable_sample_would_make_the_rule_unreachable() -> None:
    r = np.ones((30, 1))  # y(0) = 0 is fixed by x0
    with pytest.warns(ilc.InitialOutputWarning, match=r"reference\[0\] = \[1.0\].*\[0.0\]"):
        res_all = ilc.run(
            first_order(), r, ilc.PType(0.5), max_trials=50, samples="all", stop="max"
        )
    assert res_all.status == "max_trials"
    assert res_all.max_error.min() == pytest.approx(1.0)  # stuck at t = 0
    with pytest.warns(ilc.InitialOutputWarning):
        res = ilc.run(first_order(), r, ilc.PType(0.5), max_trials=50, stop="max")
    assert res.converged


def test_no_warning_when_reference_starts_at_the_initial_output() -> None:
    plant = first_order(x0=0.3)
    r = np.full((30, 1), 0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ilc.InitialOutputWarning)
        res = ilc.run(plant, r, ilc.PType(0.5), max_trials=50, stop="max")
    assert res.converged


def test_plant_without_initial_output_warns_from_the_first_trial() -> None:
    with pytest.warns(ilc.InitialOutputWarning, match=r"reference\[0\] = \[0.5\].*\[0.0\]"):
        res = ilc.run(TanhPlant(), 0.5 * np.ones((30, 1)), ilc.PType(0.5), max_trials=3, stop="max")
    assert res.n_trials == 3


def test_custom_mask_and_nonlinear_plant() -> None:
    mask = np.zeros((30, 1), bool)
    mask[10:] = True
    res = ilc.run(
        TanhPlant(),
        0.5 * np.ones((30, 1)),
        ilc.PType(0.5),
        samples=mask,
        max_trials=200,
        tol=1e-4,
        warn_initial=False,
        stop="max",
    )
    assert res.converged
    assert np.abs(res.e[-1, 10:]).max() < 1e-4
    np.testing.assert_array_equal(res.mask, mask)


def test_divergence_is_detected_without_overflow_or_nonfinite_output() -> None:
    plant = first_order(60)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning (overflow) may escape
        res = ilc.run(
            plant,
            np.ones((60, 1)),
            ilc.PType(50.0),
            max_trials=1000,
            warn_initial=False,
            stop="max",
        )
    assert res.status == "diverged" and "bound" in res.reason
    for arr in (res.u, res.y, res.e, res.max_error, res.rms_error):
        assert np.all(np.isfinite(arr))
    assert res.max_error[-1] > 1e6 * res.max_error[0]


def test_divergence_with_unbounded_factor_hits_non_finite_and_drops_that_trial() -> None:
    plant = first_order(60)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = ilc.run(
            plant,
            np.ones((60, 1)),
            ilc.PType(1e6),
            max_trials=10000,
            divergence_factor=1e308,
            warn_initial=False,
            stop="max",
        )
    assert res.status == "diverged" and "non-finite" in res.reason
    assert np.all(np.isfinite(res.y)) and np.all(np.isfinite(res.u))


def test_nan_output_and_raising_plant_end_as_diverged() -> None:
    res = ilc.run(
        NaNPlant(bad_trial=2),
        np.ones((30, 1)),
        ilc.PType(0.1),
        max_trials=10,
        tol=1e-9,
        warn_initial=False,
        stop="max",
    )
    assert res.status == "diverged" and res.n_trials == 2 and np.all(np.isfinite(res.y))
    res2 = ilc.run(
        RaisingPlant(),
        np.ones((30, 1)),
        ilc.PType(0.1),
        max_trials=10,
        tol=1e-9,
        warn_initial=False,
        stop="max",
    )
    assert res2.status == "diverged" and "blew up" in res2.reason and res2.n_trials == 1


def test_law_giving_nan_ends_as_diverged() -> None:
    class NaNLaw(ilc.LearningLaw):
        def update(self, u: np.ndarray, e: np.ndarray, trial: ilc.Trial) -> np.ndarray:
            return np.full_like(u, np.nan)

    res = ilc.run(
        first_order(), np.ones((30, 1)), NaNLaw(), max_trials=5, warn_initial=False, stop="max"
    )
    assert res.status == "diverged" and "non-finite input" in res.reason and res.n_trials == 1


def test_trial_record_gives_model_based_laws_the_plant() -> None:
    got: list[ilc.Trial] = []

    class Spy(ilc.PType):
        def update(self, u: np.ndarray, e: np.ndarray, trial: ilc.Trial) -> np.ndarray:
            got.append(trial)
            return super().update(u, e, trial)

    plant = first_order()
    ilc.run(
        plant, np.ones((30, 1)), Spy(0.5), max_trials=3, tol=1e-12, warn_initial=False, stop="max"
    )
    assert [t.index for t in got] == [0, 1]
    assert got[0].plant is plant and got[0].mask.shape == (30, 1)
    np.testing.assert_allclose(got[1].e, got[1].reference - got[1].y)


def test_model_based_law_on_nonlinear_plant_needs_a_model() -> None:
    with pytest.raises(ilc.ModelRequiredError, match=r"model: NormOptimal needs a linear model"):
        ilc.run(TanhPlant(), np.ones((30, 1)), ilc.NormOptimal(), stop="max")
    res = ilc.run(
        TanhPlant(),
        0.5 * np.ones((30, 1)),
        ilc.NormOptimal(model=first_order()),
        max_trials=50,
        tol=1e-3,
        warn_initial=False,
        stop="max",
    )
    assert res.converged


def test_law_masks_do_not_follow_the_stop_rule_samples() -> None:
    # the D-type's exclusion of e(t_0) is about the plant, not about what the rule reads
    r = np.ones((30, 1))
    with pytest.warns(ilc.InitialOutputWarning):
        res = ilc.run(first_order(), r, ilc.DType(0.05), max_trials=2, samples="all", stop="max")
    assert np.abs(res.u[1]).max() > 0  # learned from the jump e(t_0) = 0 -> e(t_1) = 1
    assert res.mask.all()


def test_reasons_number_trials_from_one_like_n_trials() -> None:
    """'trial k' in a reason is the k-th trial run: the failing one is n_trials + 1."""
    nan = ilc.run(
        NaNPlant(bad_trial=2),
        np.ones((30, 1)),
        ilc.PType(0.1),
        tol=1e-9,
        warn_initial=False,
        stop="max",
    )
    assert nan.n_trials == 2
    assert nan.reason.startswith("trial 3: non-finite output"), nan.reason
    raised = ilc.run(
        RaisingPlant(), np.ones((30, 1)), ilc.PType(0.1), tol=1e-9, warn_initial=False, stop="max"
    )
    assert raised.n_trials == 1
    assert raised.reason.startswith("trial 2: plant.simulate raised"), raised.reason
    bounded = ilc.run(
        first_order(),
        np.ones((30, 1)),
        ilc.PType(30.0),
        divergence_factor=10.0,
        warn_initial=False,
        stop="max",
    )
    assert bounded.status == "diverged"
    assert bounded.reason.startswith(f"trial {bounded.n_trials}: max |e|"), bounded.reason
    done = ilc.run(
        first_order(), np.ones((30, 1)), ilc.PType(0.5), tol=1e-3, warn_initial=False, stop="max"
    )
    assert done.reason.endswith(f"at trial {done.n_trials}"), done.reason


def test_law_giving_nan_names_the_trial_it_followed() -> None:
    class NaNLaw(ilc.LearningLaw):
        def update(self, u: np.ndarray, e: np.ndarray, trial: ilc.Trial) -> np.ndarray:
            return np.full_like(u, np.nan)

    res = ilc.run(
        first_order(), np.ones((30, 1)), NaNLaw(), max_trials=5, warn_initial=False, stop="max"
    )
    assert res.n_trials == 1
    assert res.reason.startswith("after trial 1: the law gave a non-finite input"), res.reason
