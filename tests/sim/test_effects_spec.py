"""``--effects`` text -> :class:`Effects`: every key maps onto its field; bad items named."""

from __future__ import annotations

import pytest

from twolink_pin import InputError
from twolink_pin.sim.effects import (
    ActuatorLag,
    Effects,
    Friction,
    InitialStateVariation,
    JointElasticity,
    LoadDisturbance,
    Quantization,
    TorqueRateLimit,
)
from twolink_pin.sim.effects_spec import KEYS, parse_effects


def test_the_issue_example_is_the_record() -> None:
    got = parse_effects("friction=0.5,lag=0.005,delay=1")
    assert got == Effects(friction=Friction(coulomb=0.5), lag=ActuatorLag(0.005), delay=1)


def test_every_key_sets_its_field_and_per_joint_values_take_colons() -> None:
    text = ("friction=0.5:0.3, static=0.7, viscous=0.05, smoothing=0.1, stribeck=0.2, "
            "lag=0.004, delay=2, quantization=4096, torque_rate=300, q_sigma=1e-3, "
            "v_sigma=0.01, load=0.1:0, load_sigma=0.02, load_time=0.05, elasticity=2e4, "
            "gear_damping=3, motor_inertia=0.1")  # fmt: skip
    got = parse_effects(text)
    assert got == Effects(
        friction=Friction(coulomb=(0.5, 0.3), static=0.7, viscous=0.05, smoothing=0.1,
                          stribeck_velocity=0.2),
        lag=ActuatorLag(0.004), delay=2, quantization=Quantization(4096.0),
        torque_rate=TorqueRateLimit(300.0),
        initial_state=InitialStateVariation(q_sigma=1e-3, v_sigma=0.01),
        load=LoadDisturbance(profile=(0.1, 0.0), sigma=0.02, correlation_time=0.05),
        elasticity=JointElasticity(2e4, 3.0, 0.1),
    )  # fmt: skip
    assert {k for k in KEYS} == {item.split("=")[0].strip() for item in text.split(",")}


def test_nothing_is_none_and_a_detail_alone_switches_its_part_on() -> None:
    assert parse_effects("") is None and parse_effects(" , ") is None
    assert parse_effects("viscous=0.1") == Effects(friction=Friction(viscous=0.1))
    assert parse_effects("quantization=inf") == Effects(quantization=Quantization(float("inf")))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("friction", r"^--effects: expected items key=value, got 'friction'$"),
        ("friction=", r"expected items key=value, got 'friction='"),
        ("bogus=1", r"unknown effect 'bogus'; expected one of friction, static"),
        ("lag=1,lag=2", r"^--effects: lag given twice$"),
        ("lag=fast", r"--effects: lag: expected a number or one per joint \(a:b:...\), got"),
        ("delay=1.5", r"--effects: delay: expected an integer >= 0 \[samples\], got '1.5'"),
        ("delay=-1", r"delay: expected an integer >= 0"),
        ("load_time=1:2", r"load_time: expected a number, got '1:2'"),
        ("lag=-1", r"^--effects: lag.time_constant: expected a scalar or \(nv,\)"),
        ("friction=0.5,static=0.2", r"--effects: friction.static: expected values >= friction"),
        ("quantization=0", r"--effects: quantization.counts: expected .* > 0"),
    ],
)
def test_bad_items_are_named(text: str, message: str) -> None:
    with pytest.raises(InputError, match=message) as info:
        parse_effects(text)
    assert info.value.argument == "--effects"


def test_the_option_name_is_the_callers() -> None:
    with pytest.raises(InputError, match=r"^effects: unknown effect") as info:
        parse_effects("x=1", "effects")
    assert info.value.argument == "effects"
