"""The parameters in which two arms differ, as records for reports and ``results.json``.

:func:`parameter_diff` compares what the edits of :mod:`twolink_pin.model.arm_edits` change:
gravity, the joints, every link's inertial (mass, centre of mass, inertia about it, in the link
frame), links present in one arm only (a leaf fixed to the tree is reported as a ``payload``),
and each joint's damping and armature. It does not compare the kinematics (joint origins, axes)
or the visuals.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from twolink_pin.model import urdf_edits as edits

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.model.arm_like import DescribedArm

#: Values differ when ``|a - b| > RTOL * max(|a|, |b|)`` (largest entry of the parameter).
RTOL = 1e-12

#: A value of a record: a number, a list of numbers, a payload's description, or ``None``.
Value = float | list[float] | list[str] | dict[str, Any] | None


@dataclass(frozen=True)
class ParameterChange:
    """One parameter in which two arms differ.

    Attributes:
        element: the link or joint it belongs to, or ``"arm"`` (gravity, the joint list).
        parameter: ``"g"`` [m/s^2], ``"joints"``, ``"mass"`` [kg], ``"com"`` [m],
            ``"inertia"`` (about the com, link axes, ``[ixx, ixy, ixz, iyy, iyz, izz]``
            [kg m^2]), ``"payload"`` or ``"link"`` (present in one arm only),
            ``"damping"`` [N m s/rad] or ``"armature"`` [kg m^2].
        value: the first arm's value (``None``: it has no such element).
        other: the second arm's value.
    """

    element: str
    parameter: str
    value: Value
    other: Value

    def to_dict(self) -> dict[str, Any]:
        """The record as a JSON-ready dict with keys element, parameter, value, other."""
        return {
            "element": self.element,
            "parameter": self.parameter,
            "value": self.value,
            "other": self.other,
        }


def _differ(a: Any, b: Any) -> bool:
    x, y = np.atleast_1d(np.asarray(a, dtype=float)), np.atleast_1d(np.asarray(b, dtype=float))
    scale = max(float(np.abs(x).max()), float(np.abs(y).max()))
    return bool(np.any(np.abs(x - y) > RTOL * scale))


def _link_values(link: ET.Element) -> dict[str, Value]:
    inertial = edits.read_inertial(link)
    return {"mass": inertial.mass, "com": inertial.com.tolist(), "inertia": inertial.six()}


def _lone_link(root: ET.Element, name: str) -> tuple[str, dict[str, Any]]:
    """How to report a link that the other arm lacks: ``payload`` if a fixed leaf."""
    joints = list(edits.joints(root).values())
    parent = next((j for j in joints if edits.child_link(j) == name), None)
    leaf = not any(edits.parent_link(j) == name for j in joints)
    values: dict[str, Any] = dict(_link_values(edits.links(root)[name]))
    if parent is None:
        return "link", values
    origin = parent.find("origin")
    offset = (
        [0.0, 0.0, 0.0]
        if origin is None
        else [float(x) for x in origin.get("xyz", "0 0 0").split()]
    )
    values = {"frame": edits.parent_link(parent), "offset": offset, **values}
    return ("payload" if leaf and parent.get("type") == "fixed" else "link"), values


def parameter_diff(a: DescribedArm, b: DescribedArm) -> list[ParameterChange]:
    """The parameters in which arm ``a`` differs from arm ``b`` (empty if none).

    Args:
        a: the first arm (its values are the records' ``value``).
        b: the second arm (``other``).

    Returns:
        Records in the order: gravity and joints, links of ``a`` (then links only ``b`` has),
        joints' damping and armature.
    """
    out: list[ParameterChange] = []
    if _differ(a.gravity_constant, b.gravity_constant):
        out.append(ParameterChange("arm", "g", a.gravity_constant, b.gravity_constant))
    if a.joint_names != b.joint_names:
        out.append(ParameterChange("arm", "joints", a.joint_names, b.joint_names))
    root_a, root_b = edits.parse(a.urdf_text), edits.parse(b.urdf_text)
    links_a, links_b = edits.links(root_a), edits.links(root_b)
    for name, el in links_a.items():
        if name not in links_b:
            kind, values = _lone_link(root_a, name)
            out.append(ParameterChange(name, kind, values, None))
            continue
        va, vb = _link_values(el), _link_values(links_b[name])
        for key in ("mass", "com", "inertia"):
            if _differ(va[key], vb[key]):
                out.append(ParameterChange(name, key, va[key], vb[key]))
    for name in links_b:
        if name not in links_a:
            kind, values = _lone_link(root_b, name)
            out.append(ParameterChange(name, kind, None, values))
    for key, va_, vb_ in (
        ("damping", a.damping, b.damping),
        ("armature", a.armature, b.armature),
    ):
        by_name = dict(zip(b.joint_names, vb_.tolist(), strict=True))
        for joint, value in zip(a.joint_names, va_.tolist(), strict=True):
            if joint in by_name and _differ(value, by_name[joint]):
                out.append(ParameterChange(joint, key, value, by_name[joint]))
    return out
