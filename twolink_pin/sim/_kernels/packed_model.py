"""A Pinocchio model packed into flat arrays for the compiled dynamics in :mod:`.rk4_numba`.

The compiled path handles kinematic trees of one-degree-of-freedom joints that Pinocchio builds
from URDF: revolute joints about any fixed axis (``JointModelRX/RY/RZ``,
``JointModelRevoluteUnaligned``) and prismatic ones (``JointModelPX/PY/PZ``,
``JointModelPrismaticUnaligned``). Anything else (continuous joints with ``nq = 2``, free
flyers, spherical or mimic joints) makes :func:`pack_model` return ``None`` and the simulation
falls back to Pinocchio itself.

Layout. For movable joint ``k`` (Pinocchio joint ``k + 1``) the integer table holds
``[parent, kind, idx_v, plain]`` (``parent = -1`` at the root, ``kind`` 0 revolute / 1 prismatic,
``plain`` 1 when the joint placement's rotation is the identity, a shortcut) and the
float vector holds a record of :data:`JOINT_RECORD` numbers::

    axis (3) | placement rotation R (9, row-major) | placement translation p (3)
    | mass m (1) | first moment h = m c (3) | rotational inertia about the joint origin I_o (9)

followed by gravity (3), armature (nv) and viscous damping (nv). Only numpy is imported here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: floats per movable joint in the packed vector
JOINT_RECORD = 28

_REVOLUTE = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)
_PRISMATIC = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)


@dataclass(frozen=True)
class PackedModel:
    """A model in the compiled kernel's layout.

    Attributes:
        ints: ``(nj, 4)`` int64 table ``[parent, kind, idx_v, plain]`` of the movable joints.
        params: float64 vector of ``nj * JOINT_RECORD + 3 + 2 nv`` numbers.
        nv: number of degrees of freedom (equal to ``nq``).
    """

    ints: NDArray[np.int64]
    params: NDArray[np.float64]
    nv: int


def unsupported_reason(model: Any) -> str | None:
    """Why the compiled kernel cannot take ``model``, or ``None`` if it can.

    Args:
        model: a ``pinocchio.Model``.

    Returns:
        A short reason (e.g. ``"joint 'j1' is JointModelRUBX"``), or ``None``.
    """
    if model.nq != model.nv:
        return f"nq ({model.nq}) != nv ({model.nv})"
    if model.njoints < 2:
        return "the model has no movable joint"
    for i in range(1, model.njoints):
        kind = model.joints[i].shortname()
        if kind not in _REVOLUTE and kind not in _PRISMATIC:
            return f"joint {model.names[i]!r} is {kind}"
        if model.parents[i] >= i:
            return f"joint {model.names[i]!r} comes before its parent"
    return None


def pack_model(model: Any, damping: NDArray[np.float64]) -> PackedModel | None:
    """Pack ``model`` (and joint damping) for the compiled kernel.

    Args:
        model: a ``pinocchio.Model``.
        damping: viscous damping per degree of freedom, shape ``(nv,)`` [N m s/rad or N s/m].

    Returns:
        The packed model, or ``None`` if :func:`unsupported_reason` gives a reason.
    """
    if unsupported_reason(model) is not None:
        return None
    import pinocchio as pin

    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    nj = model.njoints - 1
    nv = int(model.nv)
    ints = np.empty((nj, 4), dtype=np.int64)
    params = np.empty(nj * JOINT_RECORD + 3 + 2 * nv)
    for k in range(nj):
        i = k + 1
        motion = np.asarray(data.joints[i].S).reshape(6)
        prismatic = model.joints[i].shortname() in _PRISMATIC
        axis = motion[:3] if prismatic else motion[3:]
        placement = model.jointPlacements[i]
        plain = bool(np.array_equal(np.asarray(placement.rotation), np.eye(3)))
        ints[k] = (int(model.parents[i]) - 1, int(prismatic), int(model.joints[i].idx_v), plain)
        inertia = model.inertias[i]
        mass = float(inertia.mass)
        com = np.asarray(inertia.lever, dtype=float)
        i_com = np.asarray(inertia.inertia, dtype=float)
        i_origin = i_com + mass * (com @ com * np.eye(3) - np.outer(com, com))
        params[k * JOINT_RECORD : (k + 1) * JOINT_RECORD] = np.concatenate(
            [
                axis,
                np.asarray(placement.rotation).reshape(9),
                np.asarray(placement.translation).reshape(3),
                [mass],
                mass * com,
                i_origin.reshape(9),
            ]
        )
    tail = nj * JOINT_RECORD
    params[tail : tail + 3] = np.asarray(model.gravity.linear)
    params[tail + 3 : tail + 3 + nv] = np.asarray(model.armature)
    params[tail + 3 + nv :] = damping
    return PackedModel(ints=ints, params=params, nv=nv)
