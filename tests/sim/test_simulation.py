"""``simulate``: the compiled path against the Pinocchio reference, physics and options."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import (
    Arm,
    Noise,
    PDFeedback,
    RolloutOptions,
    SimulationError,
    TorqueLimit,
    array_reference,
    quintic_reference,
    simulate,
)
from twolink_pin.paper.plants import PINOCCHIO_Q

HANG = np.array(PINOCCHIO_Q)  # hanging down: the paper's operating point
PINOCCHIO = RolloutOptions(method="pinocchio")


def _on_pinocchio(kwargs: dict) -> dict:
    """``kwargs`` of a rollout with its options on the Pinocchio path."""
    options = kwargs.get("options", RolloutOptions())
    return {**kwargs, "options": replace(options, method="pinocchio")}


@pytest.fixture(scope="module")
def arm() -> Arm:
    return Arm.from_params(m1=1.3, m2=1.3, payload=0.2, damping=(0.05, 0.02))


def _energy(arm: Arm, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    model, data = arm.model, arm.data
    return np.array(
        [
            pin.computeKineticEnergy(model, data, qi, vi)
            + pin.computePotentialEnergy(model, data, qi)
            for qi, vi in zip(q, v, strict=True)
        ]
    )


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"options": RolloutOptions(substeps=3)},
        {
            "feedback": PDFeedback([8.0, 4.0], [0.4, 0.2]),
            "options": RolloutOptions(torque_limit=TorqueLimit(3.0)),
        },
        {
            "feedback": PDFeedback(8.0, 0.4, mode="continuous"),
            "options": RolloutOptions(torque_limit=TorqueLimit([3.0, 2.0])),
        },
        {
            "feedback": PDFeedback(8.0, 0.4),
            "options": RolloutOptions(noise=Noise(0.05, 1e-3, 1e-2)),
            "seed": 11,
        },
    ],
    ids=["open_loop", "substeps", "pd_sampled", "pd_continuous", "noise"],
)
def test_compiled_rollout_equals_pinocchio_reference(arm: Arm, options: dict) -> None:
    rng = np.random.default_rng(1)
    n, dt = 300, 2e-3
    u = rng.normal(0.0, 1.0, (n, 2))
    ref = quintic_reference(HANG, HANG + np.array([0.8, -0.5]), N=n, dt=dt)
    if "feedback" in options:
        options = {**options, "reference": ref}
    fast = simulate(arm, u, dt, q0=HANG, **options)
    slow = simulate(arm, u, dt, q0=HANG, **_on_pinocchio(options))
    assert (fast.method, slow.method) == ("numba", "pinocchio")
    for name in ("q", "v", "tau", "q_meas", "v_meas"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-12)
    assert fast.status == slow.status == "ok"


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_full_stable_trial_compiled_equals_pinocchio(arm: Arm, mode: str) -> None:
    # the default experiment: 8 s at 1 ms, quintic move, PD (50, 20) / (5, 2) N m (s)/rad; the
    # loop is stable, so rounding differences do not grow (an open-loop swing is chaotic)
    n, dt = 8000, 1e-3
    ref = quintic_reference(HANG, [0.0, np.pi / 2], N=n, dt=dt, duration=6.0)
    fb = PDFeedback([50.0, 20.0], [5.0, 2.0], mode=mode)  # type: ignore[arg-type]
    u = np.random.default_rng(2).normal(0.0, 0.2, (n, 2))
    fast = simulate(arm, u, dt, q0=HANG, feedback=fb, reference=ref)
    slow = simulate(arm, u, dt, q0=HANG, feedback=fb, reference=ref, options=PINOCCHIO)
    assert (fast.method, slow.method) == ("numba", "pinocchio")
    assert fast.status == slow.status == "ok"
    for name in ("q", "v", "tau"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-12)


def test_result_shapes_and_initial_state(arm: Arm) -> None:
    n, dt = 40, 1e-3
    res = simulate(arm, np.zeros((n, 2)), dt, q0=[0.1, 0.2], v0=[0.3, -0.1])
    assert res.t.shape == (n + 1,) and res.t[-1] == pytest.approx(n * dt)
    assert res.q.shape == res.v.shape == res.q_meas.shape == (n + 1, 2)
    assert res.tau.shape == (n, 2) and res.n_samples == n and res.batch_size is None
    np.testing.assert_array_equal(res.q[0], [0.1, 0.2])
    np.testing.assert_array_equal(res.v[0], [0.3, -0.1])
    assert res.diverged_at is None and not res.diverged
    np.testing.assert_array_equal(res.q_meas, res.q)  # no noise: measured is true


def test_hanging_at_rest_stays_at_rest(arm: Arm) -> None:
    res = simulate(arm, np.zeros((500, 2)), 1e-3, q0=HANG)
    np.testing.assert_allclose(res.q, np.tile(HANG, (501, 1)), atol=1e-12)


def test_gravity_feedforward_holds_the_arm_horizontal(arm: Arm) -> None:
    q0 = np.array([0.0, 0.0])
    u = np.tile(arm.gravity(q0), (400, 1))
    res = simulate(arm, u, 1e-3, q0=q0)
    np.testing.assert_allclose(res.q, 0.0, atol=1e-10)


def test_energy_conserved_without_damping_and_dissipated_with_it() -> None:
    free = Arm.from_params(payload=0.1)
    res = simulate(free, np.zeros((2000, 2)), 1e-3, q0=[0.3, 1.0])
    energy = _energy(free, res.q, res.v)
    assert np.ptp(energy) < 1e-7 * np.max(np.abs(energy))
    damped = Arm.from_params(payload=0.1, damping=(0.2, 0.2))
    res = simulate(damped, np.zeros((2000, 2)), 1e-3, q0=[0.3, 1.0])
    energy = _energy(damped, res.q, res.v)
    assert np.all(np.diff(energy) <= 1e-12) and energy[-1] < energy[0] - 0.1


def test_rk4_is_fourth_order(arm: Arm) -> None:
    n, dt = 100, 1e-2
    u = np.tile([0.5, -0.3], (n, 1))

    def final(substeps: int) -> np.ndarray:
        options = RolloutOptions(substeps=substeps)
        return simulate(arm, u, dt, q0=[0.2, 0.4], options=options).q[-1]

    finest = final(64)
    errs = [np.max(np.abs(final(s) - finest)) for s in (1, 2, 4)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.5), orders


def test_input_is_held_over_each_sample(arm: Arm) -> None:
    """Splitting a sample's constant input over sub-samples changes nothing but the step size."""
    rng = np.random.default_rng(2)
    u = rng.normal(0.0, 1.0, (50, 2))
    coarse = simulate(arm, u, 2e-3, q0=HANG, options=RolloutOptions(substeps=2))
    fine = simulate(arm, np.repeat(u, 2, axis=0), 1e-3, q0=HANG)
    np.testing.assert_allclose(fine.q[::2], coarse.q, atol=1e-12)


