r"""Inverse kinematics along a tool path: :func:`solve_path` (damped least squares).

Sample by sample, starting from the previous solution (the first from ``q_start``), Newton
steps on the frame's task error

.. math::
    e = \begin{bmatrix} p_{ref} - p(q) \\ \log_3(R_{ref} R(q)^\top) \end{bmatrix}, \qquad
    \delta q = J^\top (J J^\top + \lambda^2 I)^{-1} e,

with :math:`J` the frame's Jacobian in the world-aligned frame (position rows only on arms of
fewer than 6 joints, or with ``orientation=False``; the orientation held at the start's when
the path gives none), until :math:`\lVert e \rVert <` ``tol``. The minimum-norm step keeps a
redundant arm (the Panda) near the previous sample, so the joint path is as smooth as the tool
path. ``docs/task-space.md`` compares it with ``pin-pink``'s differential IK on UR5 and Panda
paths (``benchmarks/bench_ik.py``): this solver reaches the path to the tolerance at every
sample where pink's velocity-level QP tracks it with a lag that shrinks only with its gain, and
it is faster; the library uses it.

Failures are one :class:`PathError` naming the sample, its time and the point: a point the
arm does not reach (the residual after ``max_iter`` steps), a singular configuration on the way
(the smallest singular value of :math:`J` below ``min_singular``), or a joint leaving its limits.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError
from twolink_pin.task.paths import ToolPath


class PathError(InputError):
    """A tool path the arm cannot follow; ``sample`` and ``point`` say where."""

    def __init__(self, message: str, sample: int, point: FloatArray) -> None:
        super().__init__(message, "path")
        self.sample = sample
        self.point = point


def frame_id(model: Any, frame: str) -> int:
    """The id of the frame ``frame`` of ``model``, or an :class:`InputError` listing some."""
    if not isinstance(frame, str) or not model.existFrame(frame):
        names = [f.name for f in model.frames][-8:]
        raise InputError(
            f"tool: no frame {frame!r} on the arm; expected one of its frames, e.g. "
            f"{', '.join(names)}",
            "tool",
        )
    return int(model.getFrameId(frame))


def tool_positions(model: Any, frame: str, q: ArrayLike) -> FloatArray:
    """The frame's world position ``(T, 3)`` [m] at the configurations ``q`` ``(T, nq)``
    (compiled, :mod:`twolink_pin.sim._kernels.frame_numba`, for the models the compiled
    kernels take; Pinocchio otherwise)."""
    fid = frame_id(model, frame)
    qs = np.asarray(q, dtype=float)
    compiled = frame_along(model, fid, qs, jacobians=False)
    if compiled is not None:
        return compiled[0]
    data = model.createData()
    out = np.empty((qs.shape[0], 3))
    for k, qk in enumerate(qs):
        pin.forwardKinematics(model, data, qk)
        out[k] = pin.updateFramePlacement(model, data, fid).translation
    return out


def frame_along(
    model: Any, fid: int, q: FloatArray, *, jacobians: bool
) -> tuple[FloatArray, FloatArray] | None:
    """Frame ``fid``'s world positions ``(T, 3)`` [m] and, with ``jacobians``, its
    world-aligned position Jacobians ``(T, 3, nv)`` (else ``(0, 3, nv)``) at ``q`` ``(T, nv)``,
    compiled; ``None`` for a model the compiled kernels do not take."""
    from twolink_pin.sim._kernels.packed_model import pack_model

    nv = int(model.nv)
    packed = pack_model(model, np.zeros(nv))
    if packed is None or q.ndim != 2 or q.shape[1] != nv:
        return None
    from twolink_pin.sim._kernels.frame_numba import frame_along as compiled

    frame = model.frames[fid]
    offset = np.ascontiguousarray(frame.placement.translation, dtype=float)
    qs = np.ascontiguousarray(q, dtype=float)
    points = np.empty((qs.shape[0], 3))
    jac = np.empty((qs.shape[0] if jacobians else 0, 3, nv))
    compiled(packed.ints, packed.params, qs, int(frame.parentJoint) - 1, offset, points, jac)
    return points, jac


def _where(path: ToolPath, k: int) -> str:
    p = path.position[k]
    return f"sample {k} (t = {k * path.dt:.4g} s) at ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g}) m"


def solve_path(
    model: Any,
    frame: str,
    path: ToolPath,
    q_start: ArrayLike,
    *,
    orientation: bool | None = None,
    damping: float = 1e-5,
    tol: float = 1e-9,
    reach: float = 1e-6,
    max_iter: int = 50,
    min_singular: float = 1e-3,
) -> FloatArray:
    """Joint positions ``(N+1, nq)`` [rad] that put ``frame`` on ``path``.

    Args:
        model: the (model) arm's ``pinocchio.Model`` (``nq == nv``).
        frame: the tool frame's name.
        path: the :class:`~twolink_pin.task.paths.ToolPath`.
        q_start: where the search starts at sample 0 ``(nq,)`` [rad].
        orientation: track the orientation too; default: when the arm has 6 joints or more.
        damping: :math:`\\lambda` of the damped least squares [-].
        tol: the task error a sample stops at [m, rad].
        reach: the largest task error accepted after ``max_iter`` steps [m, rad].
        max_iter: Newton steps per sample at most.
        min_singular: the smallest singular value of the task Jacobian accepted [m/rad].

    Raises:
        PathError: a point out of reach, a singular configuration or a joint limit, naming the
            sample and the point.
        InputError: an unknown frame, or a ``q_start`` of the wrong size.
    """
    fid = frame_id(model, frame)
    q = np.array(q_start, dtype=float)
    if q.shape != (model.nq,) or model.nq != model.nv:
        raise InputError(f"q_start: expected ({model.nq},) joint positions on an arm with nq == "
                         f"nv, got shape {q.shape}", "q_start")  # fmt: skip
    data = model.createData()
    rows = slice(0, 6) if (model.nv >= 6 if orientation is None else orientation) else slice(0, 3)
    n_rows = rows.stop
    pin.forwardKinematics(model, data, q)
    rot0 = pin.updateFramePlacement(model, data, fid).rotation.copy()
    rots = None
    if path.orientation is not None:
        rots = [pin.Quaternion(np.asarray(x)).toRotationMatrix() for x in path.orientation]
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    out = np.empty((path.n_samples + 1, model.nq))
    eye = np.eye(n_rows) * damping**2
    err = np.zeros(6)
    for k, target in enumerate(path.position):
        rot_ref = rot0 if rots is None else rots[k]
        if k >= 2:  # predict from the last two samples: one Newton step mostly suffices
            q = 2.0 * out[k - 1] - out[k - 2]
        for _ in range(max_iter):
            pin.computeJointJacobians(model, data, q)
            placement = pin.updateFramePlacement(model, data, fid)
            err[:3] = target - placement.translation
            err[3:] = pin.log3(rot_ref @ placement.rotation.T)
            if np.linalg.norm(err[rows]) < tol:
                break
            jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[rows]
            q = q + jac.T @ np.linalg.solve(jac @ jac.T + eye, err[rows])
        residual = float(np.linalg.norm(err[rows]))
        if residual > reach:
            raise PathError(f"path: {_where(path, k)} is out of reach of {frame!r} (residual "
                            f"{residual:.3g} after {max_iter} steps)", k, target)  # fmt: skip
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[rows]
        sigma = float(np.linalg.svd(jac, compute_uv=False)[-1])
        if sigma < min_singular:
            raise PathError(
                f"path: {_where(path, k)} passes a singular configuration (smallest singular "
                f"value {sigma:.3g} < {min_singular:g})",
                k,
                target,
            )
        outside = np.nonzero((q < lo - 1e-9) | (q > hi + 1e-9))[0]
        if outside.size:
            j = int(outside[0])
            name = model.names[int(_joint_of_index(model, j))]
            raise PathError(
                f"path: {_where(path, k)} needs joint {name!r} at {q[j]:.4g} rad, outside its "
                f"limits [{lo[j]:.4g}, {hi[j]:.4g}]",
                k,
                target,
            )
        out[k] = q
    return out


def _joint_of_index(model: Any, idx_q: int) -> int:
    for j in range(1, model.njoints):
        if model.joints[j].idx_q <= idx_q < model.joints[j].idx_q + model.joints[j].nq:
            return j
    return 0  # pragma: no cover - every position index belongs to a joint
