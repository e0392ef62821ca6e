"""Elastic joints (Spong's model): against scipy's solve_ivp on the same equations, energy
balance, the two kernels equal, the start at rest, the stiff limit, and bad input named."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from twolink_pin import (
    ActuatorLag,
    Effects,
    Friction,
    InputError,
    JointElasticity,
    PDFeedback,
    Quantization,
    RolloutOptions,
    simulate,
)
from twolink_pin.model.example_robots import example_robot_urdf
from twolink_pin.sim.effects_spec import parse_effects
from twolink_pin.sim.references import quintic_reference

DT = 1e-3
HANG = np.array([-np.pi / 2, 0.0])
K, DE, B = np.array([2e3, 1e3]), np.array([0.5, 0.2]), np.array([0.02, 0.01])


def _paper_model(damping: bool = True) -> Any:
    from twolink_pin.experiments.setup import ILCSetup

    arm = ILCSetup().model_arm()
    model = arm.model.copy()
    model.damping[:] = arm.damping if damping else 0.0
    model.armature[:] = 0.0
    return model


def _elastic(**kw: Any) -> RolloutOptions:
    el = JointElasticity(K, kw.pop("gear_damping", DE), B)
    return RolloutOptions(effects=Effects(elasticity=el, **kw.pop("effects", {})), **kw)


def _u(n: int) -> np.ndarray:
    t = np.arange(n) * DT
    return np.stack([0.8 * np.sin(2 * np.pi * 1.5 * t), 0.3 * np.cos(2 * np.pi * 2.0 * t)], 1)


def test_the_rollout_is_the_spong_model_as_solve_ivp_integrates_it() -> None:
    model, n = _paper_model(), 400
    u = _u(n)
    q0, v0 = HANG + np.array([0.3, -0.2]), np.array([0.5, -0.4])
    res = simulate(model, u, DT, q0, v0, options=_elastic(substeps=2))
    data = model.createData()

    def rhs(_t: float, x: np.ndarray, uk: np.ndarray) -> np.ndarray:
        q, v, th, om = np.split(x, 4)
        spring = K * (th - q) + DE * (om - v)
        a = pin.aba(model, data, q, v, spring - model.damping * v)
        return np.concatenate([v, a, om, (uk - spring) / B])

    grav = pin.computeGeneralizedGravity(model, data, q0)
    x = np.concatenate([q0, v0, q0 + grav / K, v0])
    assert np.allclose(res.q_motor[0], q0 + grav / K)
    for k in range(n):  # the input held over each sample
        x = solve_ivp(rhs, (0, DT), x, args=(u[k],), rtol=1e-11, atol=1e-12, method="DOP853").y[
            :, -1
        ]
    q, _, th, om = np.split(x, 4)
    np.testing.assert_allclose(res.q[-1], q, atol=2e-8)
    np.testing.assert_allclose(res.q_motor[-1], th, atol=2e-8)
    np.testing.assert_allclose(res.v_motor[-1], om, atol=2e-6)
    assert np.max(np.abs(res.q - res.q_motor)) > 1e-4  # the gear does twist


def _energy(model: Any, res: Any) -> np.ndarray:
    data = model.createData()
    out = []
    for q, v, th, om in zip(res.q, res.v, res.q_motor, res.v_motor, strict=True):
        kinetic = pin.computeKineticEnergy(model, data, q, v)
        potential = pin.computePotentialEnergy(model, data, q)
        out.append(kinetic + potential + 0.5 * B @ om**2 + 0.5 * K @ (th - q) ** 2)
    return np.array(out)


def test_without_damping_the_energy_is_kept_and_with_it_only_lost() -> None:
    model, n = _paper_model(damping=False), 1000
    q0, v0 = HANG + np.array([0.6, 0.4]), np.array([1.0, -2.0])
    drift = []
    for substeps in (2, 4):
        options = _elastic(gear_damping=0.0, substeps=substeps)
        free = simulate(model, np.zeros((n, 2)), DT, q0, v0, options=options)
        energy = _energy(model, free)
        drift.append(np.max(np.abs(energy - energy[0])) / abs(energy[0]))
    assert drift[1] < 1e-6 and drift[0] / drift[1] > 16  # RK4's error, order >= 4
    assert np.max(np.abs(free.q - free.q_motor)) > 1e-4
    damped = simulate(model, np.zeros((n, 2)), DT, q0, v0, options=_elastic())
    energy = _energy(model, damped)
    assert np.all(np.diff(energy) < 1e-9) and energy[-1] < energy[0] - 1e-3


def test_a_trial_starts_at_rest_with_the_spring_holding_the_arm() -> None:
    model, n = _paper_model(), 300
    q0 = HANG + np.array([0.7, 0.5])
    grav = pin.computeGeneralizedGravity(model, model.createData(), q0)
    res = simulate(model, np.tile(grav, (n, 1)), DT, q0, options=_elastic())
    np.testing.assert_allclose(res.q, np.tile(q0, (n + 1, 1)), atol=1e-10)
    np.testing.assert_allclose(res.q_motor - res.q, np.tile(grav / K, (n + 1, 1)), atol=1e-10)


def test_the_encoders_and_the_pd_loop_sit_on_the_motors() -> None:
    model, n = _paper_model(), 2000
    ref = quintic_reference(HANG, HANG + np.array([0.8, -0.6]), N=n, dt=DT, duration=1.2)
    fb = PDFeedback([50.0, 20.0], [5.0, 2.0])
    options = _elastic(effects={"quantization": Quantization(4096)})
    res = simulate(model, np.zeros((n, 2)), DT, feedback=fb, reference=ref, options=options)
    step = 2 * np.pi / 4096
    assert np.max(np.abs(res.q_meas - res.q_motor)) <= step / 2 + 1e-12
    assert np.max(np.abs(res.q_meas - res.q)) > step  # not the link
    # at rest at the goal the link hangs behind the motor by the gravity the spring carries
    grav = pin.computeGeneralizedGravity(model, model.createData(), res.q[-1])
    np.testing.assert_allclose(res.q_motor[-1] - res.q[-1], grav / K, rtol=0.1)  # settling


def test_a_stiff_gear_is_the_rigid_arm_with_the_motor_inertia_added() -> None:
    model, n = _paper_model(), 300
    q0, v0 = HANG + np.array([0.3, 0.2]), np.array([0.5, -0.4])
    u = _u(n)
    stiff = RolloutOptions(effects=Effects(elasticity=JointElasticity(1e6, 20.0, B)), substeps=20)
    elastic = simulate(model, u, DT, q0, v0, options=stiff)
    rigid_model = model.copy()
    rigid_model.armature[:] = B
    rigid = simulate(rigid_model, u, DT, q0, v0)
    assert np.max(np.abs(elastic.q - rigid.q)) < 2e-4
    soft = simulate(model, u, DT, q0, v0, options=_elastic())
    assert np.max(np.abs(soft.q - rigid.q)) > 10 * np.max(np.abs(elastic.q - rigid.q))


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_compiled_equals_pinocchio_with_elastic_joints_and_other_effects(mode: str) -> None:
    model, n = _paper_model(), 600
    ref = quintic_reference(HANG, HANG + np.array([0.8, -0.6]), N=n, dt=DT, duration=0.5)
    fb = PDFeedback([50.0, 20.0], [5.0, 2.0], mode=mode)  # type: ignore[arg-type]
    more = {"friction": Friction(0.2, smoothing=0.5), "lag": ActuatorLag(3e-3)}
    if mode == "sampled":
        more["delay"] = 1  # type: ignore[assignment]
    res = [
        simulate(model, _u(n), DT, feedback=fb, reference=ref,
                 options=_elastic(effects=more, method=method))
        for method in ("numba", "pinocchio")
    ]  # fmt: skip
    assert [r.method for r in res] == ["numba", "pinocchio"]
    for name in ("q", "v", "q_motor", "v_motor", "q_meas", "tau", "tau_cmd"):
        np.testing.assert_allclose(getattr(res[0], name), getattr(res[1], name), atol=1e-11)


@pytest.mark.parametrize("robot", ["ur5_robot", "panda"])
def test_any_arm_takes_elastic_joints_on_both_paths(robot: str) -> None:
    model = pin.buildModelFromUrdf(str(example_robot_urdf(robot)))
    nv, n = model.nv, 200
    q0 = pin.neutral(model)
    ref = np.tile(q0, (n + 1, 1))
    fb = PDFeedback(np.full(nv, 200.0), np.full(nv, 10.0))
    options = [
        RolloutOptions(effects=Effects(elasticity=JointElasticity(2e4, 5.0, 0.05)), method=m)
        for m in ("numba", "pinocchio")
    ]
    res = [simulate(model, np.zeros((n, nv)), DT, q0, None, fb, ref, options=o) for o in options]
    np.testing.assert_allclose(res[0].q, res[1].q, atol=1e-11)
    np.testing.assert_allclose(res[0].q_motor, res[1].q_motor, atol=1e-11)
    assert not res[0].diverged and res[0].q_motor.shape == (n + 1, nv)


def test_a_batch_trial_carries_its_motor_states() -> None:
    from twolink_pin import simulate_batch

    model, n = _paper_model(), 100
    u = np.stack([_u(n), 0.5 * _u(n)])
    batch = simulate_batch(model, u, DT, HANG, options=_elastic())
    one = simulate(model, u[1], DT, HANG, options=_elastic())
    assert batch.q_motor is not None and batch.q_motor.shape == (2, n + 1, 2)
    np.testing.assert_allclose(batch.trial(1).q_motor, one.q_motor, atol=1e-13)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"stiffness": 0.0}, r"^elasticity.stiffness: expected a scalar or \(nv,\) .* > 0"),
        ({"stiffness": 1e4, "damping": -1.0}, r"^elasticity.damping: expected .* >= 0"),
        ({"stiffness": 1e4, "motor_inertia": 0.0}, r"^elasticity.motor_inertia: expected .* > 0"),
        ({"stiffness": [1e4, np.nan]}, r"^elasticity.stiffness: expected"),
    ],
)  # fmt: skip
def test_bad_fields_are_named(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(InputError, match=message) as info:
        JointElasticity(**kwargs)
    assert info.value.argument == message[1:].split(":")[0]


def test_bad_uses_are_named() -> None:
    model = _paper_model()
    three = RolloutOptions(effects=Effects(elasticity=JointElasticity([1e4, 1e4, 1e4])))
    with pytest.raises(InputError, match=r"elasticity.stiffness: expected a scalar or \(2,\)"):
        simulate(model, np.zeros((5, 2)), DT, HANG, options=three)
    continuous = pin.buildModelFromUrdf(str(example_robot_urdf("double_pendulum_continuous")))
    options = RolloutOptions(effects=Effects(elasticity=JointElasticity(1e4)))
    with pytest.raises(InputError, match=r"elasticity: needs a model with nq == nv") as info:
        simulate(continuous, np.zeros((5, 2)), DT, options=options)
    assert info.value.argument == "elasticity"
    with pytest.raises(InputError, match=r"elasticity: expected a JointElasticity, got float"):
        Effects(elasticity=2e4)  # type: ignore[arg-type]


def test_the_cli_text_names_the_elastic_joint() -> None:
    got = parse_effects("elasticity=2e4,gear_damping=5,motor_inertia=0.1:0.05")
    assert got == Effects(elasticity=JointElasticity(2e4, 5.0, (0.1, 0.05)))
    with pytest.raises(InputError, match=r"--effects: gear_damping and motor_inertia need elas"):
        parse_effects("gear_damping=5")
    with pytest.raises(InputError, match=r"--effects: elasticity.stiffness: expected"):
        parse_effects("elasticity=-1")
