"""Every check run on a URDF's text before Pinocchio's C++ parser sees it.

:func:`check_urdf` checks the XML for everything that would make the parser fail, or give a
model that is not a fixed-base chain of revolute joints with a non-singular mass matrix, and
raises a :class:`~twolink_pin.exceptions.ModelError` naming the link or joint and the problem
(:func:`twolink_pin.model.urdf_prepare.prepare_urdf` runs it, then rewrites the text for the
parser). :func:`visual_problem` checks what only the visual model needs, and returns the
problem instead of raising, so that the dynamics stay usable without visuals.

Checked:

- the text parses as XML with a ``<robot>`` root; links and joints have unique names; every
  joint names an existing parent and child; one root link, no link with two parents;
- joint types: ``revolute``, ``continuous`` and ``fixed``; any other movable type only if the
  joint is in ``locked``; at least one movable joint that is not locked; revolute joints have a
  ``<limit>``; axes are non-zero;
- numbers (origins, axes, masses, inertias, limits, damping) are finite; a joint's lower
  limit is not above its upper limit;
- no ``<mimic>`` joint unless it is locked: the model would move it independently of the
  joint it mimics, so its dynamics would be wrong;
- masses are non-negative; inertia tensors are positive semi-definite and their principal
  moments satisfy the triangle inequality :math:`I_a + I_b \\ge I_c`;
- visual and collision shapes have positive sizes (box sizes, radii, lengths) and meshes
  non-zero scales (a malformed shape is left to :func:`visual_problem`, which keeps the
  dynamics usable without visuals);
- every movable joint carries some mass or inertia in its subtree (else ``M`` is singular).
  Massless links on fixed joints (tool frames) are fine.

Joint friction (``<dynamics friction=...>``, Coulomb friction) is not part of the model: only
``damping`` is; :func:`twolink_pin.model.urdf_load.build_model` warns when a moving joint has some.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Collection

import numpy as np

from twolink_pin.exceptions import ModelError

SUPPORTED_TYPES = ("revolute", "continuous")
LOCKABLE_TYPES = ("revolute", "continuous", "prismatic")
_KNOWN_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")

#: Relative tolerance of the inertia checks.
_INERTIA_RTOL = 1e-9


def _floats(text: str | None, n: int, what: str, element: str, default: str) -> list[float]:
    raw = default if text is None else text
    try:
        values = [float(s) for s in raw.split()]
    except ValueError:
        raise ModelError(f"{what}: expected {n} numbers, got {raw!r}", element) from None
    if len(values) != n or not all(math.isfinite(x) for x in values):
        raise ModelError(f"{what}: expected {n} finite numbers, got {raw!r}", element)
    return values


def _check_origin(parent: ET.Element, what: str, element: str) -> list[float]:
    origin = parent.find("origin")
    if origin is None:
        return [0.0, 0.0, 0.0]
    _floats(origin.get("rpy"), 3, f"{what} origin rpy", element, "0 0 0")
    return _floats(origin.get("xyz"), 3, f"{what} origin xyz", element, "0 0 0")


def _check_inertial(link: ET.Element, name: str) -> tuple[float, float]:
    """Validate a link's ``<inertial>``; return ``(mass, trace of inertia)``."""
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0, 0.0
    _check_origin(inertial, f"link {name!r} inertial", name)
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise ModelError(f"link {name!r}: <inertial> has no <mass>", name)
    (mass,) = _floats(mass_el.get("value"), 1, f"link {name!r} mass", name, "")
    if mass < 0:
        raise ModelError(f"link {name!r}: negative mass {mass:g} [kg]", name)
    inertia_el = inertial.find("inertia")
    if inertia_el is None:
        raise ModelError(f"link {name!r}: <inertial> has no <inertia>", name)
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    vals = {}
    for key in keys:
        raw = inertia_el.get(key)
        if raw is None:
            raise ModelError(f"link {name!r}: <inertia> lacks {key}", name)
        (vals[key],) = _floats(raw, 1, f"link {name!r} inertia {key}", name, "")
    ixx, ixy, ixz, iyy, iyz, izz = (vals[key] for key in keys)
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments = np.linalg.eigvalsh(tensor)
    tol = _INERTIA_RTOL * max(float(np.abs(moments).max()), 1e-300)
    if moments[0] < -tol:
        raise ModelError(
            f"link {name!r}: inertia tensor is not positive semi-definite "
            f"(principal moments {np.array2string(moments, precision=4)} [kg m^2])",
            name,
        )
    if moments[0] + moments[1] < moments[2] - tol:
        raise ModelError(
            f"link {name!r}: inertia violates the triangle inequality: principal moments "
            f"{moments[0]:.4g} + {moments[1]:.4g} < {moments[2]:.4g} [kg m^2]",
            name,
        )
    return mass, float(moments.sum())


#: Geometry shapes a visual model loads: name -> {attribute: count of numbers}.
_SHAPES: dict[str, dict[str, int]] = {
    "box": {"size": 3},
    "cylinder": {"radius": 1, "length": 1},
    "sphere": {"radius": 1},
    "mesh": {},
}
#: Sizes that must be positive, per shape (capsules too: Pinocchio reads them for collisions).
_SIZES: dict[str, dict[str, int]] = {**_SHAPES, "capsule": {"radius": 1, "length": 1}}


