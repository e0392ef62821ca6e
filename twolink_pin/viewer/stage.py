"""The stage around the arm: a plain background, no axes clutter, and a camera that frames it.

Meshcat's default scene has a blue gradient background, an RGB axes marker at the origin and a
camera at (3, 1, 0) looking at the origin. :func:`stage_commands` replaces the background with a
light grey gradient (so the arm's colours stand out), hides the axes marker, and places the
camera.

Given the configurations the replay goes through, the camera frames what the arm sweeps: the
corners :math:`p` of every geometry's bounding box at every configuration
(:meth:`ArmScene.swept_corners`). It looks at their centre :math:`c` (the centre of their
bounding box, centred across the view) from the view direction :math:`v`, at the smallest
distance :math:`d` at which every corner is inside the view (vertical field of view :math:`\varphi`,
aspect ratio :math:`a`, margin :math:`m` on the box's extent seen from the camera):

.. math::

    d = \\max_p \\Big( (p - c) \\cdot v + m \\max\big(
        \tfrac{|(p - c) \\cdot u|}{\tan(\varphi / 2)},
        \tfrac{|(p - c) \\cdot r|}{a \tan(\varphi / 2)} \big) \\Big)

with :math:`u` and :math:`r` the camera's up and right directions.
Without configurations it falls back to the arm's whole reach
(:meth:`ArmScene.bounding_sphere`):

.. math::

    d = \\frac{m \\, r}{\\tan(\\varphi / 2)} \\quad \\text{(planar arm)}, \\qquad
    d = \\frac{m \\, r}{\\sin(\\varphi / 2)} \\quad \\text{(any other)}

with :math:`r` the reach [m], :math:`\\varphi` = 75° meshcat's vertical field of view, and
:math:`m` a margin. A planar arm (all joint axes parallel) is seen along its joint axis, so its
motion is seen undistorted and its disc of reach fills the view's height; any other arm is seen
from an oblique direction, its sphere of reach inside the view cone.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin.viewer.scene import ArmScene, Command

#: meshcat's default camera: vertical field of view [deg]
CAMERA_FOV_DEG = 75.0

#: meshcat path of the group that holds the arms (moved so that the camera's target is at the
#: world origin, where meshcat's orbit controls look)
SCENE_ROOT = "/meshcat/twolink"

#: aspect ratio (width / height) assumed when framing: a landscape view (notebooks are wider)
CAMERA_ASPECT = 4.0 / 3.0

#: background gradient, top and bottom, RGB in [0, 1]
BACKGROUND_TOP = (0.97, 0.97, 0.97)
BACKGROUND_BOTTOM = (0.80, 0.80, 0.82)

_OBLIQUE = np.array([1.0, -1.2, 0.6])


def _planar_axis(scene: ArmScene, q: ArrayLike | None) -> NDArray[np.float64] | None:
    """The common joint axis of a planar chain (all axes parallel), or None."""
    axes = scene.joint_axes(q)
    norms = np.linalg.norm(axes, axis=1)
    axes = axes[norms > 1e-9] / norms[norms > 1e-9, None]
    if len(axes) == 0 or np.abs(np.cross(axes, axes[0])).max() > 1e-6:
        return None
    return np.asarray(axes[0], dtype=float)


def view_direction(scene: ArmScene, q: ArrayLike | None = None) -> NDArray[np.float64]:
    """Unit vector from the arm's centre towards the camera.

    A planar chain (all joint axes parallel) is seen along its axis, from the side the axis
    points to (the bundled arm's axes point along -y, so it is seen from -y, with x to the
    right and z up); a horizontal-plane chain is seen from slightly in front of the vertical;
    any other chain obliquely.

    Args:
        scene: the arm's scene.
        q: configuration at which the axes are taken, shape (nq,); neutral if None.
    """
    axis = _planar_axis(scene, q)
    if axis is None:
        return _OBLIQUE / np.linalg.norm(_OBLIQUE)
    if abs(axis[2]) > 0.9:  # looking straight down or up would be degenerate for the orbit
        axis = np.array([0.0, -0.35, math.copysign(1.0, axis[2])])
    return axis / np.linalg.norm(axis)


def camera_offset(
    scene: ArmScene, q: ArrayLike | None = None, margin: float = 1.1
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Camera target and camera position relative to it [m].

    Args:
        scene: the arm's scene.
        q: configuration for the base placement and joint axes, shape (nq,); neutral if None.
        margin: factor > 0 on the distance that just fits the reach.

    Returns:
        ``(target, offset)``, each of shape (3,), in world coordinates [m].
    """
    centre, radius = scene.bounding_sphere(q)
    half = math.radians(CAMERA_FOV_DEG) / 2
    fit = math.tan(half) if _planar_axis(scene, q) is not None else math.sin(half)
    distance = margin * radius / fit
    return centre, distance * view_direction(scene, q)