def test_pd_feedback_tracks_better_with_higher_gains(arm: Arm) -> None:
    n, dt = 1500, 1e-3
    ref = quintic_reference(HANG, HANG + np.array([1.0, 0.5]), N=n, dt=dt)
    errors = []
    for kp in (2.0, 8.0, 32.0):
        fb = PDFeedback(kp, 0.1 * np.sqrt(kp))
        res = simulate(arm, np.zeros((n, 2)), dt, feedback=fb, reference=ref)
        errors.append(np.max(np.abs(res.q - ref.q)))
    assert errors[0] > errors[1] > errors[2]


def test_reference_array_gets_finite_difference_velocities(arm: Arm) -> None:
    n, dt = 400, 1e-3
    ref = quintic_reference(HANG, HANG + np.array([0.5, 0.5]), N=n, dt=dt)
    fb = PDFeedback(10.0, 1.0)
    as_object = simulate(arm, np.zeros((n, 2)), dt, feedback=fb, reference=ref)
    as_array = simulate(arm, np.zeros((n, 2)), dt, feedback=fb, reference=ref.q)
    as_wrapped = simulate(
        arm, np.zeros((n, 2)), dt, feedback=fb, reference=array_reference(ref.q, dt=dt)
    )
    np.testing.assert_allclose(as_array.q, as_object.q, atol=1e-5)  # O(dt^2) differences
    np.testing.assert_array_equal(as_array.q, as_wrapped.q)
    np.testing.assert_array_equal(as_object.q[0], HANG)  # q0 defaults to the reference's start


