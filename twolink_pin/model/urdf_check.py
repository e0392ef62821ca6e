"""Every check run on a URDF's text before Pinocchio's C++ parser sees it.

:func:`check_urdf` checks the XML for everything that would make the parser fail, or give a
model that is not a fixed-base tree of revolute and prismatic joints with a non-singular mass
matrix, and
raises a :class:`~twolink_pin.exceptions.ModelError` naming the link or joint and the problem
(:func:`twolink_pin.model.urdf_prepare.prepare_urdf` runs it, then rewrites the text for the
parser). The visual and collision elements are checked by :mod:`twolink_pin.model.
urdf_visual_check` (:func:`visual_problem` returns the problem instead of raising, so that the
dynamics stay usable without visuals).

Checked:

- the text parses as XML (valid Unicode, nested at most
  :data:`~twolink_pin.model.model_bounds.MAX_XML_DEPTH` deep) with a ``<robot>`` root; links
  and joints have unique names of at most :data:`~twolink_pin.model.model_bounds.MAX_NAME`
  characters; at most :data:`~twolink_pin.model.model_bounds.MAX_LINKS` links and joints;
  every joint names an existing parent and child; one root link, no link with two parents;
- joint types: ``revolute``, ``continuous``, ``prismatic`` and ``fixed`` (``floating`` and
  ``planar`` are refused); at least one and at most :data:`~twolink_pin.model.model_bounds.
  MAX_JOINTS` movable joints that are not locked; revolute and prismatic joints have a
  ``<limit>``, prismatic ones with ``lower < upper`` [m]; axes are non-zero and can be
  normalised;
- numbers (origins, axes, masses, inertias, limits, damping) are finite; origins' ``xyz`` within
  :data:`~twolink_pin.model.model_bounds.MAX_OFFSET` [m]; a joint's lower limit is not above
  its upper limit; effort and velocity limits are not negative; damping is within
  :data:`~twolink_pin.model.model_bounds.MAX_DAMPING`;
- no ``<mimic>`` joint unless it is locked: the model would move it independently of the
  joint it mimics, so its dynamics would be wrong;
- masses are non-negative; inertia tensors are positive semi-definite and their principal
  moments satisfy the triangle inequality :math:`I_a + I_b \\ge I_c`;
- visual and collision shapes have positive sizes (box sizes, radii, lengths) and meshes
  non-zero scales (a malformed shape is left to :func:`visual_problem`, which keeps the
  dynamics usable without visuals);
- every movable joint carries some mass or inertia in its subtree (else ``M`` is singular).
  Massless links on fixed joints (tool frames) are fine.

Not refused, but warned about by :func:`twolink_pin.model.urdf_load.build_model` (a
:class:`~twolink_pin.exceptions.ModelWarning`): joint friction (``<dynamics friction=...>``,
Coulomb friction), which the model ignores (only ``damping`` is modelled); and a link with zero
mass but a non-zero inertia (:func:`massless_inertia_links`), which no body has, though
Pinocchio takes it (example-robot-data's ``bolt`` feet have it).

Values are quoted in messages with :func:`~twolink_pin.model.model_bounds.shown`, cut when long.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Collection

import numpy as np

from twolink_pin.exceptions import ModelError
from twolink_pin.model.model_bounds import (
    MAX_JOINTS,
    MAX_LINKS,
    MAX_NAME,
    MAX_XML_DEPTH,
    check_origin,
    count_problem,
    floats,
    shown,
    shown_list,
)
from twolink_pin.model.urdf_joint_check import LOCKABLE_TYPES, SUPPORTED_TYPES, check_joint
from twolink_pin.model.urdf_visual_check import check_shapes, visual_problem

__all__ = ["LOCKABLE_TYPES", "SUPPORTED_TYPES", "check_urdf", "massless_inertia_links",
           "visual_problem"]  # fmt: skip

#: Relative tolerance of the inertia checks.
_INERTIA_RTOL = 1e-9
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _check_inertial(link: ET.Element, name: str) -> tuple[float, float]:
    """Validate a link's ``<inertial>``; return ``(mass, largest principal moment)``."""
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0, 0.0
    check_origin(inertial, f"link {name!r} inertial", name)
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise ModelError(f"link {name!r}: <inertial> has no <mass>", name)
    (mass,) = floats(mass_el.get("value"), 1, f"link {name!r} mass", name, "")
    if mass < 0:
        raise ModelError(f"link {name!r}: negative mass {mass:g} [kg]", name)
    inertia_el = inertial.find("inertia")
    if inertia_el is None:
        raise ModelError(f"link {name!r}: <inertial> has no <inertia>", name)
    vals = {}
    for key in _INERTIA_KEYS:
        raw = inertia_el.get(key)
        if raw is None:
            raise ModelError(f"link {name!r}: <inertia> lacks {key}", name)
        (vals[key],) = floats(raw, 1, f"link {name!r} inertia {key}", name, "")
    ixx, ixy, ixz, iyy, iyz, izz = (vals[key] for key in _INERTIA_KEYS)
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    scale = max(float(np.abs(tensor).max()), 1e-300)
    unit = np.linalg.eigvalsh(tensor / scale)  # scaled: no overflow for huge entries
    moments = unit * scale
    if unit[0] < -_INERTIA_RTOL * max(float(np.abs(unit).max()), 1e-300):
        raise ModelError(
            f"link {name!r}: inertia tensor is not positive semi-definite "
            f"(principal moments {np.array2string(moments, precision=4)} [kg m^2])",
            name,
        )
    if unit[0] + unit[1] < unit[2] - _INERTIA_RTOL * float(np.abs(unit).max()):
        raise ModelError(
            f"link {name!r}: inertia violates the triangle inequality: principal moments "
            f"{moments[0]:.4g} + {moments[1]:.4g} < {moments[2]:.4g} [kg m^2]",
            name,
        )
    return mass, float(np.abs(tensor).max())


