"""Where the bundled URDF files live, in a built wheel and in a source checkout alike.

A wheel carries the top-level ``urdf/`` directory as the package resource ``twolink_pin/_urdf``
(``pyproject.toml``'s force-include). An editable install or a plain checkout has no such
resource, so the lookup falls back to ``<repository>/urdf``.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path
from typing import Any

from twolink_pin.exceptions import ModelError, VisualGeometryWarning

#: The paper's arm, generated from :mod:`twolink_pin.model.urdf_template`.
PAPER_URDF = "two_link.urdf"


def _candidates(name: str) -> list[Path]:
    found: list[Path] = []
    try:
        traversable = resources.files("twolink_pin").joinpath("_urdf").joinpath(name)
        found.append(Path(str(traversable)))
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - zipped or odd loaders
        pass
    found.append(Path(__file__).resolve().parents[2] / "urdf" / name)
    return found


def bundled_urdf_path(name: str = PAPER_URDF) -> Path:
    """Path of a URDF file bundled with the package.

    Args:
        name: file name inside the bundled ``urdf`` directory; the paper's arm by default.

    Returns:
        An existing file path: the wheel's package resource when installed, else the checkout's
        ``urdf/`` file.

    Raises:
        ModelError: no such bundled file (the message lists where it looked).
    """
    candidates = _candidates(name)
    for path in candidates:
        if path.is_file():
            return path
    looked = ", ".join(str(p) for p in candidates)
    raise ModelError(f"bundled URDF {name!r} not found; looked in: {looked}", name, argument="name")


#: Geometry elements and their required numeric attributes (name -> count of numbers).
_SHAPES: dict[str, dict[str, int]] = {
    "box": {"size": 3},
    "cylinder": {"radius": 1, "length": 1},
    "sphere": {"radius": 1},
    "mesh": {},
}


def _numbers_ok(raw: str | None, n: int) -> bool:
    if raw is None:
        return False
    try:
        values = [float(x) for x in raw.split()]
    except ValueError:
        return False
    return len(values) == n and all(math.isfinite(x) for x in values)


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


class VisualGeometry:
    """Builds an arm's visual ``pin.GeometryModel`` from its URDF on first use, once.

    Meshes are looked up in the given package directories and in ``example-robot-data``'s.
    If they cannot be loaded the result is ``None`` and :attr:`error` says why (a warning is
    issued too), so that dynamics never depend on meshes being present.

    Args:
        text: the URDF text that Pinocchio parsed.
        package_dirs: directories resolving ``package://`` URIs and relative mesh paths.
        full_model: the model before locking joints.
        locked_ids: joint indices of ``full_model`` that were locked (may be empty).
        q_ref: configuration of ``full_model`` at which they were locked [rad or m].
    """

    def __init__(
        self,
        text: str,
        package_dirs: list[str],
        full_model: Any,
        locked_ids: list[int],
        q_ref: Any,
    ) -> None:
        self.text = text
        self.package_dirs = package_dirs
        self.full_model = full_model
        self.locked_ids = locked_ids
        self.q_ref = q_ref
        self.error: str | None = None
        self._built = False
        self._geom: Any = None

    def visual(self) -> Any:
        """The visual geometry model (built on the first call, then cached), or ``None``."""
        if not self._built:
            self._built = True
            self._geom = self._build()
        return self._geom

    def fresh(self) -> VisualGeometry:
        """A new, unbuilt loader from the same source (for an independent copy of an arm)."""
        return VisualGeometry(
            self.text, self.package_dirs, self.full_model, self.locked_ids, self.q_ref
        )

    def _build(self) -> Any:
        import pinocchio as pin

        from twolink_pin.model.example_robots import package_dirs
        from twolink_pin.model.urdf_check import prepare_urdf

        dirs = [*self.package_dirs, *package_dirs()]
        locked = [self.full_model.names[i] for i in self.locked_ids]
        text = prepare_urdf(self.text, locked, keep_visuals=True)
        problem = visual_problem(text)
        if problem is not None:
            self.error = f"visual geometry not loaded: {problem}"
            warnings.warn(self.error, VisualGeometryWarning, stacklevel=3)
            return None
        try:
            geom = pin.buildGeomFromUrdfString(
                self.full_model, text, pin.GeometryType.VISUAL, package_dirs=dirs
            )
            if self.locked_ids:
                _, geom = pin.buildReducedModel(self.full_model, geom, self.locked_ids, self.q_ref)
        except Exception as exc:  # the C++ loaders raise ValueError, RuntimeError, ...
            self.error = f"visual geometry not loaded: {exc} (package_dirs: {dirs})"
            warnings.warn(self.error, VisualGeometryWarning, stacklevel=3)
            return None
        return geom
