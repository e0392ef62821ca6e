r"""The torque equation, linear in the unknowns: :math:`\tau - \tau_{model} = A\,(\phi - \phi_0)`.

At each point :math:`(q, \dot q, \ddot q)` Pinocchio's ``computeJointTorqueRegressor`` gives
:math:`Y` (nv, 10 nv) with :math:`\mathrm{RNEA}(q, \dot q, \ddot q) = Y \pi` for the links'
stacked dynamic parameters :math:`\pi` (armature excluded). The selected unknowns
:math:`\phi` (:mod:`~twolink_pin.identification.unknowns`) enter through columns of

.. math::

    \tau = Y \pi + \sum_{p} Y_{j(p)} T_p \pi_p + F_v \dot q + F_c \operatorname{sign}(\dot q)
    + I_a \ddot q

(links :math:`Y_j`: joint ``j``'s 10 columns; payloads at a frame of joint ``j(p)``, moved to
the joint frame by :math:`T_p`; viscous and Coulomb friction and armature diagonal). The rest
is the model arm's, so with :math:`\tau_{model}` its torque (RNEA with its armature, plus its
damping) and :math:`\phi_0` its values of the unknowns the equations are
:math:`A \phi = b = \tau - \tau_{model} + A \phi_0`, rows ``k * nv + i`` (point ``k``,
joint ``i``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from twolink_pin._validation import FloatArray
from twolink_pin.identification.signals import Samples
from twolink_pin.identification.unknowns import Layout


@dataclass(frozen=True)
class Equations:
    """Stacked torque equations :math:`A \\phi = b` of one trial or more.

    Attributes:
        a: ``(n_rows, n_parameters)`` regressor of the unknowns.
        b: ``(n_rows,)`` right-hand side [N m].
        n_points: points per trial (rows are ``nv`` per point, point-major).
    """

    a: FloatArray
    b: FloatArray
    n_points: tuple[int, ...]


def joint_regressors(
    model: Any, data: Any, q: FloatArray, v: FloatArray, a: FloatArray
) -> FloatArray:
    """``computeJointTorqueRegressor`` at each of ``n`` points: ``(n, nv, 10 nv)``."""
    n, nv = q.shape
    out = np.empty((n, nv, 10 * nv))
    for k in range(n):
        out[k] = pin.computeJointTorqueRegressor(model, data, q[k], v[k], a[k])
    return out


def columns(y_full: FloatArray, v: FloatArray, a: FloatArray, layout: Layout) -> FloatArray:
    """The unknowns' columns ``(n, nv, n_parameters)`` from the full regressors ``y_full``."""
    n, nv = v.shape
    parts = [y_full[:, :, 10 * (b.joint - 1) : 10 * b.joint] @ b.transform for b in layout.inertial]
    eye = np.eye(nv)
    signals = {"viscous": v, "coulomb": np.sign(v), "armature": a}
    parts += [signals[kind][:, None, :] * eye for kind in layout.joint_kinds]
    return np.concatenate(parts, axis=2) if parts else np.zeros((n, nv, 0))


def equations(arm: Any, layout: Layout, samples: list[Samples]) -> Equations:
    """The torque equations of every trial's points, stacked.

    Args:
        arm: the model :class:`~twolink_pin.Arm`.
        layout: the unknowns.
        samples: each trial's points.
    """
    model, data = arm.model, arm.data
    pi_model = np.concatenate(
        [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
    )
    damping, armature = arm.damping, np.asarray(model.armature, float)
    rows_a, rows_b = [], []
    for s in samples:
        y_full = joint_regressors(model, data, s.q, s.v, s.a)
        cols = columns(y_full, s.v, s.a, layout)
        tau_model = y_full @ pi_model + damping * s.v + armature * s.a
        b = s.tau - tau_model + cols @ layout.prior
        rows_a.append(cols.reshape(-1, layout.n))
        rows_b.append(b.reshape(-1))
    return Equations(
        np.concatenate(rows_a), np.concatenate(rows_b), tuple(len(s.q) for s in samples)
    )


def random_columns(arm: Any, layout: Layout, n_points: int, seed: int = 0) -> FloatArray:
    """The unknowns' columns at ``n_points`` random states, stacked ``(n_points nv, n)``.

    Positions uniform within the joint limits (``[-pi, pi]`` where they are wider or
    unbounded), velocities and accelerations standard normal [rad/s, rad/s^2]: a generic
    motion, for the structural rank.
    """
    model = arm.model
    rng = np.random.default_rng(seed)
    low = np.maximum(np.asarray(model.lowerPositionLimit, float), -np.pi)
    high = np.minimum(np.asarray(model.upperPositionLimit, float), np.pi)
    bad = ~(high > low)
    low[bad], high[bad] = -np.pi, np.pi
    q = rng.uniform(low, high, (n_points, model.nv))
    v = rng.standard_normal((n_points, model.nv))
    a = rng.standard_normal((n_points, model.nv))
    y_full = joint_regressors(model, arm.data, q, v, a)
    return columns(y_full, v, a, layout).reshape(-1, layout.n)
