"""NormOptimal: lifted and Riccati agree; eq. 8 in <= 10 trials; N = 8001 within 1 GiB."""

from __future__ import annotations

import tracemalloc
import warnings
from typing import Any

import numpy as np
import pytest

import ilc
from twolink_pin import paper


def eq8(N: int = paper.N_SAMPLES) -> ilc.LinearPlant:
    a, b, c, _ = paper.state_space()
    return ilc.LinearPlant(a, b, c, paper.DT_S, N)


def random_plant(seed: int, m: int, p: int, N: int) -> ilc.LinearPlant:
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((4, 4))
    a *= 0.9 / np.abs(np.linalg.eigvals(a)).max()
    return ilc.LinearPlant(
        a, rng.standard_normal((4, m)), rng.standard_normal((p, 4)), 0.01, N, discrete=True
    )


@pytest.mark.parametrize(("m", "p", "seed"), [(1, 1, 0), (2, 2, 1), (2, 3, 2), (3, 2, 3)])
def test_riccati_equals_lifted(m: int, p: int, seed: int) -> None:
    plant = random_plant(seed, m, p, 40)
    rng = np.random.default_rng(seed + 10)
    qm = rng.standard_normal((p, p))
    q = qm @ qm.T + np.eye(p)
    r = 0.1 * np.eye(m) + 0.01
    lifted = ilc.NormOptimal(q=q, r=r, method="lifted")
    ric = ilc.NormOptimal(q=q, r=r, method="riccati")
    ref = np.zeros((40, p))
    lifted.setup(plant, ref)
    ric.setup(plant, ref)
    assert (lifted.used_method, ric.used_method) == ("lifted", "riccati")
    e = rng.standard_normal((40, p))
    du = lifted.step(e)
    np.testing.assert_allclose(ric.step(e), du, rtol=1e-8, atol=1e-10 * np.abs(du).max())


def test_riccati_step_ltv_equals_lifted_ltv() -> None:
    rng = np.random.default_rng(7)
    n, m, p, N = 3, 2, 2, 15
    a = 0.3 * rng.standard_normal((N, n, n))
    b = rng.standard_normal((N, n, m))
    c = rng.standard_normal((N, p, n))
    g = np.zeros((N * p, N * m))  # y_j = C_j Phi(j, k+1) B_k u_k, j > k
    for k in range(N):
        x = b[k]
        for j in range(k + 1, N):
            g[j * p : (j + 1) * p, k * m : (k + 1) * m] = c[j] @ x
            x = a[j] @ x
    q, r = np.diag([1.0, 3.0]), 0.05 * np.eye(m)
    e = rng.standard_normal((N, p))
    qbar, rbar = np.kron(np.eye(N), q), np.kron(np.eye(N), r)
    expected = np.linalg.solve(g.T @ qbar @ g + rbar, g.T @ qbar @ e.ravel())
    got = ilc.norm_optimal_step(a, b, c, q, r, e)
    np.testing.assert_allclose(got.ravel(), expected, rtol=1e-9, atol=1e-12)


def test_auto_method_by_horizon() -> None:
    small, big = ilc.NormOptimal(), ilc.NormOptimal()
    small.setup(eq8(), np.zeros((81, 2)))
    big.setup(eq8(1500), np.zeros((1500, 2)))
    assert (small.used_method, big.used_method) == ("lifted", "riccati")


def test_default_norm_optimal_tracks_eq8_step_within_10_trials() -> None:
    plant = eq8()
    r = np.ones((81, 2))  # unit step on both links from rest
    with pytest.warns(ilc.InitialOutputWarning, match=r"reference\[0\]"):
        res = ilc.run(plant, r, ilc.NormOptimal(), max_trials=10, tol=paper.TOL, stop="max")
    assert res.converged, res.reason
    assert res.n_trials <= 10
    assert np.all(np.diff(res.rms_error) < 0)
    assert not res.mask[0].any() and res.mask[1:].all()  # t = 0 excluded: fixed by x0


def test_norm_optimal_with_a_wrong_model_still_learns_eq8() -> None:
    a, b, c, _ = paper.state_space()
    model = ilc.LinearPlant(a, 1.2 * b, c, paper.DT_S, paper.N_SAMPLES)  # 20 % input gain error
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ilc.InitialOutputWarning)
        res = ilc.run(
            eq8(), np.ones((81, 2)), ilc.NormOptimal(model=model), max_trials=30, stop="max"
        )
    assert res.converged, res.reason