def _numbers(raw: str | None) -> list[float] | None:
    """The numbers in ``raw``, or None if it does not parse (left to :func:`visual_problem`)."""
    try:
        return None if raw is None else [float(x) for x in raw.split()]
    except ValueError:
        return None


def _numbers_ok(raw: str | None, n: int) -> bool:
    values = _numbers(raw)
    return values is not None and len(values) == n and all(math.isfinite(x) for x in values)


def _check_shapes(link: ET.Element, name: str) -> None:
    """Reject visual and collision shapes of zero or negative size, or meshes of zero scale."""
    for tag in ("visual", "collision"):
        for element in link.findall(tag):
            geometry = element.find("geometry")
            for shape in [] if geometry is None else list(geometry):
                for key, n in _SIZES.get(shape.tag, {}).items():
                    values = _numbers(shape.get(key))
                    if values is not None and len(values) == n and not min(values) > 0:
                        raise ModelError(
                            f"link {name!r} {tag}: <{shape.tag}> {key}={shape.get(key)!r}; "
                            f"expected {'sizes' if n > 1 else 'a value'} > 0 [m]",
                            name,
                        )
                scale = _numbers(shape.get("scale")) if shape.tag == "mesh" else None
                if scale is not None and len(scale) == 3 and 0.0 in scale:
                    raise ModelError(
                        f"link {name!r} {tag}: <mesh> scale={shape.get('scale')!r}; expected "
                        "non-zero scales",
                        name,
                    )


def _element_problem(el: ET.Element, where: str) -> str | None:
    origin = el.find("origin")
    if origin is not None:
        for key in ("xyz", "rpy"):
            if origin.get(key) is not None and not _numbers_ok(origin.get(key), 3):
                return f"{where}: origin {key}={origin.get(key)!r}"
    geometry = el.find("geometry")
    shapes = [] if geometry is None else [c for c in geometry if c.tag in _SHAPES]
    if len(shapes) != 1:
        return f"{where}: <geometry> needs exactly one of {', '.join(_SHAPES)}"
    shape = shapes[0]
    for key, n in _SHAPES[shape.tag].items():
        if not _numbers_ok(shape.get(key), n):
            return f"{where}: <{shape.tag}> {key}={shape.get(key)!r}"
    if shape.tag == "mesh":
        if not shape.get("filename"):
            return f"{where}: <mesh> has no filename"
        if shape.get("scale") is not None and not _numbers_ok(shape.get("scale"), 3):
            return f"{where}: <mesh> scale={shape.get('scale')!r}"
    return None


def _material_problem(material: ET.Element, where: str) -> str | None:
    if material.get("name") is None:  # an empty name is accepted, a missing one is not
        return f"{where}: <material> has no name attribute"
    color = material.find("color")
    if color is not None and not _numbers_ok(color.get("rgba"), 4):
        return f"{where}: <color> rgba={color.get('rgba')!r}"
    texture = material.find("texture")
    if texture is not None and not texture.get("filename"):
        return f"{where}: <texture> has no filename"
    return None


def visual_problem(text: str) -> str | None:
    """Why the visual and collision elements of a URDF cannot be parsed, or ``None``.

    Checked in Python before Pinocchio's parser sees them: each has exactly one known shape with
    finite dimensions, meshes have a file name, materials a name and 4 rgba numbers.
    """
    root = ET.fromstring(text)
    for material in root.findall("material"):
        problem = _material_problem(material, "robot")
        if problem:
            return problem
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                where = f"link {link.get('name')!r} {tag}"
                problem = _element_problem(el, where)
                mat = el.find("material")
                if problem is None and tag == "visual" and mat is not None:
                    problem = _material_problem(mat, where)
                if problem:
                    return problem
    return None


def _parse(text: str) -> ET.Element:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"URDF does not parse as XML: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"URDF root element must be <robot>, got <{root.tag}>")
    if not root.get("name"):
        raise ModelError("URDF <robot> has no name attribute")
    version = root.get("version")
    if version is not None and version.strip() not in ("1", "1.0"):
        raise ModelError(f"URDF version {version!r} is not supported (only 1.0)")
    return root


