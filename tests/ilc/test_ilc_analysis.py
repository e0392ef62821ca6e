"""analyze() and pick_gain(): predictions checked against runs."""

from __future__ import annotations

import tracemalloc
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ilc
from ilc.analysis import analysis_bytes


def first_order(N: int = 40, a: float = 0.5) -> ilc.LinearPlant:
    return ilc.LinearPlant([[a]], [[1.0]], [[1.0]], 0.1, N, discrete=True)


def oscillator(N: int = 40) -> ilc.LinearPlant:
    """Lightly damped mass-spring (relative degree 2 in continuous time), sampled at 0.1 s."""
    return ilc.LinearPlant([[0, 1], [-9.0, -0.3]], [[0], [1.0]], [[1, 0]], 0.1, N)


def mimo(seed: int = 3, N: int = 30) -> ilc.LinearPlant:
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    a = q @ np.diag(rng.uniform(-0.7, 0.7, 4)) @ q.T
    return ilc.LinearPlant(
        a, rng.standard_normal((4, 2)), rng.standard_normal((2, 4)), 0.05, N, discrete=True
    )


def _run(
    plant: ilc.LinearPlant, r: np.ndarray, law: ilc.LearningLaw, **kw: object
) -> ilc.ILCResult:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ilc.InitialOutputWarning)
        return ilc.run(plant, r, law, **kw, stop="max")  # type: ignore[arg-type]


CASES = [
    ("siso-P", first_order, lambda: ilc.PType(0.5)),
    ("siso-PD", first_order, lambda: ilc.PDType(0.3, 0.01)),
    ("siso-D", first_order, lambda: ilc.DType(0.04)),
    ("osc-norm-optimal", oscillator, lambda: ilc.NormOptimal(r=1e-6)),
    ("osc-inverse", oscillator, lambda: ilc.ModelInverse(beta=0.7)),
    ("mimo-norm-optimal", mimo, lambda: ilc.NormOptimal()),
    ("mimo-gradient", mimo, lambda: ilc.Gradient()),
    (
        "mimo-P-decoupled",
        mimo,
        lambda: ilc.PType(0.5 * np.linalg.inv(mimo().markov_parameters(2)[1])),
    ),
]


@pytest.mark.parametrize(("name", "make_plant", "make_law"), CASES, ids=[c[0] for c in CASES])
def test_predicted_trials_equal_run(name: str, make_plant: object, make_law: object) -> None:
    plant = make_plant()  # type: ignore[operator]
    r = np.ones((plant.n_samples, plant.n_outputs))
    a = ilc.analyze(plant, make_law(), r, tol=1e-2, max_trials=400)  # type: ignore[operator]
    res = _run(plant, r, make_law(), max_trials=400, tol=1e-2)  # type: ignore[operator]
    assert res.trials_to_converge == a.predicted_trials
    assert res.status == a.predicted_status
    if a.monotonic and a.trials_bound is not None and a.predicted_trials is not None:
        assert a.predicted_trials <= a.trials_bound
    if a.monotonic:  # the error contracts every trial, at least by the norm
        norms = np.linalg.norm(res.e[:, res.mask], axis=1)
        assert np.all(norms[1:] <= a.monotonic_norm * norms[:-1] * (1 + 1e-9) + 1e-12)


@pytest.mark.parametrize("gain", [2.5, 4.0])
def test_spectral_radius_above_one_means_the_error_grows(gain: float) -> None:
    plant = first_order(20)
    a = ilc.analyze(plant, ilc.PType(gain))
    assert a.spectral_radius == pytest.approx(abs(1 - gain))  # diagonal of I - G L is 1 - gain
    assert not a.converges and not a.monotonic
    res = _run(plant, np.ones((20, 1)), ilc.PType(gain), max_trials=60, tol=1e-6)
    norms = np.linalg.norm(res.e[:, 1:, 0], axis=1)
    assert norms[-1] > 1e3 * norms[0]


def test_spectral_radius_exact_for_causal_maps() -> None:
    plant = oscillator(60)
    m1 = plant.markov_parameters(2)[1]
    a = ilc.analyze(plant, ilc.PType(0.4 / m1[0, 0]))
    assert a.spectral_radius == pytest.approx(0.6, abs=1e-12)
    assert a.converges and not a.monotonic  # converges, with a large transient


def test_lead_zero_gives_spectral_radius_one() -> None:
    a = ilc.analyze(oscillator(), ilc.DType(0.5, lead=0))
    assert a.spectral_radius == pytest.approx(1.0, abs=1e-12)
    assert not a.converges


def test_frequency_condition_bounds_the_lifted_norm() -> None:
    for plant, law in [
        (first_order(80), ilc.PType(0.5)),
        (oscillator(80), ilc.DType(0.02)),
        (mimo(3, 60), ilc.PType(0.1)),
    ]:
        a = ilc.analyze(plant, law)
        assert a.frequency_norm is not None
        assert a.monotonic_norm <= a.frequency_norm + 1e-6


def test_qfilter_condition_and_input_map() -> None:
    plant = first_order(80)
    law = ilc.QFilter(ilc.PType(0.5), cutoff=2.0)
    a = ilc.analyze(plant, law, np.ones((80, 1)))
    assert a.map_kind == "input" and a.map.shape == (80, 80)
    assert a.frequency_norm is not None and a.frequency_monotonic
    assert a.converges
    assert a.fixed_point_error is not None and a.fixed_point_error > 0  # Q leaves an error


def test_model_based_laws_have_no_frequency_condition() -> None:
    assert ilc.analyze(first_order(), ilc.NormOptimal()).frequency_norm is None


