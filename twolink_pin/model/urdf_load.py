"""From URDF text to a checked Pinocchio model: validate, parse, lock joints, set gravity.

:func:`build_model` runs :func:`twolink_pin.model.urdf_prepare.prepare_urdf` first, so Pinocchio's
parser only sees text that passed the checks; then it locks the requested joints with
``pin.buildReducedModel`` and checks that the mass matrix is positive definite.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from twolink_pin._validation import as_scalar
from twolink_pin.exceptions import ModelError, ModelWarning
from twolink_pin.model.urdf_prepare import prepare_urdf

#: Joints to lock: names (locked at 0, clipped to the limits) or ``{name: position}``.
LockedJoints = Sequence[str] | Mapping[str, float] | None

#: Largest condition number of the mass matrix at the neutral configuration.
MAX_CONDITION = 1e12

#: A joint "moves no inertia" when its M[i, i] is at most this fraction of its bodies' inertia.
_IDLE_RTOL = 1e-12


def read_urdf_source(source: str | PathLike[str]) -> tuple[str, Path | None]:
    """The URDF text and, for a file, its resolved path.

    Args:
        source: a file path, or XML text (a string starting with ``<``).

    Raises:
        ModelError: not a string or path, an empty string, a directory, or no such file.
    """
    if isinstance(source, str) and source.lstrip().startswith("<"):
        return source, None
    if not isinstance(source, (str, PathLike)):
        raise ModelError(
            f"source: expected a URDF path or XML string, got {type(source)!r}", argument="source"
        )
    if isinstance(source, str) and not source.strip():
        raise ModelError(
            f"source: expected a URDF path or XML string, got {source!r}", argument="source"
        )
    path = Path(source)
    if path.is_dir():
        raise ModelError(
            f"source: expected a URDF file, got the directory {str(source)!r}",
            str(path),
            argument="source",
        )
    if not path.is_file():
        raise ModelError(
            f"source: URDF file not found: {str(path)!r}", str(path), argument="source"
        )
    return path.read_text(encoding="utf-8"), path.resolve()


def locked_joint_names(locked_joints: LockedJoints) -> list[str]:
    """The names in ``locked_joints``; a single string is one joint's name.

    Raises:
        ModelError: ``locked_joints`` is not a string, a sequence of strings or a mapping
            from strings.
    """
    if locked_joints is None:
        return []
    if isinstance(locked_joints, str):
        return [locked_joints]
    if not isinstance(locked_joints, (Sequence, Mapping, set, frozenset)):
        raise ModelError(
            "locked_joints: expected joint names or a {name: position} mapping, got "
            f"{type(locked_joints).__name__} {locked_joints!r}",
            argument="locked_joints",
        )
    names = list(locked_joints)
    bad = [n for n in names if not isinstance(n, str)]
    if bad:
        raise ModelError(
            f"locked_joints: expected joint names (strings), got {bad[0]!r}",
            argument="locked_joints",
        )
    return names


@dataclass(frozen=True)
class BuiltModel:
    """A checked Pinocchio model and what is needed to rebuild its geometry.

    Attributes:
        model: the ``pin.Model`` (joints locked, gravity set).
        text: the URDF text Pinocchio parsed (see :func:`prepare_urdf`).
        full_model: the model before locking joints.
        locked_ids: joint indices of ``full_model`` that were locked.
        q_ref: configuration of ``full_model`` at which they were locked, or ``None``.
    """

    model: Any
    text: str
    full_model: Any
    locked_ids: list[int]
    q_ref: Any


def build_model(text: str, g: float, locked_joints: LockedJoints = None) -> BuiltModel:
    """Validate a URDF, parse it with Pinocchio, lock joints and check the mass matrix.

    Args:
        text: the URDF's XML.
        g: gravity [m/s^2] along ``-z``.
        locked_joints: names of joints to lock (at 0, clipped to the limits; a single string
            is one name), or a ``{name: position}`` mapping [rad or m]; ``None`` for none.

    Raises:
        ModelError: from :func:`prepare_urdf`, or a mass matrix that is singular or
            ill-conditioned at the neutral configuration (see :data:`MAX_CONDITION`).

    Warns:
        ModelWarning: a moving joint has Coulomb friction (``<dynamics friction=...>``),
            which the dynamics ignore.
    """
    import pinocchio as pin

    locked = locked_joint_names(locked_joints)  # a single string is one name
    prepared = prepare_urdf(text, locked=locked)
    try:
        full = pin.buildModelFromXML(prepared)
    except (ValueError, RuntimeError) as exc:  # pragma: no cover - a gap in prepare_urdf
        raise ModelError(
            f"URDF passed twolink_pin's checks but Pinocchio's parser rejected it: {exc}"
        ) from exc
    model, ids, q_ref = _lock(full, locked_joints if isinstance(locked_joints, Mapping) else locked)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -g]), np.zeros(3))
    _check_mass_matrix(model)
    _warn_friction(model)
    return BuiltModel(model, prepared, full, ids, q_ref)


def _warn_friction(model: Any) -> None:
    """Warn that the moving joints' Coulomb friction (parsed by Pinocchio) is ignored."""
    friction = np.asarray(model.friction, dtype=float)
    joints = [f"{n!r} {f:g}" for n, f in zip(list(model.names)[1:], friction, strict=True) if f]
    if joints:
        warnings.warn(
            f"joint friction is ignored: the dynamics model viscous damping only, not the "
            f"Coulomb friction of <dynamics friction=...> [N m]: {', '.join(joints)}",
            ModelWarning,
            stacklevel=4,
        )