def test_torque_limits_clip_the_applied_torque(arm: Arm) -> None:
    n = 200
    ref = np.tile(HANG + np.array([1.0, 1.0]), (n + 1, 1))
    ref[0] = HANG
    res = simulate(
        arm,
        np.zeros((n, 2)),
        1e-3,
        HANG,
        None,
        PDFeedback(100.0, 1.0),
        ref,
        options=RolloutOptions(torque_limit=TorqueLimit([2.0, 0.5])),
    )
    assert np.max(np.abs(res.tau[:, 0])) == pytest.approx(2.0)
    assert np.max(np.abs(res.tau[:, 1])) == pytest.approx(0.5)


def test_noise_is_seeded_and_separates_measured_from_true_state(arm: Arm) -> None:
    n = 2000
    u = np.zeros((n, 2))
    noise = Noise(position=0.01, velocity=0.1)
    noisy = RolloutOptions(noise=noise)
    a = simulate(arm, u, 1e-3, q0=HANG, options=noisy, seed=3)
    b = simulate(arm, u, 1e-3, q0=HANG, options=noisy, seed=3)
    c = simulate(arm, u, 1e-3, q0=HANG, options=noisy, seed=4)
    np.testing.assert_array_equal(a.q_meas, b.q_meas)
    assert np.max(np.abs(a.q_meas - c.q_meas)) > 1e-3
    np.testing.assert_allclose(a.q, HANG + 0 * a.q, atol=1e-12)  # open loop: noise only measured
    assert np.std(a.q_meas - a.q) == pytest.approx(0.01, rel=0.1)
    assert np.std(a.v_meas - a.v) == pytest.approx(0.1, rel=0.1)
    pushed = simulate(
        arm, u, 1e-3, q0=HANG, options=RolloutOptions(noise=Noise(process=0.5)), seed=3
    )
    assert np.max(np.abs(pushed.q - HANG)) > 1e-3  # process noise moves the arm
    np.testing.assert_array_equal(pushed.tau, 0.0)  # and is not part of the commanded torque


def test_divergence_is_flagged_with_finite_held_states(arm: Arm) -> None:
    u = np.full((300, 2), 500.0)
    guard = RolloutOptions(max_speed=50.0)
    res = simulate(arm, u, 1e-3, q0=HANG, on_divergence="flag", options=guard)
    assert res.status == "diverged" and res.diverged
    at = res.diverged_at
    assert isinstance(at, int) and 0 < at < 300
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.v))
    np.testing.assert_array_equal(res.q[at:], np.tile(res.q[at - 1], (301 - at, 1)))
    np.testing.assert_array_equal(res.tau[at:], 0.0)
    assert np.all(np.abs(res.v[:at]) <= 50.0)
    slow = simulate(
        arm, u, 1e-3, q0=HANG, on_divergence="flag", options=replace(guard, method="pinocchio")
    )
    assert slow.diverged_at == at
    with pytest.raises(SimulationError, match=f"diverged at sample {at}") as info:
        simulate(arm, u, 1e-3, q0=HANG, options=guard)
    assert info.value.step == at


def test_non_finite_blow_up_is_caught_without_nan(arm: Arm) -> None:
    unguarded = RolloutOptions(max_speed=np.inf)
    res = simulate(arm, np.full((50, 2), 1e300), 1e-3, on_divergence="flag", options=unguarded)
    assert res.diverged_at == 1
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.v))
