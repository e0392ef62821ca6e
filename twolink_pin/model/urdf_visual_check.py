"""The checks of a URDF's visual and collision elements (shapes, meshes, materials).

:func:`check_shapes` refuses shapes of zero or negative size and meshes of zero scale (they
would make the collision model degenerate); :func:`twolink_pin.model.urdf_check.check_urdf` runs
it on every link. :func:`visual_problem` checks what only the visual model needs, and returns
the problem instead of raising, so that the dynamics stay usable without visuals
(:class:`~twolink_pin.model.visuals.VisualGeometry` then warns). Values are quoted with
:func:`~twolink_pin.model.model_bounds.shown`, cut when long.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from twolink_pin.exceptions import ModelError
from twolink_pin.model.model_bounds import MAX_VISUALS, shown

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


def check_shapes(link: ET.Element, name: str) -> None:
    """Reject visual and collision shapes of zero or negative size, or meshes of zero scale."""
    for tag in ("visual", "collision"):
        for element in link.findall(tag):
            geometry = element.find("geometry")
            for shape in [] if geometry is None else list(geometry):
                for key, n in _SIZES.get(shape.tag, {}).items():
                    values = _numbers(shape.get(key))
                    if values is not None and len(values) == n and not min(values) > 0:
                        raise ModelError(
                            f"link {shown(name)} {tag}: <{shape.tag}> "
                            f"{key}={shown(shape.get(key))}; expected "
                            f"{'sizes' if n > 1 else 'a value'} > 0 [m]",
                            name,
                        )
                scale = _numbers(shape.get("scale")) if shape.tag == "mesh" else None
                if scale is not None and len(scale) == 3 and 0.0 in scale:
                    raise ModelError(
                        f"link {shown(name)} {tag}: <mesh> "
                        f"scale={shown(shape.get('scale'))}; expected non-zero scales",
                        name,
                    )


def _element_problem(el: ET.Element, where: str) -> str | None:
    origin = el.find("origin")
    if origin is not None:
        for key in ("xyz", "rpy"):
            if origin.get(key) is not None and not _numbers_ok(origin.get(key), 3):
                return f"{where}: origin {key}={shown(origin.get(key))}"
    geometry = el.find("geometry")
    shapes = [] if geometry is None else [c for c in geometry if c.tag in _SHAPES]
    if len(shapes) != 1:
        return f"{where}: <geometry> needs exactly one of {', '.join(_SHAPES)}"
    shape = shapes[0]
    for key, n in _SHAPES[shape.tag].items():
        if not _numbers_ok(shape.get(key), n):
            return f"{where}: <{shape.tag}> {key}={shown(shape.get(key))}"
    if shape.tag == "mesh":
        if not shape.get("filename"):
            return f"{where}: <mesh> has no filename"
        if shape.get("scale") is not None and not _numbers_ok(shape.get("scale"), 3):
            return f"{where}: <mesh> scale={shown(shape.get('scale'))}"
    return None


def _material_problem(material: ET.Element, where: str) -> str | None:
    if material.get("name") is None:  # an empty name is accepted, a missing one is not
        return f"{where}: <material> has no name attribute"
    color = material.find("color")
    if color is not None and not _numbers_ok(color.get("rgba"), 4):
        return f"{where}: <color> rgba={shown(color.get('rgba'))}"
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
    shapes = sum(
        len(link.findall(t)) for link in root.findall("link") for t in ("visual", "collision")
    )
    if shapes > MAX_VISUALS:
        return (
            f"the URDF has {shapes} <visual> and <collision> elements, more than the "
            f"{MAX_VISUALS} whose geometry is built for the viewer"
        )
    for material in root.findall("material"):
        problem = _material_problem(material, "robot")
        if problem:
            return problem
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                where = f"link {shown(link.get('name'))} {tag}"
                problem = _element_problem(el, where)
                mat = el.find("material")
                if problem is None and tag == "visual" and mat is not None:
                    problem = _material_problem(mat, where)
                if problem:
                    return problem
    return None
