"""ilc.norm_optimal_step: its three back ends (compiled Riccati, NumPy Riccati, lifted) give the
same step on random seeded LTV models, masked and unmasked, and equal the lifted closed form built
here independently; the shared compiled Cholesky against NumPy; bad input named."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import ilc
from ilc._cholesky_numba import cholesky, solve, solve_vector
from ilc.optimal_step import LIFTED_MAX_SAMPLES

BACK_ENDS = ("numba", "riccati", "lifted")


def _system(seed: int, n: int, m: int, p: int, samples: int) -> dict[str, Any]:
    """A random stable-ish LTV model with a constant C, weights and an error."""
    rng = np.random.default_rng(seed)
    a = np.eye(n) + 0.2 * rng.standard_normal((samples, n, n)) / np.sqrt(n)
    b = rng.standard_normal((samples, n, m))
    c = rng.standard_normal((p, n))
    w = rng.standard_normal((p, p))
    q = w @ w.T + 0.1 * np.eye(p)
    r = np.diag(rng.uniform(1e-3, 1e-1, m))
    e = rng.standard_normal((samples, p))
    mask = rng.random((samples, p)) > 0.25
    return {"A": a, "B": b, "C": c, "Q": q, "R": r, "e": e, "mask": mask}


def _closed_form(s: dict[str, Any], masked: bool) -> np.ndarray:
    """``(G^T Qbar G + Rbar)^-1 G^T Qbar e``, G from its definition (a double loop)."""
    a, b, c, e = s["A"], s["B"], s["C"], s["e"]
    samples, _, m = b.shape
    p = c.shape[0]
    g = np.zeros((samples * p, samples * m))
    for k in range(samples):  # y_j = C A_{j-1} ... A_{k+1} B_k du_k, j > k
        x = b[k]
        for j in range(k + 1, samples):
            g[j * p : (j + 1) * p, k * m : (k + 1) * m] = c @ x
            x = a[j] @ x
    d = np.diag(s["mask"].ravel().astype(float)) if masked else np.eye(samples * p)
    qbar = d @ np.kron(np.eye(samples), s["Q"]) @ d
    lhs = g.T @ qbar @ g + np.kron(np.eye(samples), s["R"])
    return np.linalg.solve(lhs, g.T @ qbar @ e.ravel()).reshape(samples, m)


def _relative(got: np.ndarray, want: np.ndarray) -> float:
    return float(np.abs(got - want).max() / np.abs(want).max())


@pytest.mark.parametrize("masked", [False, True])
@pytest.mark.parametrize(
    ("seed", "n", "m", "p"),
    [(0, 4, 2, 2), (1, 3, 1, 2), (2, 12, 6, 6), (3, 9, 2, 3)],  # nx > 4 takes the BLAS pass
)
def test_the_back_ends_agree_with_each_other_and_the_closed_form(
    seed: int, n: int, m: int, p: int, masked: bool
) -> None:
    s = _system(seed, n, m, p, samples=40)
    mask = s["mask"] if masked else None
    want = _closed_form(s, masked)
    steps = {
        k: ilc.norm_optimal_step(
            s["A"], s["B"], s["C"], s["Q"], s["R"], s["e"], mask=mask, method=k
        )
        for k in (*BACK_ENDS, "auto")
    }
    for k, du in steps.items():
        assert du.shape == (40, m)
        assert _relative(du, want) < 1e-8, k
    assert _relative(steps["numba"], steps["riccati"]) < 1e-9
    np.testing.assert_array_equal(steps["auto"], steps["numba"])  # auto: compiled for one C


@pytest.mark.parametrize("n", [4, 6])  # the loops' backward pass and the BLAS one
def test_a_per_sample_c_is_compiled_under_auto_and_matches_riccati_and_lifted(n: int) -> None:
    s = _system(4, n, 2, 2, samples=30)
    rng = np.random.default_rng(5)
    c = s["C"] + 0.1 * rng.standard_normal((30, 2, n))
    args = (s["A"], s["B"], c, s["Q"], s["R"], s["e"])
    auto = ilc.norm_optimal_step(*args, mask=s["mask"])
    np.testing.assert_array_equal(
        auto, ilc.norm_optimal_step(*args, mask=s["mask"], method="numba")
    )
    numpy = ilc.norm_optimal_step(*args, mask=s["mask"], method="riccati")
    assert _relative(auto, numpy) < 1e-9
    lifted = ilc.norm_optimal_step(*args, mask=s["mask"], method="lifted")
    assert _relative(auto, lifted) < 1e-8


def test_an_lti_model_is_the_ltv_model_with_repeated_matrices() -> None:
    s = _system(6, 4, 2, 2, samples=25)
    a0, b0 = s["A"][0], s["B"][0]
    for method in BACK_ENDS:
        lti = ilc.norm_optimal_step(a0, b0, s["C"], s["Q"], s["R"], s["e"], method=method)
        ltv = ilc.norm_optimal_step(
            np.repeat(a0[None], 25, 0), np.repeat(b0[None], 25, 0), s["C"], s["Q"], s["R"],
            s["e"], method=method,
        )  # fmt: skip
        assert _relative(lti, ltv) < 1e-12, method


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"method": "fast"},
            r"method: expected one of \('auto', 'numba', 'riccati', 'lifted'\), got 'fast'",
        ),
        ({"mask": np.ones((5, 2), bool)}, r"mask: expected a bool array of shape \(5, 1\)"),
        ({"mask": np.ones((5, 1))}, r"mask: expected a bool array of shape \(5, 1\), got \(5, 1\)"),
    ],
)
def test_bad_input_is_named(kwargs: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = {
        "A": 0.5 * np.eye(2), "B": np.ones((2, 1)), "C": np.ones((1, 2)), "Q": np.eye(1),
        "R": np.eye(1), "e": np.ones((5, 1)),
    }  # fmt: skip
    with pytest.raises((ilc.ILCValueError, ilc.ShapeError), match=match) as info:
        ilc.norm_optimal_step(**{**args, **kwargs})
    assert info.value.argument == match.split(":")[0]


def test_lifted_refuses_a_long_horizon() -> None:
    n = LIFTED_MAX_SAMPLES + 1
    with pytest.raises(
        ilc.ILCValueError, match=rf"expected N <= {LIFTED_MAX_SAMPLES}, got N = {n}"
    ):
        ilc.norm_optimal_step(
            [[0.5]], [[1.0]], [[1.0]], [[1.0]], [[1.0]], np.ones((n, 1)), method="lifted"
        )


@pytest.mark.parametrize("method", BACK_ENDS)
def test_an_overflowing_model_is_a_nonfinite_error_naming_a(method: str) -> None:
    with pytest.raises(ilc.NonFiniteError, match="A: expected a model whose Riccati sweep"):
        ilc.norm_optimal_step([[1e200]], [[1e200]], [[1e200]], [[1.0]], [[1.0]], np.ones((4, 1)),
                              method=method)  # fmt: skip


def test_the_shared_cholesky_matches_numpy_and_marks_a_non_positive_pivot_nan() -> None:
    rng = np.random.default_rng(8)
    for size in (1, 2, 6, 7):
        w = rng.standard_normal((size, size))
        spd = w @ w.T + size * np.eye(size)
        factor = spd.copy()
        cholesky(factor)
        np.testing.assert_allclose(np.tril(factor), np.linalg.cholesky(spd), rtol=1e-12, atol=1e-13)
        x = rng.standard_normal((size, 5))
        want = np.linalg.solve(spd, x[:, 1:4])
        solve(factor, x, 1, 4)
        assert _relative(x[:, 1:4], want) < 1e-12
        v = rng.standard_normal(size)
        want_v = np.linalg.solve(spd, v)
        solve_vector(factor, v)
        assert _relative(v, want_v) < 1e-12
    bad = np.array([[1.0, 2.0], [2.0, 1.0]])  # eigenvalues 3 and -1
    cholesky(bad)
    assert np.isnan(bad[1, 1])
