"""Tool paths drawn as lines in the replay: :func:`line_command`.

A path ``(M, 3)`` [m] becomes one meshcat ``set_object`` command holding a three.js ``Line``
in plain JSON (the positions as a list, no msgpack), so it goes into the self-contained HTML
page (:mod:`twolink_pin.viewer.html`) and to a live viewer alike. ``Replay(paths=...)``
(:class:`~twolink_pin.viewer.playback.Replay`) adds them to its scene; ``twolink-ilc run
--html`` with ``--tool/--path`` draws the reference path and the last trial's tool path.
"""

from __future__ import annotations

import uuid

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import as_matrix
from twolink_pin.viewer.scene import Command

#: where the lines go in the meshcat tree
PATHS_PATH = "/meshcat/twolink/paths"
#: line colours by order: the reference (green), then the trials (orange, blue, ...)
COLORS = (0x2CA02C, 0xFF7F0E, 0x1F77B4, 0xD62728, 0x9467BD)


def line_command(name: str, points: ArrayLike, color: int) -> Command:
    """The ``set_object`` command of a line through ``points`` ``(M, 3)`` [m], at most 2000
    of them (a longer path is thinned evenly, keeping both ends)."""
    pts = as_matrix(f"paths[{name!r}]", points, (None, 3))
    if pts.shape[0] > 2000:
        pts = pts[np.unique(np.linspace(0, pts.shape[0] - 1, 2000).astype(int))]
    geometry, material, obj = (str(uuid.uuid5(uuid.NAMESPACE_URL, f"{name}/{part}"))
                               for part in ("geometry", "material", "object"))  # fmt: skip
    return {
        "type": "set_object",
        "path": f"{PATHS_PATH}/{name}",
        "object": {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [{"uuid": geometry, "type": "BufferGeometry", "data": {"attributes": {
                "position": {"itemSize": 3, "type": "Float32Array", "normalized": False,
                             "array": [float(x) for x in pts.ravel()]}}}}],
            "materials": [{"uuid": material, "type": "LineBasicMaterial", "color": int(color),
                           "linewidth": 2}],
            "object": {"uuid": obj, "type": "Line", "geometry": geometry, "material": material,
                       "matrix": [1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0]},
        },
    }  # fmt: skip
