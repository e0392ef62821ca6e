r"""The residual's basis functions: what a converged feedforward needs beyond an arm's rigid
inverse dynamics, as functions of the reference state.

Along a reference :math:`(q, \dot q, \ddot q)` with :math:`\tau_{id}` the (identified) arm's
inverse dynamics, a trial that tracks it needs, per joint :math:`i`,

.. math::

    u_i \approx \tau_{id,i} + \underbrace{F_{c,i} \tanh(\dot q_i / \varepsilon)
        + F_{v,i} \dot q_i}_{\text{friction}}
      + \underbrace{T_i \big(\dot\tau_{id,i} + F_{c,i}\,\tfrac{d}{dt}\tanh(\dot q_i/\varepsilon)
        \big)}_{\text{lag}}
      + \underbrace{I_i \ddot q_i + b_i}_{\text{inertia}}

(a first-order actuator lag :math:`\dot\tau_a = (c - \tau_a)/T` needs the command
:math:`c = \tau + T\dot\tau`; the feedforward held over each sample adds half a sample of
such lead, which the lag term takes up too). The columns of joint ``i`` are
:data:`COLUMNS`, grouped into the parts :data:`PARTS`; each joint's residual is linear in its
own columns. :math:`\dot\tau_{id}` and :math:`\tfrac{d}{dt}\tanh` are central differences
along the reference's ``N + 1`` samples.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from twolink_pin._validation import FloatArray

#: the columns of one joint, in order, and the part each belongs to
COLUMNS: tuple[tuple[str, str], ...] = (
    ("coulomb", "friction"),  # tanh(v / eps)
    ("viscous", "friction"),  # v
    ("torque_rate", "lag"),  # d tau_id / dt
    ("friction_rate", "lag"),  # d/dt tanh(v / eps)
    ("armature", "inertia"),  # a
    ("bias", "inertia"),  # 1
)
#: the parts of the residual
PARTS: tuple[str, ...] = ("friction", "lag", "inertia")


def inverse_dynamics(arm: Any, q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
    r"""``arm``'s torques ``(n, nv)`` [N m] along ``(q, v, a)``: RNEA (with its armature) plus
    its damping :math:`D \dot q`, as :meth:`ILCSetup.inverse_dynamics
    <twolink_pin.experiments.setup.ILCSetup.inverse_dynamics>` computes the model's."""
    model, data = arm.model, arm.data
    tau = np.empty((q.shape[0], model.nv))
    for j in range(q.shape[0]):
        tau[j] = pin.rnea(model, data, q[j], v[j], a[j])
    return np.asarray(tau + v * arm.damping)


def columns(
    v: FloatArray, a: FloatArray, tau_id: FloatArray, dt: float, smoothing: float
) -> FloatArray:
    r"""The basis ``(N, nv, len(COLUMNS))`` on the first ``N`` of ``N + 1`` reference samples.

    Args:
        v: reference velocities ``(N+1, nv)`` [rad/s].
        a: reference accelerations ``(N+1, nv)`` [rad/s^2].
        tau_id: the arm's inverse dynamics along the reference ``(N+1, nv)`` [N m].
        dt: sample time [s].
        smoothing: :math:`\varepsilon` of the velocity sign [rad/s], > 0.
    """
    return stack_columns(v, a, np.gradient(tau_id, dt, axis=0), smoothing)[:-1]


def stack_columns(v: FloatArray, a: FloatArray, rate: FloatArray, smoothing: float) -> FloatArray:
    """The basis ``(n, nv, len(COLUMNS))`` from velocities, accelerations and the rate of the
    inverse dynamics ``rate`` [N m/s] at ``n`` points."""
    sign = np.tanh(v / smoothing)
    sign_rate = (1.0 - sign**2) * a / smoothing
    cols = [sign, v, rate, sign_rate, a, np.ones_like(v)]
    return np.stack(cols, axis=2)


def part_mask(part: str) -> np.ndarray:
    """Bool ``(len(COLUMNS),)``: the columns of ``part``."""
    return np.array([p == part for _, p in COLUMNS])