def massless_inertia_links(root: ET.Element) -> list[str]:
    """Links of a checked ``<robot>`` with zero mass but a non-zero rotational inertia."""
    out = []
    for link in root.findall("link"):
        mass = link.find("inertial/mass")
        inertia = link.find("inertial/inertia")
        if mass is None or inertia is None or float(mass.get("value", "0")) != 0.0:
            continue
        if any(float(inertia.get(key, "0")) != 0.0 for key in _INERTIA_KEYS):
            out.append(str(link.get("name")))
    return out


def _depth_problem(root: ET.Element) -> str | None:
    """Why ``root`` nests too deep (checked without recursion), or ``None``."""
    stack = [(root, 1)]
    while stack:
        el, depth = stack.pop()
        if depth > MAX_XML_DEPTH:
            return (
                f"URDF nests XML elements more than {MAX_XML_DEPTH} levels deep (a URDF needs "
                f"about 6): <{shown(el.tag, 30)[1:-1]}> at level {depth}"
            )
        stack.extend((child, depth + 1) for child in el)
    return None


def _parse(text: str) -> ET.Element:
    if not isinstance(text, str):
        raise ModelError(f"URDF text: expected a str, got {type(text).__name__}", argument="text")
    too_many = count_problem(text)
    if too_many:
        raise ModelError(too_many)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"URDF does not parse as XML: {exc}") from None
    except UnicodeEncodeError as exc:  # a lone surrogate: not Unicode text
        bad = exc.object[exc.start : exc.end]
        raise ModelError(
            f"URDF text holds {bad!r} at index {exc.start}, a lone surrogate (not valid "
            "Unicode); decode files strictly or pass the file's path",
            argument="source",
        ) from None
    problem = _depth_problem(root)
    if problem:
        raise ModelError(problem)
    if root.tag != "robot":
        raise ModelError(f"URDF root element must be <robot>, got <{shown(root.tag)[1:-1]}>")
    if not root.get("name"):
        raise ModelError("URDF <robot> has no name attribute")
    version = root.get("version")
    if version is not None and version.strip() not in ("1", "1.0"):
        raise ModelError(f"URDF version {shown(version)} is not supported (only 1.0)")
    return root


def _link_name(joint: ET.Element, tag: str, name: str, links: Collection[str]) -> str:
    el = joint.find(tag)
    link = None if el is None else el.get("link")
    if link is None:
        raise ModelError(f"joint {name!r}: missing <{tag} link=...>", name)
    if link not in links:
        raise ModelError(f"joint {name!r}: {tag} link {shown(link)} is not defined", name)
    return link


