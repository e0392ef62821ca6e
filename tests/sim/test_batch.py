"""``simulate_batch``: B trials equal B single rollouts, threads change nothing, bad batches."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin import (
    Arm,
    InputError,
    Noise,
    PDFeedback,
    RolloutOptions,
    SimulationError,
    TorqueLimit,
    quintic_reference,
    simulate,
    simulate_batch,
)
from twolink_pin.paper.plants import PINOCCHIO_Q
from twolink_pin.sim.batch import trial_seeds

N, DT = 200, 2e-3
HANG = np.array(PINOCCHIO_Q)  # hanging down: the paper's operating point


@pytest.fixture(scope="module")
def arms() -> list[Arm]:
    return [Arm.from_params(m1=1.0 + 0.2 * i, l2=0.3 + 0.05 * i, payload=0.1 * i) for i in range(3)]


@pytest.fixture(scope="module")
def inputs() -> np.ndarray:
    return np.random.default_rng(0).normal(0.0, 0.5, (5, N, 2))


def _fields(res: object) -> list[np.ndarray]:
    return [getattr(res, name) for name in ("q", "v", "tau", "q_meas", "v_meas")]


@pytest.mark.parametrize("threads", [1, 2])
def test_batch_of_one_arm_equals_single_rollouts(
    arms: list[Arm], inputs: np.ndarray, threads: int
) -> None:
    ref = quintic_reference(HANG, HANG + np.array([0.6, -0.4]), N=N, dt=DT)
    options = {
        "feedback": PDFeedback([6.0, 3.0], [0.3, 0.1]),
        "reference": ref,
        "options": RolloutOptions(torque_limit=TorqueLimit(4.0), noise=Noise(0.02, 1e-3, 1e-2)),
    }
    batch = simulate_batch(arms[0], inputs, DT, seed=42, threads=threads, **options)
    assert batch.q.shape == (5, N + 1, 2) and batch.tau.shape == (5, N, 2)
    assert batch.batch_size == 5 and batch.status == ("ok",) * 5
    seeds = trial_seeds(42, 5)
    for b in range(5):
        single = simulate(arms[0], inputs[b], DT, seed=seeds[b], **options)
        for got, want in zip(_fields(batch.trial(b)), _fields(single), strict=True):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_batch_of_arm_variants_equals_single_rollouts(arms: list[Arm], inputs: np.ndarray) -> None:
    q0 = np.array([HANG, HANG + 0.1, HANG - 0.2])
    two_steps = RolloutOptions(substeps=2)
    batch = simulate_batch(arms, inputs[:3], DT, q0=q0, options=two_steps)
    for b, arm in enumerate(arms):
        single = simulate(arm, inputs[b], DT, q0=q0[b], options=two_steps)
        np.testing.assert_allclose(batch.q[b], single.q, rtol=0, atol=1e-12)
    assert np.max(np.abs(batch.q[0] - batch.q[2])) > 1e-3  # the variants do differ


def test_threads_and_paths_agree(arms: list[Arm], inputs: np.ndarray) -> None:
    one = simulate_batch(arms[1], inputs, DT, q0=HANG, threads=1)
    two = simulate_batch(arms[1], inputs, DT, q0=HANG, threads=2)
    slow = simulate_batch(
        arms[1], inputs[:2], DT, q0=HANG, options=RolloutOptions(method="pinocchio")
    )
    np.testing.assert_array_equal(one.q, two.q)
    np.testing.assert_allclose(slow.q, one.q[:2], rtol=0, atol=1e-12)
    assert (one.method, slow.method) == ("numba", "pinocchio")


def test_per_trial_references(arms: list[Arm]) -> None:
    goals = [np.array([0.3, 0.0]), np.array([0.0, 0.5])]
    refs = np.stack([quintic_reference(HANG, HANG + g, N=N, dt=DT).q for g in goals])
    fb = PDFeedback(8.0, 0.4)
    batch = simulate_batch(arms[0], np.zeros((2, N, 2)), DT, feedback=fb, reference=refs)
    for b in range(2):
        single = simulate(arms[0], np.zeros((N, 2)), DT, feedback=fb, reference=refs[b])
        np.testing.assert_allclose(batch.q[b], single.q, rtol=0, atol=1e-12)


def test_a_diverging_trial_does_not_stop_the_others(arms: list[Arm], inputs: np.ndarray) -> None:
    u = inputs.copy()
    u[2] = 400.0
    guard = RolloutOptions(max_speed=50.0)
    batch = simulate_batch(arms[0], u, DT, q0=HANG, options=guard)
    assert batch.status[2] == "diverged" and batch.diverged
    assert batch.status[:2] + batch.status[3:] == ("ok",) * 4
    np.testing.assert_array_equal(batch.diverged_mask, [False, False, True, False, False])
    assert np.all(np.isfinite(batch.q))
    single = simulate(arms[0], u[4], DT, q0=HANG)
    np.testing.assert_allclose(batch.q[4], single.q, rtol=0, atol=1e-12)
    with pytest.raises(SimulationError, match=r"1 of 5 trials diverged \(first: trial 2"):
        simulate_batch(arms[0], u, DT, q0=HANG, options=guard, on_divergence="raise")


def test_seed_sequence_per_trial(arms: list[Arm], inputs: np.ndarray) -> None:
    noise = RolloutOptions(noise=Noise(position=0.01))
    a = simulate_batch(arms[0], inputs[:2], DT, options=noise, seed=[1, 2])
    b = simulate_batch(arms[0], inputs[:2], DT, options=noise, seed=[1, 2])
    np.testing.assert_array_equal(a.q_meas, b.q_meas)
    single = simulate(arms[0], inputs[1], DT, options=noise, seed=2)
    np.testing.assert_array_equal(a.q_meas[1], single.q_meas)


BAD = [
    ({"n_arms": 3, "u": slice(0, 2)}, r"arm_or_arms: expected one arm or B = 2 arms .* got 3"),
    ({"u": slice(0, 0)}, r"U: expected shape \(B, N, nv\) with B >= 1, got shape \(0, 200, 2\)"),
    ({"u": 0}, r"U: expected shape \(B, N, nv\).*got shape \(200, 2\)"),
    ({"threads": 0}, r"threads: expected an integer >= 1, got 0"),
    ({"threads": 1.5}, r"threads: expected an integer >= 1, got 1.5"),
    ({"n_arms": 0}, r"arm_or_arms: expected an arm or a non-empty list"),
    ({"seed": [1, 2]}, r"seed: expected 5 seeds \(one per trial\), got 2"),
    ({"q0": np.zeros((4, 2))}, r"q0: expected shape \(2,\) or \(5, 2\), got shape \(4, 2\)"),
    ({"on_divergence": "nan"}, r"on_divergence: expected 'raise' or 'flag'"),
]


@pytest.mark.parametrize(("kwargs", "match"), BAD)
def test_bad_batches_are_named(
    arms: list[Arm], inputs: np.ndarray, kwargs: dict, match: str
) -> None:
    options = dict(kwargs)
    n_arms = options.pop("n_arms", None)
    target = arms[0] if n_arms is None else arms[:n_arms]
    u = inputs[options.pop("u", slice(None))]
    with pytest.raises(InputError, match=match):
        simulate_batch(target, u, DT, **options)


def test_arms_of_different_structure_are_refused(arms: list[Arm]) -> None:
    from twolink_pin.model.example_robots import example_robot_urdf

    ur5 = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    with pytest.raises(InputError, match=r"arms\[1\]: expected the structure of arms\[0\] \(nq=2"):
        simulate_batch([arms[0], ur5], np.zeros((2, 10, 2)), DT)


def test_trial_index_out_of_range(arms: list[Arm], inputs: np.ndarray) -> None:
    batch = simulate_batch(arms[0], inputs[:2], DT)
    with pytest.raises(InputError, match=r"b: expected an index in \[0, 2\), got 2"):
        batch.trial(2)


def test_concurrent_calls_from_python_threads(arms: list[Arm], inputs: np.ndarray) -> None:
    from concurrent.futures import ThreadPoolExecutor

    def work(b: int) -> np.ndarray:
        single = simulate(arms[0], inputs[b], DT, q0=HANG).q
        batch = simulate_batch(arms[0], inputs, DT, q0=HANG, threads=2).q
        return np.concatenate([single[None], batch])

    with ThreadPoolExecutor(max_workers=3) as pool:
        outs = list(pool.map(work, range(5)))
    expected = simulate_batch(arms[0], inputs, DT, q0=HANG, threads=1).q
    for b, out in enumerate(outs):
        np.testing.assert_array_equal(out[0], expected[b])
        np.testing.assert_array_equal(out[1:], expected)
