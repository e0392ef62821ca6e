"""Meshes for the replay: vertex-clustering decimation (budget, shape, sharp edges) and the
triangle meshes read from Pinocchio's visual model (cache, dtypes, encodings)."""

from __future__ import annotations

import base64

import numpy as np
import pytest

from twolink_pin import Arm
from twolink_pin.exceptions import InputError
from twolink_pin.model.example_robots import example_robot_urdf
from twolink_pin.viewer import ArmScene
from twolink_pin.viewer.decimate import decimate, vertex_normals
from twolink_pin.viewer.meshes import TriangleMesh, bvh_arrays, triangle_mesh


def _grid_cube(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A unit cube whose six faces are separate n x n grids (as CAD exports: split edges)."""
    u = np.linspace(-0.5, 0.5, n + 1)
    a, b = (x.ravel() for x in np.meshgrid(u, u, indexing="ij"))
    quads = np.array(
        [[i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1, i * (n + 1) + j + 1]
         for i in range(n) for j in range(n)]
    )  # fmt: skip
    vertices, faces = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = np.zeros((len(a), 3))
            p[:, axis] = 0.5 * sign
            p[:, (axis + 1) % 3], p[:, (axis + 2) % 3] = a, b
            tri = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
            if sign < 0:
                tri = tri[:, ::-1]  # outward normals
            faces.append(tri + sum(len(v) for v in vertices))
            vertices.append(p)
    return np.vstack(vertices), np.vstack(faces)


def _face_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def test_decimation_meets_the_budget_and_keeps_the_box_and_the_edges() -> None:
    v, f = _grid_cube(24)  # 6912 triangles
    for budget in (2000, 500, 100):
        dv, df = decimate(v, f, budget)
        assert 0.25 * budget < len(df) <= budget  # the grid steps coarsely on a cube
        assert np.all(df < len(dv)) and len(np.unique(df)) == len(dv)  # every vertex used
        assert np.allclose(dv.min(axis=0), -0.5, atol=0.06)  # the shape's extent is kept
        assert np.allclose(dv.max(axis=0), 0.5, atol=0.06)
        # every face stays on a face of the cube: the edges are not rounded off
        normals = _face_normals(dv, df)
        assert np.abs(normals).max(axis=1).min() > 0.999
        on_face = np.abs(np.abs(dv).max(axis=1) - 0.5) < 1e-9
        assert on_face.all()


def test_a_mesh_within_the_budget_is_kept_whole() -> None:
    v, f = _grid_cube(4)
    extra = np.vstack([v, [[9.0, 9.0, 9.0]]])  # an unused vertex is dropped
    dv, df = decimate(extra, f, len(f))
    assert np.array_equal(dv, v) and np.array_equal(df, f)


def test_decimation_bad_budget() -> None:
    v, f = _grid_cube(2)
    with pytest.raises(InputError, match=r"max_triangles: expected an integer >= 1, got 0"):
        decimate(v, f, 0)


def test_vertex_normals_point_outwards() -> None:
    v, f = _grid_cube(3)
    normals = vertex_normals(v, f)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    assert np.all(np.sum(normals * v, axis=1) > 0)


@pytest.fixture(scope="module")
def panda() -> Arm:
    fingers = ["panda_finger_joint1", "panda_finger_joint2"]
    return Arm.from_urdf(example_robot_urdf("panda"), locked_joints=fingers)


def test_panda_meshes_are_decimated_once_and_shared(panda: Arm) -> None:
    scene = ArmScene.from_arm(panda, max_triangles=3000)
    objects = panda.visual_model.geometryObjects
    assert len(objects) == 11 and len(scene.meshes) == 10  # both fingers: one mesh
    assert all(m.n_triangles <= 3000 for m in scene.meshes)
    assert sum(m.source_triangles for m in scene.meshes) > 120_000
    again = ArmScene.from_arm(panda, max_triangles=3000)  # cached: the very same meshes
    assert all(a is b for a, b in zip(scene.meshes, again.meshes, strict=True))
    whole = triangle_mesh(objects[6], max_triangles=None)
    assert whole.n_triangles == whole.source_triangles == objects[6].geometry.num_tris
    # the decimated link spans the box Pinocchio computes for the whole one
    link = triangle_mesh(objects[6], max_triangles=3000)
    size = np.ptp(whole.vertices, axis=0)
    assert np.allclose(link.vertices.min(axis=0), whole.vertices.min(axis=0), atol=0.03 * size)
    assert np.allclose(link.vertices.max(axis=0), whole.vertices.max(axis=0), atol=0.03 * size)


def test_triangle_mesh_dtypes_and_encodings(panda: Arm) -> None:
    obj = panda.visual_model.geometryObjects[1]
    v, f = bvh_arrays(obj.geometry)
    assert v.shape == (obj.geometry.num_vertices, 3) and f.shape == (obj.geometry.num_tris, 3)
    mesh = TriangleMesh.build(v, f, None)
    assert mesh.vertices.dtype == np.dtype("<f4") and mesh.faces.dtype == np.dtype("<u2")
    assert mesh.index_type == "Uint16Array" and mesh.nbytes == 12 * len(v) + 6 * len(f)
    encoded = mesh.encoded()
    back = np.frombuffer(base64.b64decode(encoded["position"]), dtype="<f4").reshape(-1, 3)
    assert np.allclose(back, v, atol=1e-6)
    assert np.array_equal(
        np.frombuffer(base64.b64decode(encoded["index"]), dtype="<u2").reshape(-1, 3), f
    )
    big = TriangleMesh.build(np.zeros((70_000, 3)), np.array([[0, 1, 69_999]]), None)
    assert big.index_type == "Uint32Array"
    live = mesh.geometry("u")["data"]
    assert live["index"]["type"] == "Uint32Array"
    assert len(live["index"]["array"].data) == 12 * len(f)
    with pytest.raises(InputError, match=r"max_triangles: expected an integer >= 1, got 0"):
        ArmScene.from_arm(panda, max_triangles=0)
