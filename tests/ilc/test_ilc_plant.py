"""LinearPlant: sampling, simulation, lifted form, relative degree, python-control input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

import ilc
from ilc.model import apply_lifted, apply_lifted_adjoint, lifted_norm


def random_plant(seed: int, n: int, m: int, p: int, N: int, dt: float = 0.05) -> ilc.LinearPlant:
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    a = q @ np.diag(rng.uniform(-0.8, 0.8, n)) @ q.T
    return ilc.LinearPlant(
        a, rng.standard_normal((n, m)), rng.standard_normal((p, n)), dt, N, discrete=True
    )


def test_zoh_matches_scipy_cont2discrete() -> None:
    rng = np.random.default_rng(1)
    a, b, c = (
        rng.standard_normal((3, 3)) - 2 * np.eye(3),
        rng.standard_normal((3, 2)),
        rng.standard_normal((1, 3)),
    )
    plant = ilc.LinearPlant(a, b, c, 0.05, 10)
    ad, bd, *_ = scipy.signal.cont2discrete((a, b, c, np.zeros((1, 2))), 0.05, method="zoh")
    np.testing.assert_allclose(plant.Ad, ad, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(plant.Bd, bd, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize(("m", "p"), [(1, 1), (2, 2), (3, 2)])
def test_lifted_reproduces_simulation(m: int, p: int) -> None:
    plant = random_plant(2, 4, m, p, 25)
    plant_x0 = ilc.LinearPlant(
        plant.Ad, plant.Bd, plant.C, plant.dt, 25, x0=np.ones(4), discrete=True
    )
    u = np.random.default_rng(3).standard_normal((25, m))
    g = plant.lifted()
    assert g.shape == (25 * p, 25 * m)
    y = plant_x0.simulate(u)
    np.testing.assert_allclose(
        y.ravel(), g @ u.ravel() + plant_x0.free_response().ravel(), atol=1e-10
    )
    # block lower-triangular with zero diagonal (no feedthrough)
    blocks = g.reshape(25, p, 25, m).transpose(0, 2, 1, 3)
    j, k = np.meshgrid(np.arange(25), np.arange(25), indexing="ij")
    assert np.all(blocks[j <= k] == 0.0)


def test_adjoint_and_norm_match_lifted() -> None:
    plant = random_plant(4, 3, 2, 2, 30)
    g = plant.lifted()
    rng = np.random.default_rng(5)
    u, w = rng.standard_normal((30, 2)), rng.standard_normal((30, 2))
    np.testing.assert_allclose(apply_lifted(plant, u).ravel(), g @ u.ravel(), atol=1e-10)
    np.testing.assert_allclose(apply_lifted_adjoint(plant, w).ravel(), g.T @ w.ravel(), atol=1e-10)
    assert lifted_norm(plant, rtol=1e-10, iterations=2000) == pytest.approx(
        np.linalg.norm(g, 2), rel=1e-4
    )


def test_relative_degree_of_sampled_double_integrator_is_one() -> None:
    # continuous relative degree 2 (y = position), sampled: u(t_j) first shows in y(t_{j+1})
    plant = ilc.LinearPlant([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0.1, 20)
    assert plant.relative_degree == (1,)
    assert plant.markov_parameters(2)[1, 0, 0] == pytest.approx(0.1**2 / 2)
    mask = ilc.influence_mask(plant)
    assert mask.shape == (20, 1) and not mask[0, 0] and mask[1:].all()


def test_relative_degree_of_discrete_chain_and_override() -> None:
    a = np.diag([1.0, 1.0], k=-1) + 0.0 * np.eye(3)  # u -> x0 -> x1 -> x2 (shift chain)
    plant = ilc.LinearPlant(a, [[1], [0], [0]], [[0, 0, 1]], 1.0, 10, discrete=True)
    assert plant.relative_degree == (3,)
    assert ilc.influence_mask(plant)[:3].sum() == 0
    assert ilc.influence_mask(plant, relative_degree=0).all()


def test_statespace_from_python_control() -> None:
    control = pytest.importorskip("control")
    sys = control.ss([[0, 1], [-4, -0.4]], [[0], [1]], [[1, 0]], 0)
    direct = ilc.LinearPlant([[0, 1], [-4, -0.4]], [[0], [1]], [[1, 0]], 0.1, 30)
    via = ilc.LinearPlant(sys, dt=0.1, N=30)
    u = np.sin(np.linspace(0, 3, 30))
    np.testing.assert_allclose(via.simulate(u), direct.simulate(u), atol=1e-12)
    dsys = control.c2d(sys, 0.1)
    dplant = ilc.LinearPlant(dsys, N=30)
    assert dplant.discrete and dplant.dt == pytest.approx(0.1)
    np.testing.assert_allclose(dplant.simulate(u), direct.simulate(u), atol=1e-10)


def test_plant_protocol_and_initial_output() -> None:
    plant = ilc.LinearPlant(np.eye(2) * 0.5, np.eye(2), np.eye(2), 0.1, 5, x0=[1, 2], discrete=True)
    assert isinstance(plant, ilc.Plant)
    np.testing.assert_allclose(plant.initial_output(), [1, 2])
    np.testing.assert_allclose(plant.simulate(np.zeros((5, 2)))[0], [1, 2])
    assert plant.with_samples(7).n_samples == 7


def test_frequency_response_is_z_transform_of_markov() -> None:
    plant = random_plant(6, 3, 1, 1, 400)
    w = np.array([0.3])
    mk = plant.markov_parameters(400)[:, 0, 0]
    expected = np.sum(mk * np.exp(-1j * w[0] * np.arange(400)))
    assert plant.frequency_response(w)[0, 0, 0] == pytest.approx(expected, rel=1e-8)


@pytest.mark.parametrize("simulation", ["lifted", "auto"])
def test_lifted_simulation_equals_the_recursion(simulation: str) -> None:
    rng = np.random.default_rng(11)
    base = random_plant(3, 4, 2, 3, 120)
    x0, d = rng.standard_normal(4), rng.standard_normal((3, 2))
    a, b, c, dt = base.Ad, base.Bd, base.C, base.dt
    rec = ilc.LinearPlant(a, b, c, dt, 120, x0=x0, discrete=True, D=d)
    lif = ilc.LinearPlant(a, b, c, dt, 120, x0=x0, discrete=True, D=d, simulation=simulation)
    assert lif.simulates_lifted and not rec.simulates_lifted
    for _ in range(3):  # G and y_free are formed once, then reused
        u = rng.standard_normal((120, 2))
        np.testing.assert_allclose(lif.simulate(u), rec.simulate(u), rtol=1e-12, atol=1e-12)
    assert lif.with_samples(50).simulation == simulation
    np.testing.assert_allclose(lif.free_response(), rec.free_response(), rtol=1e-12, atol=1e-12)


def test_lifted_simulation_keeps_the_input_checks() -> None:
    plant = random_plant(4, 3, 2, 2, 40)
    lif = ilc.LinearPlant(
        plant.Ad, plant.Bd, plant.C, plant.dt, 40, discrete=True, simulation="lifted"
    )
    with pytest.raises(ilc.NonFiniteError, match=r"^u: expected finite values, got 80 NaN/inf"):
        lif.simulate(np.full((40, 2), np.nan))
    with pytest.raises(ilc.ShapeError, match=r"^u: expected shape \(40, 2\)"):
        lif.simulate(np.zeros((3, 2)))
    with pytest.raises(ilc.ILCValueError, match=r"^simulation: expected one of \('recursive', "):
        ilc.LinearPlant(plant.Ad, plant.Bd, plant.C, plant.dt, 40, simulation="fast")


def test_auto_simulation_picks_by_size_and_falls_back_on_overflow() -> None:
    big = ilc.LinearPlant([[0.5]], [[1.0]], [[1.0]], 0.1, 3000, discrete=True, simulation="auto")
    assert not big.simulates_lifted  # G would take 72 MB > LIFTED_SIMULATION_BYTES
    boom = ilc.LinearPlant(np.eye(1) * 5, np.eye(1), np.eye(1), 1.0, 500, simulation="auto")
    assert boom.simulates_lifted
    with np.errstate(over="ignore", invalid="ignore"):  # the recursion overflows, as it says
        y = boom.simulate(np.ones(500))
    assert not boom.simulates_lifted and not np.all(np.isfinite(y))  # the recursion's answer
    res = ilc.run(boom, np.ones(500), ilc.PType(0.1), warn_initial=False, stop="max")
    assert res.status == "diverged"
    strict = ilc.LinearPlant(np.eye(1) * 5, np.eye(1), np.eye(1), 1.0, 500, simulation="lifted")
    with pytest.raises(ilc.NonFiniteError, match=r"^simulation: expected a finite lifted matrix"):
        strict.simulate(np.zeros(500))


def test_paper_plants_use_the_checked_lifted_simulation() -> None:
    """twolink_pin's experiment plants are plain LinearPlants in lifted mode (no subclass)."""
    from twolink_pin import paper
    from twolink_pin.paper import plants

    fast = plants.eq8_plant()
    assert type(fast) is ilc.LinearPlant and fast.simulation == "lifted"
    slow = ilc.LinearPlant(paper.A, paper.B, paper.C, dt=paper.DT_S, N=paper.N_SAMPLES)
    u = np.random.default_rng(5).normal(size=(paper.N_SAMPLES, 2))
    np.testing.assert_allclose(fast.simulate(u), slow.simulate(u), rtol=1e-12, atol=1e-12)
    with pytest.raises(ilc.NonFiniteError, match=r"^u: expected finite values, got 162 NaN/inf"):
        fast.simulate(np.full((paper.N_SAMPLES, 2), np.nan))