def _lock(model: Any, locked: LockedJoints) -> tuple[Any, list[int], Any]:
    """Lock joints by building a reduced model; returns (model, locked ids, reference q)."""
    import pinocchio as pin

    if not locked:
        return model, [], None
    q_ref = pin.neutral(model)
    values = dict(locked) if isinstance(locked, Mapping) else dict.fromkeys(locked, None)
    ids = []
    for name, value in values.items():
        jid = model.getJointId(name)
        ids.append(jid)
        idx = model.joints[jid].idx_q
        lower, upper = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
        if value is None:
            q_ref[idx] = min(max(0.0, lower), upper)
        else:
            q_ref[idx] = as_scalar(f"locked_joints[{name!r}]", value, error=ModelError)
    return pin.buildReducedModel(model, ids, q_ref), ids, q_ref


def _check_mass_matrix(model: Any) -> None:
    r"""Raise ModelError if ``M`` is singular or ill-conditioned at the neutral configuration.

    ``M`` is rejected when :math:`\lambda_{min} \le \lambda_{max} / \kappa_{max}`
    (:data:`MAX_CONDITION`). A joint is blamed only if it moves (almost) no inertia about its
    axis: :math:`M_{ii}` at most ``1e-12`` of :math:`\sum_b \mathrm{tr}(I_b)/2 + m_b d_b^2`
    over the bodies ``b`` it moves (:math:`d_b`: distance of the body's centre of mass from
    the joint). Otherwise the message gives the condition number and the joints' inertias.
    """
    import pinocchio as pin

    data = model.createData()
    q = pin.neutral(model)
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    eig, vec = np.linalg.eigh(mass)
    if eig[0] > max(abs(eig[-1]), 1e-300) / MAX_CONDITION:
        return
    names = list(model.names)[1:]
    diag = np.diag(mass)
    pin.forwardKinematics(model, data, q)
    for i in range(model.nv):
        joint = i + 1
        origin = data.oMi[joint].translation
        scale = 0.0
        for body in model.subtrees[joint]:
            inertia = model.inertias[body]
            com = data.oMi[body].act(inertia.lever)
            scale += 0.5 * float(np.trace(inertia.inertia))
            scale += inertia.mass * float(np.sum((com - origin) ** 2))
        if not diag[i] > _IDLE_RTOL * scale:
            raise ModelError(
                f"mass matrix is singular at the neutral configuration: joint {names[i]!r} "
                f"moves no inertia about its axis (M[{i}, {i}] = {diag[i]:.3g} [kg m^2])",
                names[i],
            )
    cond = eig[-1] / eig[0] if eig[0] > 0 else float("inf")
    lo, hi = int(np.argmin(diag)), int(np.argmax(diag))
    weak = vec[:, 0] * np.sign(vec[int(np.argmax(np.abs(vec[:, 0]))), 0])  # largest part > 0
    parts = [
        f"{names[j]!r} {weak[j]:+.2f}" for j in np.argsort(-np.abs(weak)) if abs(weak[j]) >= 0.1
    ]
    raise ModelError(
        f"mass matrix is ill-conditioned at the neutral configuration: condition number "
        f"{cond:.3g} (at most {MAX_CONDITION:.0e}); eigenvalues {eig[0]:.3g} to {eig[-1]:.3g} "
        f"[kg m^2] (weakest direction {', '.join(parts)}); every joint moves inertia, from "
        f"{diag[lo]:.3g} ({names[lo]!r}) to {diag[hi]:.3g} ({names[hi]!r}) [kg m^2]: bring the "
        "masses, lengths and inertias to closer scales"
    )
