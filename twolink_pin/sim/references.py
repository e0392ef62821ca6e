r"""Joint-space references on the sample times :math:`t_j = j\,\Delta t`, :math:`j = 0 \dots N`.

A :class:`Reference` holds positions, velocities and accelerations at the ``N + 1`` sample times
of a rollout of ``N`` input samples (:func:`~twolink_pin.simulate` takes it as ``reference``);
:meth:`Reference.outputs` gives the ``(N, nq)`` slice an ILC run tracks. Constructors:

- :func:`step_reference`: the paper's step, :math:`r_j = q_0` before ``step_at`` and
  :math:`q_0 + a` from it on (velocities and accelerations zero);
- :func:`quintic_reference`: a smooth point-to-point move (minimum jerk), with
  :math:`s(\sigma) = 10\sigma^3 - 15\sigma^4 + 6\sigma^5` on :math:`\sigma \in [0, 1]`:

  .. math::
      r(t) = q_a + (q_b - q_a)\, s\!\left(\frac{t - t_0}{T}\right),

  at rest at both ends (zero velocity and acceleration);
- :func:`array_reference`: a user array (velocities and accelerations by second-order finite
  differences unless given).

Lengths: a reference made for ``N`` input samples has ``N + 1`` samples, :math:`t_0 \dots t_N`
(the rollout's states); build the plant with the same ``N`` (``ArmPlant(arm, dt, N,
reference=ref)``, or :meth:`ArmPlant.from_reference <twolink_pin.ArmPlant.from_reference>`,
which reads ``N`` and ``dt`` from it). :func:`ilc.run` knows nothing of robots and takes the
``(N, nq)`` array of the tracked outputs, so pass ``ref.outputs()`` (or the plant's
``output_reference``, which uses the plant's output offset)::

    ref = quintic_reference(q_start, q_goal, N=N, dt=dt)
    plant = ArmPlant.from_reference(arm, ref, feedback=PDFeedback(50.0, 5.0))
    result = ilc.run(plant, plant.output_reference, law)   # == ref.outputs() for offset 0

Every constructor takes what the reference is positionally (``step_reference(amplitude, q0)``,
``quintic_reference(q_start, q_goal)``, ``array_reference(q)``) and the time grid by keyword
only: ``N=`` (input samples) and ``dt=`` [s].

Every reference starts where it is told to; :func:`check_start` warns
(:class:`ReferenceWarning`), or raises with ``strict=True``, when it starts away from the arm's
initial state, since the first samples could then never be tracked.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray, as_matrix, as_scalar, as_vector
from twolink_pin.exceptions import InputError, ReferenceWarning


@dataclass(frozen=True, eq=False)
class Reference:
    """Positions, velocities and accelerations at ``t_j = j dt``, ``j = 0..N``.

    Attributes:
        q: positions ``(N+1, nq)`` [rad].
        v: velocities ``(N+1, nq)`` [rad/s].
        a: accelerations ``(N+1, nq)`` [rad/s^2].
        dt: sample time [s].
    """

    q: FloatArray
    v: FloatArray
    a: FloatArray
    dt: float

    @property
    def n_samples(self) -> int:
        """Input samples N of the rollout it is made for (``len(q) - 1``)."""
        return int(self.q.shape[0]) - 1

    @property
    def t(self) -> FloatArray:
        """Sample times ``(N+1,)`` [s]."""
        return np.arange(self.q.shape[0], dtype=np.float64) * self.dt

    def outputs(self, offset: int = 0) -> FloatArray:
        """The ``(N, nq)`` positions an ILC run tracks: rows ``offset .. N - 1 + offset``.

        Args:
            offset: 0 if output ``j`` is the state at ``t_j`` (as :class:`ilc.LinearPlant` and
                :class:`~twolink_pin.ArmPlant` by default), 1 if it is the state at ``t_{j+1}``.
        """
        if offset not in (0, 1):
            raise InputError(f"offset: expected 0 or 1, got {offset!r}", "offset")
        return np.array(self.q[offset : offset + self.n_samples], dtype=np.float64)


def _horizon(n: int, dt: float) -> tuple[int, float]:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"N: expected an integer >= 1, got {n!r}", "N")
    return int(n), as_scalar("dt", dt, low=0.0, strict=True)


def step_reference(
    amplitude: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    N: int,
    dt: float,
    step_at: int = 1,
) -> Reference:
    """The paper's step: ``q0`` before sample ``step_at``, ``q0 + amplitude`` from it on.

    Args:
        amplitude: step height per joint [rad], shape ``(nq,)`` (a scalar needs ``q0``).
        q0: the initial state [rad]; zeros by default.
        N: input samples (the reference has ``N + 1``).
        dt: sample time [s].
        step_at: first sample at the new value, in ``[0, N]``; the default 1 keeps ``r_0 = q0``.

    Returns:
        A :class:`Reference` with zero velocities and accelerations (the ideal step).
    """
    n, dt_ = _horizon(N, dt)
    amp = np.asarray(amplitude, dtype=float)
    if amp.ndim == 0:
        if q0 is None:
            raise InputError("amplitude: a scalar needs q0 to fix the joint count", "amplitude")
        amp = np.full(np.shape(q0), float(amp))
    amp = as_vector("amplitude", amp, amp.size)
    start = np.zeros(amp.size) if q0 is None else as_vector("q0", q0, amp.size)
    if isinstance(step_at, bool) or not isinstance(step_at, (int, np.integer)):
        raise InputError(f"step_at: expected an integer, got {step_at!r}", "step_at")
    if not 0 <= step_at <= n:
        raise InputError(f"step_at: expected a sample in [0, {n}], got {step_at}", "step_at")
    q = np.tile(start, (n + 1, 1))
    q[step_at:] += amp
    zeros = np.zeros_like(q)
    return Reference(q=q, v=zeros, a=zeros.copy(), dt=dt_)


def quintic_reference(
    q_start: ArrayLike,
    q_goal: ArrayLike,
    *,
    N: int,
    dt: float,
    t_start: float = 0.0,
    duration: float | None = None,
) -> Reference:
    """A minimum-jerk move from ``q_start`` to ``q_goal``, at rest before and after.

    Args:
        q_start: start configuration [rad], shape ``(nq,)``.
        q_goal: goal configuration [rad], shape ``(nq,)``.
        N: input samples (the reference has ``N + 1``).
        dt: sample time [s].
        t_start: time the move starts [s], >= 0.
        duration: length of the move [s], > 0; default the rest of the horizon.

    Returns:
        A :class:`Reference` with the analytic velocities and accelerations.
    """
    n, dt_ = _horizon(N, dt)
    qa = as_vector("q_start", q_start, np.size(q_start))
    qb = as_vector("q_goal", q_goal, qa.size)
    t0 = as_scalar("t_start", t_start, low=0.0)
    horizon = n * dt_
    if t0 >= horizon:
        raise InputError(f"t_start: expected < the horizon {horizon:g} s, got {t0:g}", "t_start")
    length = (
        horizon - t0 if duration is None else as_scalar("duration", duration, low=0.0, strict=True)
    )
    t = np.arange(n + 1) * dt_
    sigma = np.clip((t - t0) / length, 0.0, 1.0)[:, None]
    s = sigma**3 * (10.0 - 15.0 * sigma + 6.0 * sigma**2)
    ds = 30.0 * sigma**2 * (1.0 - sigma) ** 2 / length
    dds = 60.0 * sigma * (1.0 - sigma) * (1.0 - 2.0 * sigma) / length**2
    delta = qb - qa
    return Reference(q=qa + s * delta, v=ds * delta, a=dds * delta, dt=dt_)


def array_reference(
    q: ArrayLike, *, dt: float, v: ArrayLike | None = None, a: ArrayLike | None = None
) -> Reference:
    """Wrap user positions ``(N+1, nq)``; velocities/accelerations by finite differences if absent.

    Args:
        q: positions at ``t_j = j dt`` [rad], shape ``(N+1, nq)``, ``N + 1 >= 3``.
        dt: sample time [s].
        v: velocities [rad/s], same shape, or ``None`` for ``np.gradient`` of ``q``.
        a: accelerations [rad/s^2], same shape, or ``None`` for ``np.gradient`` of ``v``.

    Returns:
        A :class:`Reference`.
    """
    dt_ = as_scalar("dt", dt, low=0.0, strict=True)
    pos = as_matrix("q", q, (None, None)).copy()
    if pos.shape[0] < 3:
        raise InputError(f"q: expected at least 3 samples, got shape {pos.shape}", "q")
    vel = np.gradient(pos, dt_, axis=0, edge_order=2) if v is None else as_matrix("v", v, pos.shape)
    acc = np.gradient(vel, dt_, axis=0, edge_order=2) if a is None else as_matrix("a", a, pos.shape)
    return Reference(q=pos, v=np.array(vel), a=np.array(acc), dt=dt_)


def check_start(
    reference: Reference | ArrayLike,
    q0: ArrayLike,
    *,
    strict: bool = False,
    atol: float = 1e-9,
    stacklevel: int = 2,
) -> float:
    """How far [rad] the reference starts from ``q0``; warns (or raises) past ``atol``.

    Args:
        reference: a :class:`Reference` or positions ``(M, nq)``.
        q0: the initial positions [rad], shape ``(nq,)``.
        strict: raise :class:`InputError` instead of warning.
        atol: tolerance [rad].
        stacklevel: passed to :func:`warnings.warn`.

    Returns:
        ``max |reference[0] - q0|`` [rad].
    """
    first = np.asarray(getattr(reference, "q", reference), dtype=float)
    if first.ndim != 2:
        raise InputError(f"reference: expected shape (M, nq), got {first.shape}", "reference")
    start = as_vector("q0", q0, first.shape[1])
    gap = float(np.max(np.abs(first[0] - start)))
    if gap > atol:
        msg = (
            f"reference: starts {gap:.3g} rad away from the initial state (reference[0] = "
            f"{np.round(first[0], 6)}, q0 = {np.round(start, 6)})"
        )
        if strict:
            raise InputError(msg + "; strict=True", "reference")
        warnings.warn(msg + "; pass q0=reference[0], or strict=True", ReferenceWarning, stacklevel)
    return gap
