"""A copy of an :class:`~twolink_pin.Arm` with other inertias, damping and armature.

TODO(integrator): switch to ``arm.with_dynamic_parameters(pi)`` once ``Arm`` has it (same
layout: ``(n_links, 10)`` in ``Inertia.toDynamicParameters`` order); until then this private
helper copies the ``pin.Model`` and sets ``model.inertias[j]`` itself.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pinocchio as pin

from twolink_pin._validation import FloatArray


def dynamic_parameters(arm: Any) -> FloatArray:
    """The links' dynamic parameters ``(n_links, 10)`` (joint ``j`` is row ``j - 1``)."""
    model = arm.model
    return np.array([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])


def arm_with(
    arm: Any,
    pi: FloatArray,
    damping: FloatArray | None = None,
    armature: FloatArray | None = None,
) -> Any:
    """A new arm like ``arm`` with link parameters ``pi`` ``(n_links, 10)``.

    Args:
        arm: the :class:`~twolink_pin.Arm` to copy (kept unchanged).
        pi: dynamic parameters per link, Pinocchio's order (consistent, or Pinocchio's
            algorithms may fail).
        damping: joint viscous damping ``(nv,)`` [N m s/rad]; default ``arm``'s.
        armature: joint armature ``(nv,)`` [kg m^2]; default ``arm``'s.

    Returns:
        An independent :class:`~twolink_pin.Arm` (its own model and data); its ``params`` is
        ``None``, since the ``from_params`` parameters no longer describe it.
    """
    model = pin.Model(arm.model)
    for j in range(1, model.njoints):
        model.inertias[j] = pin.Inertia.FromDynamicParameters(np.asarray(pi[j - 1], float))
    if armature is not None:
        model.armature = np.asarray(armature, float).copy()
    damp = arm.damping if damping is None else np.asarray(damping, float)
    source = replace(arm._source, params=None)
    return type(arm)(model, source, arm._geometry.fresh(), damp)
