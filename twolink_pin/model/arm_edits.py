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

:class:`ArmEdits` holds the methods; :class:`~twolink_pin.Arm` inherits them.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray, as_scalar
from twolink_pin.exceptions import FrameNotFound, ModelError, ModelWarning
from twolink_pin.model import dynamic_parameters as dyn
from twolink_pin.model import urdf_edits as edits
from twolink_pin.model.parameter_diff import ParameterChange, parameter_diff

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.model.arm import Arm


def rebuild(
    arm: Arm, root: ET.Element, *, damping: FloatArray | None = None,
    armature: FloatArray | None = None,
) -> Arm:  # fmt: skip
    """A new arm from the edited ``root``, with ``arm``'s gravity, locked joints, package
    directories and (unless given) damping and armature; the damping is written into the
    URDF's ``<dynamics damping=...>`` where it differs."""
    damp = arm.damping if damping is None else damping
    edits.set_damping(root, dict(zip(arm.joint_names, damp.tolist(), strict=True)))
    geometry = arm._geometry
    full = geometry.full_model
    locked = {
        str(full.names[i]): float(geometry.q_ref[full.joints[i].idx_q]) for i in geometry.locked_ids
    }
    with warnings.catch_warnings():  # the original arm already warned about joint friction
        warnings.simplefilter("ignore", ModelWarning)
        new = type(arm).from_urdf(
            edits.serialize(root),
            g=arm.gravity_constant,
            damping=damp,
            locked_joints=locked or None,
            package_dirs=geometry.package_dirs,
        )
    new.model.armature[:] = arm.armature if armature is None else armature
    return new


def _joint_values(arm: Arm, name: str, values: ArrayLike | Mapping[str, float]) -> FloatArray:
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


def _frame_link(arm: Arm, root: ET.Element, frame: object) -> str:
    """The URDF link whose frame is ``frame`` (a link, or a joint: its child link)."""
    links, joints = edits.links(root), edits.joints(root)
    if isinstance(frame, str) and frame in links:
        return frame
    if isinstance(frame, str) and frame in joints:
        return edits.child_link(joints[frame])
    valid = [f for f in arm.frame_names if f in links or f in joints]
    raise FrameNotFound(str(frame), valid)


def _blamed(build: Callable[[], Arm], argument: str) -> Arm:
    """``build()``, its :class:`ModelError` (e.g. an ill-conditioned mass matrix) naming the
    edit's ``argument`` that caused it."""
    try:
        return build()
    except ModelError as exc:
        raise ModelError(str(exc), exc.element, argument=argument) from None


def with_payload(
    arm: Arm, mass: float, frame: str, offset: ArrayLike = (0.0, 0.0, 0.0),
    inertia: ArrayLike | None = None,
) -> Arm:  # fmt: skip
    """See :meth:`ArmEdits.with_payload`."""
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
    arm: Arm, link: str, *, mass: float | None = None, com: ArrayLike | None = None,
    inertia: ArrayLike | None = None, scale: float | None = None,
) -> Arm:  # fmt: skip
    """See :meth:`ArmEdits.with_link`."""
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


def with_dynamic_parameters(arm: Arm, pi: ArrayLike) -> Arm:
    """See :meth:`ArmEdits.with_dynamic_parameters`."""
    root = edits.parse(arm.urdf_text)
    dyn.set_dynamic_parameters(root, arm.model, pi)
    return rebuild(arm, root)


