"""Parameter edits of an arm: each returns a new :class:`~twolink_pin.Arm`.

Every edit changes the arm's URDF text (:mod:`twolink_pin.model.urdf_edits`) and rebuilds the
arm through :meth:`Arm.from_urdf <twolink_pin.Arm.from_urdf>`, the loader every arm goes
through, so the new arm's Pinocchio model, :attr:`~twolink_pin.Arm.urdf_text` and
:attr:`~twolink_pin.Arm.visual_model` agree. The rebuilt arm keeps the original's gravity,
damping, armature, locked joints (at the positions they were locked at) and package
directories; it is built from text, so its ``urdf_path`` and ``params`` are ``None``.

Armature (rotor inertia reflected to the joint, :math:`M(q) + \\operatorname{diag}(a)`) has no
element in URDF 1.0: it lives in ``arm.model.armature`` and is carried by every edit, but is not
written into ``urdf_text``. Pinocchio's CRBA, ABA and ABA derivatives include it, and so does the
compiled simulation kernel (:mod:`twolink_pin.sim._kernels.packed_model` packs it), so
:meth:`~twolink_pin.Arm.mass_matrix`, :meth:`~twolink_pin.Arm.forward_dynamics`,
:meth:`~twolink_pin.Arm.linearize` and the simulations all see it.

These are plain functions of an arm; :class:`~twolink_pin.Arm`'s methods (``with_payload``,
``with_link``, ...) call them.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray, as_scalar
from twolink_pin.exceptions import FrameNotFound, ModelError, ModelWarning
from twolink_pin.model import dynamic_parameters as dyn
from twolink_pin.model import urdf_edits as edits

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.model.arm_like import DescribedArm

    class EditableArm(DescribedArm, Protocol):
        """An arm the edits can rebuild (:class:`~twolink_pin.Arm` is one)."""

        def rebuilt(
            self: ArmT, urdf_text: str, *, damping: FloatArray | None = None,
            armature: FloatArray | None = None,
        ) -> ArmT: ...  # fmt: skip


#: the arm an edit is given and the one it returns (an :class:`~twolink_pin.Arm`)
ArmT = TypeVar("ArmT", bound="EditableArm")


def rebuild(
    arm: ArmT, root: ET.Element, *, damping: FloatArray | None = None,
    armature: FloatArray | None = None,
) -> ArmT:  # fmt: skip
    """A new arm from the edited ``root``, with ``arm``'s gravity, locked joints, package
    directories and (unless given) damping and armature; the damping is written into the
    URDF's ``<dynamics damping=...>`` where it differs."""
    damp = arm.damping if damping is None else damping
    edits.set_damping(root, dict(zip(arm.joint_names, damp.tolist(), strict=True)))
    with warnings.catch_warnings():  # the original arm already warned about joint friction
        warnings.simplefilter("ignore", ModelWarning)
        return arm.rebuilt(edits.serialize(root), damping=damp, armature=armature)


def with_damping(arm: ArmT, values: ArrayLike | Mapping[str, float]) -> ArmT:
    """See :meth:`Arm.with_damping <twolink_pin.Arm.with_damping>`."""
    damping = _joint_values(arm, "damping", values)
    return rebuild(arm, edits.parse(arm.urdf_text), damping=damping)


def with_armature(arm: ArmT, values: ArrayLike | Mapping[str, float]) -> ArmT:
    """See :meth:`Arm.with_armature <twolink_pin.Arm.with_armature>`."""
    armature = _joint_values(arm, "armature", values)
    return rebuild(arm, edits.parse(arm.urdf_text), armature=armature)


def _joint_values(arm: ArmT, name: str, values: ArrayLike | Mapping[str, float]) -> FloatArray:
    """``values`` as ``(nv,)`` (a scalar applies to every joint; a dict ``{joint: value}``
    changes the joints it names, the others keep the arm's), each finite and >= 0."""
    if isinstance(values, Mapping):
        current = arm.damping if name == "damping" else arm.armature
        index = {j: i for i, j in enumerate(arm.joint_names)}
        for joint, value in values.items():
            if joint not in index:
                raise ModelError(
                    f"{name}: expected joint names from {', '.join(arm.joint_names)}, got "
                    f"{joint!r}",
                    argument=name,
                )
            current[index[joint]] = float(edits.as_array(f"{name}[{joint!r}]", value, name, ()))
        values = current
    elif np.ndim(values) == 0 and not isinstance(values, str):
        values = np.full(arm.nv, values, dtype=float) if np.isrealobj(values) else values
    arr = edits.as_array(name, values, name, (arm.nv,))
    bad = [f"{j!r} {v:g}" for j, v in zip(arm.joint_names, arr, strict=True) if v < 0]
    if bad:
        raise ModelError(f"{name}: expected values >= 0, got {', '.join(bad)}", name)
    return arr


