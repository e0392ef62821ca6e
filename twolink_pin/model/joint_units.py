"""Which joints of a model are linear (prismatic) and the units of their positions.

A revolute joint's position is an angle [rad], its velocity [rad/s] and its effort a torque
[N m]; a prismatic joint's (a linear axis, a gantry, SCARA's quill) a length [m], [m/s] and a
force [N]. Messages about joint positions name the unit of the joint they are about.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def linear_joints(model: Any) -> NDArray[np.bool_]:
    """``(nv,)``: ``True`` on the velocities of prismatic (translation) joints of a
    ``pin.Model``, else ``False``."""
    out = np.zeros(int(model.nv), dtype=bool)
    for j in range(1, model.njoints):
        name = model.joints[j].shortname()
        linear = "Prismatic" in name or "Translation" in name or name.startswith("JointModelP")
        if linear and not name.startswith("JointModelPlanar"):
            iv, nvj = model.joints[j].idx_v, model.joints[j].nv
            out[iv : iv + nvj] = True
    return out


def position_unit(model: Any, j: int) -> str:
    """The unit of joint velocity index ``j``'s position: ``"m"`` (prismatic) or ``"rad"``."""
    return "m" if bool(linear_joints(model)[j]) else "rad"


def positions_unit(model: Any) -> str:
    """The unit of a joint-space error of ``model``: ``"rad"`` (no prismatic joint), ``"m"``
    (only prismatic joints) or ``"rad or m"`` (both: each joint's error in its own unit)."""
    linear = linear_joints(model)
    return "m" if linear.all() else "rad or m" if linear.any() else "rad"
