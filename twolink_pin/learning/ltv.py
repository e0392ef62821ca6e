r"""Linear time-varying (LTV) models of an arm along a trajectory, for model-based ILC.

Along one trial :math:`(q_t, v_t, \tau_t)`, :math:`t = 0 \dots N-1`, the arm's dynamics
:math:`\dot x = f(x, \tau)`, :math:`x = (q, v)`, are linearised once per sample with Pinocchio's
``computeABADerivatives`` (joint damping :math:`D` included: the ABA sees
:math:`\tau - D v`):

.. math::

    A^c_t = \begin{bmatrix} 0 & I \\ \partial\ddot q/\partial q &
            \partial\ddot q/\partial v - M^{-1} D \end{bmatrix}, \qquad
    B^c_t = \begin{bmatrix} 0 \\ M^{-1} \end{bmatrix}.

The ILC input is the *feedforward* torque; a PD loop :math:`\tau = u + K_p (r - q) +
K_d(\dot r - v)` runs inside each trial, so the model is the closed loop. With the feedback
evaluated inside the integrator (``feedback_mode="continuous"``), the closed-loop matrix is
:math:`A^c_t - B^c_t K` with :math:`K = [K_p \; K_d]`; with a sampled controller that holds its
torque over the sample (``"sampled"``) the feedback enters after discretisation.

Discretisation is what the simulation's fixed-step RK4 does to the linear system frozen over a
sample (input held: ZOH), :math:`h = \Delta t / s` with ``s`` sub-steps:

.. math::

    \Phi_h = \sum_{i=0}^{4} \frac{(h A)^i}{i!}, \qquad
    \Gamma_h = h \sum_{i=0}^{3} \frac{(h A)^i}{(i+1)!} B, \qquad
    A_t = \Phi_h^s, \quad B_t = \sum_{j<s} \Phi_h^j \Gamma_h.

Both steps run compiled (numba, :mod:`twolink_pin.sim._kernels.ltv_numba`) for the models the
compiled rollout takes (trees of revolute and prismatic joints), in one pass over the trial with
no Python per sample; other models, or ``method="pinocchio"``, take one
``pin.computeABADerivatives`` per sample and the NumPy discretisation. The two agree to
rounding (the tests hold them to 1e-12 of the largest entry).

The trial's outputs are the joint angles at the sample times, as :class:`ilc.Plant` and
:class:`~twolink_pin.ArmPlant` define them: :math:`y_t = C x_t`, :math:`C = [I\; 0]`, so input
:math:`t` first shows in :math:`y_{t+1}` and :math:`y_0` is fixed by the initial state.

A known actuator lag and transport delay (``lag=``, ``delay=``) extend the state
(:mod:`~twolink_pin.learning.ltv_actuator`); by default the model is the rigid arm alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilc.optimal_step import lifted_matrix
from twolink_pin._validation import as_choice, as_int, as_matrix, as_scalar
from twolink_pin.exceptions import InputError
from twolink_pin.model.arm_like import ArmOrModel, arm_parts
from twolink_pin.sim.records import FeedbackMode, Method

FloatArray = NDArray[np.float64]


def _packed(model: Any, damping: FloatArray, method: Method) -> Any:
    """The packed model for the compiled path, or ``None`` for the Pinocchio one."""
    as_choice("method", method, ("auto", "numba", "pinocchio"))
    if method == "pinocchio":
        return None
    from twolink_pin.sim._kernels.packed_model import pack_model, unsupported_reason

    packed = pack_model(model, damping)
    if packed is None and method == "numba":
        reason = unsupported_reason(model)
        raise InputError(f"method: 'numba' cannot take this model ({reason})", "method")
    return packed


@dataclass(frozen=True)
class LTVModel:
    r"""A discrete LTV model of one trial: :math:`x_{t+1} = A_t x_t + B_t u_t`,
    :math:`y_t = C x_t` (or :math:`C_t x_t`), :math:`x_0 = 0`.

    The model maps input *deviations* (changes of the feedforward) to output deviations.

    Attributes:
        A: state matrices, shape ``(N, nx, nx)``.
        B: input matrices, shape ``(N, nx, nu)``.
        C: output matrix, shape ``(ny, nx)``, or one per sample ``(N, ny, nx)``.
        dt: sample time [s].
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    dt: float

    @property
    def n_samples(self) -> int:
        """Number of samples ``N`` of the trial."""
        return int(self.A.shape[0])

    @property
    def nx(self) -> int:
        """State dimension."""
        return int(self.A.shape[1])

    @property
    def nu(self) -> int:
        """Input dimension."""
        return int(self.B.shape[2])

    @property
    def ny(self) -> int:
        """Output dimension."""
        return int(self.C.shape[-2])

    def response(self, du: ArrayLike) -> FloatArray:
        """The output deviation caused by an input deviation, from :math:`x_0 = 0`.

        Args:
            du: input deviation, shape ``(N, nu)`` [N m].

        Returns:
            Output deviation, shape ``(N, ny)`` [rad].
        """
        du = as_matrix("du", du, (self.n_samples, self.nu))
        x = np.zeros(self.nx)
        states = np.empty((self.n_samples, self.nx))
        for t in range(self.n_samples):
            states[t] = x
            x = self.A[t] @ x + self.B[t] @ du[t]
        if self.C.ndim == 3:
            return np.einsum("tij,tj->ti", self.C, states)
        return states @ self.C.T

    def lifted(self) -> FloatArray:
        r"""The lifted matrix :math:`G` with :math:`\mathrm{vec}(y) = G\, \mathrm{vec}(u)`.

        Rows are ``(t, output)`` pairs and columns ``(t, input)`` pairs, both time-major, so that
        ``(G @ du.ravel()).reshape(N, ny)`` equals :meth:`response`. Memory is
        :math:`O(N^2)`: meant for short horizons and tests; long horizons use the Riccati path
        (:func:`twolink_pin.learning.model_based.ltv_norm_optimal_step`).

        It is :func:`ilc.optimal_step.lifted_matrix` of the model (the lifted back end of
        :func:`ilc.norm_optimal_step`); :meth:`ilc.LinearPlant.lifted` builds the same matrix for
        a time-*invariant* model from its Markov parameters (a test holds them equal for
        constant matrices).

        Returns:
            Shape ``(N * ny, N * nu)``.
        """
        c = np.broadcast_to(self.C, (self.n_samples, *self.C.shape[-2:]))
        return lifted_matrix(self.A, self.B, c)