def _frame_link(arm: ArmT, root: ET.Element, frame: object) -> str:
    """The URDF link whose frame is ``frame`` (a link, or a joint: its child link)."""
    links, joints = edits.links(root), edits.joints(root)
    if isinstance(frame, str) and frame in links:
        return frame
    if isinstance(frame, str) and frame in joints:
        return edits.child_link(joints[frame])
    valid = [f for f in arm.frame_names if f in links or f in joints]
    raise FrameNotFound(str(frame), valid)


def _blamed(build: Callable[[], ArmT], argument: str) -> ArmT:
    """``build()``, its :class:`ModelError` (e.g. an ill-conditioned mass matrix) naming the
    edit's ``argument`` that caused it."""
    try:
        return build()
    except ModelError as exc:
        raise ModelError(str(exc), exc.element, argument=argument) from None


def with_payload(
    arm: ArmT, mass: float, frame: str, offset: ArrayLike = (0.0, 0.0, 0.0),
    inertia: ArrayLike | None = None,
) -> ArmT:  # fmt: skip
    """See :meth:`Arm.with_payload <twolink_pin.Arm.with_payload>`."""
    mass_ = as_scalar("mass", mass, low=0.0, error=ModelError)
    root = edits.parse(arm.urdf_text)
    parent = _frame_link(arm, root, frame)
    offset_ = edits.as_array("offset", offset, "payload", (3,))
    tensor = (
        np.zeros((3, 3)) if inertia is None else edits.as_inertia("inertia", inertia, "payload")
    )
    value = edits.Inertial(mass_, np.zeros(3), tensor)
    edits.check_physical("payload", value)
    edits.add_payload(root, parent, offset_, value)
    return _blamed(lambda: rebuild(arm, root), "mass")


def with_link(
    arm: ArmT, link: str, *, mass: float | None = None, com: ArrayLike | None = None,
    inertia: ArrayLike | None = None, scale: float | None = None,
) -> ArmT:  # fmt: skip
    """See :meth:`Arm.with_link <twolink_pin.Arm.with_link>`."""
    root = edits.parse(arm.urdf_text)
    links = edits.links(root)
    if not isinstance(link, str) or link not in links:
        raise ModelError(f"link {link!r} not found; valid links: {', '.join(links)}", str(link))
    if scale is not None and (mass is not None or inertia is not None):
        raise ModelError(f"with_link({link!r}): give scale, or mass and inertia, not both", link)
    if mass is None and com is None and inertia is None and scale is None:
        raise ModelError(f"with_link({link!r}): give mass, com, inertia or scale", link)
    old = edits.read_inertial(links[link])
    try:
        new_mass = old.mass if mass is None else as_scalar("mass", mass, error=ModelError)
        new_com = old.com if com is None else edits.as_array("com", com, link, (3,))
        tensor = old.inertia if inertia is None else edits.as_inertia("inertia", inertia, link)
        factor = 1.0 if scale is None else as_scalar("scale", scale, low=0.0, error=ModelError)
    except ModelError as exc:
        raise ModelError(f"link {link!r}: {exc}", link) from None
    new_mass, tensor = factor * new_mass, factor * tensor
    value = edits.Inertial(new_mass, new_com, tensor)
    edits.check_physical(link, value)
    edits.write_inertial(links[link], value)
    given = [n for n, v in (("scale", scale), ("mass", mass), ("inertia", inertia), ("com", com))
             if v is not None]  # fmt: skip
    return _blamed(lambda: rebuild(arm, root), given[0])


def with_dynamic_parameters(arm: ArmT, pi: ArrayLike) -> ArmT:
    """See :meth:`Arm.with_dynamic_parameters <twolink_pin.Arm.with_dynamic_parameters>`."""
    root = edits.parse(arm.urdf_text)
    dyn.set_dynamic_parameters(root, arm.model, pi)
    return rebuild(arm, root)
