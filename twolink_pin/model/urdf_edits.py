r"""Edits of URDF text: link inertials, payload links and joint damping (``xml.etree``).

The functions here change a parsed ``<robot>`` tree in place; :func:`parse` keeps the file's
comments and :func:`serialize` writes it back. Numbers are written with ``repr`` so that a value
read back is the value written. :mod:`twolink_pin.model.arm_edits` rebuilds an arm from the
edited text.

A link's inertial is held as :class:`Inertial`: mass, centre of mass in the link frame and the
rotational inertia about the centre of mass **in the link frame's axes**; a URDF ``<inertial>``
with a rotated ``<origin rpy=...>`` is rotated into the link frame on reading,

.. math:: I_{link} = R(rpy)\, I_{urdf}\, R(rpy)^T,

and written back with ``rpy="0 0 0"`` when it changes.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray, holds_text_or_bool
from twolink_pin.exceptions import ModelError

#: Density [kg/m^3] that sizes a payload's sphere (aluminium), and the smallest radius [m].
PAYLOAD_DENSITY = 2700.0
PAYLOAD_MIN_RADIUS = 0.01
#: Colour of the payload's sphere (RGBA): a magenta that none of the bundled arms use.
PAYLOAD_RGBA = (0.85, 0.1, 0.65, 1.0)

#: Relative tolerance of the inertia checks (as in :mod:`twolink_pin.model.urdf_check`).
INERTIA_RTOL = 1e-9

_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


@dataclass(frozen=True)
class Inertial:
    """A link's inertial parameters.

    Attributes:
        mass: mass [kg].
        com: centre of mass in the link frame [m], shape ``(3,)``.
        inertia: rotational inertia about the centre of mass, link-frame axes [kg m^2],
            shape ``(3, 3)``.
    """

    mass: float
    com: FloatArray
    inertia: FloatArray

    def six(self) -> list[float]:
        """The inertia as URDF's six numbers ``[ixx, ixy, ixz, iyy, iyz, izz]`` [kg m^2]."""
        i = self.inertia
        return [float(x) for x in (i[0, 0], i[0, 1], i[0, 2], i[1, 1], i[1, 2], i[2, 2])]


def parse(text: str) -> ET.Element:
    """The ``<robot>`` element of URDF text, comments kept."""
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    try:
        return ET.fromstring(text, parser=parser)
    except ET.ParseError as exc:
        raise ModelError(f"URDF does not parse as XML: {exc}") from None


def serialize(root: ET.Element) -> str:
    """URDF text of a ``<robot>`` element, with an XML declaration."""
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _num(x: float) -> str:
    return repr(float(x))


def _nums(xs: ArrayLike) -> str:
    return " ".join(_num(x) for x in np.asarray(xs, dtype=float).ravel())


def links(root: ET.Element) -> dict[str, ET.Element]:
    """The ``<link>`` elements by name, in file order."""
    return {str(el.get("name")): el for el in root.findall("link")}


def joints(root: ET.Element) -> dict[str, ET.Element]:
    """The ``<joint>`` elements by name, in file order."""
    return {str(el.get("name")): el for el in root.findall("joint")}


def child_link(joint: ET.Element) -> str:
    """The name of a joint's child link."""
    child = joint.find("child")
    return "" if child is None else str(child.get("link"))


def parent_link(joint: ET.Element) -> str:
    """The name of a joint's parent link."""
    parent = joint.find("parent")
    return "" if parent is None else str(parent.get("link"))


def rpy_matrix(rpy: ArrayLike) -> FloatArray:
    """URDF's fixed-axis roll-pitch-yaw rotation :math:`R_z(y) R_y(p) R_x(r)`."""
    r, p, y = (float(a) for a in np.asarray(rpy, dtype=float))
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _origin(el: ET.Element) -> tuple[FloatArray, FloatArray]:
    origin = el.find("origin")
    xyz = "0 0 0" if origin is None else origin.get("xyz", "0 0 0")
    rpy = "0 0 0" if origin is None else origin.get("rpy", "0 0 0")
    return np.array(xyz.split(), dtype=float), np.array(rpy.split(), dtype=float)


