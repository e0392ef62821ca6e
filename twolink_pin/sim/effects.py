r"""Effects of the true arm beyond the rigid body: :class:`Effects` and its parts.

Each part is a frozen record, ``None`` (or ``delay=0``) when absent, checked when it is built
(errors name the field, e.g. ``friction.coulomb``); per-joint values are a scalar or one per
joint, checked against the arm's joint count when a rollout is set up. They go into
``RolloutOptions(effects=Effects(...))`` and act alike in the compiled kernel and the Pinocchio
fallback, on any arm::

    Effects(friction=Friction(coulomb=0.5), lag=ActuatorLag(5e-3), delay=1)

One sample :math:`k` of a rollout with every effect (``docs/effects.md`` has the details):

.. math::
    \tilde q_k &= Q(q_k + n^q_k), \qquad
    c_k = \operatorname{rate}\big(\operatorname{clip}(u_k + K_p (r_k - \tilde q_k)
        + K_d (\dot r_k - \tilde v_k))\big), \\
    \dot\tau_a &= (c_{k-d} - \tau_a) / T_a, \qquad
    M(q)\ddot q + b(q, \dot q) = \tau_a + w_k + \ell_k + \tau_f(\dot q) - D \dot q,

with the encoder quantizer :math:`Q`, the commanded torque :math:`c_k` (amplitude, then rate
limit), the transport delay :math:`d`, the actuator lag :math:`T_a`, process noise :math:`w_k`,
the load torque :math:`\ell_k` and the friction :math:`\tau_f` of the true velocity.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError

#: default smoothing velocity of the friction's sign [rad/s]
SMOOTHING = 0.05
#: default Stribeck velocity [rad/s]
STRIBECK_VELOCITY = 0.1


def _values(name: str, value: Any, *, positive: bool = False, inf: bool = False) -> FloatArray:
    """A scalar or 1-D array of finite values >= 0 (> 0 with ``positive``; ``inf`` allowed)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.full((1, 1), np.nan)  # reported below like any other bad value
    low_ok = np.all(arr > 0) if positive else np.all(arr >= 0)
    finite_ok = np.all(np.isfinite(arr) | (inf & (arr == np.inf)))
    if arr.ndim > 1 or not (low_ok and finite_ok):
        what = "> 0" if positive else ">= 0"
        raise InputError(
            f"{name}: expected a scalar or (nv,) of finite values {what}"
            f"{' (inf allowed)' if inf else ''}, got {value!r}",
            name,
        )
    return arr


def per_joint(name: str, value: Any, nv: int, **kwargs: bool) -> FloatArray:
    """``value`` (checked as at construction) as a ``(nv,)`` array, or an error naming it."""
    arr = _values(name, value, **kwargs)
    if arr.ndim == 0:
        return np.full(nv, float(arr))
    if arr.shape != (nv,):
        raise InputError(
            f"{name}: expected a scalar or ({nv},) (one per joint), got {value!r}", name
        )
    return arr


