"""What a rollout does besides its everyday arguments: :class:`RolloutOptions` and its parts.

:func:`~twolink_pin.simulate`, :func:`~twolink_pin.simulate_batch` and
:class:`~twolink_pin.ArmPlant` take the arm, the input, the sample time, the initial state,
the feedback and its reference as arguments, plus one ``options=RolloutOptions(...)`` for the
rest; the per-call ``seed`` and ``on_divergence`` stay arguments of each entry point, because
their meaning and default differ between them (a seed per rollout, per batch or per stream of
trials; raise, flag or NaN). A record is frozen and checked when it is built (errors name the
field), so one can be shared by many rollouts::

    options = RolloutOptions(torque_limit=TorqueLimit([3.0, 2.0]), noise=Noise(position=1e-3))
    simulate(arm, U, dt, feedback=fb, reference=ref, options=options, seed=1)

The record groups what belongs together: the effects of the true arm beyond the rigid body
(friction, actuator lag, delay, encoder quantization, torque-rate limit, trial-to-trial
variation of the initial state and of a load) are one further part,
``effects=Effects(...)`` (:mod:`twolink_pin.sim.effects`), each of its parts ``None`` when
absent. Checks that need the arm's joint count run when a rollout is set up.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray, as_scalar
from twolink_pin.exceptions import InputError
from twolink_pin.sim.effects import Effects
from twolink_pin.sim.records import MAX_SPEED, Method, Noise

_METHODS = ("auto", "numba", "pinocchio")


def _positive_peak(value: Any) -> FloatArray:
    """A scalar or 1-D array of values > 0 (``inf`` allowed), or an :class:`InputError`."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.full((1, 1), np.nan)  # reported below like any other bad value
    size = f"{arr.shape[0]}" if arr.ndim == 1 else "nv"
    if arr.ndim > 1 or not np.all(arr > 0):
        raise InputError(
            f"torque_limit: expected a scalar or ({size},) of values > 0, got {value!r}",
            "torque_limit",
        )
    return arr


@dataclass(frozen=True)
class TorqueLimit:
    r"""The limit on the applied torque: :math:`|\tau_i| \le \tau_{max,i}` after the feedback.

    The command (feedforward plus feedback) is clipped to :math:`[-\tau_{max}, \tau_{max}]`
    before the process noise is added; the limit is the saturation of the actuator.

    Attributes:
        peak: :math:`\tau_{max}` [N m]: a scalar or one per joint, > 0 (``inf``: no limit on
            that joint).
    """

    peak: ArrayLike

    def __post_init__(self) -> None:
        _positive_peak(self.peak)

    def bounds(self, nv: int) -> tuple[FloatArray, FloatArray]:
        """``(lo, hi)`` clip bounds, each ``(nv,)`` [N m]; raises on a peak not of ``nv`` joints."""
        hi = _positive_peak(self.peak)
        hi = np.full(nv, float(hi)) if hi.ndim == 0 else hi
        if hi.shape != (nv,):
            raise InputError(
                f"torque_limit: expected a scalar or ({nv},) of values > 0, got {self.peak!r}",
                "torque_limit",
            )
        return -hi, hi


def _check_part(name: str, value: Any, kind: type) -> None:
    if value is not None and not isinstance(value, kind):
        raise InputError(
            f"{name}: expected a {kind.__name__}, got {type(value).__name__}", name
        )  # fmt: skip


#: the most RK4 steps per sample (a step of dt / 1000 is far below any arm's time scale)
MAX_SUBSTEPS = 1000


@dataclass(frozen=True)
class RolloutOptions:
    """How a rollout runs, besides its arm, input, initial state, feedback and reference.

    Attributes:
        torque_limit: the actuator's torque limit, or ``None`` for none.
        noise: process and measurement noise deviations, or ``None`` for none; drawn from the
            entry point's ``seed``.
        substeps: RK4 steps per sample, an integer from 1 to :data:`MAX_SUBSTEPS`.
        max_speed: joint speed [rad/s] (or [m/s]) past which a rollout has diverged, > 0
            (``inf`` keeps only the finiteness check).
        method: ``"auto"`` (compiled when the model allows, else Pinocchio), ``"numba"`` (the
            compiled kernel, or an error) or ``"pinocchio"`` (the reference Python RK4 over
            ``pin.aba``).
        strict: raise, instead of warning, when the reference starts away from ``q0``.
        effects: friction, actuator lag, delay, quantization, torque-rate limit and
            trial-to-trial variation of the true arm (an :class:`~twolink_pin.sim.effects.
            Effects`), or ``None`` for the rigid body; random parts draw from the entry
            point's ``seed`` after the noise.

    Raises:
        InputError: a bad field, named in the message and in ``.argument``.
    """

    torque_limit: TorqueLimit | None = None
    noise: Noise | None = None
    substeps: int = 1
    max_speed: float = MAX_SPEED
    method: Method = "auto"
    strict: bool = False
    effects: Effects | None = None

    def __post_init__(self) -> None:
        _check_part("torque_limit", self.torque_limit, TorqueLimit)
        _check_part("noise", self.noise, Noise)
        _check_part("effects", self.effects, Effects)
        steps = self.substeps
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise InputError(f"substeps: expected an integer >= 1, got {steps!r}", "substeps")
        if steps > MAX_SUBSTEPS:  # 10^7 ran for a minute on a 2-sample input
            raise InputError(
                f"substeps: expected an integer from 1 to {MAX_SUBSTEPS}, got {steps!r}", "substeps"
            )
        object.__setattr__(self, "substeps", int(steps))
        if not isinstance(self.strict, (bool, np.bool_)):
            raise InputError(f"strict: expected True or False, got {self.strict!r}", "strict")
        speed_is_inf = isinstance(self.max_speed, (float, np.floating)) and self.max_speed == np.inf
        if not speed_is_inf:
            try:
                speed = as_scalar("max_speed", self.max_speed, low=0.0, strict=True)
            except InputError as exc:  # as_scalar's errors do not carry the argument's name
                raise InputError(str(exc), "max_speed") from None
            object.__setattr__(self, "max_speed", speed)
        if self.method not in _METHODS:
            raise InputError(
                f"method: expected 'auto', 'numba' or 'pinocchio', got {self.method!r}", "method"
            )


def as_options(options: Any) -> RolloutOptions:
    """``options`` itself, the defaults for ``None``, or an :class:`InputError` naming it."""
    if options is None:
        return DEFAULT
    if not isinstance(options, RolloutOptions):
        raise InputError(
            f"options: expected a RolloutOptions, got {type(options).__name__}", "options"
        )
    return options


#: the options of a rollout given none
DEFAULT = RolloutOptions()