def read_inertial(link: ET.Element) -> Inertial:
    """A link's inertial in the link frame; zero mass and inertia when it has none."""
    inertial = link.find("inertial")
    if inertial is None:
        return Inertial(0.0, np.zeros(3), np.zeros((3, 3)))
    xyz, rpy = _origin(inertial)
    mass_el = inertial.find("mass")
    mass = 0.0 if mass_el is None else float(mass_el.get("value", "0"))
    el = inertial.find("inertia")
    v = {k: 0.0 if el is None else float(el.get(k, "0")) for k in _INERTIA_KEYS}
    tensor = np.array(
        [
            [v["ixx"], v["ixy"], v["ixz"]],
            [v["ixy"], v["iyy"], v["iyz"]],
            [v["ixz"], v["iyz"], v["izz"]],
        ]
    )
    if np.any(rpy != 0.0):
        rot = rpy_matrix(rpy)
        tensor = rot @ tensor @ rot.T
        tensor = 0.5 * (tensor + tensor.T)
    return Inertial(mass, xyz, tensor)


def write_inertial(link: ET.Element, value: Inertial) -> None:
    """Replace a link's ``<inertial>`` by ``value`` (origin ``rpy="0 0 0"``)."""
    old = link.find("inertial")
    index = list(link).index(old) if old is not None else 0
    if old is not None:
        link.remove(old)
    new = ET.Element("inertial")
    ET.SubElement(new, "origin", xyz=_nums(value.com), rpy="0 0 0")
    ET.SubElement(new, "mass", value=_num(value.mass))
    ET.SubElement(new, "inertia", dict(zip(_INERTIA_KEYS, map(_num, value.six()), strict=True)))
    ET.indent(new, space="  ", level=2)
    new.tail = old.tail if old is not None else "\n    "
    link.insert(index, new)


def as_inertia(name: str, value: ArrayLike, element: str) -> FloatArray:
    """A ``(3, 3)`` inertia tensor from a 3x3 matrix, URDF's six numbers
    ``[ixx, ixy, ixz, iyy, iyz, izz]`` or three principal moments ``[ixx, iyy, izz]`` [kg m^2].

    Raises:
        ModelError: another shape, non-finite values or a 3x3 matrix that is not symmetric.
    """
    arr = as_array(name, value, element)
    if arr.shape == (3, 3):
        scale = max(float(np.abs(arr).max()), 1e-300)
        if np.abs(arr - arr.T).max() > 1e-12 * scale:
            raise ModelError(
                f"{name}: expected a symmetric 3x3 matrix, got {arr.tolist()}", element
            )
        return 0.5 * (arr + arr.T)
    if arr.shape == (6,):
        xx, xy, xz, yy, yz, zz = arr
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    if arr.shape == (3,):
        return np.diag(arr)
    raise ModelError(
        f"{name}: expected a 3x3 matrix, 6 numbers [ixx, ixy, ixz, iyy, iyz, izz] or 3 "
        f"principal moments [kg m^2], got shape {arr.shape}",
        element,
    )


def as_array(
    name: str, value: ArrayLike, element: str, shape: tuple[int, ...] | None = None
) -> FloatArray:
    """``value`` as a finite float array (of ``shape`` if given), else a :class:`ModelError`
    (text and booleans are not numbers, even where NumPy would convert them)."""
    if holds_text_or_bool(value):
        raise ModelError(f"{name}: expected real numbers, got {value!r}", element)
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{name}: expected real numbers, got {value!r}", element) from None
    if shape is not None and arr.shape != shape:
        raise ModelError(f"{name}: expected shape {shape}, got shape {arr.shape}", element)
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"{name}: expected finite values, got {arr.tolist()}", element)
    return arr


