"""The data records of a rollout: :class:`PDFeedback`, :class:`Noise`, :class:`SimResult`,
and the checks they share with :mod:`~twolink_pin.sim.rollout` and :mod:`~twolink_pin.sim.batch`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin._validation import FloatArray, as_seed, check_finite
from twolink_pin.exceptions import InputError

FeedbackMode = Literal["sampled", "continuous"]
Method = Literal["auto", "numba", "pinocchio"]
OnDivergence = Literal["raise", "flag"]

#: default bound on every joint speed [rad/s] (or [m/s]) past which a rollout has diverged
MAX_SPEED = 1e3


def check_seed(seed: Any, name: str = "seed") -> None:
    """Raise :class:`InputError` naming ``name`` unless numpy accepts ``seed`` as a noise seed.

    Accepted: ``None``, an integer >= 0, a ``SeedSequence`` or a ``Generator``
    (:func:`~twolink_pin._validation.as_seed` with ``streams=True``).
    """
    as_seed(name, seed, streams=True)


def check_on_divergence(value: str, allowed: tuple[str, ...]) -> None:
    """Raise :class:`InputError` unless ``on_divergence`` is one of ``allowed``."""
    if value not in allowed:
        expected = " or ".join(repr(a) for a in allowed)
        raise InputError(
            f"on_divergence: expected {expected}, got {value!r}", "on_divergence"
        )  # fmt: skip


def _gain(name: str, value: ArrayLike, nv: int) -> FloatArray:
    """A scalar or ``(nv,)`` non-negative gain as a ``(nv,)`` array."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    if arr.shape != (nv,):
        raise InputError(
            f"{name}: expected a scalar or shape ({nv},), got shape {arr.shape}", name.split(".")[0]
        )
    check_finite(name, arr)
    if np.any(arr < 0):
        raise InputError(f"{name}: expected values >= 0, got {arr}", name.split(".")[0])
    return arr


def _check_gain_values(name: str, value: ArrayLike) -> None:
    """A scalar or 1-D array of finite values >= 0 (the joint count is checked later)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"{name}: expected a number or one per joint, got {value!r}", name
        ) from None
    if arr.ndim > 1:
        raise InputError(f"{name}: expected a scalar or shape (nv,), got shape {arr.shape}", name)
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError(f"{name}: expected finite values >= 0, got {value!r}", name)


@dataclass(frozen=True)
class PDFeedback:
    r"""Joint-space PD feedback :math:`K_p (r - \tilde q) + K_d (\dot r - \tilde v)` in the loop.

    Attributes:
        kp: proportional gains [N m/rad]: a scalar or one per joint.
        kd: derivative gains [N m s/rad]: a scalar or one per joint.
        mode: ``"sampled"`` (a digital controller: evaluated at each sample and held over it) or
            ``"continuous"`` (evaluated on the state at every RK4 stage; the reference is still
            held over the sample).
    """

    kp: ArrayLike
    kd: ArrayLike = 0.0
    mode: FeedbackMode = "sampled"

    def __post_init__(self) -> None:
        if self.mode not in ("sampled", "continuous"):
            raise InputError(
                f"feedback.mode: expected 'sampled' or 'continuous', got {self.mode!r}", "feedback"
            )
        _check_gain_values("kp", self.kp)
        _check_gain_values("kd", self.kd)

    def gains(self, nv: int) -> tuple[FloatArray, FloatArray]:
        """``(kp, kd)`` as ``(nv,)`` arrays; raises :class:`InputError` on bad gains."""
        return _gain("feedback.kp", self.kp, nv), _gain("feedback.kd", self.kd, nv)


#: largest noise deviation accepted [N m], [rad] or [rad/s]: standard normals times more
#: than this can overflow a float
NOISE_MAX = 1e100


@dataclass(frozen=True)
class Noise:
    """Gaussian noise standard deviations; a scalar or one per joint each.

    Per trial the draws are, in this order, from one ``numpy.random.Generator``: process noise
    ``(N, nv)``, position noise ``(N+1, nv)``, velocity noise ``(N+1, nv)`` (standard normal
    times the deviation; a zero deviation still draws, so streams do not shift).

    Attributes:
        process: torque disturbance added to the applied torque, held over a sample [N m].
        position: measurement noise on the joint positions [rad].
        velocity: measurement noise on the joint velocities [rad/s].
    """

    process: ArrayLike = 0.0
    position: ArrayLike = 0.0
    velocity: ArrayLike = 0.0

    def __post_init__(self) -> None:
        for name in ("process", "position", "velocity"):
            value = getattr(self, name)
            _check_gain_values(name, value)
            if np.any(np.asarray(value, dtype=float) > NOISE_MAX):  # draws would overflow
                raise InputError(
                    f"{name}: expected deviations <= {NOISE_MAX:g}, got {value!r}", name
                )

    def draw(
        self, rng: np.random.Generator, n_samples: int, nv: int
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(w (N, nv), n_q (N+1, nv), n_v (N+1, nv))`` drawn from ``rng``."""
        sw = _gain("noise.process", self.process, nv)
        sq = _gain("noise.position", self.position, nv)
        sv = _gain("noise.velocity", self.velocity, nv)
        w = rng.standard_normal((n_samples, nv)) * sw
        nq = rng.standard_normal((n_samples + 1, nv)) * sq
        nvel = rng.standard_normal((n_samples + 1, nv)) * sv
        return w, nq, nvel


