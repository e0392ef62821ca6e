"""The compiled kernel and the Pinocchio fallback agree under every effect, on any arm."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import (
    ActuatorLag,
    Arm,
    Effects,
    Friction,
    InitialStateVariation,
    LoadDisturbance,
    Noise,
    PDFeedback,
    Quantization,
    RolloutOptions,
    TorqueLimit,
    TorqueRateLimit,
    quintic_reference,
    simulate,
    simulate_batch,
)
from twolink_pin.model.example_robots import example_robot_urdf
from twolink_pin.sim.batch import trial_seeds

DT = 1e-3
HANG = np.array([-np.pi / 2, 0.0])
FB = PDFeedback([50.0, 20.0], [5.0, 2.0])
FRICTION = Friction(coulomb=[0.5, 0.3], static=[0.7, 0.4], viscous=[0.05, 0.02])
EVERY = {
    "friction": Effects(friction=FRICTION),
    "lag": Effects(lag=ActuatorLag([5e-3, 2e-3])),
    "delay": Effects(delay=2),
    "quantization": Effects(quantization=Quantization([2048, 4096])),
    "torque_rate": Effects(torque_rate=TorqueRateLimit([300.0, 100.0])),  # binds 26 %, 68 %
    "initial_state": Effects(initial_state=InitialStateVariation(1e-3, 1e-2)),
    "load": Effects(load=LoadDisturbance([0.1, -0.05], 0.1, 1.5, 0.2, 0.05, 0.01)),
}
EVERY["all"] = Effects(
    friction=FRICTION, lag=ActuatorLag(5e-3), delay=1, quantization=Quantization(4096),
    torque_rate=TorqueRateLimit(300.0), initial_state=InitialStateVariation(1e-3, 1e-2),
    load=LoadDisturbance(amplitude=0.1, frequency=0.5, sigma=0.05, correlation_time=0.02),
)  # fmt: skip


def _both(arm: Any, n: int, effects: Effects, fb: PDFeedback = FB, **kw: Any) -> tuple[Any, Any]:
    """Both paths on a stable (closed-loop) motion; a rate limit that binds on nearly every
    sample would open the loop, and the open-loop double pendulum is chaotic."""
    ref = quintic_reference(HANG, HANG + np.array([0.8, -0.6]), N=n, dt=DT, duration=0.75 * n * DT)
    u = np.random.default_rng(1).normal(0.0, 0.2, (n, 2))
    out = []
    for method in ("numba", "pinocchio"):
        options = RolloutOptions(
            effects=effects, method=method, noise=Noise(0.01, 1e-4, 1e-3), **kw
        )
        out.append(simulate(arm, u, DT, HANG, None, fb, ref, options=options, seed=4))
    return out[0], out[1]


def _assert_equal(fast: Any, slow: Any) -> None:
    assert (fast.method, slow.method) == ("numba", "pinocchio")
    for name in ("q", "v", "tau", "tau_cmd", "q_meas", "v_meas"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", list(EVERY))
def test_compiled_equals_pinocchio_for_each_effect_and_all_together(name: str) -> None:
    arm = Arm.from_params(m1=1.2, payload=0.1, damping=(0.02, 0.01))
    fast, slow = _both(arm, 1500, EVERY[name], torque_limit=TorqueLimit([8.0, 3.0]))
    _assert_equal(fast, slow)


def test_compiled_equals_pinocchio_over_a_full_trial_with_every_effect() -> None:
    fast, slow = _both(Arm.paper(), 8000, EVERY["all"])
    _assert_equal(fast, slow)
    assert not fast.diverged


def test_continuous_feedback_takes_friction_lag_and_quantization() -> None:
    effects = Effects(friction=FRICTION, lag=ActuatorLag(4e-3), quantization=Quantization(4096))
    fast, slow = _both(
        Arm.paper(), 1500, effects, PDFeedback([50.0, 20.0], [5.0, 2.0], "continuous")
    )
    _assert_equal(fast, slow)
    assert np.max(np.abs(fast.tau - fast.tau_cmd)) > 1e-3  # the lag separates them


def test_a_batch_trial_equals_the_single_rollout_with_its_seed() -> None:
    arm, n, b = Arm.paper(), 400, 3
    ref = quintic_reference(HANG, HANG + np.array([0.5, 0.3]), N=n, dt=DT)
    options = RolloutOptions(effects=EVERY["all"])
    u = np.zeros((b, n, 2))
    batch = simulate_batch(arm, u, DT, HANG, None, FB, ref, options=options, seed=9, threads=2)
    for i, seed in enumerate(trial_seeds(9, b)):
        one = simulate(arm, u[i], DT, HANG, None, FB, ref, options=options, seed=seed)
        np.testing.assert_array_equal(batch.trial(i).q, one.q)
        np.testing.assert_array_equal(batch.trial(i).tau_cmd, one.tau_cmd)
    assert np.max(np.abs(batch.q[1] - batch.q[0])) > 1e-5  # each trial its own variation


@pytest.mark.parametrize("robot", ["ur5_robot", "panda"])
def test_any_arm_takes_the_effects_on_both_paths(robot: str) -> None:
    model = pin.buildModelFromUrdf(str(example_robot_urdf(robot)))
    nv, n = model.nv, 200
    q0 = pin.neutral(model)
    ref = np.tile(q0, (n + 1, 1))
    kp, kd = np.full(nv, 200.0), np.full(nv, 10.0)
    effects = Effects(
        friction=Friction(0.2, smoothing=0.5), lag=ActuatorLag(3e-3), delay=1,
        quantization=Quantization(2**14), torque_rate=TorqueRateLimit(2000.0),
        initial_state=InitialStateVariation(1e-3), load=LoadDisturbance(sigma=0.01),
    )  # fmt: skip
    res = [
        simulate(model, np.zeros((n, nv)), DT, q0, None, PDFeedback(kp, kd), ref, seed=3,
                 options=RolloutOptions(effects=effects, method=method))
        for method in ("numba", "pinocchio")
    ]  # fmt: skip
    np.testing.assert_allclose(res[0].q, res[1].q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(res[0].tau, res[1].tau, rtol=0, atol=1e-9)
    if robot == "panda":  # prismatic fingers: a count per metre
        joints = [model.joints[j] for j in range(1, model.njoints)]
        fingers = [j.idx_v for j in joints if j.shortname().startswith("JointModelP")]
        assert fingers
        counts = res[0].q_meas[:, fingers] * 2**14
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)


def test_a_model_with_continuous_joints_takes_what_applies_to_it() -> None:
    model = pin.buildModelFromUrdf(str(example_robot_urdf("double_pendulum_continuous")))
    n = 300
    effects = Effects(
        friction=Friction(0.05, smoothing=0.5), lag=ActuatorLag(3e-3), delay=1,
        initial_state=InitialStateVariation(0.05, 0.1),
        load=LoadDisturbance([0.01, 0.0], sigma=0.01),
    )  # fmt: skip
    res = simulate(
        model, np.full((n, 2), 0.05), DT, options=RolloutOptions(effects=effects), seed=1
    )
    assert res.method == "pinocchio" and not res.diverged
    cos_sin = res.q.reshape(n + 1, 2, 2)
    np.testing.assert_allclose(np.linalg.norm(cos_sin, axis=2), 1.0, atol=1e-12)
    start = pin.difference(model, pin.neutral(model), res.q[0])
    assert np.all(np.abs(start) > 0)  # the initial state was moved on the group