def check_physical(link: str, value: Inertial) -> None:
    r"""Raise :class:`ModelError` naming ``link`` if ``value`` is not a physical rigid body:
    mass not finite or negative, a centre of mass not finite, an inertia tensor that is not
    positive semi-definite or whose principal moments break the triangle inequality
    :math:`I_a + I_b \ge I_c` (tolerance :data:`INERTIA_RTOL`)."""
    if not math.isfinite(value.mass) or value.mass < 0:
        raise ModelError(f"link {link!r}: mass must be >= 0 [kg], got {value.mass:g}", link)
    if not np.all(np.isfinite(value.com)) or not np.all(np.isfinite(value.inertia)):
        raise ModelError(f"link {link!r}: centre of mass and inertia must be finite", link)
    moments = np.linalg.eigvalsh(value.inertia)
    tol = INERTIA_RTOL * max(float(np.abs(moments).max()), 1e-300)
    if moments[0] < -tol:
        raise ModelError(
            f"link {link!r}: inertia is not positive semi-definite (principal moments "
            f"{np.array2string(moments, precision=4)} [kg m^2])",
            link,
        )
    if moments[0] + moments[1] < moments[2] - tol:
        raise ModelError(
            f"link {link!r}: inertia violates the triangle inequality: principal moments "
            f"{moments[0]:.4g} + {moments[1]:.4g} < {moments[2]:.4g} [kg m^2]",
            link,
        )


def unique_name(base: str, taken: set[str]) -> str:
    """``base``, or ``base_2``, ``base_3``, ... : the first that is not in ``taken``."""
    name, k = base, 1
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    return name


def payload_radius(mass: float) -> float:
    """Radius [m] of the sphere drawn for a payload of ``mass`` [kg] (:data:`PAYLOAD_DENSITY`)."""
    return max(PAYLOAD_MIN_RADIUS, (3.0 * mass / (4.0 * math.pi * PAYLOAD_DENSITY)) ** (1 / 3))


def add_payload(root: ET.Element, parent: str, offset: FloatArray, value: Inertial) -> str:
    """Add a payload link, fixed to link ``parent`` at ``offset`` [m] (in ``parent``'s axes).

    The new link (named ``payload``, or ``payload_2``, ... if taken) has the inertial ``value``
    (its com relative to the payload frame, normally zero) and a sphere visual of
    :func:`payload_radius` in :data:`PAYLOAD_RGBA`.

    Returns:
        The new link's name.
    """
    name = unique_name("payload", set(links(root)))
    joint_name = unique_name(f"{name}_joint", set(joints(root)))
    materials = {str(m.get("name")) for m in root.iter("material")}
    if len(root):
        root[-1].tail = "\n  "
    link = ET.SubElement(root, "link", name=name)
    write_inertial(link, value)
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz=_nums(value.com), rpy="0 0 0")
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, "sphere", radius=_num(payload_radius(value.mass)))
    material = ET.SubElement(visual, "material", name=unique_name(f"{name}_colour", materials))
    ET.SubElement(material, "color", rgba=_nums(PAYLOAD_RGBA))
    joint = ET.SubElement(root, "joint", name=joint_name, type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=name)
    ET.SubElement(joint, "origin", xyz=_nums(offset), rpy="0 0 0")
    for el in (link, joint):
        ET.indent(el, space="  ", level=1)
        el.tail = "\n  "
    joint.tail = "\n"
    return name


def joint_damping(joint: ET.Element) -> float:
    """A joint's ``<dynamics damping=...>`` [N m s/rad]; 0 when it has none."""
    dynamics = joint.find("dynamics")
    return 0.0 if dynamics is None else float(dynamics.get("damping", "0"))


def set_damping(root: ET.Element, damping: dict[str, float]) -> None:
    """Write ``<dynamics damping=...>`` of the named joints where it differs from the text."""
    by_name = joints(root)
    for name, value in damping.items():
        joint = by_name[name]
        if joint_damping(joint) == value:
            continue
        dynamics = joint.find("dynamics")
        if dynamics is None:
            dynamics = ET.SubElement(joint, "dynamics")
        dynamics.set("damping", _num(value))