@dataclass(frozen=True)
class Friction:
    r"""Joint friction: Coulomb + viscous with a smooth Stribeck curve, on the true velocity.

    .. math::
        \tau_f(v) = -\big(F_c + (F_s - F_c)\, e^{-(v / v_s)^2}\big)
            \tanh(v / v_\varepsilon) - F_v\, v

    It opposes the motion (:math:`\tau_f v \le 0`) and :math:`|\tau_f| \le F_s + F_v |v|`;
    it is evaluated at every RK4 stage on the stage's velocity (not the measured one). The
    smoothing :math:`v_\varepsilon` makes it stiff near :math:`v = 0` (slope
    :math:`F_s / v_\varepsilon`): explicit RK4 stays stable while
    :math:`h F_s / (v_\varepsilon\, \lambda_{min}(M)) \lesssim 2.8`, :math:`h` the RK4 step;
    a smaller :math:`v_\varepsilon` needs more ``substeps`` (the rollout warns).

    Attributes:
        coulomb: :math:`F_c` [N m] (or [N] on a prismatic joint), >= 0.
        static: :math:`F_s \ge F_c` [N m], the breakaway level; default :math:`F_c` (no
            Stribeck dip).
        stribeck_velocity: :math:`v_s` [rad/s], > 0.
        viscous: :math:`F_v` [N m s/rad], >= 0 (on top of the arm's own damping).
        smoothing: :math:`v_\varepsilon` [rad/s], > 0.
    """

    coulomb: ArrayLike = 0.0
    static: ArrayLike | None = None
    stribeck_velocity: ArrayLike = STRIBECK_VELOCITY
    viscous: ArrayLike = 0.0
    smoothing: ArrayLike = SMOOTHING

    def __post_init__(self) -> None:
        fc = _values("friction.coulomb", self.coulomb)
        if self.static is not None:
            fs = _values("friction.static", self.static)
            try:
                below = bool(np.any(fs < fc))
            except ValueError:  # shapes that do not broadcast: checked against the arm
                below = False
            if below:
                raise InputError(
                    f"friction.static: expected values >= friction.coulomb, got {self.static!r} "
                    f"< {self.coulomb!r}",
                    "friction.static",
                )
        _values("friction.stribeck_velocity", self.stribeck_velocity, positive=True)
        _values("friction.viscous", self.viscous)
        _values("friction.smoothing", self.smoothing, positive=True)

    def columns(self, nv: int) -> tuple[FloatArray, ...]:
        """``(F_c, F_s - F_c, 1/v_s, 1/v_eps, F_v)``, each ``(nv,)``, for the kernels' table."""
        fc = per_joint("friction.coulomb", self.coulomb, nv)
        fs = fc if self.static is None else per_joint("friction.static", self.static, nv)
        if np.any(fs < fc):
            raise InputError(
                f"friction.static: expected values >= friction.coulomb, got {fs} < {fc}",
                "friction.static",
            )
        vs = per_joint("friction.stribeck_velocity", self.stribeck_velocity, nv, positive=True)
        veps = per_joint("friction.smoothing", self.smoothing, nv, positive=True)
        fv = per_joint("friction.viscous", self.viscous, nv)
        return fc, fs - fc, 1.0 / vs, 1.0 / veps, fv

    def torque(self, v: ArrayLike, nv: int) -> FloatArray:
        """:math:`\\tau_f(v)` [N m] for velocities ``v`` ``(..., nv)`` [rad/s] (the kernels')."""
        fc, dfs, inv_vs, inv_eps, fv = self.columns(nv)
        v = np.asarray(v, dtype=float)
        x = v * inv_vs
        return np.asarray(-(fc + dfs * np.exp(-(x * x))) * np.tanh(v * inv_eps) - fv * v)


@dataclass(frozen=True)
class ActuatorLag:
    r"""A first-order actuator: the applied torque follows the command,
    :math:`\dot\tau_a = (c - \tau_a) / T_a`.

    The lag state is integrated with the arm in the RK4 state (the command held over the
    sample, or re-evaluated per stage with continuous feedback); it starts at the torque
    before the trial, the gravity torque :math:`G(q_0)` holding the arm at rest where the
    trial starts. RK4 needs :math:`T_a \ge h`.

    Attributes:
        time_constant: :math:`T_a` [s], >= 0, a scalar or one per joint (0: no lag there).
    """

    time_constant: ArrayLike

    def __post_init__(self) -> None:
        _values("lag.time_constant", self.time_constant)


@dataclass(frozen=True)
class Quantization:
    r"""An encoder on each joint: the *measured* position is quantized,
    :math:`\tilde q = \Delta \lfloor (q + n^q) / \Delta + 1/2 \rfloor`.

    The PD feedback and the outputs (``SimResult.q_meas``) see :math:`\tilde q`; the step is
    :math:`\Delta = 2\pi / \text{counts}` [rad] on a revolute joint and
    :math:`1 / \text{counts}` [m] on a prismatic one. Needs ``nq == nv`` (no continuous or
    free joints).

    Attributes:
        counts: counts per revolution (per metre on a prismatic joint), > 0, a scalar or one
            per joint (``inf``: not quantized).
    """

    counts: ArrayLike

    def __post_init__(self) -> None:
        _values("quantization.counts", self.counts, positive=True, inf=True)


