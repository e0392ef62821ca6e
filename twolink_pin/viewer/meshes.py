"""Triangle meshes of an arm's visual geometry, decimated once and encoded compactly.

Pinocchio has already loaded every mesh file of a visual model (STL, OBJ, DAE, through
assimp), scaled by the URDF's ``scale``, into a ``BVHModel``: :func:`triangle_mesh` reads its
vertices and triangles from there, so the replay draws exactly the geometry Pinocchio sees,
whatever the file format, and needs neither the files nor a mesh library. A dense mesh is
decimated to a triangle budget (:func:`twolink_pin.viewer.decimate.decimate`). The result is
cached per mesh file, scale and budget, so the ghost arm, every trial, and every replay of the
same robot reuse one mesh.

A :class:`TriangleMesh` lowers two ways:

- :meth:`TriangleMesh.geometry`: a three.js ``BufferGeometry`` whose arrays are msgpack
  extension types (typed arrays in the browser), for the live viewer;
- :meth:`TriangleMesh.encoded`: the two buffers as base64 text (little-endian ``float32``
  positions, ``uint16`` or ``uint32`` indices), embedded once in an HTML replay and shared by
  every object that draws the mesh.
"""

from __future__ import annotations

import base64
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from twolink_pin.viewer.decimate import decimate

#: triangles per mesh above which a mesh is decimated (the Panda's links have 6k-22k)
DEFAULT_MAX_TRIANGLES = 4000

#: msgpack extension codes of typed arrays (meshcat's ``pack_numpy_array``, msgpack-lite)
_EXT = {"Float32Array": 0x17, "Uint32Array": 0x16}


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """An indexed triangle mesh in its geometry's own frame.

    Attributes:
        vertices: positions, shape (n, 3) [m], ``float32``.
        faces: vertex indices of each triangle, shape (m, 3), ``uint16`` (n <= 65536) or
            ``uint32``.
        source_triangles: the triangle count before decimation.
    """

    vertices: NDArray[np.float32]
    faces: NDArray[np.unsignedinteger[Any]]
    source_triangles: int

    @classmethod
    def build(
        cls, vertices: NDArray[Any], faces: NDArray[Any], max_triangles: int | None
    ) -> TriangleMesh:
        """The mesh, decimated to ``max_triangles`` (None: as it is), in compact dtypes."""
        v = np.asarray(vertices, dtype=float).reshape(-1, 3)
        f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        source = len(f)
        if max_triangles is not None:
            v, f = decimate(v, f, max_triangles)
        index = np.uint16 if len(v) <= 2**16 else np.uint32
        out_v = np.ascontiguousarray(v, dtype="<f4")
        out_f = np.ascontiguousarray(f, dtype=np.dtype(index).newbyteorder("<"))
        out_v.setflags(write=False)
        out_f.setflags(write=False)
        return cls(out_v, out_f, source)

    @property
    def n_triangles(self) -> int:
        """Number of triangles."""
        return len(self.faces)

    @property
    def index_type(self) -> str:
        """The three.js typed array of the indices: ``"Uint16Array"`` or ``"Uint32Array"``."""
        return "Uint16Array" if self.faces.dtype.itemsize == 2 else "Uint32Array"

    @property
    def nbytes(self) -> int:
        """Size of the two buffers [bytes]."""
        return int(self.vertices.nbytes + self.faces.nbytes)

    def geometry(self, uuid: str) -> dict[str, Any]:
        """The three.js ``BufferGeometry`` JSON, its arrays as msgpack typed arrays (live use)."""
        import umsgpack

        def attribute(kind: str, data: NDArray[Any], size: int) -> dict[str, Any]:
            raw = umsgpack.Ext(_EXT[kind], np.ascontiguousarray(data).tobytes())
            return {"itemSize": size, "type": kind, "array": raw, "normalized": False}

        return {
            "uuid": uuid,
            "type": "BufferGeometry",
            "data": {
                "attributes": {"position": attribute("Float32Array", self.vertices, 3)},
                "index": attribute("Uint32Array", self.faces.astype("<u4"), 1),
            },
        }

    def encoded(self) -> dict[str, str]:
        """The buffers as base64 text: ``position`` (float32), ``index`` and ``index_type``."""
        return {
            "position": base64.b64encode(self.vertices.tobytes()).decode("ascii"),
            "index": base64.b64encode(self.faces.tobytes()).decode("ascii"),
            "index_type": self.index_type,
        }


def bvh_arrays(geometry: Any) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Vertices (n, 3) [m] and triangles (m, 3) of a coal/hpp-fcl ``BVHModel``."""
    vertices = np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3)
    get = geometry.tri_indices
    flat: list[int] = []
    for k in range(int(geometry.num_tris)):
        tri = get(k)
        flat += (tri[0], tri[1], tri[2])
    return vertices, np.asarray(flat, dtype=np.int64).reshape(-1, 3)


#: meshes built so far: (path, mtime, size, scale, budget) -> mesh (a few MB for a few robots)
_CACHE: OrderedDict[tuple[Any, ...], TriangleMesh] = OrderedDict()
_CACHE_SIZE = 256
_LOCK = threading.Lock()


def triangle_mesh(obj: Any, max_triangles: int | None = DEFAULT_MAX_TRIANGLES) -> TriangleMesh:
    """The (decimated) triangle mesh of a Pinocchio geometry object loaded from a mesh file.

    Args:
        obj: a ``pinocchio.GeometryObject`` whose geometry is a ``BVHModel`` (a mesh file).
        max_triangles: decimate meshes with more triangles than this; None keeps them whole.

    Returns:
        The mesh, in the geometry's frame (the file's scale applied), cached per file (path,
        modification time, size), scale and budget.
    """
    path = str(obj.meshPath)
    try:
        stat = os.stat(path)
    except OSError:  # no file (a mesh built in memory): nothing to cache on
        return TriangleMesh.build(*bvh_arrays(obj.geometry), max_triangles)
    scale = np.asarray(obj.meshScale, dtype=float).round(12).tolist()
    key = (path, stat.st_mtime_ns, stat.st_size, *scale, max_triangles)
    with _LOCK:
        mesh = _CACHE.get(key)
        if mesh is not None:
            _CACHE.move_to_end(key)
            return mesh
    mesh = TriangleMesh.build(*bvh_arrays(obj.geometry), max_triangles)
    with _LOCK:
        _CACHE[key] = mesh
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return mesh
