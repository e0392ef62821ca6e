"""Learning laws on seeded SISO and MIMO plants: update equations and convergence."""

from __future__ import annotations

import numpy as np
import pytest

import ilc


def first_order(N: int = 60, a: float = 0.5) -> ilc.LinearPlant:
    """y_{j+1} = a y_j + u_j: z P(z) = z / (z - a) has positive real part (P-type friendly)."""
    return ilc.LinearPlant([[a]], [[1.0]], [[1.0]], 0.1, N, discrete=True)


def mimo(seed: int, N: int = 50) -> ilc.LinearPlant:
    """A stable random 2x2 plant; seeds 1, 3, 5 are minimum phase (seeds 0, 2 are not: their
    lifted matrices have singular values ~1e-13, whose directions no law can learn)."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    a = q @ np.diag(rng.uniform(-0.7, 0.7, 4)) @ q.T
    return ilc.LinearPlant(
        a, rng.standard_normal((4, 2)), rng.standard_normal((2, 4)), 0.05, N, discrete=True
    )


def smooth_reference(N: int, p: int, dt: float) -> np.ndarray:
    t = np.arange(N) * dt
    return np.stack([np.sin(2 * np.pi * t / (N * dt) * (i + 1)) ** 2 for i in range(p)], axis=1)


def test_ptype_update_equation_with_lead() -> None:
    plant = first_order(10)
    law = ilc.PType(0.5)
    law.setup(plant, np.zeros((10, 1)))
    e = np.arange(10.0).reshape(-1, 1)
    du = law.update(np.zeros((10, 1)), e, None)  # type: ignore[arg-type]
    # u_j += 0.5 e_{j+1}; e_0 is not influenceable, the last input sees nothing
    np.testing.assert_allclose(du[:-1, 0], 0.5 * e[1:, 0])
    assert du[-1, 0] == 0.0


@pytest.mark.parametrize(
    ("derivative", "expected"),
    [
        ("backward", lambda e, dt: (e[1:] - e[:-1]) / dt),
        ("forward", lambda e, dt: np.append((e[2:] - e[1:-1]) / dt, 0.0)),
    ],
)
def test_dtype_difference_schemes(derivative: str, expected: object) -> None:
    plant = first_order(12)
    law = ilc.DType(0.2, derivative=derivative)
    law.setup(plant, np.zeros((12, 1)))
    e = np.random.default_rng(0).standard_normal(12)
    e0 = e.copy()
    e0[0] = 0.0  # uninfluenceable sample zeroed
    du = law.correction(e.reshape(-1, 1))[:, 0]
    np.testing.assert_allclose(du[:-1], 0.2 * expected(e0, 0.1), atol=1e-12)  # type: ignore[operator]


def test_paper_literal_dtype_learns_nothing_from_a_step_from_rest() -> None:
    # lead 0, e(0) kept: the sampled derivative of a constant error is zero everywhere
    plant = first_order(20)
    res = ilc.run(
        plant,
        np.ones((20, 1)),
        ilc.DType(0.5, lead=0, exclude_uninfluenceable=False),
        max_trials=5,
        warn_initial=False,
        stop="max",
    )
    assert res.status == "max_trials"
    np.testing.assert_array_equal(res.u, 0.0)


def test_dtype_with_lead_and_exclusion_learns_a_step() -> None:
    plant = first_order(40)
    choice = ilc.pick_gain(plant, "D")
    res = ilc.run(
        plant, np.ones((40, 1)), choice.law, max_trials=200, warn_initial=False, stop="max"
    )
    assert res.converged
    assert np.all(np.diff(np.linalg.norm(res.e[:, 1:, 0], axis=1)) < 1e-12)


@pytest.mark.parametrize(
    "law_factory",
    [
        lambda: ilc.PType(0.5),
        lambda: ilc.PDType(0.4, 0.005),
        lambda: ilc.NormOptimal(),
        lambda: ilc.Gradient(),
        lambda: ilc.ModelInverse(beta=0.8),
    ],
)
def test_laws_converge_on_siso(law_factory: object) -> None:
    plant = first_order(60)
    r = smooth_reference(60, 1, 0.1)
    res = ilc.run(plant, r, law_factory(), max_trials=300, tol=1e-3, stop="max")  # type: ignore[operator]
    assert res.converged, res.reason
    assert res.max_error[-1] < 1e-3


@pytest.mark.parametrize("seed", [1, 3, 5])
@pytest.mark.parametrize(
    "law_factory",
    [
        lambda: ilc.NormOptimal(),
        lambda: ilc.NormOptimal(method="riccati", q=[1.0, 2.0], r=1e-4),
        lambda: ilc.ModelInverse(beta=0.9),
        lambda: ilc.Gradient(),
    ],
)
def test_model_based_laws_converge_on_mimo(seed: int, law_factory: object) -> None:
    plant = mimo(seed)
    r = smooth_reference(50, 2, 0.05)
    law = law_factory()  # type: ignore[operator]
    res = ilc.run(plant, r, law, max_trials=1000, tol=1e-2, stop="max")
    fresh = law_factory()  # type: ignore[operator]
    predicted = ilc.analyze(plant, fresh, r, tol=1e-2, max_trials=1000).predicted_trials
    assert res.trials_to_converge == predicted, res.reason
    if not isinstance(law, ilc.Gradient):  # gradient: slow where sigma_min << sigma_max
        assert predicted is not None and predicted < 1000
    rms = res.rms_error
    assert np.all(np.diff(rms) <= 1e-12 * rms[0])  # monotonic on an exact model


def test_non_minimum_phase_plant_has_unlearnable_directions() -> None:
    plant = mimo(0)
    res = ilc.run(
        plant, smooth_reference(50, 2, 0.05), ilc.NormOptimal(), max_trials=50, tol=1e-2, stop="max"
    )
    a = ilc.analyze(plant, ilc.NormOptimal())
    assert res.status == "max_trials"
    assert a.monotonic_norm == pytest.approx(1.0, abs=1e-9)  # a mode that never contracts


def test_picked_p_gain_converges_monotonically_on_mimo_when_it_exists() -> None:
    plant = mimo(3)
    try:
        choice = ilc.pick_gain(plant, "P")
    except ilc.NoMonotonicGainError as exc:
        assert exc.best_norm >= 1.0
        return
    r = smooth_reference(50, 2, 0.05)
    res = ilc.run(plant, r, choice.law, max_trials=3000, tol=1e-2, stop="max")
    norms = np.linalg.norm(res.e[:, res.mask], axis=1)
    assert np.all(np.diff(norms) <= 1e-12)


def test_qfilter_is_zero_phase_and_wraps() -> None:
    plant = first_order(200)
    inner = ilc.PType(0.5)
    q = ilc.QFilter(inner, cutoff=1.0)
    q.setup(plant, np.zeros((200, 1)))
    t = np.arange(200) * 0.1
    x = np.sin(2 * np.pi * 0.2 * t).reshape(-1, 1)  # well inside the pass band
    y = q.filter(x)
    lag = np.argmax(np.correlate(y[:, 0], x[:, 0], "full")) - 199
    assert lag == 0
    assert np.abs(y[20:-20] - x[20:-20]).max() < 0.05
    w = np.array([0.0, np.pi])
    np.testing.assert_allclose(q.q_response(w), [1.0, 0.0], atol=1e-9)
    # u_{k+1} = Q(u_k + L e_k)
    e = np.random.default_rng(1).standard_normal((200, 1))
    u = np.random.default_rng(2).standard_normal((200, 1))
    expected = q.filter(u + inner.correction(e))
    expected[-1] = 0.0  # the last input reaches no output sample
    np.testing.assert_allclose(q.update(u, e, None), expected)  # type: ignore[arg-type]


def test_qfilter_run_stays_bounded_and_smooth() -> None:
    plant = first_order(200)
    r = smooth_reference(200, 1, 0.1)
    res = ilc.run(
        plant, r, ilc.QFilter(ilc.PType(0.5), cutoff=2.0), max_trials=50, tol=1e-9, stop="max"
    )
    assert res.status == "max_trials"
    assert res.rms_error[-1] < 0.1 * res.rms_error[0]


def test_law_before_setup_raises() -> None:
    with pytest.raises(ilc.NotSetUpError, match="setup"):
        ilc.PType(1.0).correction(np.zeros((3, 1)))


def test_pdtype_frequency_response_matches_lifted_in_the_interior() -> None:
    plant = first_order(64)
    law = ilc.PDType(0.3, 0.02, derivative="central", lead=2)
    law.setup(plant, np.zeros((64, 1)))
    _, te = law.lifted_update()
    w = 2 * np.pi * 5 / 64
    x = np.exp(1j * w * np.arange(64))
    lx = te @ x
    expected = law.frequency_response(np.array([w]))[0, 0, 0] * x
    np.testing.assert_allclose(lx[10:-10], expected[10:-10], atol=1e-12)


def test_model_free_adjoint_equals_the_model_adjoint() -> None:
    from ilc.model import apply_lifted_adjoint

    plant = mimo(3)
    law = ilc.ModelFree(beta=0.1)
    law.setup(plant, np.zeros((50, 2)))
    w = np.random.default_rng(4).standard_normal((50, 2))
    before = law.experiments
    np.testing.assert_allclose(law.adjoint(w), apply_lifted_adjoint(plant, w), atol=1e-12)
    assert law.experiments - before == 4  # m p time-reversed experiments


def test_model_free_matches_gradient_without_a_model() -> None:
    plant = mimo(3)
    r = smooth_reference(50, 2, 0.05)
    free = ilc.run(plant, r, ilc.ModelFree(), max_trials=300, tol=1e-2, stop="max")
    grad = ilc.run(plant, r, ilc.Gradient(), max_trials=300, tol=1e-2, stop="max")
    assert free.converged and grad.converged
    assert abs(free.n_trials - grad.n_trials) <= 1
    norms = np.linalg.norm(free.e[:, free.mask], axis=1)
    assert np.all(np.diff(norms) < 0)
