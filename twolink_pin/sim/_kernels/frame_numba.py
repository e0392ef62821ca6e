r"""A frame's world position and position Jacobian, compiled (numba), from the world
placements and motion axes that
:func:`~twolink_pin.sim._kernels.aba_derivatives_numba.derivatives` leaves in its work arrays.

A frame fixed on joint ``parent`` (packed index; ``-1`` on the universe) at ``offset`` in that
joint's frame sits at :math:`p = o_j + R_j\,\text{offset}`. With the world motion axis
:math:`S_k = (s_k, u_k)` (linear part the velocity of the world origin, as in Pinocchio) of
each joint :math:`k` on the way to the root, the frame's linear velocity is
:math:`\sum_k (s_k + u_k \times p)\,\dot q_k`: the position rows of Pinocchio's
``LOCAL_WORLD_ALIGNED`` frame Jacobian (the tests hold them to ``computeFrameJacobian``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from twolink_pin.sim._kernels.aba_derivatives_numba import kinematics, make_work
from twolink_pin.sim._kernels.numba_flags import REPRODUCIBLE, REPRODUCIBLE_NO_ALLOC


@njit(**REPRODUCIBLE_NO_ALLOC)
def frame_point(work: Any, parent: int, offset: Any, point: Any) -> None:  # pragma: no cover
    """``point (3,)``: the frame's world position from the placements in ``work``."""
    rot, pos = work[0], work[1]
    for r in range(3):
        if parent < 0:
            point[r] = offset[r]
        else:
            acc = pos[parent, r]
            for c in range(3):
                acc += rot[parent, r, c] * offset[c]
            point[r] = acc


@njit(**REPRODUCIBLE_NO_ALLOC)
def frame_jacobian(
    ints: Any, work: Any, parent: int, point: Any, jac: Any
) -> None:  # pragma: no cover - compiled
    """``jac (3, nv)``: the position Jacobian of the point ``point`` fixed on joint ``parent``
    (world-aligned), from the motion axes in ``work``."""
    ax = work[2]
    for r in range(3):
        for c in range(jac.shape[1]):
            jac[r, c] = 0.0
    p0, p1, p2 = point[0], point[1], point[2]
    k = parent
    while k >= 0:
        iv = ints[k, 2]
        u0, u1, u2 = ax[k, 3], ax[k, 4], ax[k, 5]
        jac[0, iv] = ax[k, 0] + u1 * p2 - u2 * p1
        jac[1, iv] = ax[k, 1] + u2 * p0 - u0 * p2
        jac[2, iv] = ax[k, 2] + u0 * p1 - u1 * p0
        k = ints[k, 0]


@njit(**REPRODUCIBLE)
def frame_along(
    ints: Any, params: Any, q: Any, parent: int, offset: Any, points: Any, jacobians: Any
) -> None:  # pragma: no cover - compiled
    """``points (T, 3)`` and, unless ``jacobians`` has no rows, ``jacobians (T, 3, nv)`` at
    the configurations ``q (T, nv)``."""
    nv = q.shape[1]
    work = make_work(ints.shape[0], nv)
    still = np.zeros(nv)
    for t in range(q.shape[0]):
        kinematics(ints, params, q[t], still, work)
        frame_point(work, parent, offset, points[t])
        if jacobians.shape[0]:
            frame_jacobian(ints, work, parent, points[t], jacobians[t])
