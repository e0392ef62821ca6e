"""Learning under measurement noise: the predicted stationary covariance against Monte Carlo,
decreasing gains, trial averaging, and their argument checks."""

from __future__ import annotations

import numpy as np
import pytest

import ilc

N = 30
SIGMA = 1e-3
RAMP = np.linspace(0.0, 1.0, N)[:, None]  # from the initial output 0


def _plant(n: int = N) -> ilc.LinearPlant:
    """First order, dt = 0.05 s: C B_d = 0.095, so PType(3) has spectral radius 0.71."""
    return ilc.LinearPlant([[-2.0]], [[2.0]], [[1.0]], 0.05, n, simulation="lifted")


def _final_true_ms(law: ilc.LearningLaw, seed: int, trials: int) -> float:
    noisy = ilc.NoisyPlant(_plant(), SIGMA, seed=seed)
    res = ilc.run(
        noisy, np.zeros((N, 1)), law, max_trials=trials, tol=1e-12, warn_initial=False, stop="max"
    )
    assert res.n_trials == trials
    return float(noisy.true_rms(res)[-1] ** 2)


def test_predicted_stationary_rms_of_a_p_type_matches_200_seeded_runs() -> None:
    """r = 0 from rest: the fixed point is e = 0, so the true error is the noise's alone; 30
    trials reach stationarity (the finite-trial covariance is within 1e-5 of the limit)."""
    pred = ilc.noise_covariance(_plant(), ilc.PType(3.0), SIGMA)
    assert pred.stationary and pred.map_kind == "error"
    measured = np.sqrt(np.mean([_final_true_ms(ilc.PType(3.0), s, 30) for s in range(200)]))
    assert abs(measured / pred.true_rms - 1.0) <= 0.2
    assert pred.measured_rms == pytest.approx(np.hypot(pred.true_rms, SIGMA), rel=1e-9)


def test_the_lyapunov_solution_is_the_limit_of_the_covariance_recursion() -> None:
    plant, law = _plant(12), ilc.PType(5.0)
    pred = ilc.noise_covariance(plant, law, SIGMA)
    g = plant.lifted()
    _, te = law.lifted_update()
    sel = ilc.influence_mask(plant).reshape(-1)
    t = np.eye(int(sel.sum())) - g[sel] @ te[:, sel]
    b = g[sel] @ te
    cov = np.zeros_like(t)
    for _ in range(400):
        cov = t @ cov @ t.T + SIGMA**2 * b @ b.T
    assert pred.covariance is not None
    assert np.abs(pred.covariance - cov).max() <= 1e-9 * np.abs(cov).max()


def test_analyze_reports_the_noise_only_when_asked() -> None:
    plant = _plant()
    plain = ilc.analyze(plant, ilc.PType(3.0))
    noisy = ilc.analyze(plant, ilc.PType(3.0), noise_sigma=SIGMA)
    assert plain.noise is None
    assert isinstance(noisy.noise, ilc.NoiseCovariance)
    assert noisy.noise.true_rms == pytest.approx(
        ilc.noise_covariance(plant, ilc.PType(3.0), SIGMA).true_rms, rel=1e-12
    )
    assert np.array_equal(plain.map, noisy.map) and plain.spectral_radius == noisy.spectral_radius


def test_a_q_filtered_law_uses_the_input_map() -> None:
    pred = ilc.noise_covariance(_plant(40), ilc.QFilter(ilc.PType(3.0), 2.0), SIGMA)
    assert pred.map_kind == "input" and pred.stationary and 0 < pred.true_rms < np.inf


def test_a_divergent_law_has_no_stationary_covariance() -> None:
    pred = ilc.noise_covariance(_plant(), ilc.PType(30.0), SIGMA)
    assert not pred.stationary and pred.true_rms == np.inf and pred.covariance is None


def test_the_noise_covariance_refuses_a_large_lifted_system() -> None:
    with pytest.raises(ilc.ILCValueError, match=r"plant_or_model: .*GiB.*max_bytes"):
        ilc.noise_covariance(_plant(), ilc.PType(3.0), SIGMA, max_bytes=1e4)


@pytest.mark.parametrize(("sigma", "match"), [(-1.0, "noise_sigma"), ([1.0, 2.0], "noise_sigma")])
def test_a_bad_noise_sigma_is_refused(sigma: object, match: str) -> None:
    with pytest.raises(ilc.ILCValueError, match=match):
        ilc.analyze(_plant(), ilc.PType(3.0), noise_sigma=sigma)


def test_decreasing_gain_beats_the_constant_gain_under_noise() -> None:
    """sigma = 1e-4 on a near-deadbeat law (default NormOptimal: every mode contracts by ~0 per
    trial): the constant gain stays at the noise's level (predicted amplification 1), the gain
    1/(k + 1) averages it, ~ sigma / sqrt(29) after 30 trials."""
    plant = _plant()
    r = np.sin(np.linspace(0.0, np.pi, N))[:, None]
    rms = {}
    for name, law in {
        "constant": ilc.NormOptimal(),
        "decreasing": ilc.DecreasingGain(ilc.NormOptimal(), gamma0=1.0, exponent=1.0),
    }.items():
        noisy = ilc.NoisyPlant(plant, 1e-4, seed=7)
        res = ilc.run(noisy, r, law, max_trials=30, tol=1e-12, stop="max")
        rms[name] = noisy.true_rms(res)[-1]
    assert rms["decreasing"] <= 0.5 * rms["constant"]
    pred = ilc.noise_covariance(plant, ilc.NormOptimal(), 1e-4)
    assert pred.amplification == pytest.approx(1.0, abs=0.05)


