r"""Naming a robot and loading it: the bundled paper arm, an example-robot-data arm or a URDF.

An experiment names its robot by a string, so that a set-up stays small, picklable and
JSON-able (:class:`~twolink_pin.experiments.setup.ILCSetup` ships it to sweep workers):

- ``"paper"``: the bundled two-link arm of the paper (:meth:`Arm.paper
  <twolink_pin.Arm.paper>`; with the template keys of :mod:`~twolink_pin.model.edits`,
  :meth:`Arm.from_params <twolink_pin.Arm.from_params>`);
- an ``example-robot-data`` name, e.g. ``"ur5_robot"`` or ``"panda"``
  (:func:`~twolink_pin.model.example_robots.example_robot_urdf`);
- the path of a ``.urdf`` file.

Joints can be locked (removed, held at 0 or the nearest limit): by default Panda's two prismatic
fingers (:data:`~twolink_pin.model.example_robots.FIXED_BASE_ARMS`), nothing elsewhere.
Prismatic joints (a linear axis, a gantry) are arm joints like revolute ones (positions in m,
forces in N). A URDF with a floating base, or with a ``<mimic>`` joint that is not locked, is
refused with a message that says how to fix it.

Loaded arms are cached per ``(robot, locked joints, g)`` and the URDF file's modification time;
every call returns an independent copy (its own ``pin.Data``), so threads of a sweep never share
one.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from twolink_pin._validation import FloatArray, as_scalar
from twolink_pin.exceptions import InputError
from twolink_pin.model.joint_units import position_unit
from twolink_pin.paper import constants as paper

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.model.arm import Arm

#: The bundled two-link arm of the paper.
PAPER = "paper"
#: Largest move of one joint in the default reference of a robot other than the paper's [rad].
MOVE = 0.5


def example_arms() -> list[str]:
    """The installed example-robot-data arms known to load (fixed base, revolute joints)."""
    from twolink_pin.model.example_robots import FIXED_BASE_ARMS, available

    names = set(available())
    return [name for name in FIXED_BASE_ARMS if name in names]


def _is_path(robot: str) -> bool:
    return "/" in robot or "\\" in robot or Path(robot).is_file()


def robot_source(robot: str) -> tuple[Path | None, tuple[str, ...]]:
    """Where ``robot`` is, and the joints locked by default.

    Returns:
        ``(None, ())`` for the paper arm, else ``(urdf_path, default_locked_joints)``.

    Raises:
        InputError: an unknown name (the message lists the available ones) or a missing file.
    """
    from twolink_pin.model.example_robots import FIXED_BASE_ARMS, available, example_robot_urdf

    if not isinstance(robot, str) or not robot.strip():
        raise InputError(f"robot: expected a robot name or a URDF path, got {robot!r}", "robot")
    if robot == PAPER:
        return None, ()
    stem = robot.removesuffix(".urdf")
    if _is_path(robot):
        path = Path(robot).expanduser()
        if not path.is_file():
            raise InputError(f"robot: URDF file not found: {robot!r}", "robot")
        return path.resolve(), ()
    if stem in available():
        return example_robot_urdf(stem), FIXED_BASE_ARMS.get(stem, ())
    if robot.lower().endswith(".urdf"):
        raise InputError(f"robot: URDF file not found: {robot!r}", "robot")
    names = ", ".join([PAPER, *example_arms()])
    raise InputError(
        f"robot: unknown robot {robot!r}; available: {names} (any example-robot-data name), "
        "or the path of a .urdf file",
        "robot",
    )


def check_joint_types(text: str, robot: str, locked: Sequence[str]) -> None:
    """Refuse a floating base and unlocked mimic joints, saying how to fix it (prismatic
    joints are arm joints).

    Raises:
        InputError: naming the joints; a floating base is welded by making its joint
            ``fixed`` in the URDF, mimic joints are locked with ``--lock``
            (``ILCSetup(locked_joints=...)``).
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError(f"robot: {robot} is not valid XML: {exc}", "robot") from None
    kinds: dict[str, list[str]] = {}
    for joint in root.iter("joint"):
        if joint.get("name") not in locked:
            kinds.setdefault(str(joint.get("type")), []).append(str(joint.get("name")))
    floating = kinds.get("floating", []) + kinds.get("planar", [])
    if floating:
        raise InputError(
            f"robot: {robot} has a floating base (joint {floating[0]!r} of type floating or "
            "planar); only fixed-base arms are supported: make that joint 'fixed' in the URDF "
            "to weld the base to the world",
            "robot",
        )
    mimic = [
        str(j.get("name"))
        for j in root.iter("joint")
        if j.find("mimic") is not None and j.get("type") != "fixed" and j.get("name") not in locked
    ]
    if mimic:
        shown = ", ".join(map(repr, mimic))
        raise InputError(
            f"robot: {robot} has mimic joints ({shown}), which the model cannot follow: lock "
            f"them with --lock {','.join(mimic)} (ILCSetup(locked_joints=({shown},)))",
            "robot",
        )


def default_locked(robot: str) -> tuple[str, ...]:
    """The joints ``robot`` locks when none are named (Panda's fingers; else none)."""
    return robot_source(robot)[1]