def _check_joint(joint: ET.Element, name: str, locked: Collection[str]) -> str:
    """Validate one joint's attributes; return its type."""
    jtype = joint.get("type")
    if jtype not in _KNOWN_TYPES:
        raise ModelError(f"joint {name!r}: unknown joint type {jtype!r}", name)
    if jtype != "fixed" and jtype not in SUPPORTED_TYPES and name not in locked:
        hint = f"; lock it with locked_joints=[{name!r}]" if jtype in LOCKABLE_TYPES else ""
        raise ModelError(
            f"joint {name!r} has type {jtype!r}; only revolute, continuous and fixed joints "
            f"are supported{hint}",
            name,
        )
    if name in locked and jtype not in LOCKABLE_TYPES:
        raise ModelError(f"joint {name!r} of type {jtype!r} cannot be locked", name)
    _check_origin(joint, f"joint {name!r}", name)
    if jtype != "fixed":
        axis_el = joint.find("axis")
        axis = _floats(
            None if axis_el is None else axis_el.get("xyz"),
            3,
            f"joint {name!r} axis",
            name,
            "1 0 0",
        )
        if math.hypot(*axis) == 0.0:
            raise ModelError(f"joint {name!r}: axis is zero", name)
    limit = joint.find("limit")
    if jtype in ("revolute", "prismatic") and limit is None:
        raise ModelError(f"joint {name!r}: a {jtype} joint needs a <limit> element", name)
    if limit is not None:
        bounds = {}
        for key in ("lower", "upper", "effort", "velocity"):
            if limit.get(key) is not None:
                (bounds[key],) = _floats(limit.get(key), 1, f"joint {name!r} limit {key}", name, "")
            elif key in ("effort", "velocity") and jtype != "continuous":
                raise ModelError(f"joint {name!r}: <limit> has no {key}", name)
        lower, upper = bounds.get("lower", 0.0), bounds.get("upper", 0.0)  # URDF defaults: 0
        if jtype != "continuous" and lower > upper:
            raise ModelError(
                f"joint {name!r}: limit lower={lower:g} is above upper={upper:g}; expected "
                "lower <= upper",
                name,
            )
    mimic = joint.find("mimic")
    if mimic is not None and jtype != "fixed" and name not in locked:
        raise ModelError(
            f"joint {name!r} mimics joint {mimic.get('joint')!r} (<mimic>), which the model "
            "cannot follow: it would move independently and give wrong dynamics; lock it with "
            f"locked_joints=[{name!r}]",
            name,
        )
    dyn = joint.find("dynamics")
    if dyn is not None:
        if dyn.get("damping") is None and dyn.get("friction") is None:
            raise ModelError(f"joint {name!r}: <dynamics> has neither damping nor friction", name)
        for key in ("damping", "friction"):
            if dyn.get(key) is not None:
                (val,) = _floats(dyn.get(key), 1, f"joint {name!r} {key}", name, "")
                if val < 0:
                    raise ModelError(f"joint {name!r}: negative {key} {val:g}", name)
    return str(jtype)


def _link_name(joint: ET.Element, tag: str, name: str, links: Collection[str]) -> str:
    el = joint.find(tag)
    link = None if el is None else el.get("link")
    if link is None:
        raise ModelError(f"joint {name!r}: missing <{tag} link=...>", name)
    if link not in links:
        raise ModelError(f"joint {name!r}: {tag} link {link!r} is not defined", name)
    return link


def check_urdf(text: str, locked: Collection[str] = ()) -> ET.Element:
    """Validate a URDF for the dynamics.

    Args:
        text: the URDF's XML.
        locked: names of joints that will be locked (removed) after parsing; these may be
            prismatic, and do not count as movable joints.

    Returns:
        The parsed ``<robot>`` element (every check passed).

    Raises:
        ModelError: naming the link or joint and the problem (see the module docstring).
    """
    root = _parse(text)
    links: dict[str, tuple[float, float]] = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise ModelError("URDF has a <link> without a name")
        if name in links:
            raise ModelError(f"link {name!r} is defined twice", name)
        links[name] = _check_inertial(link, name)
        _check_shapes(link, name)
    if not links:
        raise ModelError("URDF has no <link>")

    joints = root.findall("joint")
    names = [j.get("name") or "" for j in joints]
    unknown_locked = sorted(set(locked) - set(names))
    if unknown_locked:
        raise ModelError(
            f"locked_joints: no joint named {', '.join(map(repr, unknown_locked))}; "
            f"joints: {', '.join(names)}",
            unknown_locked[0],
        )
    children: dict[str, list[str]] = {name: [] for name in links}
    parent_of: dict[str, str] = {}
    movable: list[tuple[str, str]] = []  # (joint, child link)
    seen: set[str] = set()
    for joint, name in zip(joints, names, strict=True):
        if not name:
            raise ModelError("URDF has a <joint> without a name")
        if name in seen:
            raise ModelError(f"joint {name!r} is defined twice", name)
        seen.add(name)
        jtype = _check_joint(joint, name, locked)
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
        raise ModelError(f"URDF must be one tree: found {what} {roots}")
    reached = _subtree(roots[0], children)
    if len(reached) != len(links):
        raise ModelError(f"links not attached to the tree: {sorted(set(links) - set(reached))}")
    if not movable:
        raise ModelError("URDF has no movable joint (only fixed or locked joints)")

    for name, child in movable:
        sub = _subtree(child, children)
        if all(links[link] == (0.0, 0.0) for link in sub):
            raise ModelError(
                f"joint {name!r} moves links {sub} that have no mass and no inertia, "
                "so the mass matrix would be singular",
                name,
            )

    return root


def _subtree(link: str, children: dict[str, list[str]]) -> list[str]:
    out, stack = [], [link]
    while stack:
        cur = stack.pop()
        if cur in out:  # pragma: no cover - cycles are caught by the single-parent rule
            continue
        out.append(cur)
        stack.extend(children[cur])
    return out
