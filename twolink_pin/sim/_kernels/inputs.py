"""The packed inputs of a rollout kernel: :class:`KernelInputs`, :class:`KernelSettings`,
:class:`KernelOutputs`, and the column layout of the per-joint table.

Both kernels (:mod:`.rk4_numba`, compiled, and :mod:`.rk4_pinocchio`, the reference) take
these three named tuples (numba compiles named tuples of arrays and scalars), each array with
a leading trial axis ``B``; trial ``b`` of a kernel call reads row ``b`` of every array.

Per-joint parameters sit in one table ``joints`` of shape ``(B, nv, JOINT_FIELDS)``, a column
per parameter (:data:`KP`, :data:`KD`, :data:`TAU_LO`, :data:`TAU_HI`, then the effects of
:mod:`twolink_pin.sim.effects`: friction, lag, quantization, rate limit): a new per-joint effect
is a new column (and a larger :data:`JOINT_FIELDS`), not a new kernel argument. Scalars of the
whole call are :class:`KernelSettings`; which effects are on is its bit mask ``effects``
(:data:`FX_FRICTION` ...), so a rollout without effects takes the plain path. Only numpy is
imported here.
"""

from __future__ import annotations

from typing import Any, NamedTuple, TypeVar

import numpy as np
from numpy.typing import NDArray

#: columns of :attr:`KernelInputs.joints`: proportional gain [N m/rad], derivative gain
#: [N m s/rad], lower and upper clip bound of the applied torque [N m]
KP, KD, TAU_LO, TAU_HI = 0, 1, 2, 3
#: friction columns (:class:`~twolink_pin.sim.effects.Friction`): Coulomb level F_c [N m],
#: Stribeck excess F_s - F_c [N m], 1 / v_s [s/rad], 1 / v_eps [s/rad], viscous F_v [N m s/rad]
F_COULOMB, F_STRIBECK, F_INV_VS, F_INV_VEPS, F_VISCOUS = 4, 5, 6, 7, 8
#: 1 / T_a of the actuator lag [1/s] (0: no lag on the joint); encoder step [rad] (0: exact);
#: largest change of the command per sample, r dt [N m] (inf: no rate limit)
LAG_RATE, Q_STEP, DTAU_MAX = 9, 10, 11
#: elastic joint (:class:`~twolink_pin.sim.effects.JointElasticity`): stiffness K [N m/rad],
#: gear damping D_e [N m s/rad], 1 / motor inertia [1/(kg m^2)]
E_STIFFNESS, E_DAMPING, E_INV_INERTIA = 12, 13, 14
#: number of columns of :attr:`KernelInputs.joints`
JOINT_FIELDS = 15

#: bits of :attr:`KernelSettings.effects`: friction, actuator lag, quantization, rate limit,
#: elastic joints
FX_FRICTION, FX_LAG, FX_QUANTIZE, FX_RATE, FX_ELASTIC = 1, 2, 4, 8, 16

#: :attr:`KernelSettings.feedback` values: no feedback, sampled PD, PD at every RK4 stage
FB_NONE, FB_SAMPLED, FB_CONTINUOUS = 0, 1, 2

Array = NDArray[np.float64]


class KernelInputs(NamedTuple):
    """Every array a rollout reads; leading axis B (one row per trial), C-contiguous float64.

    Attributes:
        joints: per-joint parameters ``(B, nv, JOINT_FIELDS)`` (columns :data:`KP` ...).
        q0: initial positions ``(B, nq)`` [rad].
        v0: initial velocities ``(B, nv)`` [rad/s].
        u: feedforward torques ``(B, N, nv)`` [N m], held over each sample.
        q_ref: reference positions on ``t_0 .. t_{N-1}``, ``(B, N, nq)`` [rad].
        v_ref: reference velocities ``(B, N, nv)`` [rad/s].
        w: process noise (a torque disturbance) ``(B, N, nv)`` [N m].
        noise_q: position measurement noise ``(B, N+1, nv)`` [rad].
        noise_v: velocity measurement noise ``(B, N+1, nv)`` [rad/s].
        tau0: the actuator's torque before the trial ``(B, nv)`` [N m]: the delay buffer and
            the lag start there and the first rate-limited step counts from it (the gravity
            torque holding the arm at ``q0``, from :mod:`twolink_pin.sim.effect_inputs`).
        theta0: the motors' initial positions ``(B, nv)`` [rad] with elastic joints (their
            velocities start at ``v0``); ``(0, 0)`` without.
    """

    joints: Array
    q0: Array
    v0: Array
    u: Array
    q_ref: Array
    v_ref: Array
    w: Array
    noise_q: Array
    noise_v: Array
    tau0: Array
    theta0: Array = np.empty((0, 0))


class KernelSettings(NamedTuple):
    """The scalars of a kernel call, shared by its trials.

    Attributes:
        dt: sample time [s].
        substeps: RK4 steps per sample.
        feedback: :data:`FB_NONE`, :data:`FB_SAMPLED` or :data:`FB_CONTINUOUS`.
        max_speed: divergence bound on every joint speed [rad/s].
        delay: transport delay of the command [samples], >= 0.
        effects: bit mask of the per-joint effects on (:data:`FX_FRICTION` ...).
    """

    dt: float
    substeps: int
    feedback: int
    max_speed: float
    delay: int = 0
    effects: int = 0


class KernelOutputs(NamedTuple):
    """Preallocated results, filled by the kernel; leading axis B.

    Attributes:
        q: positions ``(B, N+1, nq)`` [rad].
        v: velocities ``(B, N+1, nv)`` [rad/s].
        tau: applied torque at the start of each sample ``(B, N, nv)`` [N m] (after the
            delay and the lag).
        status: int64 ``(B,)``: -1 for a valid rollout, else the first invalid sample.
        tau_cmd: commanded torque of each sample ``(B, N, nv)`` [N m] (after the amplitude
            and rate limits); a kernel given the empty default keeps it in a scratch array.
        q_motor: motor positions ``(B, N+1, nv)`` [rad] with elastic joints (else not
            written: the empty default).
        v_motor: motor velocities ``(B, N+1, nv)`` [rad/s], as ``q_motor``.
    """

    q: Array
    v: Array
    tau: Array
    status: NDArray[np.int64]
    tau_cmd: Array = np.empty((0, 0, 0))
    q_motor: Array = np.empty((0, 0, 0))
    v_motor: Array = np.empty((0, 0, 0))


_Packed = TypeVar("_Packed", KernelInputs, KernelOutputs)


def trials(x: _Packed, start: int, stop: int) -> _Packed:
    """Trials ``start:stop`` of every array of ``x`` (views, for a chunk of a batch)."""
    parts: list[Any] = [a[start:stop] for a in x]
    return type(x)(*parts)
