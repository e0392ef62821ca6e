r"""The effects of the true arm as one line of text: :func:`parse_effects` (``--effects``).

``"friction=0.5,lag=0.005,delay=1"`` is ``Effects(friction=Friction(coulomb=0.5),
lag=ActuatorLag(0.005), delay=1)``. Items are ``key=value`` separated by commas; a per-joint
value is one number for every joint or one per joint separated by colons
(``friction=0.5:0.3``). The keys and the record field each sets:

=================  ==============================================  ==================
key                field                                           unit
=================  ==============================================  ==================
``friction``       ``Friction.coulomb``                            [N m]
``static``         ``Friction.static``                             [N m]
``viscous``        ``Friction.viscous``                            [N m s/rad]
``smoothing``      ``Friction.smoothing``                          [rad/s]
``stribeck``       ``Friction.stribeck_velocity``                  [rad/s]
``lag``            ``ActuatorLag.time_constant``                   [s]
``delay``          ``Effects.delay``                               [samples]
``quantization``   ``Quantization.counts``                         [counts/rev]
``torque_rate``    ``TorqueRateLimit.rate``                        [N m/s]
``q_sigma``        ``InitialStateVariation.q_sigma``               [rad]
``v_sigma``        ``InitialStateVariation.v_sigma``               [rad/s]
``load``           ``LoadDisturbance.profile`` (constant)          [N m]
``load_sigma``     ``LoadDisturbance.sigma``                       [N m]
``load_time``      ``LoadDisturbance.correlation_time``            [s]
``elasticity``     ``JointElasticity.stiffness``                   [N m/rad]
``gear_damping``   ``JointElasticity.damping``                     [N m s/rad]
``motor_inertia``  ``JointElasticity.motor_inertia``               [kg m^2]
=================  ==============================================  ==================

A friction detail (``static``, ``viscous``, ...) alone switches the friction on with
``coulomb = 0``; ``load_sigma`` or ``load_time`` alone a random load; ``gear_damping`` and
``motor_inertia`` need ``elasticity``. The empty text is no effect (``None``). Every error
is an :class:`~twolink_pin.exceptions.InputError` whose ``argument`` is the option's name and
whose message names the item.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from twolink_pin.exceptions import InputError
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
from twolink_pin.sim.options import RolloutOptions

#: key -> (record part, field of that part); ``delay`` is a field of :class:`Effects` itself
KEYS: dict[str, tuple[str, str]] = {
    "friction": ("friction", "coulomb"),
    "static": ("friction", "static"),
    "viscous": ("friction", "viscous"),
    "smoothing": ("friction", "smoothing"),
    "stribeck": ("friction", "stribeck_velocity"),
    "lag": ("lag", "time_constant"),
    "delay": ("effects", "delay"),
    "quantization": ("quantization", "counts"),
    "torque_rate": ("torque_rate", "rate"),
    "q_sigma": ("initial_state", "q_sigma"),
    "v_sigma": ("initial_state", "v_sigma"),
    "load": ("load", "profile"),
    "load_sigma": ("load", "sigma"),
    "load_time": ("load", "correlation_time"),
    "elasticity": ("elasticity", "stiffness"),
    "gear_damping": ("elasticity", "damping"),
    "motor_inertia": ("elasticity", "motor_inertia"),
}
#: the keys that take one number, not one per joint
_SCALAR_KEYS = ("delay", "load_time")
_PARTS: dict[str, Callable[..., Any]] = {
    "friction": Friction,
    "lag": ActuatorLag,
    "quantization": Quantization,
    "torque_rate": TorqueRateLimit,
    "initial_state": InitialStateVariation,
    "load": LoadDisturbance,
    "elasticity": JointElasticity,
}


def _value(option: str, key: str, text: str) -> float | tuple[float, ...]:
    """One number, or one per joint (``a:b:c``) for a per-joint key."""
    parts = [p.strip() for p in text.split(":")]
    try:
        numbers = tuple(float(p) for p in parts)
    except ValueError:
        numbers = ()
    if key == "delay":
        if len(numbers) == 1 and numbers[0].is_integer() and numbers[0] >= 0:
            return numbers[0]
        raise InputError(
            f"{option}: delay: expected an integer >= 0 [samples], got {text!r}", option
        )
    if not numbers or (len(numbers) > 1 and key in _SCALAR_KEYS):
        what = "a number" if key in _SCALAR_KEYS else "a number or one per joint (a:b:...)"
        raise InputError(f"{option}: {key}: expected {what}, got {text!r}", option)
    return numbers[0] if len(numbers) == 1 else numbers


def parse_effects(text: str, option: str = "--effects") -> Effects | None:
    """``"friction=0.5,lag=0.005,delay=1"`` -> an :class:`~twolink_pin.Effects`.

    Args:
        text: comma-separated ``key=value`` items (keys: the module's table); empty: none.
        option: the option's name, in the messages and as the errors' ``argument``.

    Returns:
        The effects, or ``None`` when ``text`` names none.

    Raises:
        InputError: an item that is not ``key=value``, an unknown or repeated key, a value
            that is not a number (or not one per joint where allowed), or a value the record
            refuses (e.g. ``lag=-1``), each naming the item.
    """
    fields: dict[str, dict[str, Any]] = {}
    seen: set[str] = set()
    for item in (part.strip() for part in str(text).split(",")):
        if not item:
            continue
        key, sep, value = (part.strip() for part in item.partition("="))
        if not sep or not value:
            raise InputError(f"{option}: expected items key=value, got {item!r}", option)
        if key not in KEYS:
            raise InputError(
                f"{option}: unknown effect {key!r}; expected one of {', '.join(KEYS)}", option
            )
        if key in seen:
            raise InputError(f"{option}: {key} given twice", option)
        seen.add(key)
        part, name = KEYS[key]
        fields.setdefault(part, {})[name] = _value(option, key, value)
    if not fields:
        return None
    if "elasticity" in fields and "stiffness" not in fields["elasticity"]:
        raise InputError(
            f"{option}: gear_damping and motor_inertia need elasticity=K (the stiffness)", option
        )
    kwargs: dict[str, Any] = {}
    try:
        for part, values in fields.items():
            if part == "effects":
                kwargs["delay"] = int(values["delay"])
            else:
                kwargs[part] = _PARTS[part](**values)
        return Effects(**kwargs)
    except InputError as exc:
        raise InputError(f"{option}: {exc}", option) from None


def check_effects_text(text: Any, linear: bool = False, option: str = "effects") -> None:
    """Check a set-up's ``effects`` text (:func:`parse_effects`); ``linear``: its plant is the
    linear model, which takes none.

    Raises:
        InputError: ``text`` is not a string or not effects, or effects on a linear plant.
    """
    if not isinstance(text, str):
        raise InputError(
            f"{option}: expected a text such as 'friction=0.5,lag=0.005', got {text!r}", option
        )
    if parse_effects(text, option) is not None and linear:
        raise InputError(
            f"{option}: act on the nonlinear plant only; drop them or use plant='nonlinear'",
            option,
        )


def effects_options(text: str, option: str = "effects") -> RolloutOptions:
    """The :class:`~twolink_pin.sim.options.RolloutOptions` carrying the effects ``text``."""
    return RolloutOptions(effects=parse_effects(text, option))
