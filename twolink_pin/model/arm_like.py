"""What the simulation, the linearisation and the viewer need of an arm: the protocols
:class:`ArmLike` and :class:`VisualArmLike`, and :func:`arm_parts`.

:func:`~twolink_pin.simulate`, :class:`~twolink_pin.ArmPlant` and
:func:`~twolink_pin.learning.ltv.linearize_trial` need only the Pinocchio model and the joint
damping :math:`D` of :math:`M\\ddot q + C + G = \\tau - D\\dot q`, so they take any
:class:`ArmLike` (an :class:`~twolink_pin.Arm`, or an object with ``.model`` and ``.damping``)
or a bare ``pinocchio.Model`` (its ``damping`` field is then :math:`D`). :func:`arm_parts` is
the one place that tells them apart. The viewer (:class:`~twolink_pin.viewer.Replay`) needs
the visual geometry instead: a :class:`VisualArmLike`.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError


class ArmLike(Protocol):
    """An arm as the dynamics see it: a Pinocchio model and its joint damping.

    :class:`~twolink_pin.Arm` is one; so is any object with these two attributes.
    """

    @property
    def model(self) -> Any:
        """The ``pinocchio.Model``."""
        ...

    @property
    def damping(self) -> Any:
        """Viscous joint damping [N m s/rad], shape ``(nv,)``."""
        ...


class DescribedArm(Protocol):
    """An arm as its parameters describe it (what :func:`~twolink_pin.model.parameter_diff.
    parameter_diff` and the edits of :mod:`~twolink_pin.model.arm_edits` read):
    :class:`~twolink_pin.Arm` is one."""

    @property
    def model(self) -> Any: ...

    @property
    def urdf_text(self) -> str: ...

    @property
    def joint_names(self) -> list[str]: ...

    @property
    def frame_names(self) -> list[str]: ...

    @property
    def nv(self) -> int: ...

    @property
    def damping(self) -> FloatArray: ...

    @property
    def armature(self) -> FloatArray: ...

    @property
    def gravity_constant(self) -> float: ...


class VisualArmLike(Protocol):
    """An arm as the viewer sees it: a Pinocchio model and its visual geometry.

    :class:`~twolink_pin.Arm` is one (``visual_model`` is ``None`` when its meshes could not be
    loaded; the viewer then raises, quoting ``visual_model_error`` when the arm has one).
    """

    @property
    def model(self) -> Any:
        """The ``pinocchio.Model``."""
        ...

    @property
    def visual_model(self) -> Any:
        """The visual ``pinocchio.GeometryModel``, or ``None``."""
        ...


#: what the rollouts and the linearisation accept: an :class:`ArmLike` or a ``pinocchio.Model``
#: (``pinocchio`` has no type information, so the model side is ``Any`` to a type checker)
ArmOrModel = ArmLike | Any


def arm_parts(arm: ArmOrModel, name: str = "arm") -> tuple[Any, FloatArray]:
    """``(pinocchio.Model, damping (nv,))`` of an :class:`ArmLike` or a bare ``pinocchio.Model``.

    Args:
        arm: an :class:`~twolink_pin.Arm` (or any :class:`ArmLike`) or a ``pinocchio.Model``
            (its ``damping`` field is the damping).
        name: the argument's name, for the error message.

    Returns:
        The model and a float copy of the damping [N m s/rad].

    Raises:
        InputError: ``arm`` is neither, or its damping has the wrong shape.
    """
    import pinocchio as pin

    if isinstance(arm, pin.Model):
        return arm, np.array(arm.damping, dtype=float)
    model = getattr(arm, "model", None)
    if not isinstance(model, pin.Model):
        raise InputError(
            f"{name}: expected an Arm or a pinocchio.Model, got {type(arm).__name__}", name
        )
    damping = np.asarray(getattr(arm, "damping", model.damping), dtype=float)
    if damping.shape != (model.nv,):
        raise InputError(f"{name}.damping: expected shape ({model.nv},), got {damping.shape}", name)
    return model, damping
