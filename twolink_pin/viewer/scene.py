"""Meshcat geometry of a Pinocchio visual model, and where it is at a configuration.

:class:`ArmScene` turns each :class:`pinocchio.GeometryObject` of a visual
:class:`pinocchio.GeometryModel` (boxes, cylinders, cones, spheres, capsules drawn as
cylinders, and STL / OBJ / DAE meshes, with their URDF colours) into a meshcat object, and
computes the world placement ``oMg`` of every geometry at a configuration ``q`` with
Pinocchio's forward kinematics. It only produces meshcat *commands* (the dictionaries
meshcat's ``lower()`` methods build); the playback sends them to a live server or embeds them
in a self-contained HTML file.

Pinocchio's cylinders run along their local ``z`` axis, three.js's along ``y``; the rotation
between the two is the object's intrinsic matrix, :math:`R_x(\\pi/2)`, so the node placements
stay Pinocchio's own.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from twolink_pin._validation import as_int, as_matrix, as_vector
from twolink_pin.exceptions import InputError, ModelError
from twolink_pin.model.arm_like import VisualArmLike
from twolink_pin.viewer.meshes import DEFAULT_MAX_TRIANGLES, TriangleMesh, triangle_mesh

with warnings.catch_warnings():  # meshcat's package import loads its server (pyzmq deprecation)
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat.geometry as mg

#: meshcat command, as built by ``meshcat.commands.*.lower()``
Command = dict[str, Any]

_Y_TO_Z = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)


class _ZCylinder(mg.Cylinder):
    """A meshcat cylinder (or cone) whose axis is the local ``z`` axis, as in Pinocchio."""

    def intrinsic_transform(self) -> NDArray[np.float64]:
        return _Y_TO_Z


class _BufferMesh(mg.Geometry):
    """A triangle mesh (:class:`~twolink_pin.viewer.meshes.TriangleMesh`) as a meshcat geometry."""

    def __init__(self, mesh: TriangleMesh) -> None:
        super().__init__()
        self.mesh = mesh

    def lower(self, object_data: Any) -> dict[str, Any]:
        return self.mesh.geometry(self.uuid)


def _mesh_geometry(obj: Any, max_triangles: int | None) -> mg.Geometry:
    if not (hasattr(obj.geometry, "vertices") and hasattr(obj.geometry, "tri_indices")):
        kind = type(obj.geometry).__name__
        raise ModelError(f"geometry {obj.name!r}: mesh of type {kind} not supported", obj.name)
    return _BufferMesh(triangle_mesh(obj, max_triangles))


def _shape(obj: Any, max_triangles: int | None) -> mg.Geometry:
    """The meshcat geometry of one Pinocchio geometry object."""
    geom = obj.geometry
    kind = type(geom).__name__  # coal (pin 3) or hppfcl (pin 2) shapes, by name
    if kind == "Box":
        return mg.Box(tuple(float(x) for x in 2.0 * geom.halfSide))
    if kind == "Sphere":
        return mg.Sphere(float(geom.radius))
    if kind in ("Cylinder", "Capsule"):
        return _ZCylinder(2.0 * float(geom.halfLength), float(geom.radius))
    if kind == "Cone":
        return _ZCylinder(2.0 * float(geom.halfLength), radiusTop=0.0, radiusBottom=geom.radius)
    if str(obj.meshPath) or hasattr(geom, "tri_indices"):
        return _mesh_geometry(obj, max_triangles)
    raise ModelError(f"geometry {obj.name!r}: shape {type(geom).__name__} not supported", obj.name)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "geometry"


def _hex(rgb: ArrayLike) -> int:
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0)) for c in np.asarray(rgb)[:3])
    return (r << 16) | (g << 8) | b


@dataclass(frozen=True)
class GeometryNode:
    """One visual geometry of the scene.

    Attributes:
        name: path-safe node name (unique in the scene).
        index: index of the object in the Pinocchio geometry model.
        rgba: its colour, red, green, blue and opacity in [0, 1].
        moving: whether it hangs from a movable joint (else it is fixed to the world).
    """

    name: str
    index: int
    rgba: tuple[float, float, float, float]
    moving: bool


class ArmScene:
    """The meshcat scene of a Pinocchio model's visual geometry.

    Meshes are drawn from the triangles Pinocchio loaded (any file format), each decimated to
    at most ``max_triangles`` (:mod:`twolink_pin.viewer.meshes`); :attr:`meshes` lists each
    distinct mesh once (two geometries of one file share it).

    Args:
        model: the kinematic model (``pin.Model``).
        visual_model: its visual geometry (``pin.GeometryModel``).
        max_triangles: triangle budget per mesh (>= 1); None draws meshes whole.

    Raises:
        ModelError: a geometry of a kind meshcat cannot show, or no geometry at all.
        InputError: ``max_triangles`` not an integer >= 1.
    """

    def __init__(
        self, model: Any, visual_model: Any, *, max_triangles: int | None = DEFAULT_MAX_TRIANGLES
    ) -> None:
        if len(visual_model.geometryObjects) == 0:
            raise ModelError(
                "visual_model: expected at least one visual geometry, got none",
                argument="visual_model",
            )
        if max_triangles is not None:
            max_triangles = as_int("max_triangles", max_triangles, minimum=1)
        self.model = model
        self.visual_model = visual_model
        self.max_triangles = max_triangles
        self._data = model.createData()
        self._gdata = pin.GeometryData(visual_model)
        self._shapes: list[mg.Geometry] = []
        nodes: list[GeometryNode] = []
        seen: set[str] = set()
        for i, obj in enumerate(visual_model.geometryObjects):
            name = _safe(obj.name)
            while name in seen:
                name += "_"
            seen.add(name)
            self._shapes.append(_shape(obj, max_triangles))
            r, g, b, a = (float(c) for c in obj.meshColor)
            nodes.append(GeometryNode(name, i, (r, g, b, a), int(obj.parentJoint) != 0))
        self.nodes: tuple[GeometryNode, ...] = tuple(nodes)
        meshes: list[TriangleMesh] = []
        for shape in self._shapes:
            if isinstance(shape, _BufferMesh) and not any(shape.mesh is m for m in meshes):
                meshes.append(shape.mesh)
        #: every distinct mesh of the scene, once (the ``twolink_mesh`` index of a shared object)
        self.meshes: tuple[TriangleMesh, ...] = tuple(meshes)

    @classmethod
    def from_arm(
        cls, arm: VisualArmLike | ArmScene, *, max_triangles: int | None = DEFAULT_MAX_TRIANGLES
    ) -> ArmScene:
        """The scene of an object with ``.model`` and ``.visual_model`` (a ``twolink_pin.Arm``).

        Args:
            arm: the arm; an :class:`ArmScene` is returned as it is.
            max_triangles: triangle budget per mesh (see :class:`ArmScene`).

        Raises:
            InputError: ``arm`` lacks one of the two attributes.
            ModelError: its visual model is None (meshes that could not be loaded).
        """
        if isinstance(arm, ArmScene):
            return arm
        if not (hasattr(arm, "model") and hasattr(arm, "visual_model")):
            raise InputError(
                f"arm: expected an Arm (with .model and .visual_model), got {type(arm).__name__}",
                "arm",
            )
        if arm.visual_model is None:
            why = getattr(arm, "visual_model_error", None) or "not loaded"
            raise ModelError(f"arm: has no visual geometry to show ({why})", argument="arm")
        return cls(arm.model, arm.visual_model, max_triangles=max_triangles)

    @classmethod
    def from_urdf_string(cls, xml: str, package_dirs: Sequence[str] = ()) -> ArmScene:
        """The scene of a URDF given as text, parsed by Pinocchio directly.

        Args:
            xml: the URDF.
            package_dirs: directories in which ``package://`` mesh paths are looked up.
        """
        model = pin.buildModelFromXML(xml)
        visual = pin.buildGeomFromUrdfString(
            model, xml, pin.GeometryType.VISUAL, package_dirs=[str(d) for d in package_dirs]
        )
        return cls(model, visual)

    @classmethod
    def from_urdf(cls, path: str | Path, package_dirs: Sequence[str] = ()) -> ArmScene:
        """The scene of a URDF file, parsed by Pinocchio directly (no model checks).

        Args:
            path: the URDF file.
            package_dirs: directories for ``package://`` mesh paths (the file's own directory
                and its parents are added).
        """
        file = Path(path)
        dirs = [*map(str, package_dirs), *(str(p) for p in list(file.resolve().parents)[:6])]
        return cls.from_urdf_string(file.read_text(encoding="utf-8"), dirs)

    @property
    def nq(self) -> int:
        """Number of configuration variables of the model."""
        return int(self.model.nq)

    def object_commands(
        self, prefix: str, *, opacity: float = 1.0, lighten: float = 0.0, shared: bool = False
    ) -> list[Command]:
        """``set_object`` commands that create every geometry under ``prefix``.

        Args:
            prefix: meshcat path of the group, e.g. ``"/meshcat/twolink/arm"``.
            opacity: opacity multiplier in (0, 1]; below 1 the materials are transparent.
            lighten: fraction in [0, 1] by which colours are mixed with white (for a ghost).
            shared: a mesh's geometry is then a reference, ``{"uuid", "type":
                "BufferGeometry", "twolink_mesh": i}`` with ``i`` its index in :attr:`meshes`
                (the HTML page fills it in), instead of the mesh's arrays; plain JSON.

        Returns:
            One command per geometry node, in the order of :attr:`nodes`.
        """
        commands = []
        for node, shape in zip(self.nodes, self._shapes, strict=True):
            rgb = np.asarray(node.rgba[:3])
            rgb = (1.0 - lighten) * rgb + lighten
            alpha = node.rgba[3] * opacity
            material = mg.MeshPhongMaterial(
                color=_hex(rgb), opacity=alpha, transparent=alpha < 1.0, depthWrite=alpha >= 1.0
            )
            obj = mg.Mesh(shape, material).lower()
            if shared and isinstance(shape, _BufferMesh):
                index = next(i for i, m in enumerate(self.meshes) if m is shape.mesh)
                obj["geometries"] = [
                    {"uuid": shape.uuid, "type": "BufferGeometry", "twolink_mesh": index}
                ]
            commands.append({"type": "set_object", "path": f"{prefix}/{node.name}", "object": obj})
        return commands

    def placements(self, q: ArrayLike) -> NDArray[np.float64]:
        """World placements of every geometry node at one configuration.

        Args:
            q: configuration, shape (nq,) [rad].

        Returns:
            Homogeneous matrices, shape (n_nodes, 4, 4) [m].
        """
        qv = as_vector("q", q, self.nq)
        pin.forwardKinematics(self.model, self._data, qv)
        pin.updateGeometryPlacements(self.model, self._data, self.visual_model, self._gdata)
        return np.stack([self._gdata.oMg[n.index].homogeneous for n in self.nodes])

    def trajectory(self, q: ArrayLike) -> NDArray[np.float64]:
        """World placements of every geometry node along a trajectory.

        Args:
            q: configurations, shape (F, nq) [rad].

        Returns:
            Homogeneous matrices, shape (F, n_nodes, 4, 4) [m].
        """
        qs = as_matrix("q", q, (None, self.nq))
        return np.stack([self.placements(row) for row in qs])

    def bounding_sphere(self, q: ArrayLike | None = None) -> tuple[NDArray[np.float64], float]:
        """A sphere about the first joint that holds the arm in every configuration.

        With :math:`L_j` the sum of the joint offsets on the path from joint 1 to joint
        :math:`j` and :math:`r_g` the farthest corner of geometry :math:`g`'s bounding box from
        its joint, the radius is :math:`\\max_g (L_{j(g)} + r_g)`: a bound for any ``q``.

        Args:
            q: configuration that places the base, shape (nq,); neutral if None.

        Returns:
            ``(centre, radius)``: the first joint's position, shape (3,) [m], and the radius [m].
        """
        model = self.model
        qv = pin.neutral(model) if q is None else as_vector("q", q, self.nq)
        pin.forwardKinematics(model, self._data, qv)
        centre = np.array(self._data.oMi[1].translation if model.njoints > 1 else np.zeros(3))
        path = np.zeros(model.njoints)
        for j in range(2, model.njoints):
            offset = float(np.linalg.norm(model.jointPlacements[j].translation))
            path[j] = path[model.parents[j]] + offset
        radius = 1e-3
        for node in self.nodes:
            obj = self.visual_model.geometryObjects[node.index]
            corners = _corners(obj)
            joint = int(obj.parentJoint)
            if joint == 0:  # fixed to the world: measured from the first joint
                world = corners @ self._data.oMi[0].rotation.T + self._data.oMi[0].translation
                reach = float(np.linalg.norm(world - centre, axis=1).max())
            else:
                reach = path[joint] + float(np.linalg.norm(corners, axis=1).max())
            radius = max(radius, reach)
        return centre, radius

    def swept_corners(self, q: ArrayLike) -> NDArray[np.float64]:
        """The corners of every geometry's bounding box at every configuration of ``q``.

        Args:
            q: configurations, shape (F, nq) [rad].

        Returns:
            World points, shape (F * n_nodes * 8, 3) [m].
        """
        placements = self.trajectory(q)  # (F, n, 4, 4)
        objects = self.visual_model.geometryObjects
        local = np.stack([local_corners(objects[n.index]) for n in self.nodes])
        rotation, translation = placements[:, :, :3, :3], placements[:, :, :3, 3]
        world = np.einsum("fnij,nkj->fnki", rotation, local) + translation[:, :, None, :]
        return np.asarray(world.reshape(-1, 3), dtype=float)

    def bounding_box(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The world box that holds every geometry's bounding box along a trajectory.

        Args:
            q: configurations, shape (F, nq) [rad].

        Returns:
            ``(low, high)``: the box's corners, each of shape (3,) [m].
        """
        points = self.swept_corners(q)
        return points.min(axis=0), points.max(axis=0)

    def joint_axes(self, q: ArrayLike | None = None) -> NDArray[np.float64]:
        """World directions of the joint axes (angular part of the joint Jacobian).

        Args:
            q: configuration, shape (nq,); neutral if None.

        Returns:
            Unit vectors, shape (nv, 3) (zero rows for prismatic motion).
        """
        qv = pin.neutral(self.model) if q is None else as_vector("q", q, self.nq)
        jac = pin.computeJointJacobians(self.model, self._data, qv)
        return np.asarray(jac[3:, :].T, dtype=float)


def _corners(obj: Any) -> NDArray[np.float64]:
    """The 8 corners of a geometry's bounding box in its parent joint's frame, shape (8, 3) [m]."""
    box = local_corners(obj)
    placement = obj.placement
    return np.asarray(box @ placement.rotation.T + placement.translation, dtype=float)


def local_corners(obj: Any) -> NDArray[np.float64]:
    """The 8 corners of a geometry's bounding box in its own frame, shape (8, 3) [m].

    Pinocchio loads meshes scaled, so their boxes are in metres; a geometry without one counts
    as a 0.1 m cube.
    """
    geom = obj.geometry
    try:
        geom.computeLocalAABB()
        low, high = np.asarray(geom.aabb_local.min_), np.asarray(geom.aabb_local.max_)
    except (AttributeError, RuntimeError):
        low, high = np.full(3, -0.05), np.full(3, 0.05)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        low, high = np.full(3, -0.05), np.full(3, 0.05)
    return np.array([[(high if (i >> a) & 1 else low)[a] for a in range(3)] for i in range(8)])