def _gain_vector(name: str, value: ArrayLike, n: int) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected a finite scalar or shape ({n},), got {value!r}", name)
    return arr


def feedback_matrix(kp: ArrayLike, kd: ArrayLike, nv: int) -> FloatArray:
    r"""The PD state-feedback matrix :math:`K = [\mathrm{diag}(K_p)\;\mathrm{diag}(K_d)]`.

    Args:
        kp: proportional gains [N m/rad], scalar or shape ``(nv,)``.
        kd: derivative gains [N m s/rad], scalar or shape ``(nv,)``.
        nv: number of joints.

    Returns:
        Shape ``(nv, 2 nv)``.
    """
    kp_v = _gain_vector("kp", kp, nv)
    kd_v = _gain_vector("kd", kd, nv)
    return np.hstack([np.diag(kp_v), np.diag(kd_v)])


def _nonzero_columns(k: FloatArray) -> NDArray[np.int64]:
    """Per row of ``k``, its nonzero columns, padded with -1 (``(rows, max count)``)."""
    nonzero = k != 0.0
    width = max(int(nonzero.sum(axis=1).max(initial=0)), 1)
    cols = np.full((k.shape[0], width), -1, dtype=np.int64)
    for r in range(k.shape[0]):
        idx = np.flatnonzero(nonzero[r])
        cols[r, : idx.size] = idx
    return cols


def _trajectory(
    arm: ArmOrModel, q: ArrayLike, v: ArrayLike, tau: ArrayLike, damping: ArrayLike | None
) -> tuple[FloatArray, FloatArray, FloatArray, Any, FloatArray]:
    """``(q, v, tau)`` checked and C-contiguous, the model and the damping."""
    model, arm_damping = arm_parts(arm)
    nv = int(model.nv)
    q = np.ascontiguousarray(as_matrix("q", q, (None, nv)))
    n = q.shape[0]
    v = np.ascontiguousarray(as_matrix("v", v, (n, nv)))
    tau = np.ascontiguousarray(as_matrix("tau", tau, (n, nv)))
    d = arm_damping if damping is None else np.asarray(damping, dtype=float).reshape(nv)
    return q, v, tau, model, np.ascontiguousarray(d, dtype=float)


