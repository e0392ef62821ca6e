"""Each effect of the true arm does what its model says (issue 12's property tests)."""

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
    PDFeedback,
    Quantization,
    RolloutOptions,
    TorqueLimit,
    TorqueRateLimit,
    quintic_reference,
    simulate,
    simulate_batch,
)
from twolink_pin.sim.effect_inputs import draw_trial

DT = 1e-3
HANG = np.array([-np.pi / 2, 0.0])
FB = PDFeedback([50.0, 20.0], [5.0, 2.0])
METHODS = ["numba", "pinocchio"]


def _move(n: int) -> Any:
    return quintic_reference(HANG, HANG + np.array([0.8, -0.6]), N=n, dt=DT)


def _options(method: str = "auto", **effects: Any) -> RolloutOptions:
    return RolloutOptions(effects=Effects(**effects), method=method)


def test_friction_opposes_the_motion_and_is_bounded() -> None:
    fric = Friction(coulomb=[0.5, 0.2], static=[0.8, 0.3], stribeck_velocity=0.2, viscous=0.1)
    v = np.linspace(-3.0, 3.0, 6001)[:, None] * np.ones(2)
    tau = fric.torque(v, 2)
    assert np.all(tau * v <= 0.0)
    assert np.all(np.abs(tau) <= np.array([0.8, 0.3]) + 0.1 * np.abs(v))
    np.testing.assert_allclose(fric.torque(np.zeros(2), 2), 0.0)  # smooth through v = 0
    far = fric.torque(np.array([3.0, -3.0]), 2)  # past the Stribeck dip: F_c + F_v |v|
    np.testing.assert_allclose(far, [-(0.5 + 0.3), 0.2 + 0.3], atol=1e-12)


def _naive_rk4(arm: Arm, u: np.ndarray, q0: np.ndarray, fric: Friction) -> np.ndarray:
    """An independent RK4 loop over ``pin.aba`` with the friction of each stage's velocity."""
    model, data = arm.model, arm.model.createData()

    def acc(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return np.asarray(pin.aba(model, data, q, v, tau + fric.torque(v, 2)))

    q, v, out = q0.copy(), np.zeros(2), [q0.copy()]
    for tau in u:
        k1v, k1a = v, acc(q, v, tau)
        k2v, k2a = v + DT / 2 * k1a, acc(q + DT / 2 * k1v, v + DT / 2 * k1a, tau)
        k3v, k3a = v + DT / 2 * k2a, acc(q + DT / 2 * k2v, v + DT / 2 * k2a, tau)
        k4v, k4a = v + DT * k3a, acc(q + DT * k3v, v + DT * k3a, tau)
        q = q + DT / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        v = v + DT / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
        out.append(q)
    return np.array(out)


@pytest.mark.parametrize("method", METHODS)
def test_friction_acts_on_the_true_velocity_at_every_stage(method: str) -> None:
    arm, n = Arm.paper(), 300
    fric = Friction(coulomb=[0.3, 0.1], static=[0.4, 0.15], viscous=0.05, smoothing=0.1)
    u = np.column_stack([np.sin(np.arange(n) * 0.02), 0.2 * np.cos(np.arange(n) * 0.03)])
    got = simulate(arm, u, DT, HANG, options=_options(method, friction=fric))
    np.testing.assert_allclose(got.q, _naive_rk4(arm, u, HANG, fric), rtol=0, atol=1e-12)


def test_friction_only_takes_energy_out() -> None:
    arm, n = Arm.paper(), 3000
    model, data = arm.model, arm.model.createData()
    swing = simulate(arm, np.zeros((n, 2)), DT, np.array([0.0, 0.5]), options=_options(
        friction=Friction([0.05, 0.02], viscous=0.01)
    ))  # fmt: skip
    energy = [
        pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)
        for q, v in zip(swing.q, swing.v, strict=True)
    ]
    assert np.all(np.diff(energy) <= 1e-9)
    assert energy[-1] < energy[0] - 0.1


