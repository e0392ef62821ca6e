"""The effect records: bad fields fail when built, or when a rollout sets them up on an arm."""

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
    InputError,
    LoadDisturbance,
    PDFeedback,
    Quantization,
    RolloutOptions,
    TorqueRateLimit,
    simulate,
)
from twolink_pin.model.example_robots import example_robot_urdf
from twolink_pin.sim.effect_inputs import StiffFrictionWarning

N, DT = 20, 1e-3


@pytest.mark.parametrize(
    ("make", "argument", "match"),
    [
        (lambda: Friction(coulomb=-0.1), "friction.coulomb", r"friction.coulomb: expected a sca"),
        (lambda: Friction(coulomb=[[0.1]]), "friction.coulomb", r"values >= 0, got \[\[0.1\]\]"),
        (lambda: Friction(coulomb="x"), "friction.coulomb", r"friction.coulomb: expected"),
        (lambda: Friction(0.5, static=0.2), "friction.static", r"expected values >= friction.c"),
        (lambda: Friction(0.5, smoothing=0.0), "friction.smoothing", r"finite values > 0"),
        (lambda: Friction(stribeck_velocity=np.inf), "friction.stribeck_velocity", r"> 0"),
        (lambda: Friction(viscous=np.nan), "friction.viscous", r"friction.viscous: expected"),
        (lambda: ActuatorLag(-1e-3), "lag.time_constant", r"lag.time_constant: expected a sc"),
        (lambda: Quantization(0), "quantization.counts", r"values > 0 \(inf allowed\)"),
        (lambda: TorqueRateLimit(-5.0), "torque_rate.rate", r"torque_rate.rate: expected"),
        (lambda: InitialStateVariation(q_sigma=-1), "initial_state.q_sigma", r"q_sigma: exp"),
        (lambda: InitialStateVariation(v_sigma=[1, -1]), "initial_state.v_sigma", r"v_sigma"),
        (lambda: LoadDisturbance(sigma=-1), "load.sigma", r"load.sigma: expected"),
        (
            lambda: LoadDisturbance(profile=[[[1.0]]]),
            "load.profile",
            r"shape \(N, nv\), \(nv,\) or \(\)",
        ),
        (lambda: LoadDisturbance(phase=np.nan), "load.phase", r"load.phase: expected finite"),
        (lambda: LoadDisturbance(correlation_time=[1.0]), "load.correlation_time", r"scalar"),
        (lambda: Effects(delay=-1), "delay", r"delay: expected an integer >= 0 \[samples\]"),
        (lambda: Effects(delay=1.5), "delay", r"delay: expected an integer"),
        (lambda: Effects(delay=True), "delay", r"delay: expected an integer"),
        (lambda: Effects(friction=0.5), "friction", r"friction: expected a Friction, got float"),
        (lambda: Effects(lag=5e-3), "lag", r"lag: expected a ActuatorLag, got float"),
        (lambda: Effects(load={}), "load", r"load: expected a LoadDisturbance, got dict"),
        (lambda: RolloutOptions(effects=Friction()), "effects", r"effects: expected a Effects"),
    ],
)
def test_bad_fields_fail_when_built_and_name_themselves(
    make: Any, argument: str, match: str
) -> None:
    with pytest.raises(InputError, match=match) as info:
        make()
    assert info.value.argument == argument


def _run(effects: Effects, feedback: PDFeedback | None = None, **kwargs: Any) -> Any:
    ref = np.zeros((N + 1, 2)) if feedback is not None else None
    options = RolloutOptions(effects=effects, **kwargs)
    return simulate(Arm.paper(), np.zeros((N, 2)), DT, None, None, feedback, ref, options=options)


@pytest.mark.parametrize(
    ("effects", "argument", "match"),
    [
        (Effects(friction=Friction([0.1, 0.2, 0.3])), "friction.coulomb", r"\(2,\) \(one per j"),
        (Effects(lag=ActuatorLag([1e-3, 2e-3, 3e-3])), "lag.time_constant", r"\(2,\)"),
        (Effects(lag=ActuatorLag(5e-4)), "lag.time_constant", r"0 or >= the RK4 step h = dt"),
        (Effects(quantization=Quantization([1, 2, 3])), "quantization.counts", r"\(2,\)"),
        (Effects(torque_rate=TorqueRateLimit([1.0] * 3)), "torque_rate.rate", r"\(2,\)"),
        (Effects(initial_state=InitialStateVariation([0.1] * 3)), "initial_state.q_sigma", r"2"),
        (Effects(load=LoadDisturbance(profile=np.zeros((N + 1, 2)))), "load.profile", r"20, 2"),
        (Effects(load=LoadDisturbance(amplitude=[1.0] * 3)), "load.amplitude", r"\(2,\)"),
    ],
)
def test_per_joint_values_are_checked_against_the_arm(
    effects: Effects, argument: str, match: str
) -> None:
    with pytest.raises(InputError, match=match) as info:
        _run(effects)
    assert info.value.argument == argument


def test_a_lag_is_allowed_down_to_the_rk4_step_with_substeps() -> None:
    result = _run(Effects(lag=ActuatorLag([5e-4, 0.0])), substeps=2)  # h = 0.5 ms; 0: no lag there
    assert result.status == "ok" and np.isfinite(result.q).all()


@pytest.mark.parametrize(
    ("effects", "argument"),
    [(Effects(delay=1), "delay"), (Effects(torque_rate=TorqueRateLimit(5.0)), "torque_rate")],
)
def test_delay_and_rate_limit_need_a_sampled_controller(effects: Effects, argument: str) -> None:
    continuous = PDFeedback(5.0, 0.5, mode="continuous")
    with pytest.raises(InputError, match=rf"{argument}: acts on the sampled command") as info:
        _run(effects, continuous)
    assert info.value.argument == argument
    _run(effects, PDFeedback(5.0, 0.5))  # sampled: fine


def test_quantization_needs_one_dof_joints() -> None:
    model = pin.buildModelFromUrdf(str(example_robot_urdf("double_pendulum_continuous")))
    options = RolloutOptions(effects=Effects(quantization=Quantization(1024)))
    with pytest.raises(InputError, match=r"quantization: needs a model with nq == nv") as info:
        simulate(model, np.zeros((N, 2)), DT, options=options)
    assert info.value.argument == "quantization"


def test_a_friction_too_stiff_for_the_step_warns_and_substeps_cure_it() -> None:
    sharp = Effects(friction=Friction(0.5, smoothing=1e-3))
    with pytest.warns(StiffFrictionWarning, match=r"raise substeps or friction.smoothing"):
        _run(sharp)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", StiffFrictionWarning)
        _run(Effects(friction=Friction(0.5)))  # the default smoothing suits the paper's arm
        _run(sharp, substeps=40)


def test_records_are_frozen_and_compare_by_value() -> None:
    a = Effects(friction=Friction(0.5), lag=ActuatorLag(5e-3), delay=np.int64(1))
    assert type(a.delay) is int
    assert a == Effects(friction=Friction(0.5), lag=ActuatorLag(5e-3), delay=1)
    assert not Effects().random and Effects(load=LoadDisturbance()).random