class ArmEdits:
    """The parameter edits of :class:`~twolink_pin.Arm` (a mixin; see the module docstring)."""

    @property
    def armature(self) -> FloatArray:
        """Rotor inertia reflected to each joint [kg m^2], shape ``(nv,)`` (a copy):
        ``model.armature``, added to the diagonal of ``M``."""
        return np.array(cast("Arm", self).model.armature, dtype=float)

    def with_payload(
        self, mass: float, frame: str, offset: ArrayLike = (0.0, 0.0, 0.0),
        inertia: ArrayLike | None = None,
    ) -> Arm:  # fmt: skip
        """A new arm carrying a rigid payload fixed to ``frame``.

        In the URDF: a new link ``payload`` (``payload_2``, ... if taken) with the payload's
        ``<inertial>`` and a sphere ``<visual>`` sized from the mass (shown in the replay), fixed
        to the frame's link at ``offset`` by a joint ``payload_joint``. Pinocchio merges it into
        the body of the joint that moves the frame.

        Args:
            mass: payload mass [kg], >= 0.
            frame: a link, or a joint (its child link's frame), e.g. UR5's ``"tool0"`` or
                Panda's ``"panda_hand_tcp"``.
            offset: the payload's centre of mass in ``frame``'s axes [m], shape ``(3,)``.
            inertia: rotational inertia about the centre of mass in ``frame``'s axes
                [kg m^2]: a 3x3 matrix, ``[ixx, ixy, ixz, iyy, iyz, izz]`` or the principal
                moments ``[ixx, iyy, izz]``; default zero (a point mass).

        Raises:
            FrameNotFound: ``frame`` is no link or joint (the message lists the valid frames).
            ModelError: mass negative or not finite; offset or inertia not finite or of
                another shape; an inertia that is not physical (see :meth:`with_link`).
        """
        return with_payload(cast("Arm", self), mass, frame, offset, inertia)

    def with_link(
        self, link: str, *, mass: float | None = None, com: ArrayLike | None = None,
        inertia: ArrayLike | None = None, scale: float | None = None,
    ) -> Arm:  # fmt: skip
        """A new arm with one link's inertial parameters set or scaled.

        Parameters not given are kept. ``scale`` multiplies the mass and the inertia and keeps
        the centre of mass (it may be combined with ``com``, not with ``mass`` or ``inertia``).

        Args:
            link: a link of the URDF (see :attr:`urdf_text`).
            mass: the link's mass [kg], >= 0.
            com: its centre of mass in the link frame [m], shape ``(3,)``.
            inertia: its rotational inertia about the centre of mass in the link frame's axes
                [kg m^2]: a 3x3 matrix, ``[ixx, ixy, ixz, iyy, iyz, izz]`` or the principal
                moments ``[ixx, iyy, izz]``.
            scale: factor >= 0 on the mass and the inertia.

        Raises:
            ModelError: an unknown link (the message lists the valid ones); nothing to change,
                or ``scale`` with ``mass``/``inertia``; a negative or non-finite mass or scale;
                an inertia that is not symmetric, not positive semi-definite or breaks the
                triangle inequality; or an arm whose mass matrix becomes singular.
        """
        return with_link(cast("Arm", self), link, mass=mass, com=com, inertia=inertia, scale=scale)

    def with_damping(self, values: ArrayLike | Mapping[str, float]) -> Arm:
        """A new arm with joint viscous damping ``values`` [N m s/rad], a scalar for every joint,
        shape ``(nv,)``, or ``{joint: value}`` (the other joints keep theirs), >= 0 (written
        into the URDF's ``<dynamics damping=...>`` too).

        Raises:
            ModelError: wrong shape, non-finite or negative values (naming the joints).
        """
        arm = cast("Arm", self)
        damping = _joint_values(arm, "damping", values)
        return rebuild(arm, edits.parse(arm.urdf_text), damping=damping)

    def with_armature(self, values: ArrayLike | Mapping[str, float]) -> Arm:
        """A new arm with rotor inertia ``values`` [kg m^2], a scalar for every joint, shape
        ``(nv,)`` or ``{joint: value}`` (the other joints keep theirs), >= 0
        (``model.armature``: ``M(q) + diag(values)``; not part of the URDF text).

        Raises:
            ModelError: wrong shape, non-finite or negative values (naming the joints).
        """
        arm = cast("Arm", self)
        armature = _joint_values(arm, "armature", values)
        return rebuild(arm, edits.parse(arm.urdf_text), armature=armature)

    def dynamic_parameters(self) -> FloatArray:
        """The bodies' inertial parameters, shape ``(nv, 10)``, one row per joint in the order
        of ``q``, in Pinocchio's order ``[m, mc_x, mc_y, mc_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``
        ([kg], [kg m], [kg m^2]; about the joint frame's origin): each body with every link
        fixed to it merged in (see :mod:`twolink_pin.model.dynamic_parameters`)."""
        return dyn.dynamic_parameters(cast("Arm", self).model)

    def with_dynamic_parameters(self, pi: ArrayLike) -> Arm:
        """A new arm whose bodies have the parameters ``pi`` (shape ``(nv, 10)``, as from
        :meth:`dynamic_parameters`).

        Each body's main link (its joint's child link) takes ``pi`` minus what the links fixed
        to it contribute; those links keep their inertials.

        Raises:
            ModelError: ``pi`` of the wrong shape or not finite; a body, or the main link that
                takes the difference, that is not physical (named with its joint and link).
        """
        return with_dynamic_parameters(cast("Arm", self), pi)

    def parameter_diff(self, other: Arm) -> list[ParameterChange]:
        """The parameters in which this arm differs from ``other``: links' mass, com and
        inertia, payloads, damping, armature, gravity (see
        :func:`twolink_pin.model.parameter_diff.parameter_diff`); empty if none.

        Raises:
            ModelError: ``other`` is not an arm.
        """
        arm = cast("Arm", self)
        if not isinstance(other, ArmEdits):
            raise ModelError(f"other: expected an Arm, got {type(other).__name__}", "other")
        return parameter_diff(arm, other)
