r"""The identified arm: a copy of the model :class:`~twolink_pin.Arm` carrying the estimates.

Built with the arm's public edits (:mod:`twolink_pin.model.arm_edits`), so the new arm's
Pinocchio model, :attr:`~twolink_pin.Arm.urdf_text` and visuals agree:

- identified links: :meth:`~twolink_pin.Arm.with_dynamic_parameters` (each body's main link
  takes the estimate minus what the links fixed to it carry);
- a payload at a frame: :meth:`~twolink_pin.Arm.with_payload` (a ``payload`` link with the
  estimated mass, centre of mass and inertia, drawn as a sphere in the replay);
- viscous friction and armature: :meth:`~twolink_pin.Arm.with_damping`,
  :meth:`~twolink_pin.Arm.with_armature`.

When a body's estimate is lighter than what the links fixed to it carry (e.g. a light wrist
with a heavy tool flange), the main link alone would not be physical: then the whole body is
put on its main link and the links fixed to it are set to zero mass (the merged body, which
is all the dynamics see, is the estimate either way).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import FrameNotFound, ModelError


def dynamic_parameters(arm: Any) -> FloatArray:
    """The bodies' dynamic parameters ``(nv, 10)`` (joint ``j`` is row ``j - 1``)."""
    return np.asarray(arm.dynamic_parameters(), dtype=float)


def arm_with(
    arm: Any,
    pi: FloatArray,
    damping: FloatArray | None = None,
    armature: FloatArray | None = None,
) -> Any:
    """A new arm like ``arm`` with body parameters ``pi`` ``(nv, 10)``.

    Args:
        arm: the :class:`~twolink_pin.Arm` to copy (kept unchanged).
        pi: dynamic parameters per body, Pinocchio's order (physically consistent).
        damping: joint viscous damping ``(nv,)`` [N m s/rad]; default ``arm``'s.
        armature: joint armature ``(nv,)`` [kg m^2]; default ``arm``'s.

    Returns:
        An independent :class:`~twolink_pin.Arm` built from its edited URDF text (its
        ``params`` and ``urdf_path`` are ``None``).

    Raises:
        ModelError: a body of ``pi`` that is not physical.
    """
    new = _with_bodies(arm, np.asarray(pi, dtype=float))
    if damping is not None:
        new = new.with_damping(np.maximum(np.asarray(damping, dtype=float), 0.0))
    if armature is not None:
        new = new.with_armature(np.maximum(np.asarray(armature, dtype=float), 0.0))
    return new


def identified_arm(arm: Any, layout: Any, phi: FloatArray) -> Any:
    """The model ``arm`` with the estimates ``phi`` of ``layout``'s unknowns (see the module
    docstring); Coulomb friction, which an arm does not carry, is left out."""
    pi = dynamic_parameters(arm)
    blocks = list(enumerate(layout.inertial))
    links = [(i, b) for i, b in blocks if not b.label.startswith("payload@")]
    payloads = [(i, b) for i, b in blocks if b.label.startswith("payload@")]
    for i, block in links:
        pi[block.joint - 1] = phi[10 * i : 10 * i + 10]
    new = _with_bodies(arm, pi) if links else arm
    for i, block in payloads:
        new = _with_payload(new, block, phi[10 * i : 10 * i + 10])
    start = layout.n_inertial
    for kind in layout.joint_kinds:
        values = np.maximum(phi[start : start + arm.nv], 0.0)
        start += arm.nv
        if kind == "viscous":
            new = new.with_damping(values)
        elif kind == "armature":
            new = new.with_armature(values)
    return arm.copy() if new is arm else new


def _with_bodies(arm: Any, pi: FloatArray) -> Any:
    """``arm.with_dynamic_parameters(pi)``; where a main link alone cannot take its body's
    estimate, the links fixed to that body are emptied first (see the module docstring)."""
    try:
        return arm.with_dynamic_parameters(pi)
    except ModelError:
        pass
    current = dynamic_parameters(arm)
    emptied = arm
    for j in range(1, arm.model.njoints):
        if np.array_equal(pi[j - 1], current[j - 1]):
            continue
        for name in _fixed_links(arm.model, j):
            emptied = emptied.with_link(name, mass=0.0, inertia=np.zeros(3))
    return emptied.with_dynamic_parameters(pi)


def _fixed_links(model: Any, joint: int) -> list[str]:
    """The links merged into joint ``joint``'s body other than its main link (the joint's
    body frames after the first)."""
    names = [
        str(f.name)
        for f in model.frames
        if f.type == pin.FrameType.BODY and int(f.parentJoint) == joint
    ]
    return names[1:]


def _with_payload(arm: Any, block: Any, phi: FloatArray) -> Any:
    """``arm`` carrying the payload ``phi`` (10 parameters in the block's frame); added to
    its body's parameters where the frame is no URDF link or joint."""
    frame = block.label[len("payload@") :]
    mass = float(phi[0])
    if mass > 0.0:
        com = np.asarray(phi[1:4], dtype=float) / mass
        xx, xy, yy, xz, yz, zz = (float(x) for x in phi[4:])
        i_origin = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        i_com = i_origin - mass * (float(com @ com) * np.eye(3) - np.outer(com, com))
        try:
            return arm.with_payload(mass, frame, com, 0.5 * (i_com + i_com.T))
        except (FrameNotFound, ModelError):
            pass
    pi = dynamic_parameters(arm)
    pi[block.joint - 1] += block.transform @ np.asarray(phi, dtype=float)
    return _with_bodies(arm, pi)