def test_analyze_needs_a_lifted_model() -> None:
    class Opaque:
        n_samples, n_inputs, n_outputs, dt = 5, 1, 1, 0.1

        def simulate(self, u: np.ndarray) -> np.ndarray:
            return u

    with pytest.raises(ilc.ModelRequiredError, match=r"plant_or_model: expected a linear plant"):
        ilc.analyze(Opaque(), ilc.PType(1.0))


@pytest.mark.parametrize("kind", ["P", "D", "PD"])
def test_pick_gain_finds_a_monotonic_gain_where_one_exists(kind: str) -> None:
    plant = first_order()
    choice = ilc.pick_gain(plant, kind)
    assert choice.monotonic and choice.monotonic_norm < 1
    a = ilc.analyze(plant, choice.law)
    assert a.monotonic_norm == pytest.approx(choice.monotonic_norm, rel=1e-9)


def test_pick_gain_says_so_where_none_exists() -> None:
    plant = oscillator()  # z P(z) has phase beyond 90 degrees: no monotonic P gain
    with pytest.raises(ilc.NoMonotonicGainError, match=r"P-type .* no monotonic gain") as info:
        ilc.pick_gain(plant, "P")
    assert info.value.best_norm >= 1.0
    best = ilc.pick_gain(plant, "P", strict=False)
    assert not best.monotonic and best.monotonic_norm == pytest.approx(info.value.best_norm)


def test_analysis_over_all_samples_sees_the_fixed_initial_output() -> None:
    plant = first_order(20)
    r = np.ones((20, 1))
    a_all = ilc.analyze(plant, ilc.PType(0.5), r, samples="all")
    a_inf = ilc.analyze(plant, ilc.PType(0.5), r)
    assert a_all.spectral_radius == pytest.approx(1.0) and not a_all.converges
    assert a_all.predicted_status == "max_trials"
    assert a_inf.converges and a_inf.predicted_status == "converged"
    assert "spectral_radius" in repr(a_inf) and "predicted_trials" in repr(a_inf)


def test_prediction_with_a_partial_stop_mask_matches_the_run() -> None:
    plant = oscillator(40)
    mask = np.zeros((40, 1), bool)
    mask[20:] = True  # the stop rule reads the second half only; the map keeps all samples
    law = lambda: ilc.NormOptimal(r=1e-3)  # noqa: E731
    a = ilc.analyze(plant, law(), np.ones((40, 1)), tol=1e-2, samples=mask, max_trials=300)
    res = _run(plant, np.ones((40, 1)), law(), samples=mask, tol=1e-2, max_trials=300)
    assert a.map.shape == (39, 39)
    assert res.trials_to_converge == a.predicted_trials is not None


@pytest.mark.parametrize(("kind", "cls"), [("P", ilc.PType), ("D", ilc.DType), ("PD", ilc.PDType)])
def test_pick_gain_returns_the_law_of_the_kind_asked_for(kind: str, cls: type) -> None:
    choice = ilc.pick_gain(first_order(), kind, derivative="forward", lead=1, strict=False)
    assert type(choice.law) is cls
    if kind == "D":
        assert choice.law.derivative == "forward" and not np.any(choice.kp)
        assert "DType(gain=" in repr(choice.law)
    if kind == "P":
        assert not np.any(choice.kd) and "PType(gain=" in repr(choice.law)
    a = ilc.analyze(first_order(), choice.law)
    assert a.monotonic_norm == pytest.approx(choice.monotonic_norm, rel=1e-9)


def test_analyze_refuses_a_horizon_whose_lifted_matrices_exceed_max_bytes() -> None:
    small = ilc.LinearPlant(0.5 * np.eye(2), np.eye(2), np.eye(2), 1e-3, 30, discrete=True)
    need = analysis_bytes(30, 2, 2)
    with pytest.raises(ilc.ILCValueError, match=rf"\({need} bytes\).*\({need - 1} bytes\)"):
        ilc.analyze(small, ilc.PType(0.5), max_bytes=need - 1)
    assert ilc.analyze(small, ilc.PType(0.5), max_bytes=need).converges
    with pytest.raises(ilc.ILCValueError, match=r"^max_bytes: expected a finite number > 0"):
        ilc.analyze(small, ilc.PType(0.5), max_bytes=-1)
    with pytest.raises(
        ilc.ILCValueError,
        match=r"^plant_or_model: analyze needs about \d+ GiB \(\d+ bytes\) for the lifted "
        r"matrices of N = 8001 samples \(m = 2, p = 2\), expected at most max_bytes = 2 GiB "
        r"\(2147483648 bytes\); analyse fewer samples \(e\.g\. plant\.with_samples\(N\)",
    ):
        ilc.analyze(small.with_samples(8001), ilc.PType(0.5))  # checked before any allocation


@pytest.mark.parametrize(
    "law",
    [lambda: ilc.PType(0.5), lambda: ilc.NormOptimal(r=1e-2)],
    ids=["PType", "NormOptimal"],
)
def test_analysis_memory_estimate_bounds_the_traced_peak(law: Callable[[], Any]) -> None:
    plant = ilc.LinearPlant(0.5 * np.eye(2), np.eye(2), np.eye(2), 0.1, 150, discrete=True)
    ilc.analyze(plant.with_samples(20), law(), np.ones((20, 2)))  # imports outside the trace
    tracemalloc.start()
    try:
        ilc.analyze(plant, law(), np.ones((150, 2)))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert 0.3 * analysis_bytes(150, 2, 2) < peak <= analysis_bytes(150, 2, 2)
