"""The text Pinocchio's URDF parser is given: checked, then rewritten for the dynamics.

:func:`prepare_urdf` runs every check of :func:`twolink_pin.model.urdf_check.check_urdf`, then
rewrites ``continuous`` joints as ``revolute`` ones with wide limits (:data:`CONTINUOUS_LIMIT`),
so that ``q`` holds angles and ``nq == nv``, and removes the elements that do not affect the
dynamics.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Collection

from twolink_pin.model.urdf_check import check_urdf

#: Position limit [rad] given to joints that the URDF declares ``continuous``.
CONTINUOUS_LIMIT = 1.0e4

#: Effort [N m] and velocity [rad/s] limits given to continuous joints that declare none.
_NO_LIMIT = "1e9"

#: Elements that do not affect the dynamics, removed before Pinocchio's parser sees the text
#: (the visual model is built from the original text, separately).
_STRIP_ROBOT = ("material", "gazebo", "transmission")
_STRIP_LINK = ("visual", "collision")
_STRIP_JOINT = ("calibration", "safety_controller", "mimic")


def prepare_urdf(text: str, locked: Collection[str] = (), *, keep_visuals: bool = False) -> str:
    """Validate a URDF and return the text for Pinocchio's parser.

    Args:
        text: the URDF's XML.
        locked: names of joints that will be locked (removed) after parsing (revolute,
            continuous or prismatic); they do not count as movable joints.
        keep_visuals: keep visual and material elements (for building the visual model).

    Returns:
        The URDF text for the dynamics: ``continuous`` joints rewritten as ``revolute`` ones
        with limits :math:`\\pm` :data:`CONTINUOUS_LIMIT` [rad]; visual, collision, material,
        gazebo and transmission elements, and joints' calibration, safety_controller and mimic
        elements removed (a mimic joint must be locked, so its mimic element is moot).

    Raises:
        ModelError: naming the link or joint and the problem (see
            :mod:`twolink_pin.model.urdf_check`).
    """
    return prepare_root(check_urdf(text, locked), keep_visuals=keep_visuals)


def prepare_root(root: ET.Element, *, keep_visuals: bool = False) -> str:
    """:func:`prepare_urdf` on a ``<robot>`` element that passed :func:`check_urdf` (changed in
    place)."""
    continuous = [j for j in root.findall("joint") if j.get("type") == "continuous"]
    _strip_for_dynamics(root, keep_visuals)
    for joint in continuous:
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit")
        limit.set("lower", repr(-CONTINUOUS_LIMIT))
        limit.set("upper", repr(CONTINUOUS_LIMIT))
        for key in ("effort", "velocity"):
            if limit.get(key) is None:
                limit.set(key, _NO_LIMIT)
    return ET.tostring(root, encoding="unicode")


def _strip_for_dynamics(root: ET.Element, keep_visuals: bool) -> None:
    for tag in _STRIP_ROBOT[keep_visuals:]:
        for el in root.findall(tag):
            root.remove(el)
    link_tags = _STRIP_LINK[keep_visuals:]
    for parent_tag, tags in (("link", link_tags), ("joint", _STRIP_JOINT)):
        for parent in root.findall(parent_tag):
            for tag in tags:
                for el in parent.findall(tag):
                    parent.remove(el)