def source_stamp(robot: str) -> int:
    """The modification time [ns] of the URDF file ``robot`` names (0 for the paper arm and
    unreadable paths): part of the cache keys, so an edited file is read again."""
    if robot == PAPER or not _is_path(robot):
        return 0
    try:
        return Path(robot).expanduser().stat().st_mtime_ns
    except OSError:
        return 0


@functools.lru_cache(maxsize=16)
def _load(robot: str, locked: tuple[str, ...], g: float | None, stamp: int) -> Arm:
    from twolink_pin.model.arm import Arm

    path, _ = robot_source(robot)
    if path is None:
        if locked:
            raise InputError(
                f"locked_joints: the paper arm has no joint to lock, got {locked}", "locked_joints"
            )
        return Arm.paper() if g is None else Arm.from_params(g=g)
    check_joint_types(path.read_text(encoding="utf-8"), robot, locked)
    return Arm.from_urdf(path, g=paper.G if g is None else g, locked_joints=list(locked) or None)


def load_robot(
    robot: str = PAPER, locked_joints: Sequence[str] | None = None, g: float | None = None
) -> Arm:
    """The unedited arm ``robot`` names (an independent copy).

    Args:
        robot: ``"paper"``, an example-robot-data name or a URDF path.
        locked_joints: joints to lock; ``None``: :func:`default_locked`.
        g: gravity [m/s^2]; ``None``: 9.8.

    Raises:
        InputError: an unknown robot, a floating base or mimic joints not locked.
        ModelError: a URDF that does not give a valid model (see :meth:`Arm.from_urdf
            <twolink_pin.Arm.from_urdf>`).
    """
    locked = default_locked(robot) if locked_joints is None else tuple(locked_joints)
    return _load(robot, locked, None if g is None else float(g), source_stamp(robot)).copy()


def default_move(arm: Arm) -> tuple[FloatArray, FloatArray]:
    r"""A start and a goal inside the joint limits that move every joint.

    The start is the middle of each joint's limits (0 for a joint with limits wider than
    :math:`\pm 2\pi`); joint :math:`i` then moves by :math:`\pm \min(0.5, (u_i - l_i)/4)` rad
    (m on a prismatic joint), the sign alternating from joint to joint (+, -, +, ...).

    Returns:
        ``(q_start, q_goal)`` [rad, or m on prismatic joints], each of shape ``(nv,)``.
    """
    lo = np.asarray(arm.model.lowerPositionLimit, dtype=float)
    hi = np.asarray(arm.model.upperPositionLimit, dtype=float)
    wide = (hi - lo) > 4 * np.pi + 1e-9
    start = np.where(wide, 0.0, 0.5 * (lo + hi))
    amplitude = np.minimum(MOVE, 0.25 * (hi - lo))
    sign = np.where(np.arange(arm.nv) % 2 == 0, 1.0, -1.0)
    return start, start + sign * amplitude


def check_in_limits(name: str, q: FloatArray, arm: Arm) -> None:
    """Raise :class:`InputError` naming the first joint of ``q`` outside the arm's limits.

    Args:
        name: the argument, e.g. ``"q_goal"`` or ``"reference_file"``.
        q: configurations [rad, or m on prismatic joints], shape ``(nv,)`` or ``(K, nv)``.
        arm: the arm whose joint limits apply.
    """
    lo = np.asarray(arm.model.lowerPositionLimit, dtype=float)
    hi = np.asarray(arm.model.upperPositionLimit, dtype=float)
    rows = np.atleast_2d(q)
    bad = (rows < lo - 1e-9) | (rows > hi + 1e-9)
    if np.any(bad):
        k, j = (int(i[0]) for i in np.nonzero(bad))
        where = f" at sample {k}" if rows.shape[0] > 1 else ""
        unit = position_unit(arm.model, j)
        raise InputError(
            f"{name}: joint {arm.joint_names[j]!r} at {rows[k, j]:.4g} {unit}{where} is outside "
            f"its limits [{lo[j]:.4g}, {hi[j]:.4g}]",
            name,
        )


def as_numbers(
    name: str, values: Sequence[float] | None, *, low: float | None = None
) -> tuple[float, ...] | None:
    """``values`` as a tuple of finite floats (each ``>= low``), or ``None``."""
    if values is None:
        return None
    if isinstance(values, (str, bytes)) or np.ndim(values) != 1 or len(values) == 0:
        raise InputError(f"{name}: expected a sequence of numbers, got {values!r}", name)
    return tuple(as_scalar(f"{name}[{i}]", v, low=low) for i, v in enumerate(values))


def per_joint(name: str, values: Sequence[float], arm: Arm, robot: str) -> FloatArray:
    """One value per joint of ``arm`` (one value is used for all), naming the joints if not."""
    if len(values) == 1:
        return np.full(arm.nv, values[0])
    if len(values) != arm.nv:
        raise InputError(
            f"{name}: expected {arm.nv} values (one per joint of {robot}: "
            f"{', '.join(arm.joint_names)}), got {len(values)}",
            name,
        )
    return np.array(values, dtype=float)
