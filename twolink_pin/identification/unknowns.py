"""What is unknown: the ``parameters`` vocabulary of :func:`~twolink_pin.identification.identify`.

One string, or a sequence of them:

=========================  ==============================================================
``"payload@<frame>"``      a rigid body fixed to ``<frame>`` (e.g. ``"payload@tool0"``): its
                           10 inertial parameters, expressed in that frame, added to the
                           frame's parent joint; the model's value is none (zero)
``"links"``                every moving link's 10 inertial parameters (in its joint's frame)
``"links:<a>,<b>"``        the named links' (a link merged into its parent by a fixed joint,
                           such as ``tool0``, selects the body it is merged into)
``"friction"``             viscous and Coulomb friction per joint (``"viscous"``,
                           ``"coulomb"`` for one kind); the model's viscous value is its
                           damping, its Coulomb value zero
``"armature"``             the rotor inertia added to each joint (``model.armature``)
``"all"``                  ``links``, ``friction`` and ``armature`` together
=========================  ==============================================================

Inertial parameters are in Pinocchio's order ``m, mc_x, mc_y, mc_z, Ixx, Ixy, Iyy, Ixz, Iyz,
Izz`` [kg, kg m, kg m^2] and named ``<link>.<p>`` (``payload@<frame>.<p>``); per-joint ones
``viscous.<joint>`` [N m s/rad], ``coulomb.<joint>`` [N m], ``armature.<joint>`` [kg m^2].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError
from twolink_pin.identification.parameters import transform_matrix

#: the ten dynamic parameters of a body, Pinocchio's order
INERTIAL_NAMES = ("m", "mc_x", "mc_y", "mc_z", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

#: per-joint kinds, in layout order
JOINT_KINDS = ("viscous", "coulomb", "armature")

_WORDS = ("payload@<frame>", "links", "links:<name>,...", "friction", "viscous", "coulomb",
          "armature", "all")  # fmt: skip


@dataclass(frozen=True)
class InertialBlock:
    """Ten inertial parameters that act on joint ``joint``'s body through ``transform``.

    Attributes:
        label: ``<link>`` or ``payload@<frame>``.
        joint: Pinocchio joint index (>= 1) the body moves with.
        transform: ``(10, 10)`` map to the joint frame's parameters (identity for a link).
        prior: the model's values ``(10,)``.
    """

    label: str
    joint: int
    transform: FloatArray
    prior: FloatArray


@dataclass(frozen=True)
class Layout:
    """The selected unknowns, in order: inertial blocks, then per-joint parameters.

    Attributes:
        inertial: the inertial blocks (10 columns each).
        joint_kinds: the per-joint kinds selected, each ``nv`` columns.
        names: every parameter's name.
        prior: the model's value of every parameter.
    """

    inertial: tuple[InertialBlock, ...]
    joint_kinds: tuple[str, ...]
    names: tuple[str, ...] = field(default=())
    prior: FloatArray = field(default_factory=lambda: np.zeros(0))

    @property
    def n(self) -> int:
        """Number of parameters."""
        return len(self.names)

    @property
    def n_inertial(self) -> int:
        """Number of inertial parameters (they come first)."""
        return 10 * len(self.inertial)


def link_names(model: pin.Model) -> dict[str, int]:
    """Every moving link (body frame on a joint >= 1) -> its joint index."""
    body = pin.FrameType.BODY
    return {
        f.name: int(f.parentJoint) for f in model.frames if f.type == body and f.parentJoint > 0
    }


def main_link(model: pin.Model, joint: int) -> str:
    """The name of joint ``joint``'s own link (its first body frame), else the joint's name."""
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == joint:
            return str(f.name)
    return str(model.names[joint])


def parse(parameters: Any, arm: Any) -> Layout:
    """The :class:`Layout` of ``parameters`` on ``arm`` (an :class:`~twolink_pin.Arm`).

    Raises:
        InputError: an unknown word, an unknown link (the message lists the valid ones), or a
            payload on a frame that does not move.
        FrameNotFound: an unknown payload frame (the message lists the valid frames).
    """
    words = [parameters] if isinstance(parameters, str) else parameters
    if not isinstance(words, Sequence) or not words or not all(isinstance(w, str) for w in words):
        raise InputError(
            f"parameters: expected a string or a non-empty sequence of strings from "
            f"{', '.join(_WORDS)}; got {parameters!r}",
            "parameters",
        )
    model = arm.model
    joints: list[int] = []
    payloads: list[str] = []
    kinds: set[str] = set()
    for word in (w.strip() for w in words):
        if word == "all":
            joints += range(1, model.njoints)
            kinds |= set(JOINT_KINDS)
        elif word == "links":
            joints += range(1, model.njoints)
        elif word.startswith("links:"):
            joints += _links(model, word[len("links:") :])
        elif word.startswith("payload@"):
            payloads.append(word[len("payload@") :])
        elif word == "friction":
            kinds |= {"viscous", "coulomb"}
        elif word in JOINT_KINDS:
            kinds.add(word)
        else:
            raise InputError(
                f"parameters: unknown {word!r}; expected one of {', '.join(_WORDS)}",
                "parameters",
            )
    blocks = [
        InertialBlock(main_link(model, j), j, np.eye(10), model.inertias[j].toDynamicParameters())
        for j in sorted(set(joints))
    ]
    blocks += [_payload(arm, frame) for frame in dict.fromkeys(payloads)]
    return _layout(tuple(blocks), tuple(k for k in JOINT_KINDS if k in kinds), arm)


def _links(model: pin.Model, spec: str) -> list[int]:
    valid = link_names(model)
    names = [s.strip() for s in spec.split(",") if s.strip()]
    if not names:
        raise InputError(
            "parameters: 'links:' names no link; e.g. 'links:link1,link2'", "parameters"
        )
    for name in names:
        if name not in valid:
            raise InputError(
                f"parameters: unknown link {name!r}; moving links: {', '.join(valid)}",
                "parameters",
            )
    return [valid[name] for name in names]


def _payload(arm: Any, frame: str) -> InertialBlock:
    fid = arm.frame_id(frame)  # FrameNotFound lists the valid frames
    f = arm.model.frames[fid]
    if f.parentJoint == 0:
        raise InputError(
            f"parameters: frame {frame!r} is fixed to the base, so a payload there moves no "
            "joint; pick a frame on a moving link",
            "parameters",
        )
    return InertialBlock(f"payload@{frame}", int(f.parentJoint), transform_matrix(f.placement),
                         np.zeros(10))  # fmt: skip


def _layout(blocks: tuple[InertialBlock, ...], kinds: tuple[str, ...], arm: Any) -> Layout:
    joint_names = list(arm.model.names)[1:]
    names = [f"{b.label}.{p}" for b in blocks for p in INERTIAL_NAMES]
    names += [f"{k}.{j}" for k in kinds for j in joint_names]
    known = {"viscous": arm.damping, "coulomb": np.zeros(arm.nv),
             "armature": np.asarray(arm.model.armature, float)}  # fmt: skip
    prior = np.concatenate([b.prior for b in blocks] + [known[k] for k in kinds] + [np.zeros(0)])
    return Layout(blocks, kinds, tuple(names), prior)