def test_decreasing_gain_schedule_and_composition() -> None:
    law = ilc.DecreasingGain(ilc.PType(1.0), gamma0=0.8, exponent=0.5, delay=2)
    assert [law.gain(k) for k in (0, 2, 3, 5)] == pytest.approx([0.8, 0.8, 0.8 / 2**0.5, 0.4])
    custom = ilc.DecreasingGain(ilc.PType(1.0), schedule=lambda k: 1.0 / (k + 2))
    assert custom.gain(0) == 0.5
    plant, r = _plant(), RAMP
    same = ilc.run(
        plant, r, ilc.DecreasingGain(ilc.PType(3.0), exponent=0.0), max_trials=5, stop="max"
    )
    ref = ilc.run(plant, r, ilc.PType(3.0), max_trials=5, stop="max")
    assert np.abs(same.u - ref.u).max() <= 1e-12
    wrapped = ilc.run(
        plant, r, ilc.DecreasingGain(ilc.QFilter(ilc.PType(3.0), 2.0)), max_trials=4, stop="max"
    )
    assert wrapped.n_trials == 4


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gamma0": 0.0}, "gamma0"),
        ({"exponent": -1.0}, "exponent"),
        ({"delay": -1}, "delay"),
        ({"schedule": 3.0}, "schedule"),
    ],
)
def test_decreasing_gain_bad_arguments(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ilc.ILCValueError, match=match):
        ilc.DecreasingGain(ilc.PType(1.0), **kwargs)  # type: ignore[arg-type]


def test_a_schedule_returning_a_bad_gain_is_named() -> None:
    law = ilc.DecreasingGain(ilc.PType(1.0), schedule=lambda k: 0.0)
    with pytest.raises(ilc.ILCValueError, match="schedule: expected a finite gain > 0"):
        ilc.run(_plant(), RAMP, law, max_trials=3, stop="max")


def test_trial_averaging_holds_the_input_and_updates_on_the_mean() -> None:
    plant, r = _plant(), RAMP
    res = ilc.run(plant, r, ilc.TrialAveraging(ilc.PType(3.0), 3), max_trials=9, stop="max")
    ref = ilc.run(plant, r, ilc.PType(3.0), max_trials=3, stop="max")
    for k in range(3):  # noise-free: the mean error is the error, one update per 3 trials
        assert np.array_equal(res.u[3 * k], res.u[3 * k + 2])
        assert np.abs(res.u[3 * k] - ref.u[k]).max() <= 1e-12


def test_trial_averaging_divides_the_stationary_covariance_by_n() -> None:
    plant, n = _plant(), 4
    one = ilc.noise_covariance(plant, ilc.PType(3.0), SIGMA)
    avg = ilc.noise_covariance(plant, ilc.TrialAveraging(ilc.PType(3.0), n), SIGMA)
    assert avg.true_rms**2 == pytest.approx(one.true_rms**2 / n, rel=1e-9)
    # measured on one long seeded run per law (stationary part, time averages)
    ms = {}
    runs = {"one": (ilc.PType(3.0), 800), "avg": (ilc.TrialAveraging(ilc.PType(3.0), n), 3200)}
    for name, (law, trials) in runs.items():
        noisy = ilc.NoisyPlant(plant, SIGMA, seed=11)
        res = ilc.run(
            noisy,
            np.zeros((N, 1)),
            law,
            max_trials=trials,
            tol=1e-12,
            warn_initial=False,
            stop="max",
        )
        ms[name] = float(np.mean(noisy.true_rms(res)[trials // 10 :] ** 2))
    assert ms["avg"] / ms["one"] == pytest.approx(1.0 / n, rel=0.2)


@pytest.mark.parametrize(
    ("make", "error", "match"),
    [
        (lambda: ilc.TrialAveraging(ilc.PType(1.0), 0), ilc.ILCValueError, "n"),
        (lambda: ilc.TrialAveraging("PType", 2), ilc.ILCValueError, "law"),
        (lambda: ilc.NoisyPlant(_plant(), -1.0), ilc.ILCValueError, "sigma"),
        (lambda: ilc.NoisyPlant(_plant(), [1.0, 1.0]), ilc.ShapeError, "sigma"),
        (lambda: ilc.NoisyPlant(_plant(), float("nan")), ilc.NonFiniteError, "sigma"),
    ],
)
def test_averaging_and_noisy_plant_bad_arguments(
    make: object, error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        make()  # type: ignore[operator]


def test_the_noisy_plant_is_seeded_and_delegates() -> None:
    plant = _plant()
    a, b = ilc.NoisyPlant(plant, SIGMA, seed=3), ilc.NoisyPlant(plant, SIGMA, seed=3)
    u = RAMP
    ya, yb = a.simulate(u), b.simulate(u)
    assert np.array_equal(ya, yb)
    assert np.std(ya - plant.simulate(u)) == pytest.approx(SIGMA, rel=0.5)
    assert a.n_samples == N and np.array_equal(a.lifted(), plant.lifted())
