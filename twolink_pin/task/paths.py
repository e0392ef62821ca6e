r"""Tool paths: where a frame should be over time, :class:`ToolPath`, and how to make one.

A path holds the frame's position ``(N+1, 3)`` [m] on the sample times (and optionally its
orientation as unit quaternions ``(N+1, 4)``, ``x, y, z, w``); :func:`circle`, :func:`line` and
:func:`polyline` build one from a few numbers and a speed, :func:`read_path` from a CSV file
with columns ``t, x, y, z[, qx, qy, qz, qw]``, and :func:`parse_path` from the CLI's
``circle:radius=R,speed=V[,center=x,y,z]`` (or a file name).

The shapes move along their arc length :math:`s(t)` with a smooth speed profile: from rest
up to the speed :math:`V` over a ramp of :math:`T_r = \max(0.2\,\text{s}, 2 V / a)`
(:math:`a` = ``accel``; the quintic blend :math:`V \sigma(t / T_r)`, :math:`\sigma` with zero
slope and curvature at both ends), at :math:`V`, then down to rest at the end of the shape,
holding there until the horizon ends. A path that needs longer than the horizon is refused.
The orientation of a shape is the tool's at the start (held).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError

#: default tangential acceleration of a shape's speed ramps [m/s^2]
ACCEL = 1.0


@dataclass(frozen=True)
class ToolPath:
    """A frame's position (and optionally orientation) on the sample times ``t_j = j dt``.

    Attributes:
        position: ``(N+1, 3)`` [m], in the world frame.
        dt: sample time [s].
        orientation: ``(N+1, 4)`` unit quaternions ``(x, y, z, w)`` or ``None`` (position only:
            the inverse kinematics keeps the orientation of the start).
        name: what made it (for messages and records).
    """

    position: FloatArray
    dt: float
    orientation: FloatArray | None = None
    name: str = "path"

    def __post_init__(self) -> None:
        pos = np.asarray(self.position, dtype=float)
        if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 3 or not np.all(np.isfinite(pos)):
            raise InputError(
                f"path: expected finite positions of shape (N+1, 3) with N + 1 >= 3, got shape "
                f"{pos.shape}",
                "path",
            )
        object.__setattr__(self, "position", pos)
        if self.orientation is not None:
            quat = np.asarray(self.orientation, dtype=float)
            if quat.shape != (pos.shape[0], 4) or not np.all(np.isfinite(quat)):
                raise InputError(
                    f"path: expected orientations of shape ({pos.shape[0]}, 4), got {quat.shape}",
                    "path",
                )
            norms = np.linalg.norm(quat, axis=1)
            if np.any(np.abs(norms - 1.0) > 1e-6):
                k = int(np.argmax(np.abs(norms - 1.0)))
                raise InputError(
                    f"path: the quaternion of sample {k} has norm {norms[k]:.6g}; expected unit "
                    "quaternions (qx, qy, qz, qw)",
                    "path",
                )
            object.__setattr__(self, "orientation", quat)

    @property
    def n_samples(self) -> int:
        """Input samples ``N`` (the path has ``N + 1`` points)."""
        return int(self.position.shape[0] - 1)

    def speed(self) -> FloatArray:
        """The frame's speed along the path ``(N+1,)`` [m/s] (finite differences)."""
        vel = np.gradient(self.position, self.dt, axis=0, edge_order=2)
        speed: FloatArray = np.linalg.norm(vel, axis=1).astype(np.float64)
        return speed