@pytest.mark.parametrize("method", METHODS)
def test_the_lag_step_response_has_its_time_constant(method: str) -> None:
    n, k0, t_a = 60, 10, 5e-3
    u = np.zeros((n, 2))
    u[k0:] = [0.2, -0.1]  # a step of the command at sample k0; no feedback
    res = simulate(Arm.paper(), u, DT, HANG, options=_options(method, lag=ActuatorLag(t_a)))
    np.testing.assert_array_equal(res.tau_cmd, u)  # the command steps, the torque lags
    m, x = np.arange(n - k0)[:, None], DT / t_a
    rk4 = 1.0 - x + x**2 / 2 - x**3 / 6 + x**4 / 24  # RK4's one-step factor of exp(-x)
    response = res.tau[k0:] / u[-1]
    np.testing.assert_allclose(response, np.broadcast_to(1.0 - rk4**m, (n - k0, 2)), atol=1e-12)
    np.testing.assert_allclose(
        response, np.broadcast_to(1.0 - np.exp(-m * x), (n - k0, 2)), atol=1e-5
    )
    reached = res.tau[k0 + round(t_a / DT)] / u[-1]
    np.testing.assert_allclose(reached, 1.0 - np.exp(-1.0), atol=1e-5)  # 63.2 % at T_a
    np.testing.assert_allclose(res.tau[: k0 + 1], 0.0, atol=1e-15)  # G(q0) hanging down: 0


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("delay", [1, 3])
def test_the_delay_shifts_the_applied_torque_by_exactly_k_samples(method: str, delay: int) -> None:
    n = 400
    u = np.random.default_rng(2).normal(0.0, 0.3, (n, 2))
    fed = simulate(
        Arm.paper(), u, DT, HANG, None, FB, _move(n), options=_options(method, delay=delay)
    )
    np.testing.assert_array_equal(fed.tau[delay:], fed.tau_cmd[:-delay])
    arm = Arm.paper()
    hold = pin.computeGeneralizedGravity(arm.model, arm.model.createData(), HANG)
    np.testing.assert_array_equal(fed.tau[:delay], np.tile(hold, (delay, 1)))  # before: G(q0)
    # open loop: a delay is the shifted input
    late = simulate(Arm.paper(), u, DT, HANG, options=_options(method, delay=delay))
    shifted = np.vstack([np.tile(hold, (delay, 1)), u[:-delay]])
    plain = simulate(Arm.paper(), shifted, DT, HANG, options=RolloutOptions(method=method))
    np.testing.assert_array_equal(late.q, plain.q)