@dataclass(frozen=True)
class TorqueRateLimit:
    r"""A slew-rate limit on the commanded torque, after the amplitude limit:
    :math:`|c_k - c_{k-1}| \le r\,\Delta t` on every sample (:math:`c_{-1}` is the torque
    before the trial, the gravity torque :math:`G(q_0)` holding the arm at its start).

    Needs a sampled controller (``PDFeedback(mode="sampled")`` or no feedback).

    Attributes:
        rate: :math:`r` [N m/s], > 0, a scalar or one per joint (``inf``: no limit there).
    """

    rate: ArrayLike

    def __post_init__(self) -> None:
        _values("torque_rate.rate", self.rate, positive=True, inf=True)


@dataclass(frozen=True)
class InitialStateVariation:
    r"""Trial-to-trial spread of the initial state: :math:`q_0 + \sigma_q \xi`,
    :math:`v_0 + \sigma_v \xi'` with fresh standard normals :math:`\xi, \xi'` per trial
    (drawn from the rollout's seed; positions in the tangent space when ``nq != nv``).

    Attributes:
        q_sigma: :math:`\sigma_q` [rad], >= 0, a scalar or one per joint.
        v_sigma: :math:`\sigma_v` [rad/s], >= 0, a scalar or one per joint.
    """

    q_sigma: ArrayLike = 0.0
    v_sigma: ArrayLike = 0.0

    def __post_init__(self) -> None:
        _values("initial_state.q_sigma", self.q_sigma)
        _values("initial_state.v_sigma", self.v_sigma)


@dataclass(frozen=True)
class LoadDisturbance:
    r"""A load torque on the joints, held over each sample: a repeating and a random part,

    .. math::
        \ell_k = P_k + A \sin(2\pi f t_k + \phi) + \eta_k, \qquad
        \eta_k = a\,\eta_{k-1} + \sqrt{1 - a^2}\,\sigma \xi_k,\quad
        a = e^{-\Delta t / T_c}, \quad \eta_0 = \sigma \xi_0.

    :math:`P` and the sinusoid are the same every trial (what ILC can learn); :math:`\eta` is
    drawn afresh per trial from the rollout's seed: Gaussian with deviation :math:`\sigma`,
    white for :math:`T_c = 0`, else low-pass (first order, time constant :math:`T_c`).

    Attributes:
        profile: :math:`P`: ``(N, nv)``, or constant ``(nv,)`` or a scalar [N m], or ``None``.
        amplitude: :math:`A` [N m], a scalar or one per joint.
        frequency: :math:`f` [Hz], >= 0.
        phase: :math:`\phi` [rad].
        sigma: :math:`\sigma` [N m], >= 0, a scalar or one per joint.
        correlation_time: :math:`T_c` [s], >= 0.
    """

    profile: ArrayLike | None = None
    amplitude: ArrayLike = 0.0
    frequency: ArrayLike = 0.0
    phase: ArrayLike = 0.0
    sigma: ArrayLike = 0.0
    correlation_time: float = 0.0

    def __post_init__(self) -> None:
        if self.profile is not None:
            try:
                prof = np.asarray(self.profile, dtype=float)
            except (TypeError, ValueError):
                prof = np.full((1, 1, 1), np.nan)
            if prof.ndim > 2 or not np.all(np.isfinite(prof)):
                raise InputError(
                    f"load.profile: expected finite values of shape (N, nv), (nv,) or (), got "
                    f"shape {prof.shape}",
                    "load.profile",
                )
        _values("load.amplitude", self.amplitude)
        _values("load.frequency", self.frequency)
        if np.ndim(self.phase) > 1 or not np.all(np.isfinite(np.asarray(self.phase, float))):
            raise InputError(
                f"load.phase: expected finite values, got {self.phase!r}", "load.phase"
            )
        _values("load.sigma", self.sigma)
        if np.ndim(self.correlation_time) != 0:
            raise InputError(
                f"load.correlation_time: expected a scalar >= 0 [s], got {self.correlation_time!r}",
                "load.correlation_time",
            )
        _values("load.correlation_time", self.correlation_time)


#: default motor-side (reflected rotor) inertia of an elastic joint [kg m^2]
MOTOR_INERTIA = 0.05