def camera_fit(
    scene: ArmScene,
    configurations: ArrayLike,
    q: ArrayLike | None = None,
    margin: float = 1.1,
    aspect: float = CAMERA_ASPECT,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Camera target and offset that frame what the arm sweeps over ``configurations``.

    The points framed are the corners of every geometry's bounding box at every configuration
    (:meth:`ArmScene.swept_corners`). The target is their bounding box's centre, moved across
    the view to the middle of their extent seen from the view direction.

    Args:
        scene: the arm's scene.
        configurations: the configurations shown, shape (F, nq) [rad].
        q: configuration at which the joint axes set the view direction; neutral if None.
        margin: factor > 0 on the extent across the view.
        aspect: width / height of the view assumed.

    Returns:
        ``(target, offset)``: the point looked at and the camera's position relative to it,
        each of shape (3,), in world coordinates [m].
    """
    points = scene.swept_corners(configurations)
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    v = view_direction(scene, q)
    right = np.cross(-v, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -v)
    for axis in (up, right):  # centre the extent across the view
        across = (points - centre) @ axis
        centre = centre + 0.5 * (across.min() + across.max()) * axis
    d = points - centre
    tan_v = math.tan(math.radians(CAMERA_FOV_DEG) / 2)
    lateral = np.maximum(np.abs(d @ up) / tan_v, np.abs(d @ right) / (aspect * tan_v))
    distance = float(np.max(d @ v + margin * lateral))
    return centre, max(distance, 1e-3) * v


def stage_commands(
    scene: ArmScene,
    q: ArrayLike | None = None,
    margin: float = 1.1,
    *,
    configurations: ArrayLike | None = None,
    root: str = SCENE_ROOT,
) -> list[Command]:
    """Commands that set the background, hide the axes and frame the arm with the camera.

    Meshcat's camera sits at ``/Cameras/default/rotated/<object>``, whose parent ``rotated``
    turns three.js's y-up into z-up (:math:`R_x(\\pi/2)`); its orbit controls always look at
    the world origin. So the scene is moved instead: the group ``root`` that holds the arm is
    translated by minus the target (meshcat's floor grid, which would then be out of place, is
    hidden), and the camera is placed
    at the offset expressed in the rotated frame, :math:`(o_x, o_z, -o_y)`; orbiting then turns
    about the target.

    Args:
        scene: the arm's scene.
        q: configuration used for the framing, shape (nq,); neutral if None.
        margin: factor on the fitting distance.
        configurations: the configurations shown, shape (F, nq) [rad]: the camera frames
            their bounding box (:func:`camera_fit`); None frames the arm's whole reach
            (:func:`camera_offset`).
        root: meshcat path of the group that holds the arm (its children keep world
            placements).
    """
    if configurations is None:
        target, offset = camera_offset(scene, q, margin)
    else:
        target, offset = camera_fit(scene, configurations, q, margin)
    shift = np.eye(4)
    shift[:3, 3] = -np.asarray(target, dtype=float)
    local = [float(offset[0]), float(offset[2]), float(-offset[1])]
    return [
        _prop("/Background", "top_color", list(BACKGROUND_TOP)),
        _prop("/Background", "bottom_color", list(BACKGROUND_BOTTOM)),
        _prop("/Axes", "visible", False),
        _transform("/Cameras/default", np.eye(4)),
        _prop("/Grid", "visible", False),
        _transform(root, shift),
        _prop("/Cameras/default/rotated/<object>", "position", local),
    ]


def _transform(path: str, matrix: NDArray[np.float64]) -> Command:
    return {"type": "set_transform", "path": path, "matrix": _column_major(matrix)}


def _prop(path: str, key: str, value: object) -> Command:
    return {"type": "set_property", "path": path, "property": key, "value": value}


def _column_major(matrix: NDArray[np.float64]) -> list[float]:
    """A 4x4 matrix as meshcat (three.js) wants it: 16 floats, column-major."""
    return [float(x) for x in np.asarray(matrix).T.flatten()]