@pytest.mark.parametrize("method", METHODS)
def test_quantization_error_is_within_half_a_count_and_feeds_the_pd(method: str) -> None:
    n, counts = 500, np.array([1024, 4096])
    step = 2 * np.pi / counts
    res = simulate(
        Arm.paper(), np.zeros((n, 2)), DT, HANG, None, FB, _move(n),
        options=_options(method, quantization=Quantization(counts)),
    )  # fmt: skip
    error = res.q_meas - res.q
    assert np.all(np.abs(error) <= step / 2 * (1 + 1e-9))
    assert np.max(np.abs(error[:, 0])) > 0.4 * step[0]  # it does quantize
    np.testing.assert_allclose(res.q_meas / step, np.round(res.q_meas / step), atol=1e-9)
    ref = _move(n)
    pd = (ref.q[:n] - res.q_meas[:n]) * FB.kp + (ref.v[:n] - res.v_meas[:n]) * FB.kd
    np.testing.assert_allclose(res.tau_cmd, pd, rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_the_rate_limit_holds_on_every_sample_after_the_amplitude_limit(method: str) -> None:
    n, rate, peak = 400, np.array([40.0, 15.0]), np.array([2.0, 0.6])
    u = np.where((np.arange(n) // 50 % 2 == 0)[:, None], 3.0, -3.0) * np.ones(2)  # square wave
    options = RolloutOptions(
        torque_limit=TorqueLimit(peak), method=method,
        effects=Effects(torque_rate=TorqueRateLimit(rate)),
    )  # fmt: skip
    res = simulate(Arm.paper(), u, DT, HANG, None, FB, _move(n), options=options)
    slew = np.abs(np.diff(res.tau_cmd, axis=0))
    assert np.all(slew <= rate * DT * (1 + 1e-12))
    np.testing.assert_allclose(np.max(slew, axis=0), rate * DT)  # it binds
    assert np.all(np.abs(res.tau_cmd) <= peak)
    np.testing.assert_array_equal(res.tau, res.tau_cmd)  # no delay, no lag


def test_initial_state_variation_has_the_requested_spread() -> None:
    sigma_q, sigma_v, b = np.array([1e-3, 3e-3]), np.array([0.02, 0.01]), 2000
    options = _options(initial_state=InitialStateVariation(sigma_q, sigma_v))
    res = simulate_batch(Arm.paper(), np.zeros((b, 2, 2)), DT, HANG, options=options, seed=5)
    dq, dv = res.q[:, 0] - HANG, res.v[:, 0]
    np.testing.assert_allclose(np.std(dq, axis=0), sigma_q, rtol=0.06)  # 3.5 sigma at B = 2000
    np.testing.assert_allclose(np.std(dv, axis=0), sigma_v, rtol=0.06)
    assert np.all(np.abs(np.mean(dq, axis=0)) < 4 * sigma_q / np.sqrt(b))
    again = simulate_batch(Arm.paper(), np.zeros((b, 2, 2)), DT, HANG, options=options, seed=5)
    np.testing.assert_array_equal(again.q, res.q)  # reproducible from the seed
    other = simulate_batch(Arm.paper(), np.zeros((4, 2, 2)), DT, HANG, options=options, seed=6)
    assert np.all(other.q[:, 0] != res.q[:4, 0])


def test_the_repeating_load_is_identical_across_trials_the_random_part_is_not() -> None:
    n, b = 300, 4
    u = np.zeros((b, n, 2))
    profile = np.column_stack([np.linspace(0.0, 0.3, n), np.full(n, -0.1)])
    repeating = LoadDisturbance(profile=profile, amplitude=[0.2, 0.1], frequency=2.0, phase=0.3)
    same = simulate_batch(Arm.paper(), u, DT, HANG, options=_options(load=repeating), seed=1)
    for i in range(1, b):
        np.testing.assert_array_equal(same.q[i], same.q[0])
    t = np.arange(n)[:, None] * DT
    load = profile + np.array([0.2, 0.1]) * np.sin(2 * np.pi * 2.0 * t + 0.3)
    as_input = simulate(Arm.paper(), load, DT, HANG)  # a load is a torque held over each sample
    np.testing.assert_allclose(same.q[0], as_input.q, rtol=0, atol=1e-14)
    random = LoadDisturbance(profile=profile, sigma=0.05, correlation_time=0.02)
    varied = simulate_batch(Arm.paper(), u, DT, HANG, options=_options(load=random), seed=1)
    gaps = [np.max(np.abs(varied.q[i] - varied.q[0])) for i in range(1, b)]
    assert min(gaps) > 1e-5


def test_the_random_load_is_low_pass_gaussian_with_its_deviation() -> None:
    n, dt, t_c = 200_000, 1e-3, 0.01
    effects = Effects(load=LoadDisturbance(sigma=[0.1, 0.3], correlation_time=t_c))
    _, _, eta = draw_trial(effects, np.random.default_rng(0), n, 2, dt)
    np.testing.assert_allclose(np.std(eta, axis=0), [0.1, 0.3], rtol=0.05)
    lag1 = [np.corrcoef(eta[1:, j], eta[:-1, j])[0, 1] for j in range(2)]
    np.testing.assert_allclose(lag1, np.exp(-dt / t_c), atol=0.01)
    white = Effects(load=LoadDisturbance(sigma=0.1))
    _, _, xi = draw_trial(white, np.random.default_rng(0), n, 2, dt)
    assert abs(np.corrcoef(xi[1:, 0], xi[:-1, 0])[0, 1]) < 0.01