@dataclass(frozen=True, eq=False)
class SimResult:
    """A rollout (or, from :func:`~twolink_pin.simulate_batch`, B of them: leading axis B).

    Attributes:
        t: sample times ``(N+1,)`` [s].
        q: joint positions ``(N+1, nq)`` [rad], or ``(B, N+1, nq)``.
        v: joint velocities ``(N+1, nv)`` [rad/s], or ``(B, N+1, nv)``.
        tau: applied torque of each sample ``(N, nv)`` [N m] (feedforward + feedback after the
            limits, without process noise; in continuous feedback mode, at the sample's start;
            with an actuator delay or lag the torque the actuator gives at the sample's start,
            without load or friction).
        q_meas: measured positions ``q + n_q`` (equal to ``q`` without noise) [rad].
        v_meas: measured velocities ``v + n_v`` [rad/s].
        status: ``"ok"`` or ``"diverged"``; for a batch, a tuple of one per trial.
        diverged_at: index of the first invalid sample (``None`` if none); a tuple for a batch.
            From it on, ``q`` and ``v`` hold the last valid sample and ``tau`` is zero.
        method: ``"numba"`` or ``"pinocchio"``, the path that computed it.
        dt: sample time [s].
        tau_cmd: commanded torque of each sample ``(N, nv)`` [N m], after the amplitude and
            rate limits and before the delay and the lag (equal to ``tau`` without them), or
            ``None`` (a result made by hand).
        q_motor: motor-side positions ``(N+1, nv)`` [rad] with elastic joints
            (:class:`~twolink_pin.sim.effects.JointElasticity`; ``q`` is then the link side
            and ``q_meas`` the motor encoders'), else ``None``.
        v_motor: motor-side velocities ``(N+1, nv)`` [rad/s], as ``q_motor``.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    tau: FloatArray
    q_meas: FloatArray
    v_meas: FloatArray
    status: str | tuple[str, ...]
    diverged_at: int | tuple[int | None, ...] | None
    method: str
    dt: float
    tau_cmd: FloatArray | None = None
    q_motor: FloatArray | None = None
    v_motor: FloatArray | None = None

    @property
    def n_samples(self) -> int:
        """Number of input samples N."""
        return int(self.tau.shape[-2])

    @property
    def batch_size(self) -> int | None:
        """B for a batch result, ``None`` for a single rollout."""
        return None if self.q.ndim == 2 else int(self.q.shape[0])

    @property
    def diverged_mask(self) -> NDArray[np.bool_]:
        """``True`` per diverged trial: shape ``()`` for one rollout, ``(B,)`` for a batch."""
        status = self.status if isinstance(self.status, tuple) else (self.status,)
        mask = np.array([s == "diverged" for s in status])
        return mask if self.batch_size is not None else mask.reshape(())

    @property
    def diverged(self) -> bool:
        """Whether the rollout (any trial of a batch) diverged."""
        return bool(np.any(self.diverged_mask))

    def trial(self, b: int) -> SimResult:
        """Trial ``b`` of a batch result, as a single-rollout result."""
        if self.batch_size is None:
            raise InputError("b: this result is a single rollout, not a batch", "b")
        if not -self.batch_size <= b < self.batch_size:
            raise InputError(f"b: expected an index in [0, {self.batch_size}), got {b}", "b")
        assert isinstance(self.status, tuple) and isinstance(self.diverged_at, tuple)
        return SimResult(
            t=self.t, q=self.q[b], v=self.v[b], tau=self.tau[b], q_meas=self.q_meas[b],
            v_meas=self.v_meas[b], status=self.status[b], diverged_at=self.diverged_at[b],
            method=self.method, dt=self.dt,
            tau_cmd=None if self.tau_cmd is None else self.tau_cmd[b],
            q_motor=None if self.q_motor is None else self.q_motor[b],
            v_motor=None if self.v_motor is None else self.v_motor[b],
        )  # fmt: skip