def linearize_along(
    arm: ArmOrModel,
    q: ArrayLike,
    v: ArrayLike,
    tau: ArrayLike,
    damping: ArrayLike | None = None,
    *,
    method: Method = "auto",
) -> tuple[FloatArray, FloatArray]:
    r"""Continuous-time Jacobians :math:`(A^c_t, B^c_t)` of a Pinocchio model at each sample.

    Compiled (one pass, :mod:`twolink_pin.sim._kernels.aba_derivatives_numba`) when the model
    allows, else one ``computeABADerivatives`` per sample writing into preallocated stacks.

    Args:
        arm: an :class:`~twolink_pin.Arm` or a ``pinocchio.Model`` (nq == nv).
        q: joint angles, shape ``(N, nv)`` [rad].
        v: joint speeds, shape ``(N, nv)`` [rad/s].
        tau: applied joint torques, shape ``(N, nv)`` [N m] (before damping).
        damping: viscous joint damping [N m s/rad], shape ``(nv,)``; default the arm's.
        method: ``"auto"`` (compiled when the model allows), ``"numba"`` (compiled, or an
            error) or ``"pinocchio"`` (``computeABADerivatives`` per sample).

    Returns:
        ``A`` of shape ``(N, 2 nv, 2 nv)`` and ``B`` of shape ``(N, 2 nv, nv)``.
    """
    import pinocchio as pin

    q, v, tau, model, d = _trajectory(arm, q, v, tau, damping)
    n, nv = q.shape
    packed = _packed(model, d, method)
    if packed is not None:
        from twolink_pin.sim._kernels.aba_derivatives_numba import continuous_along

        a_c, b_c = np.zeros((n, 2 * nv, 2 * nv)), np.zeros((n, 2 * nv, nv))
        continuous_along(packed.ints, packed.params, q, v, tau, d, a_c, b_c)
        return a_c, b_c
    data = model.createData()
    tau_eff = tau - v * d
    a = np.zeros((n, 2 * nv, 2 * nv))
    b = np.zeros((n, 2 * nv, nv))
    a[:, :nv, nv:] = np.eye(nv)
    da_dq = a[:, nv:, :nv]
    da_dv = a[:, nv:, nv:]
    minv = b[:, nv:, :]
    aba_derivatives = pin.computeABADerivatives
    for t in range(n):
        dq, dv, mi = aba_derivatives(model, data, q[t], v[t], tau_eff[t])
        da_dq[t] = dq
        da_dv[t] = dv
        minv[t] = mi
    if np.any(d):
        da_dv -= minv * d  # - M^-1 D, D diagonal: scale the columns
    return a, b