@pytest.mark.slow
def test_one_update_at_8001_samples_within_1_gib() -> None:
    plant = eq8(8001)
    r = np.ones((8001, 2))
    law = ilc.NormOptimal()
    tracemalloc.start()
    try:
        law.setup(plant, r)
        e = r - plant.simulate(np.zeros((8001, 2)))
        du = law.step(e)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert law.used_method == "riccati"
    assert np.all(np.isfinite(du))
    assert peak < 2**30
    # the update reduces the error on the plant it models
    e1 = r - plant.simulate(du)
    assert np.linalg.norm(e1[1:]) < np.linalg.norm(e[1:])


def test_feedthrough_plant_uses_the_lifted_method_and_all_samples() -> None:
    # P(z) = 2 + 1/(z - 0.5) = 2z/(z - 0.5): relative degree 0, minimum phase
    plant = ilc.LinearPlant([[0.5]], [[1.0]], [[1.0]], 0.1, 30, discrete=True, D=[[2.0]])
    assert plant.relative_degree == (0,)
    assert ilc.influence_mask(plant).all()
    law = ilc.NormOptimal()
    res = ilc.run(plant, np.ones((30, 1)), law, max_trials=20, tol=1e-3, stop="max")
    assert law.used_method == "lifted" and res.converged
    with pytest.raises(ilc.ILCValueError, match=r"method: expected 'lifted' for a model with"):
        ilc.NormOptimal(method="riccati").setup(plant, np.ones((30, 1)))


def test_riccati_mixes_constant_and_per_sample_matrices() -> None:
    """A constant C with per-sample (A_j, B_j) equals the same C repeated N times."""
    rng = np.random.default_rng(3)
    n, m, p, N = 3, 2, 1, 12
    a, b = 0.4 * rng.standard_normal((N, n, n)), rng.standard_normal((N, n, m))
    c, e = rng.standard_normal((p, n)), rng.standard_normal((N, p))
    q, r = np.eye(p), 0.1 * np.eye(m)
    got = ilc.norm_optimal_step(a, b, c, q, r, e)
    np.testing.assert_allclose(got, ilc.norm_optimal_step(a, b, np.repeat(c[None], N, 0), q, r, e))


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (
            {"A": np.zeros((11, 3, 3))},
            r"^A: expected shape \(3, 3\) or \(12, 3, 3\) .*got \(11, 3, 3\)",
        ),
        ({"A": np.zeros((12, 3, 2))}, r"^A: expected shape \(2, 2\) or \(12, 2, 2\).*\(12, 3, 2\)"),
        ({"B": np.zeros((4, 2))}, r"^B: expected shape \(3, c\) or \(12, 3, c\) .*got \(4, 2\)"),
        ({"C": np.zeros((13, 1, 3))}, r"^C: expected shape \(r, 3\) or \(12, r, 3\)"),
        ({"Q": np.eye(2)}, r"^Q: expected shape \(1, 1\), got \(2, 2\)"),
        ({"R": np.eye(3)}, r"^R: expected shape \(2, 2\), got \(3, 3\)"),
        ({"e": np.zeros((12, 2))}, r"^e: expected shape \(12, 1\) \(N, p\), got \(12, 2\)"),
        ({"e": np.zeros(12)}, r"^e: expected a 2-D array, got shape \(12,\)"),
        ({"B": np.full((3, 2), np.nan)}, r"^B: expected finite values"),
    ],
)
def test_riccati_step_names_the_bad_argument(args: dict[str, Any], match: str) -> None:
    rng = np.random.default_rng(4)
    kw: dict[str, Any] = {
        "A": 0.4 * rng.standard_normal((12, 3, 3)),
        "B": rng.standard_normal((3, 2)),
        "C": rng.standard_normal((12, 1, 3)),
        "Q": np.eye(1),
        "R": 0.1 * np.eye(2),
        "e": rng.standard_normal((12, 1)),
    }
    kw.update(args)
    with pytest.raises(ilc.ILCValueError, match=match):
        ilc.norm_optimal_step(**kw)
