r"""The arm's inertial parameters as one ``(n_bodies, 10)`` array, and back into the URDF.

Body ``k`` is the rigid body moved by joint ``k + 1`` of the Pinocchio model (one per movable
joint, in the order of ``q``). Its ten numbers are Pinocchio's
(``pin.Inertia.toDynamicParameters``), in the joint's frame:

.. math::

    \pi = [m,\ m c_x,\ m c_y,\ m c_z,\ I_{xx},\ I_{xy},\ I_{yy},\ I_{xz},\ I_{yz},\ I_{zz}],
    \qquad I = I_c + m\,(\lVert c\rVert^2 \mathbf 1 - c c^T)

with :math:`I` the rotational inertia about the joint frame's origin, :math:`I_c` about the
centre of mass :math:`c`. The parameters are linear in the body's parts: Pinocchio merges every
link fixed to the body (fixed joints, locked joints, payloads) into it, and :math:`\pi` of the
merged body is the sum of the parts' :math:`\pi`.

Writing :math:`\pi` back (:func:`set_dynamic_parameters`): each body's **main link** (the child
link of its joint, whose frame is the joint frame) takes the difference
:math:`\pi_{main} = \pi - \pi_{rest}`, where :math:`\pi_{rest}` is what the other links merged
into the body contribute today. Links fixed to the body (tool flanges, payloads) keep their
inertials and visuals; only main links change, so the merged body equals :math:`\pi`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import ModelError
from twolink_pin.model import urdf_edits as edits

#: Names of the ten parameters of a body, in order.
NAMES = ("m", "mc_x", "mc_y", "mc_z", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

#: A merged-in part's share below this fraction of the body's scale is rounding: set to zero.
_SNAP_RTOL = 1e-12


def dynamic_parameters(model: Any) -> FloatArray:
    """``(njoints - 1, 10)`` parameters of the model's bodies (see the module docstring)."""
    return np.array(
        [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)], dtype=float
    ).reshape(model.njoints - 1, 10)


def to_parameters(value: edits.Inertial) -> FloatArray:
    """The ten parameters of a link's inertial, about the link frame's origin."""
    m, c = value.mass, value.com
    i = value.inertia + m * (float(c @ c) * np.eye(3) - np.outer(c, c))
    return np.array([m, *(m * c), i[0, 0], i[0, 1], i[1, 1], i[0, 2], i[1, 2], i[2, 2]])


def from_parameters(pi: FloatArray, link: str, scale: FloatArray | None = None) -> edits.Inertial:
    """The inertial of ten parameters (the inverse of :func:`to_parameters`).

    Args:
        pi: the ten parameters.
        link: name for error messages.
        scale: magnitudes of the terms ``pi`` was computed from (same shape); entries of
            ``pi`` below ``1e-12`` of them are rounding and set to zero.

    Raises:
        ModelError: a zero mass with a non-zero first moment (a centre of mass at infinity),
            or a body that fails :func:`~twolink_pin.model.urdf_edits.check_physical`.
    """
    pi = np.array(pi, dtype=float)
    if scale is not None:
        mass_scale = max(float(scale[0]), 1e-300)
        pi[0] = 0.0 if abs(pi[0]) <= _SNAP_RTOL * mass_scale else pi[0]
        lever = max(float(np.abs(scale[1:4]).max()), 1e-300)
        pi[1:4][np.abs(pi[1:4]) <= _SNAP_RTOL * lever] = 0.0
        rot = max(float(np.abs(scale[4:]).max()), 1e-300)
        pi[4:][np.abs(pi[4:]) <= _SNAP_RTOL * rot] = 0.0
    m, h = float(pi[0]), pi[1:4]
    xx, xy, yy, xz, yz, zz = pi[4:]
    i_origin = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    if m == 0.0:
        if np.any(h != 0.0):
            raise ModelError(
                f"link {link!r}: zero mass with a first moment m c = {h.tolist()} [kg m] "
                "(expected 0 when m = 0)",
                link,
            )
        com = np.zeros(3)
    elif m < 0.0:
        raise ModelError(f"link {link!r}: mass must be >= 0 [kg], got {m:g}", link)
    else:
        com = h / m
    value = edits.Inertial(
        m, com, i_origin - m * (float(com @ com) * np.eye(3) - np.outer(com, com))
    )
    edits.check_physical(link, value)
    return value


def main_links(root: ET.Element, model: Any) -> list[str]:
    """The main link of each body: the child link of each movable joint, in model order."""
    by_name = edits.joints(root)
    return [edits.child_link(by_name[name]) for name in list(model.names)[1:]]


def as_parameters(pi: ArrayLike, n: int) -> FloatArray:
    """``pi`` as a finite ``(n, 10)`` array, else a :class:`ModelError` naming ``pi``."""
    return edits.as_array("pi", pi, "pi", (n, 10))


def set_dynamic_parameters(root: ET.Element, model: Any, pi: ArrayLike) -> list[str]:
    """Rewrite the main links' inertials of ``root`` so that the merged bodies equal ``pi``.

    Args:
        root: the URDF's ``<robot>`` element the model was built from (edited in place).
        model: that model (joints locked as the arm has them).
        pi: ``(model.njoints - 1, 10)`` parameters (see :func:`dynamic_parameters`).

    Returns:
        The links whose inertial was rewritten (bodies whose parameters are unchanged are left
        as they are).

    Raises:
        ModelError: ``pi`` of the wrong shape or not finite; a body, or the main link that
            takes the difference, that is not physical (named with its joint and link).
    """
    current = dynamic_parameters(model)
    target = as_parameters(pi, current.shape[0])
    names = list(model.names)[1:]
    link_els = edits.links(root)
    changed = []
    for k, link in enumerate(main_links(root, model)):
        if np.array_equal(target[k], current[k]):
            continue
        try:
            from_parameters(target[k], link)
        except ModelError as exc:
            raise ModelError(f"pi[{k}] (body of joint {names[k]!r}): {exc}", link) from None
        main = to_parameters(edits.read_inertial(link_els[link]))
        rest = current[k] - main
        scale = np.maximum(np.abs(target[k]), np.abs(rest))
        try:
            value = from_parameters(target[k] - rest, link, scale)
        except ModelError as exc:
            raise ModelError(
                f"pi[{k}] (body of joint {names[k]!r}): the links fixed to {link!r} carry "
                f"{rest[0]:g} kg of the body, so {link!r} would not be physical: {exc}",
                link,
            ) from None
        edits.write_inertial(link_els[link], value)
        changed.append(link)
    return changed