def discretize_rk4(
    a: ArrayLike, b: ArrayLike, dt: float, substeps: int = 1
) -> tuple[FloatArray, FloatArray]:
    r"""RK4's one-sample map of the frozen linear systems :math:`\dot x = A^c x + B^c u`.

    Args:
        a: continuous state matrices, shape ``(N, nx, nx)`` [1/s].
        b: continuous input matrices, shape ``(N, nx, nu)``.
        dt: sample time [s]; the input is held over it.
        substeps: RK4 steps per sample.

    Returns:
        ``(A_d, B_d)`` of shapes ``(N, nx, nx)`` and ``(N, nx, nu)``.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    dt = as_scalar("dt", dt, low=0.0, strict=True)
    substeps = as_int("substeps", substeps, minimum=1)
    h = dt / substeps
    eye = np.eye(a.shape[1])
    ha = h * a
    ha2 = ha @ ha
    ha3 = ha2 @ ha
    # Phi = I + hA + (hA)^2/2 + (hA)^3/6 + (hA)^4/24; Gamma = h (I + hA/2 + (hA)^2/6 + (hA)^3/24) B
    series = eye + ha / 2 + ha2 / 6 + ha3 / 24
    phi = eye + ha @ series
    gamma = h * (series @ b)
    ad, bd = phi, gamma
    for _ in range(substeps - 1):
        bd = phi @ bd + gamma
        ad = phi @ ad
    return ad, bd


def linearize_trial(
    arm: ArmOrModel,
    q: ArrayLike,
    v: ArrayLike,
    tau: ArrayLike,
    dt: float,
    *,
    feedback: FloatArray | None = None,
    feedback_mode: FeedbackMode = "sampled",
    saturated: NDArray[np.bool_] | None = None,
    damping: ArrayLike | None = None,
    substeps: int = 1,
    lag: ArrayLike | None = None,
    delay: int = 0,
    method: Method = "auto",
) -> LTVModel:
    r"""The closed-loop LTV model of a trial, from feedforward input to joint angles.

    Args:
        arm: the arm used for learning (an :class:`~twolink_pin.Arm` or a ``pinocchio.Model``),
            not necessarily the true arm.
        q: joint angles at the start of each sample, shape ``(N, nv)`` [rad].
        v: joint speeds at the start of each sample, shape ``(N, nv)`` [rad/s].
        tau: total applied torque at each sample (feedforward + feedback), ``(N, nv)`` [N m].
        dt: sample time [s].
        feedback: PD matrix :math:`K` of shape ``(nv, 2 nv)`` (see :func:`feedback_matrix`), or
            ``None`` for open loop.
        feedback_mode: ``"continuous"`` if the PD law is evaluated inside the integrator,
            ``"sampled"`` (default, as :class:`~twolink_pin.PDFeedback`) if its torque is held over
            each sample.
        saturated: ``(N, nv)`` mask of torques clipped at a limit (their derivative is zero).
        damping: joint damping [N m s/rad], default the arm's.
        substeps: RK4 steps per sample in the simulation.
        lag: the actuator's first-order lag the model assumes, time constants [s] (a scalar or
            ``(nv,)``; 0 on a joint: none), or ``None``; ``tau`` is then the lag's torque.
        delay: the transport delay of the command the model assumes [samples], >= 0 (sampled
            feedback or none).
        method: ``"auto"`` (compiled when the model allows: one pass of
            :mod:`twolink_pin.sim._kernels.ltv_numba`), ``"numba"`` (compiled, or an error) or
            ``"pinocchio"`` (``computeABADerivatives`` per sample and NumPy).

    Returns:
        The :class:`LTVModel` with ``C = [I 0]`` (zeros on the lag and delay states).
    """
    from twolink_pin.learning import ltv_actuator as act

    as_choice("feedback_mode", feedback_mode, ("continuous", "sampled"))
    delay = act.check_delay(delay)
    if delay and feedback is not None and feedback_mode == "continuous":
        raise InputError("delay: a delayed command needs feedback_mode='sampled'", "delay")
    q, v, tau, model, d = _trajectory(arm, q, v, tau, damping)
    n, nv = q.shape
    if feedback is not None:
        feedback = as_matrix("feedback", feedback, (nv, 2 * nv))
    mask = None if saturated is None else np.asarray(saturated, dtype=bool)
    if mask is not None and mask.shape != (n, nv):
        raise InputError(f"saturated: expected shape ({n}, {nv}), got {mask.shape}", "saturated")
    lags = act.lag_constants(lag, nv)
    if lags is None and not delay:  # the compiled pass knows the rigid arm only
        packed = _packed(model, d, method)
        if packed is not None:
            from twolink_pin.sim._kernels.ltv_numba import discrete_along

            dt = as_scalar("dt", dt, low=0.0, strict=True)
            substeps = as_int("substeps", substeps, minimum=1)
            keep = np.ones((n, nv)) if mask is None else (~mask).astype(float)
            fb = np.zeros((nv, 2 * nv)) if feedback is None else np.ascontiguousarray(feedback)
            ad, bd = np.empty((n, 2 * nv, 2 * nv)), np.empty((n, 2 * nv, nv))
            discrete_along(
                packed.ints, packed.params, q, v, tau, d, keep, fb, _nonzero_columns(fb),
                feedback_mode == "continuous", dt, substeps, ad, bd,
            )  # fmt: skip
            c = np.hstack([np.eye(nv), np.zeros((nv, nv))])
            return LTVModel(A=ad, B=bd, C=c, dt=float(dt))
    elif method == "numba":
        raise InputError(
            "method: the compiled linearisation has no actuator lag or delay; use method="
            "'auto' or 'pinocchio'",
            "method",
        )
    a, b = linearize_along(model, q, v, tau, d, method="pinocchio")
    if lags is not None:
        a, b = act.add_lag(a, b, lags)
    nx = a.shape[1]
    k = np.zeros((nv, nx)) if feedback is None else np.pad(feedback, ((0, 0), (0, nx - 2 * nv)))
    unsaturated = None if mask is None else ~mask
    if unsaturated is not None and not delay:
        b = b * unsaturated[:, None, :]
    if feedback is not None and feedback_mode == "continuous":
        a = a - b @ k
    ad, bd = discretize_rk4(a, b, dt, substeps)
    if delay:
        ad, bd = act.add_delay(ad, bd, k, delay, unsaturated)
    elif feedback is not None and feedback_mode == "sampled":
        ad = ad - bd @ k
    c = np.zeros((nv, ad.shape[1]))
    c[:, :nv] = np.eye(nv)
    return LTVModel(A=ad, B=bd, C=c, dt=float(dt))
