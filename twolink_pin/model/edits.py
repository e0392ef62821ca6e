r"""Parameter edits of an arm as data: ``{key: number}``, parsed from ``"payload=1.0@tool0,..."``.

An edit spec is a mapping from a key to a number, small, picklable and JSON-able (a set-up
carries one for the true arm and one for the model arm; a sweep draws its values). Keys, with
the text form the CLI takes (``--true``, ``--model``, ``--vary``):

- ``payload=1.0@tool0`` (key ``payload@tool0``): :meth:`~twolink_pin.Arm.with_payload`, a
  1 kg point mass fixed to the frame ``tool0``;
- ``forearm_link.mass=2.0`` (``forearm_link.mass``): :meth:`~twolink_pin.Arm.with_link`, the
  link's mass [kg] (its inertia kept); ``panda_link4.mass*=1.2`` (``panda_link4.mass*``): the
  mass times 1.2;
- ``forearm_link.scale=1.1``: the link's mass and inertia times 1.1 (``with_link(scale=)``);
- ``damping=0.1``, ``elbow_joint.damping=0.3``: every joint's or one joint's viscous damping
  [N m s/rad] (:meth:`~twolink_pin.Arm.with_damping`);
- ``armature=0.01``, ``elbow_joint.armature=0.02``: rotor inertia [kg m^2]
  (:meth:`~twolink_pin.Arm.with_armature`);
- ``g=9.81``: gravity [m/s^2];
- ``m1``, ``m2``, ``l1``, ``l2``, ``payload`` (no frame): the paper arm's template.

``*=`` (a key ending in ``*``) multiplies the current value instead of setting it. On the paper
arm the template keys go through :meth:`Arm.from_params <twolink_pin.Arm.from_params>` (``payload``
without a frame is its point mass at the tip); other edits act on the resulting URDF, on any arm.
Edits are applied in a fixed order whatever the mapping's order: template and gravity, links,
payloads, damping, armature.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from twolink_pin.exceptions import InputError, ModelError
from twolink_pin.model.robots import PAPER, load_robot, source_stamp
from twolink_pin.paper import constants as paper

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.model.arm import Arm

#: Keys of the paper arm's template (:meth:`Arm.from_params <twolink_pin.Arm.from_params>`).
TEMPLATE_KEYS = ("m1", "m2", "l1", "l2", "g", "payload")
LINK_FIELDS = ("mass", "scale")
JOINT_FIELDS = ("damping", "armature")
_ORDER = {"template": 0, "link": 1, "payload": 2, "damping": 3, "armature": 4}
_GRAMMAR = (
    "expected m1, m2, l1, l2, g, payload (the paper arm), payload@FRAME, LINK.mass, "
    "LINK.scale, damping, armature, JOINT.damping or JOINT.armature (a trailing * scales)"
)
Edits = Mapping[str, float]


@dataclass(frozen=True)
class Edit:
    """One parsed key of an edit spec.

    Attributes:
        key: the key as given, e.g. ``"payload@tool0"`` or ``"forearm_link.mass*"``.
        kind: ``"template"``, ``"link"``, ``"payload"``, ``"damping"`` or ``"armature"``.
        name: the link, joint or frame it acts on (``""`` for all joints or the template).
        field: ``"mass"`` or ``"scale"`` (links), the template key, or the kind.
        scales: whether the value multiplies the current one (``*=``).
    """

    key: str
    kind: str
    name: str
    field: str
    scales: bool

    def text(self, value: float) -> str:
        """The edit as CLI text, e.g. ``payload=1@tool0`` or ``x.mass*=1.2``."""
        if self.kind == "payload" and self.name:
            return f"payload={value:g}@{self.name}"
        return f"{self.key}={value:g}"


def parse_key(key: str, argument: str = "true_params") -> Edit:
    """The :class:`Edit` a key names (syntax only; names are checked on the arm).

    Raises:
        InputError: a key outside the grammar (see the module docstring).
    """
    if not isinstance(key, str):
        raise InputError(f"{argument}: expected string keys, got {key!r}", argument)
    base, at, frame = key.partition("@")
    scales = base.endswith("*")
    stem = base.removesuffix("*")
    edit: Edit | None = None
    if at:
        if stem == "payload" and frame and not scales:
            edit = Edit(key, "payload", frame, "payload", False)
    elif "." in stem:
        name, _, field = stem.rpartition(".")
        if name and field in LINK_FIELDS and not (scales and field == "scale"):
            edit = Edit(key, "link", name, field, scales)
        elif name and field in JOINT_FIELDS:
            edit = Edit(key, field, name, field, scales)
    elif stem in TEMPLATE_KEYS:
        edit = Edit(key, "template", "", stem, scales)
    elif stem in JOINT_FIELDS:
        edit = Edit(key, stem, "", stem, scales)
    if edit is None:
        raise InputError(f"{argument}: unknown arm parameter {key!r}; {_GRAMMAR}", argument)
    return edit


def check_edits(edits: Edits, argument: str = "true_params") -> dict[str, float]:
    """The spec as ``{key: float}``, each key parsed and each value checked.

    Values must be finite numbers; payload masses, link masses and scales, damping and armature
    must be >= 0 (the template's own ranges are checked by :meth:`Arm.from_params
    <twolink_pin.Arm.from_params>`).

    Raises:
        InputError: a bad key, or a value that is not a number, not finite or negative.
    """
    if not isinstance(edits, Mapping):
        raise InputError(f"{argument}: expected a mapping key -> number, got {edits!r}", argument)
    out: dict[str, float] = {}
    for key, value in edits.items():
        edit = parse_key(key, argument)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InputError(f"{argument}: {key}: expected a number, got {value!r}", argument)
        number = float(value)
        if edit.kind != "template" and not (math.isfinite(number) and number >= 0):
            what = "a mass [kg]" if edit.field in ("payload", "mass") else "a value"
            raise InputError(
                f"{argument}: {edit.text(number)}: expected {what} >= 0, got {number:g}", argument
            )
        out[key] = number
    return out


def parse_edits(text: str, option: str = "--true") -> dict[str, float]:
    """``"payload=1.0@tool0,panda_link4.mass*=1.2"`` -> ``{"payload@tool0": 1.0,
    "panda_link4.mass*": 1.2}`` (keys are checked by :func:`parse_key` later).

    Raises:
        InputError: an item that is not ``KEY=NUMBER``, ``KEY*=NUMBER`` or
            ``payload=NUMBER@FRAME``.
    """
    out: dict[str, float] = {}
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        key, sep, value = item.partition("=")
        number, at, frame = value.partition("@")
        try:
            if not sep or not key.strip():
                raise ValueError
            out[key.strip() + (f"@{frame.strip()}" if at else "")] = float(number)
        except ValueError:
            raise InputError(
                f"{option}: expected key=number items separated by commas (e.g. "
                f"payload=1.0@tool0,forearm_link.mass*=1.2), got {item!r}",
                option,
            ) from None
    return out


def parse_vary(text: str, option: str = "--vary") -> tuple[str, tuple[float, float]]:
    """``"payload=0:2@tool0"`` -> ``("payload@tool0", (0.0, 2.0))``; ``"x.mass*=0.8:1.2"`` ->
    ``("x.mass*", (0.8, 1.2))``; one value holds the parameter fixed.

    Raises:
        InputError: not ``KEY=MIN:MAX[@FRAME]``, an unknown parameter, or ``MIN > MAX``.
    """
    key, sep, value = text.partition("=")
    bounds, at, frame = value.partition("@")
    key = key.strip() + (f"@{frame.strip()}" if at else "")
    if not sep or not key:
        raise InputError(
            f"{option}: expected KEY=MIN:MAX (e.g. payload=0:2@tool0, forearm_link.mass*=0.8:1.2)"
            f", got {text!r}",
            option,
        )
    parse_key(key, option)
    try:
        values = [float(p) for p in bounds.split(":")]
    except ValueError:
        values = []
    if len(values) not in (1, 2):
        raise InputError(f"{option}: {key}: expected MIN:MAX numbers, got {bounds!r}", option)
    low, high = values[0], values[-1]
    if not (math.isfinite(low) and math.isfinite(high)):
        raise InputError(f"{option}: {key}: expected finite MIN:MAX, got {bounds!r}", option)
    if low > high:
        raise InputError(
            f"{option}: {key}: expected MIN <= MAX, got {bounds!r} ({low:g} > {high:g})", option
        )
    return key, (low, high)


def format_edits(edits: Edits) -> str:
    """The spec as CLI text (the inverse of :func:`parse_edits`)."""
    return ",".join(parse_key(k).text(float(v)) for k, v in edits.items())


def _check_template(edits: list[Edit], robot: str, argument: str) -> None:
    extra = [e for e in edits if e.kind == "template" and e.field != "g"]
    if extra and robot != PAPER:
        raise InputError(
            f"{argument}: {extra[0].key!r} is a parameter of the paper arm's template; for "
            f"{robot} edit its links (LINK.mass=...) or add a payload (payload=KG@FRAME)",
            argument,
        )


def _check_name(arm: Arm, edit: Edit, label: str, argument: str) -> None:
    from twolink_pin.model import urdf_edits

    if not edit.name or edit.kind == "template":
        return
    root = urdf_edits.parse(arm.urdf_text)
    links, joints = list(urdf_edits.links(root)), list(urdf_edits.joints(root))
    what, names = {
        "link": ("link", links),
        "payload": ("frame", links + joints),
    }.get(edit.kind, ("joint", arm.joint_names))
    if edit.name not in names:
        raise InputError(
            f"{argument}: {label}: no {what} {edit.name!r}; valid {what}s: {', '.join(names)}",
            argument,
        )


def check_names(
    robot: str | Arm,
    keys: Sequence[str],
    locked_joints: Sequence[str] | None = None,
    argument: str = "ranges",
) -> None:
    """Check that every key names a link, joint or frame of ``robot`` (values not needed).

    Raises:
        InputError: a bad key, a template key on another arm than the paper's, or a name the
            arm does not have (the message lists the valid names).
    """
    edits = [parse_key(k, argument) for k in keys]
    if isinstance(robot, str):
        _check_template(edits, robot, argument)
        arm = load_robot(robot, locked_joints)
    else:
        _check_template(edits, "an Arm given as the robot", argument)
        arm = robot
    for edit in edits:
        _check_name(arm, edit, edit.key, argument)


def apply_edits(
    robot: str | Arm,
    edits: Edits,
    locked_joints: Sequence[str] | None = None,
    argument: str = "true_params",
) -> Arm:
    """The arm ``robot`` names with ``edits`` applied (see the module docstring).

    Arms are cached per ``(robot, edits, locked joints)``; each call returns an independent
    copy (its own ``pin.Data``). ``robot`` may also be an :class:`~twolink_pin.Arm` itself (e.g.
    one made with :meth:`~twolink_pin.Arm.with_payload`): the edits act on a copy of it, with no
    joint to lock and no template key (those name how a robot is loaded).

    Raises:
        InputError: a bad key or value, a template key on another arm than the paper's, or a
            link, joint or frame the arm does not have (the message lists the valid names).
        ModelError: an edit that gives a non-physical arm (named with the edit).
    """
    checked = check_edits(edits, argument)
    if not isinstance(robot, str):
        if locked_joints:
            raise InputError(
                f"locked_joints: an Arm given as the robot is used as built; lock joints when "
                f"building it (Arm.from_urdf(..., locked_joints=...)), got {tuple(locked_joints)}",
                "locked_joints",
            )
        parsed = _parsed(checked, argument)
        _check_template([e for e, _ in parsed], "an Arm given as the robot", argument)
        for edit, value in parsed:
            _check_name(robot, edit, edit.text(value), argument)
        return _apply(robot, parsed, argument).copy()
    locked = None if locked_joints is None else tuple(locked_joints)
    stamp = source_stamp(robot)
    return _edited(robot, tuple(checked.items()), locked, argument, stamp).copy()


def _parsed(checked: Mapping[str, float], argument: str) -> list[tuple[Edit, float]]:
    """The edits parsed, in the order they are applied (template and gravity first)."""
    return sorted(
        ((parse_key(k, argument), v) for k, v in checked.items()),
        key=lambda item: (_ORDER[item[0].kind], item[0].key),
    )


@functools.lru_cache(maxsize=32)
def _edited(
    robot: str,
    items: tuple[tuple[str, float], ...],
    locked_joints: tuple[str, ...] | None,
    argument: str,
    stamp: int,
) -> Arm:
    from twolink_pin.model.arm import Arm

    parsed = _parsed(dict(items), argument)
    _check_template([e for e, _ in parsed], robot, argument)
    template = {e.field: (e, v) for e, v in parsed if e.kind == "template"}
    defaults = {**paper.params(), "payload": 0.0}
    values = {f: defaults[f] * v if e.scales else v for f, (e, v) in template.items()}
    try:
        if robot == PAPER:
            kwargs: dict[str, Any] = values
            arm = Arm.from_params(**kwargs) if values else load_robot(PAPER, locked_joints)
        else:
            arm = load_robot(robot, locked_joints, values.get("g"))
    except ModelError as exc:  # the edited template is not a valid arm: the edits are to blame
        if not template or exc.argument is not None:  # already named (e.g. payload >= 0)
            raise
        raise ModelError(str(exc), exc.element, argument=argument) from None
    for edit, value in parsed:
        _check_name(arm, edit, edit.text(value), argument)
    return _apply(arm, parsed, argument)


def _apply(arm: Arm, parsed: list[tuple[Edit, float]], argument: str) -> Arm:
    """``arm`` with the link, payload, damping and armature edits of ``parsed`` applied."""
    from twolink_pin.model.urdf_edits import links, parse, read_inertial

    damping, armature = arm.damping, arm.armature
    for edit, value in parsed:
        try:
            if edit.kind == "link":
                if edit.field == "scale":
                    arm = arm.with_link(edit.name, scale=value)
                else:
                    old = read_inertial(links(parse(arm.urdf_text))[edit.name]).mass
                    arm = arm.with_link(edit.name, mass=old * value if edit.scales else value)
            elif edit.kind == "payload":
                arm = arm.with_payload(value, edit.name)
            elif edit.kind in JOINT_FIELDS:
                target = damping if edit.kind == "damping" else armature
                index = [arm.joint_names.index(edit.name)] if edit.name else slice(None)
                target[index] = target[index] * value if edit.scales else value
        except ModelError as exc:
            raise ModelError(f"{argument}: {edit.text(value)}: {exc}", edit.name) from None
    if np.any(damping != arm.damping):
        arm = arm.with_damping(damping)
    if np.any(armature != arm.armature):
        arm = arm.with_armature(armature)
    return arm
