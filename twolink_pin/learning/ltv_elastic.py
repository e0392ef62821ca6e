r"""LTV models of an arm with elastic joints, and with the tool position as the output.

Elastic joints (:class:`~twolink_pin.sim.effects.JointElasticity`, Spong's model) linearised
along a trial: the state is :math:`x = (q, v, \theta, \omega)` (link, motor), the input the
motor torque. With the rigid arm's Jacobians :math:`\partial\ddot q/\partial q`,
:math:`\partial\ddot q/\partial v` (damping included) and :math:`M^{-1}` at the sample,

.. math::
    A^c = \begin{bmatrix}
        0 & I & 0 & 0 \\
        \partial_q\ddot q - M^{-1}K & \partial_v\ddot q - M^{-1}D_e & M^{-1}K & M^{-1}D_e \\
        0 & 0 & 0 & I \\
        B^{-1}K & B^{-1}D_e & -B^{-1}K & -B^{-1}D_e \end{bmatrix}, \qquad
    B^c = \begin{bmatrix} 0 \\ 0 \\ 0 \\ B^{-1} \end{bmatrix},

discretised as the simulation's RK4 does (:func:`~twolink_pin.learning.ltv.discretize_rk4`);
the PD loop acts on the motor states :math:`(\theta, \omega)` (sampled: after discretisation;
continuous: before). The output is the motor encoders :math:`C = [0\;0\;I\;0]`.

Compiled (``method="numba"``, the default) in one pass per trial
(:mod:`twolink_pin.sim._kernels.elastic_ltv_numba`: the rigid derivatives, these matrices, RK4's
map and the sampled PD loop, sample by sample).

Tool position as output (:func:`tool_output`): :math:`\delta y_t = J_t\,\delta q_t`, the link
side's frame Jacobian (position rows, world-aligned) at the sample, a per-sample output matrix
:math:`C_t = [J_t\; 0]` on the same state (the compiled norm-optimal step takes one per sample).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from twolink_pin.learning.ltv import (
    LTVModel,
    _packed,
    _trajectory,
    discretize_rk4,
    linearize_along,
)
from twolink_pin.sim.effects import JointElasticity, per_joint
from twolink_pin.sim.records import FeedbackMode

FloatArray = NDArray[np.float64]


def elastic_ltv(
    model: Any,
    q: ArrayLike,
    v: ArrayLike,
    tau: ArrayLike,
    dt: float,
    elasticity: JointElasticity,
    *,
    feedback: FloatArray | None = None,
    feedback_mode: FeedbackMode = "sampled",
    damping: ArrayLike | None = None,
    substeps: int = 1,
    method: Literal["numba", "numpy"] = "numba",
) -> LTVModel:
    """The closed-loop LTV model of an elastic-joint arm along a trial, motor torque in,
    motor encoders out (the module's equations).

    Args:
        model: the model arm's ``pinocchio.Model`` (or an :class:`~twolink_pin.Arm`).
        q: link positions at the samples ``(N, nv)`` [rad] (where the rigid part is linearised).
        v: link velocities ``(N, nv)`` [rad/s].
        tau: torques on the link ``(N, nv)`` [N m] (the spring's).
        dt: sample time [s].
        elasticity: the joints' stiffness, gear damping and motor inertia the model assumes.
        feedback: the PD matrix ``(nv, 2 nv)`` on the motor position and velocity, or ``None``.
        feedback_mode: ``"sampled"`` or ``"continuous"``.
        damping: the link side's viscous damping; default the arm's.
        substeps: RK4 steps per sample.
        method: ``"numba"`` (the compiled one-pass linearisation and discretisation of
            :mod:`twolink_pin.sim._kernels.elastic_ltv_numba`, for sampled feedback or none and
            a model the compiled kernels take; else the dense series) or ``"numpy"`` (the
            derivatives, then the dense series of
            :func:`~twolink_pin.learning.ltv.discretize_rk4`).

    Returns:
        The :class:`~twolink_pin.learning.ltv.LTVModel` with ``nx = 4 nv``.
    """
    qs, vs, taus, pin_model, d = _trajectory(model, q, v, tau, damping)
    n, nv = qs.shape
    k = per_joint("elasticity.stiffness", elasticity.stiffness, nv, positive=True)
    de = per_joint("elasticity.damping", elasticity.damping, nv)
    binv = 1.0 / per_joint("elasticity.motor_inertia", elasticity.motor_inertia, nv, positive=True)
    packed = None
    if method == "numba" and (feedback is None or feedback_mode == "sampled"):
        packed = _packed(pin_model, d, "auto")
    if packed is None:
        return _dense(pin_model, qs, vs, taus, dt, k, de, binv, feedback, feedback_mode, d,
                      substeps)  # fmt: skip
    from twolink_pin.sim._kernels.elastic_ltv_numba import elastic_along

    fb = np.zeros((nv, 2 * nv)) if feedback is None else np.ascontiguousarray(feedback)
    ad, bd = np.empty((n, 4 * nv, 4 * nv)), np.empty((n, 4 * nv, nv))
    elastic_along(packed.ints, packed.params, qs, vs, taus, d, k, de, binv, fb, float(dt),
                  int(substeps), ad, bd)  # fmt: skip
    c = np.zeros((nv, 4 * nv))
    c[:, 2 * nv : 3 * nv] = np.eye(nv)
    return LTVModel(A=ad, B=bd, C=c, dt=float(dt))


def _dense(
    model: Any, q: FloatArray, v: FloatArray, tau: FloatArray, dt: float, k: FloatArray,
    de: FloatArray, binv: FloatArray, feedback: FloatArray | None, feedback_mode: FeedbackMode,
    damping: FloatArray, substeps: int,
) -> LTVModel:  # fmt: skip
    """The module's matrices formed densely and discretised by the series."""
    a_r, b_r = linearize_along(model, q, v, tau, damping)
    n, nx2, nv = b_r.shape
    minv = b_r[:, nv:, :]
    c = np.zeros((nv, 4 * nv))
    c[:, nx2:nx2 + nv] = np.eye(nv)  # fmt: skip
    fb = None
    if feedback is not None:
        fb = np.zeros((nv, 4 * nv))
        fb[:, nx2:] = feedback
    a = np.zeros((n, 4 * nv, 4 * nv))
    a[:, :nx2, :nx2] = a_r
    a[:, nv:nx2, :nv] -= minv * k  # - M^-1 K (columns scaled)
    a[:, nv:nx2, nv:nx2] -= minv * de
    a[:, nv:nx2, nx2 : nx2 + nv] = minv * k
    a[:, nv:nx2, nx2 + nv :] = minv * de
    idx = np.arange(nv)
    a[:, nx2 + idx, nx2 + nv + idx] = 1.0
    a[:, nx2 + nv + idx, idx] = binv * k
    a[:, nx2 + nv + idx, nv + idx] = binv * de
    a[:, nx2 + nv + idx, nx2 + idx] = -binv * k
    a[:, nx2 + nv + idx, nx2 + nv + idx] = -binv * de
    b = np.zeros((n, 4 * nv, nv))
    b[:, nx2 + nv + idx, idx] = binv
    if fb is not None and feedback_mode == "continuous":
        a = a - b @ fb
    ad, bd = discretize_rk4(a, b, dt, substeps)
    if fb is not None and feedback_mode == "sampled":
        ad = ad - bd @ fb
    return LTVModel(A=ad, B=bd, C=c, dt=float(dt))


def frame_jacobians(model: Any, frame: str, q: ArrayLike) -> FloatArray:
    """The frame's position Jacobians ``(T, 3, nv)`` (world-aligned) at ``q`` ``(T, nq)``
    (compiled for the models the compiled kernels take, Pinocchio otherwise)."""
    from twolink_pin.task.ik import frame_along, frame_id

    fid = frame_id(model, frame)
    qs = np.asarray(q, dtype=float)
    compiled = frame_along(model, fid, qs, jacobians=True)
    if compiled is not None:
        return compiled[1]
    data = model.createData()
    out = np.empty((qs.shape[0], 3, model.nv))
    for t, qt in enumerate(qs):
        out[t] = pin.computeFrameJacobian(model, data, qt, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    return out


def tool_output(ltv: LTVModel, jacobians: ArrayLike) -> LTVModel:
    """``ltv`` with the tool position as its output (the module's per-sample output matrix).

    Args:
        ltv: a model whose state starts with the link positions ``q`` (``nv`` of them).
        jacobians: the tool's position Jacobians at the samples ``(N, 3, nv)`` (or more
            samples: the first ``N`` are used).

    Returns:
        The model with the same state and ``C_t = [J_t 0]`` ``(N, 3, nx)`` [m].
    """
    jac = np.asarray(jacobians, dtype=float)
    n, nv = ltv.n_samples, jac.shape[2]
    c = np.zeros((n, 3, ltv.nx))
    c[:, :, :nv] = jac[:n]
    return LTVModel(A=ltv.A, B=ltv.B, C=c, dt=ltv.dt)
