r"""Mesh decimation by vertex clustering, in NumPy: dense CAD meshes made light enough to embed.

A robot's visual meshes are often far denser than a replay needs (the Panda's links have 6 000 to
22 000 triangles each). :func:`decimate` merges the vertices that fall in one cell of a regular
grid of spacing :math:`h` *and* face the same way (the dominant axis of their normal, one of six
directions), then drops the triangles that collapsed. Keeping the normal direction in the key
keeps sharp edges sharp: the two sides of an edge have normals along different axes, so their
vertices are never merged, and the browser's smooth normals (``computeVertexNormals``) do not
round the edge off. The merged vertex is the mean of its cluster.

The spacing is chosen by bisection on :math:`\log h` so that at most ``max_triangles``
triangles remain (Rossignac and Borrel, 1993, "Multi-resolution 3D approximations for rendering
complex scenes"). A mesh already within the budget is returned as it is (its vertices shared by
no triangle dropped).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from twolink_pin._validation import as_int

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: bisection steps on the grid spacing (the budget is met to about 5 % of the spacing)
_STEPS = 12
#: grid cells per axis at most (2^17: three cell indices and a direction fit one int64)
_CELLS = 2**17


def vertex_normals(vertices: FloatArray, faces: IntArray) -> FloatArray:
    """Area-weighted vertex normals (unit length; zero for a vertex of no proper triangle).

    Args:
        vertices: positions, shape (n, 3) [m].
        faces: vertex indices of each triangle, shape (m, 3).

    Returns:
        Normals, shape (n, 3).
    """
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    face_normals = np.cross(b - a, c - a)  # length = twice the area: area weighting
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_normals)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)


def _direction(normals: FloatArray) -> IntArray:
    """One of six directions per normal: the dominant axis and its sign, in 0..5."""
    axis = np.argmax(np.abs(normals), axis=1)
    sign = normals[np.arange(len(normals)), axis] >= 0
    return np.asarray(2 * axis + sign, dtype=np.int64)


def cluster(
    vertices: FloatArray, faces: IntArray, spacing: float, direction: IntArray
) -> tuple[FloatArray, IntArray]:
    """One clustering pass: merge the vertices of each (grid cell, direction), drop flat faces.

    Args:
        vertices: positions, shape (n, 3) [m].
        faces: triangles, shape (m, 3).
        spacing: grid spacing [m], > 0.
        direction: normal direction of each vertex, shape (n,), in 0..5.

    Returns:
        ``(vertices, faces)`` of the clustered mesh; every vertex is used by a triangle.
    """
    cells = np.floor((vertices - vertices.min(axis=0)) / spacing).astype(np.int64)
    cells = np.minimum(cells, _CELLS - 1)  # one key per (cell, direction), in one int64
    keys = ((cells[:, 0] * _CELLS + cells[:, 1]) * _CELLS + cells[:, 2]) * 6 + direction
    _, label = np.unique(keys, return_inverse=True)
    label = label.reshape(-1)
    new_faces = label[faces]
    proper = (
        (new_faces[:, 0] != new_faces[:, 1])
        & (new_faces[:, 1] != new_faces[:, 2])
        & (new_faces[:, 0] != new_faces[:, 2])
    )
    new_faces = new_faces[proper]
    if len(new_faces):  # the same triangle twice (any rotation of its corners): keep one
        s = np.sort(new_faces, axis=1)
        n = int(label.max()) + 1
        if n < 2**21:  # three indices fit one int64
            _, first = np.unique((s[:, 0] * n + s[:, 1]) * n + s[:, 2], return_index=True)
        else:  # pragma: no cover - meshes of millions of vertices
            _, first = np.unique(s, axis=0, return_index=True)
        new_faces = new_faces[np.sort(first)]
    count = np.bincount(label, minlength=int(label.max()) + 1).astype(float)
    sums = np.zeros((len(count), 3))
    np.add.at(sums, label, vertices)
    return compact(sums / np.maximum(count, 1.0)[:, None], new_faces)


def compact(vertices: FloatArray, faces: IntArray) -> tuple[FloatArray, IntArray]:
    """The mesh without the vertices no triangle uses (faces renumbered)."""
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.reshape(-1)] = True
    index = np.cumsum(used) - 1
    return vertices[used], np.asarray(index[faces], dtype=np.int64)


def decimate(
    vertices: FloatArray, faces: IntArray, max_triangles: int
) -> tuple[FloatArray, IntArray]:
    """A mesh of at most ``max_triangles`` triangles that keeps the shape and its sharp edges.

    Args:
        vertices: positions, shape (n, 3) [m].
        faces: triangles (vertex indices), shape (m, 3).
        max_triangles: the budget, >= 1.

    Returns:
        ``(vertices, faces)``: the input (unused vertices dropped) if it has at most
        ``max_triangles`` triangles, else the clustered mesh with the most triangles within
        the budget.

    Raises:
        InputError: ``max_triangles`` not an integer >= 1.
    """
    budget = as_int("max_triangles", max_triangles, minimum=1)
    v = np.asarray(vertices, dtype=float).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(f) <= budget:
        return compact(v, f) if len(f) else (v[:0], f)
    direction = _direction(vertex_normals(v, f))
    size = float(np.ptp(v, axis=0).max())
    low, high = np.log(size / 2**16), np.log(size * 2.0)  # fine: all kept; coarse: ~nothing
    best = cluster(v, f, float(np.exp(high)), direction)
    for _ in range(_STEPS):
        mid = 0.5 * (low + high)
        trial = cluster(v, f, float(np.exp(mid)), direction)
        if len(trial[1]) <= budget:
            best, high = trial, mid
        else:
            low = mid
    return best