@dataclass(frozen=True)
class JointElasticity:
    r"""An elastic gear between motor and link (Spong's model): motor and link are separate
    states, the encoders and the PD loop sit on the motor side.

    .. math::
        M(q)\ddot q + b(q, \dot q) + D\dot q &= K (\theta - q) + D_e (\dot\theta - \dot q)
            + w + \ell, \\
        B \ddot\theta + K (\theta - q) + D_e (\dot\theta - \dot q) &= \tau_a
            + \tau_f(\dot\theta),

    with the link position :math:`q`, the motor position :math:`\theta` (on the link's scale,
    after the gear), the applied torque :math:`\tau_a` and the friction :math:`\tau_f` on the
    motor's velocity. A trial starts with the spring holding the arm at rest,
    :math:`\theta_0 = q_0 + K^{-1} G(q_0)`, :math:`\dot\theta_0 = \dot q_0`. The measured
    positions (``SimResult.q_meas``, what the PD loop sees) are the motor's; ``SimResult.q``
    is the link's, ``SimResult.q_motor`` the motor's. RK4 needs :math:`h \sqrt{K / B}` and
    :math:`h \sqrt{K / m}` below about 2.8 (:math:`m` the smallest link-side inertia); needs
    ``nq == nv``.

    Attributes:
        stiffness: :math:`K` [N m/rad] (or [N/m] on a prismatic joint), > 0, a scalar or one
            per joint.
        damping: :math:`D_e` [N m s/rad], >= 0, the gear's own damping.
        motor_inertia: :math:`B` [kg m^2] (or [kg]), > 0, the rotor inertia seen at the link.
    """

    stiffness: ArrayLike
    damping: ArrayLike = 0.0
    motor_inertia: ArrayLike = MOTOR_INERTIA

    def __post_init__(self) -> None:
        _values("elasticity.stiffness", self.stiffness, positive=True)
        _values("elasticity.damping", self.damping)
        _values("elasticity.motor_inertia", self.motor_inertia, positive=True)


def _check_part(name: str, value: Any, kind: type) -> None:
    if value is not None and not isinstance(value, kind):
        raise InputError(f"{name}: expected a {kind.__name__}, got {type(value).__name__}", name)


@dataclass(frozen=True)
class Effects:
    """What makes the true arm more than a rigid body; every part optional.

    Attributes:
        friction: joint friction (:class:`Friction`), or ``None``.
        lag: the actuator's first-order lag (:class:`ActuatorLag`), or ``None``.
        delay: transport delay of the commanded torque [samples], an integer >= 0: the
            command of sample ``k`` is applied from sample ``k + delay`` on (before that, the
            torque before the trial: the gravity torque :math:`G(q_0)` holding the arm at rest
            at its start). Needs a sampled controller.
        quantization: encoder quantization of the measured positions, or ``None``.
        torque_rate: slew-rate limit of the commanded torque, or ``None``.
        initial_state: trial-to-trial spread of the initial state, or ``None``.
        load: load-torque disturbance (repeating and random parts), or ``None``.
        elasticity: elastic joints (:class:`JointElasticity`: motor and link states, the
            encoders on the motor side), or ``None`` (rigid gears).

    Random parts draw from the entry point's ``seed``, after the noise, in the order
    ``initial_state`` (``nv`` positions, then ``nv`` velocities), ``load`` (``N x nv``).
    """

    friction: Friction | None = None
    lag: ActuatorLag | None = None
    delay: int = 0
    quantization: Quantization | None = None
    torque_rate: TorqueRateLimit | None = None
    initial_state: InitialStateVariation | None = None
    load: LoadDisturbance | None = None
    elasticity: JointElasticity | None = None

    def __post_init__(self) -> None:
        _check_part("elasticity", self.elasticity, JointElasticity)
        _check_part("friction", self.friction, Friction)
        _check_part("lag", self.lag, ActuatorLag)
        _check_part("quantization", self.quantization, Quantization)
        _check_part("torque_rate", self.torque_rate, TorqueRateLimit)
        _check_part("initial_state", self.initial_state, InitialStateVariation)
        _check_part("load", self.load, LoadDisturbance)
        d = self.delay
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 0:
            raise InputError(f"delay: expected an integer >= 0 [samples], got {d!r}", "delay")
        object.__setattr__(self, "delay", int(d))

    @property
    def random(self) -> bool:
        """Whether a part draws from the seed (initial-state spread or a load)."""
        return self.initial_state is not None or self.load is not None