def _names(elements: list[ET.Element], kind: str) -> list[str]:
    """The elements' names: present, unique, not too long; and not too many elements."""
    if len(elements) > MAX_LINKS:
        raise ModelError(f"URDF has {len(elements)} <{kind}> elements; at most {MAX_LINKS}")
    names: list[str] = []
    seen: set[str] = set()
    for el in elements:
        name = el.get("name")
        if not name:
            raise ModelError(f"URDF has a <{kind}> without a name")
        if len(name) > MAX_NAME:
            raise ModelError(
                f"{kind} name {shown(name)} is too long (at most {MAX_NAME} characters)"
            )
        if name in seen:
            raise ModelError(f"{kind} {name!r} is defined twice", name)
        seen.add(name)
        names.append(name)
    return names


def check_urdf(text: str, locked: Collection[str] = ()) -> ET.Element:
    """Validate a URDF for the dynamics.

    Args:
        text: the URDF's XML.
        locked: names of joints that will be locked (removed) after parsing (revolute,
            continuous or prismatic); they do not count as movable joints.

    Returns:
        The parsed ``<robot>`` element (every check passed).

    Raises:
        ModelError: naming the link or joint and the problem (see the module docstring).
    """
    root = _parse(text)
    link_elements = root.findall("link")
    links: dict[str, tuple[float, float]] = {}
    for link, name in zip(link_elements, _names(link_elements, "link"), strict=True):
        links[name] = _check_inertial(link, name)
        check_shapes(link, name)
    if not links:
        raise ModelError("URDF has no <link>")

    joints = root.findall("joint")
    names = _names(joints, "joint")
    unknown_locked = sorted(set(locked) - set(names))
    if unknown_locked:
        raise ModelError(
            f"locked_joints: no joint named {shown_list(unknown_locked)}; joints: "
            + ", ".join(names[:20])
            + (f", ... ({len(names) - 20} more)" if len(names) > 20 else ""),
            unknown_locked[0],
        )
    children: dict[str, list[str]] = {name: [] for name in links}
    parent_of: dict[str, str] = {}
    movable: list[tuple[str, str]] = []  # (joint, child link)
    for joint, name in zip(joints, names, strict=True):
        jtype = check_joint(joint, name, locked)
        parent = _link_name(joint, "parent", name, links)
        child = _link_name(joint, "child", name, links)
        if child in parent_of:
            raise ModelError(
                f"link {child!r} has two parent joints ({parent_of[child]!r}, {name!r})", child
            )
        parent_of[child] = name
        children[parent].append(child)
        if jtype != "fixed" and name not in locked:
            movable.append((name, child))

    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        what = "no root link (the joints form a cycle)" if not roots else f"{len(roots)} roots"
        raise ModelError(f"URDF must be one tree: found {what} [{shown_list(roots)}]")
    reached = _subtree(roots[0], children)
    if len(reached) != len(links):
        raise ModelError(
            f"links not attached to the tree: [{shown_list(sorted(set(links) - set(reached)))}]"
        )
    if not movable:
        raise ModelError("URDF has no movable joint (only fixed or locked joints)")
    if len(movable) > MAX_JOINTS:
        raise ModelError(
            f"URDF has {len(movable)} movable joints (not fixed, not locked); at most "
            f"{MAX_JOINTS} are supported (twolink_pin.model.model_bounds.MAX_JOINTS: the "
            "dynamics' working memory grows as the cube of the joint count); lock some with "
            "locked_joints=[...]"
        )

    for name, child in movable:
        sub = _subtree(child, children)
        if all(links[link] == (0.0, 0.0) for link in sub):
            raise ModelError(
                f"joint {name!r} moves links [{shown_list(sub)}] that have no mass and no "
                "inertia, so the mass matrix would be singular",
                name,
            )

    return root


def _subtree(link: str, children: dict[str, list[str]]) -> list[str]:
    out, seen, stack = [], set(), [link]
    while stack:
        cur = stack.pop()
        if cur in seen:  # pragma: no cover - cycles are caught by the single-parent rule
            continue
        seen.add(cur)
        out.append(cur)
        stack.extend(children[cur])
    return out