def _blend(x: FloatArray) -> FloatArray:
    """The quintic blend 0 -> 1 on [0, 1] with zero slope and curvature at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return np.asarray(x**3 * (10.0 - 15.0 * x + 6.0 * x * x))


def _blend_integral(x: FloatArray) -> FloatArray:
    """The integral of :func:`_blend` from 0 to ``x`` (``x`` in [0, 1])."""
    x = np.clip(x, 0.0, 1.0)
    return np.asarray(x**4 * (2.5 - 3.0 * x + x * x))


def arc_length(length: float, speed: float, n: int, dt: float, accel: float = ACCEL) -> FloatArray:
    """Arc length ``s(t_j)`` ``(n+1,)`` [m] of a move of ``length`` at ``speed`` from rest to
    rest (the module's profile), held at ``length`` after it ends.

    Raises:
        InputError: a speed or acceleration not > 0, or a move longer than ``n dt``.
    """
    for name, value in (("speed", speed), ("accel", accel)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"path: {name}: expected a number > 0, got {value!r}", "path")
    ramp = max(0.2, 2.0 * speed / accel)
    ramp_length = speed * ramp * 0.5  # the blend's integral over [0, 1] is 1/2
    if 2 * ramp_length > length:  # too short to reach the speed: ramp up and down at once
        ramp, ramp_length = length / speed, 0.5 * length
    cruise = (length - 2 * ramp_length) / speed
    total = 2 * ramp + cruise
    horizon = n * dt
    if total > horizon + 1e-12:
        raise InputError(
            f"path: the move takes {total:.4g} s at {speed:g} m/s (ramps of {ramp:.3g} s), longer "
            f"than the horizon {horizon:g} s; expected a longer horizon or a higher speed",
            "path",
        )
    t = np.arange(n + 1) * dt
    s = speed * ramp * _blend_integral(t / ramp)
    mid = np.clip(t - ramp, 0.0, cruise)
    s = s + speed * mid
    back = np.clip(t - ramp - cruise, 0.0, ramp)
    s = s + speed * ramp * (_blend_integral(np.ones_like(t)) - _blend_integral(1.0 - back / ramp))
    return np.asarray(np.where(t >= total, length, np.minimum(s, length)))


def _points(name: str, value: ArrayLike, shape: tuple[int | None, ...]) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    ok = arr.ndim == len(shape) and all(
        s is None or a == s for a, s in zip(arr.shape, shape, strict=False)
    )
    if not ok or not np.all(np.isfinite(arr)):
        raise InputError(
            f"path: {name}: expected finite values of shape {shape}, got {value!r}", "path"
        )
    return arr


def circle(
    start: ArrayLike,
    radius: float,
    speed: float,
    n: int,
    dt: float,
    *,
    center: ArrayLike | None = None,
    normal: ArrayLike = (0.0, 0.0, 1.0),
    accel: float = ACCEL,
) -> ToolPath:
    """One loop of a circle, from and back to the point nearest ``start`` on it.

    Args:
        start: the tool's position at the start ``(3,)`` [m].
        radius: [m], > 0.
        speed: the speed along the circle [m/s], > 0.
        n: samples ``N``; dt: sample time [s].
        center: the center ``(3,)`` [m]; default ``start - radius * e``, ``e`` the first axis
            perpendicular to ``normal`` (so the circle starts at ``start``).
        normal: the circle's plane normal ``(3,)`` (default vertical).
        accel: the speed ramps' acceleration [m/s^2].
    """
    p0 = _points("start", start, (3,))
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"path: radius: expected a number > 0 [m], got {radius!r}", "path")
    nrm = _points("normal", normal, (3,))
    if np.linalg.norm(nrm) == 0:
        raise InputError("path: normal: expected a non-zero vector", "path")
    nrm = nrm / np.linalg.norm(nrm)
    helper = np.array([1.0, 0.0, 0.0]) if abs(nrm[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = helper - nrm * (helper @ nrm)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(nrm, e1)
    c = p0 - radius * e1 if center is None else _points("center", center, (3,))
    rel = p0 - c - nrm * ((p0 - c) @ nrm)
    phase = math.atan2(float(rel @ e2), float(rel @ e1)) if np.linalg.norm(rel) > 0 else 0.0
    s = arc_length(2 * math.pi * radius, speed, n, dt, accel)
    angle = phase + s / radius
    pos = c + radius * (np.cos(angle)[:, None] * e1 + np.sin(angle)[:, None] * e2)
    return ToolPath(pos, dt, name=f"circle:radius={radius:g},speed={speed:g}")


def polyline(
    waypoints: ArrayLike, speed: float, n: int, dt: float, *, accel: float = ACCEL
) -> ToolPath:
    """Straight segments through ``waypoints`` ``(W, 3)`` [m], W >= 2, at ``speed`` [m/s]
    along the whole polyline (one ramp up at the first point, one down at the last)."""
    pts = _points("waypoints", waypoints, (None, 3))
    if pts.shape[0] < 2:
        raise InputError(f"path: waypoints: expected at least 2, got {pts.shape[0]}", "path")
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if np.any(seg == 0):
        k = int(np.argmin(seg))
        raise InputError(f"path: waypoints {k} and {k + 1} coincide at {pts[k].tolist()}", "path")
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = arc_length(float(cum[-1]), speed, n, dt, accel)
    pos = np.stack([np.interp(s, cum, pts[:, i]) for i in range(3)], axis=1)
    return ToolPath(pos, dt, name=f"polyline:{pts.shape[0]} points,speed={speed:g}")


def line(
    start: ArrayLike, end: ArrayLike, speed: float, n: int, dt: float, *, accel: float = ACCEL
) -> ToolPath:
    """A straight line from ``start`` to ``end`` ``(3,)`` [m] at ``speed`` [m/s]."""
    ends = np.stack([_points("start", start, (3,)), _points("end", end, (3,))])
    path = polyline(ends, speed, n, dt, accel=accel)
    return ToolPath(path.position, dt, name=f"line:speed={speed:g}")


def read_path(path: str | Path, n: int, dt: float) -> ToolPath:
    """A CSV file ``t, x, y, z[, qx, qy, qz, qw]`` (a header row of these names; times [s],
    increasing from 0, positions [m]) interpolated onto the ``n + 1`` sample times: linearly
    for positions, normalised linear for quaternions; held after the last row.

    Raises:
        InputError: a missing or unreadable file, wrong columns, non-numbers (row named),
            times not increasing from 0, or a file longer than the horizon.
    """
    name = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise InputError(f"path: cannot read {name!r}: {exc.strerror}", "path") from None
    if not rows:
        raise InputError(f"path: {name!r} is empty", "path")
    header = [h.strip() for h in rows[0]]
    allowed = (["t", "x", "y", "z"], ["t", "x", "y", "z", "qx", "qy", "qz", "qw"])
    if header not in allowed:
        raise InputError(
            f"path: {name!r}: expected the columns t,x,y,z or t,x,y,z,qx,qy,qz,qw, got "
            f"{','.join(header)}",
            "path",
        )
    data = []
    for i, row in enumerate(rows[1:], start=2):
        try:
            values = [float(x) for x in row]
        except ValueError:
            values = []
        if len(values) != len(header) or not all(math.isfinite(x) for x in values):
            raise InputError(f"path: {name!r} row {i}: expected {len(header)} numbers, got {row}",
                             "path")  # fmt: skip
        data.append(values)
    table = np.array(data)
    if table.shape[0] < 2 or table[0, 0] != 0 or np.any(np.diff(table[:, 0]) <= 0):
        raise InputError(
            f"path: {name!r}: expected at least 2 rows with times increasing from 0 [s]", "path"
        )
    if table[-1, 0] > n * dt + 1e-9:
        raise InputError(
            f"path: {name!r} ends at {table[-1, 0]:g} s, after the horizon {n * dt:g} s", "path"
        )
    t = np.arange(n + 1) * dt
    pos = np.stack([np.interp(t, table[:, 0], table[:, i]) for i in (1, 2, 3)], axis=1)
    quat = None
    if table.shape[1] == 8:
        quat = np.stack([np.interp(t, table[:, 0], table[:, i]) for i in (4, 5, 6, 7)], axis=1)
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return ToolPath(pos, dt, quat, name=Path(name).name)


def _spec_values(spec: str, body: str) -> dict[str, Any]:
    values: dict[str, Any] = {}
    key = None
    for item in (p.strip() for p in body.split(",")):
        if "=" in item:
            key, _, value = (p.strip() for p in item.partition("="))
            if key in values:
                raise InputError(f"--path: {key} given twice in {spec!r}", "--path")
            values[key] = [value]
        elif key is not None and item:  # center=x,y,z continues
            values[key].append(item)
        else:
            raise InputError(f"--path: expected key=value items, got {item!r} in {spec!r}",
                             "--path")  # fmt: skip
    out: dict[str, Any] = {}
    for k, parts in values.items():
        try:
            numbers = [float(p) for p in parts]
        except ValueError:
            raise InputError(f"--path: {k}: expected numbers, got {','.join(parts)!r}",
                             "--path") from None  # fmt: skip
        out[k] = numbers[0] if len(numbers) == 1 else numbers
    return out


#: the shapes of :func:`parse_path` and their keys (required first)
SHAPES = {"circle": ("radius", "speed", "center", "normal"), "line": ("end", "speed")}


def parse_path(spec: str, start: ArrayLike, n: int, dt: float) -> ToolPath:
    """The CLI's ``--path``: ``circle:radius=R,speed=V[,center=x,y,z][,normal=x,y,z]``,
    ``line:end=x,y,z,speed=V`` (from the tool's start) or a CSV file (:func:`read_path`).

    Args:
        spec: the text.
        start: the tool's position at the start ``(3,)`` [m].
        n: samples; dt: sample time [s].

    Raises:
        InputError: an unknown shape or key, a missing key, a bad number (``argument``
            ``"--path"``), or a bad file.
    """
    shape, sep, body = spec.partition(":")
    if not sep or shape not in SHAPES:
        if Path(spec).suffix.lower() == ".csv":
            return read_path(spec, n, dt)
        raise InputError(
            f"--path: expected circle:radius=R,speed=V[,center=x,y,z], line:end=x,y,z,speed=V "
            f"or a .csv file, got {spec!r}",
            "--path",
        )
    values = _spec_values(spec, body)
    unknown = sorted(set(values) - set(SHAPES[shape]))
    if unknown:
        raise InputError(f"--path: {shape}: unknown key {unknown[0]!r}; expected "
                         f"{', '.join(SHAPES[shape])}", "--path")  # fmt: skip
    required = ("radius", "speed") if shape == "circle" else ("end", "speed")
    missing = [k for k in required if k not in values]
    if missing:
        raise InputError(f"--path: {shape}: {missing[0]}= is required", "--path")
    try:
        if shape == "circle":
            normal = values.get("normal", (0.0, 0.0, 1.0))
            return circle(start, values["radius"], values["speed"], n, dt,
                          center=values.get("center"), normal=normal)  # fmt: skip
        return line(start, values["end"], values["speed"], n, dt)
    except InputError as exc:
        raise InputError(f"--path: {str(exc).removeprefix('path: ')}", "--path") from None
