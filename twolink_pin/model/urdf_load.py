"""From URDF text to a checked Pinocchio model: validate, parse, lock joints, set gravity.

:func:`build_model` runs :func:`twolink_pin.model.urdf_check.check_urdf` first, so Pinocchio's
parser only sees text that passed the checks; then it locks the requested joints with
``pin.buildReducedModel``, checks ``g`` and the damping against
:mod:`twolink_pin.model.model_bounds`, checks that the mass matrix is positive definite and that
the dynamics are finite at the neutral configuration. It creates the model's ``pin.Data`` once
(for 100 joints it takes tens of MB) and hands it on to the :class:`~twolink_pin.Arm`.
:func:`read_urdf_source` (from :mod:`twolink_pin.model.urdf_source`) reads a path, text or bytes.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray, as_scalar, as_vector
from twolink_pin.exceptions import InputError, ModelError, ModelWarning
from twolink_pin.model.model_bounds import MAX_DAMPING, MAX_GRAVITY, at_most, shown, shown_list
from twolink_pin.model.urdf_check import check_urdf, massless_inertia_links
from twolink_pin.model.urdf_prepare import prepare_root
from twolink_pin.model.urdf_source import read_urdf_source

__all__ = ["MAX_CONDITION", "BuiltModel", "LockedJoints", "build_model", "locked_joint_names",
           "read_urdf_source"]  # fmt: skip

#: Joints to lock: names (locked at 0, clipped to the limits) or ``{name: position}``.
LockedJoints = Sequence[str] | Mapping[str, float] | None

#: Largest condition number of the mass matrix at the neutral configuration.
MAX_CONDITION = 1e12

#: A joint "moves no inertia" when its M[i, i] is at most this fraction of its bodies' inertia.
_IDLE_RTOL = 1e-12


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
            f"{type(locked_joints).__name__} {shown(locked_joints)}",
            argument="locked_joints",
        )
    names = list(locked_joints)
    bad = [n for n in names if not isinstance(n, str)]
    if bad:
        raise ModelError(
            f"locked_joints: expected joint names (strings), got {shown(bad[0])}",
            argument="locked_joints",
        )
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ModelError(
            f"locked_joints: expected each joint once, got {shown_list(twice)} twice",
            argument="locked_joints",
        )
    return names


@dataclass(frozen=True)
class BuiltModel:
    """A checked Pinocchio model and what is needed to rebuild its geometry.

    Attributes:
        model: the ``pin.Model`` (joints locked, gravity set, ``model.damping`` set).
        data: the one ``pin.Data`` of ``model``, created by :func:`build_model`.
        damping: the joints' viscous damping [N m s/rad], shape ``(nv,)``.
        text: the URDF text Pinocchio parsed (see
            :func:`~twolink_pin.model.urdf_prepare.prepare_urdf`).
        full_model: the model before locking joints.
        locked_ids: joint indices of ``full_model`` that were locked.
        q_ref: configuration of ``full_model`` at which they were locked, or ``None``.
    """

    model: Any
    data: Any
    damping: FloatArray
    text: str
    full_model: Any
    locked_ids: list[int]
    q_ref: Any


def build_model(
    text: str, g: float, locked_joints: LockedJoints = None, damping: ArrayLike | None = None
) -> BuiltModel:
    """Validate a URDF, parse it with Pinocchio, lock joints and check the dynamics.

    Args:
        text: the URDF's XML.
        g: gravity [m/s^2] along ``-z``, in ``[0, MAX_GRAVITY]``.
        locked_joints: names of joints to lock (at 0, clipped to the limits; a single string
            is one name), or a ``{name: position}`` mapping [rad or m]; ``None`` for none.
        damping: joint viscous damping [N m s/rad], shape ``(nv,)``, each in
            ``[0, MAX_DAMPING]``; ``None`` for the URDF's ``<dynamics damping=...>``.

    Raises:
        ModelError: from :func:`check_urdf`; ``g`` or ``damping`` not finite or out of range
            (see :mod:`twolink_pin.model.model_bounds`); a mass matrix that is singular or
            ill-conditioned at the neutral configuration (see :data:`MAX_CONDITION`); or
            dynamics that overflow there.

    Warns:
        ModelWarning: a moving joint has Coulomb friction (``<dynamics friction=...>``),
            which the dynamics ignore; a link has zero mass but a non-zero inertia.
    """
    import pinocchio as pin

    g_ = as_scalar("g", g, low=0.0, error=ModelError)
    at_most("g", g_, MAX_GRAVITY, "m/s^2")
    locked = locked_joint_names(locked_joints)  # a single string is one name
    root = check_urdf(text, locked)
    massless = massless_inertia_links(root)
    prepared = prepare_root(root)
    try:
        full = pin.buildModelFromXML(prepared)
    except (ValueError, RuntimeError) as exc:  # pragma: no cover - a gap in check_urdf
        raise ModelError(
            f"URDF passed twolink_pin's checks but Pinocchio's parser rejected it: {exc}"
        ) from exc
    model, ids, q_ref = _lock(full, locked_joints if isinstance(locked_joints, Mapping) else locked)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -g_]), np.zeros(3))
    damp = _damping(model, damping)
    model.damping = damp.copy()
    data = model.createData()
    _check_mass_matrix(model, data)
    _check_finite_dynamics(model, data, damp)
    _warn_friction(model)
    if massless:
        warnings.warn(
            f"links with zero mass but a non-zero inertia (no body has that; Pinocchio takes "
            f"the inertia as given): {shown_list(massless)}",
            ModelWarning,
            stacklevel=3,
        )
    return BuiltModel(model, data, damp, prepared, full, ids, q_ref)


def _damping(model: Any, damping: ArrayLike | None) -> FloatArray:
    """The damping vector: the URDF's, or ``damping`` checked (ModelError on ``damping``)."""
    if damping is None:
        return np.array(model.damping, dtype=float)
    try:
        damp = as_vector("damping", damping, int(model.nv)).copy()
    except InputError as exc:
        raise ModelError(str(exc), argument="damping") from None
    if np.any(damp < 0):
        raise ModelError(f"damping: expected values >= 0, got {damp}", argument="damping")
    at_most("damping", float(np.max(damp)), MAX_DAMPING, "N m s/rad")
    return damp


def _check_finite_dynamics(model: Any, data: Any, damping: FloatArray) -> None:
    """Raise ModelError if ``M^{-1}``, ``G`` or the forward dynamics at ``q`` neutral,
    ``v`` = 1 rad/s, ``tau`` = 0 overflow: values each finite, but far apart in scale (e.g. masses
    of 1e-300 kg with a damping of 1e9 N m s/rad)."""
    import pinocchio as pin

    q, v = pin.neutral(model), np.ones(model.nv)
    names = list(model.names)[1:]
    probes = {
        "inverse mass matrix [1/(kg m^2)]": lambda: pin.computeMinverse(model, data, q),
        "gravity torque [N m]": lambda: pin.computeGeneralizedGravity(model, data, q),
        "acceleration at v = 1 rad/s, tau = 0 [rad/s^2]": lambda: pin.aba(
            model, data, q, v, -damping * v
        ),
    }
    for what, probe in probes.items():
        with np.errstate(all="ignore"):
            arr = np.atleast_2d(np.asarray(probe(), dtype=float))
        if not np.isfinite(arr).all():
            joint = names[int(np.argwhere(~np.isfinite(arr))[0][-1])]
            raise ModelError(
                f"the model's {what} is not finite at the neutral configuration (joint "
                f"{joint!r}): its masses [kg], inertias [kg m^2], g [m/s^2] and damping "
                "[N m s/rad] are too far apart in scale",
                joint,
            )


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
    try:
        reduced = pin.buildReducedModel(model, ids, q_ref)
    except (ValueError, RuntimeError) as exc:  # pragma: no cover - a gap in the checks
        raise ModelError(
            f"locked_joints: Pinocchio could not lock {shown_list(values)}: {exc}",
            argument="locked_joints",
        ) from None
    return reduced, ids, q_ref


def _check_mass_matrix(model: Any, data: Any) -> None:
    r"""Raise ModelError if ``M`` is singular or ill-conditioned at the neutral configuration.

    ``M`` is rejected when :math:`\lambda_{min} \le \lambda_{max} / \kappa_{max}`
    (:data:`MAX_CONDITION`). A joint is blamed only if it moves (almost) no inertia about its
    axis: :math:`M_{ii}` at most ``1e-12`` of :math:`\sum_b \mathrm{tr}(I_b)/2 + m_b d_b^2`
    over the bodies ``b`` it moves (:math:`d_b`: distance of the body's centre of mass from
    the joint). Otherwise the message gives the condition number and the joints' inertias.
    """
    import pinocchio as pin

    q = pin.neutral(model)
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    names = list(model.names)[1:]
    if not np.isfinite(mass).all():
        i = int(np.argwhere(~np.isfinite(mass))[0][0])
        raise ModelError(
            f"mass matrix is not finite at the neutral configuration (M[{i}, {i}] = "
            f"{mass[i, i]:g} [kg m^2], joint {names[i]!r}): masses or inertias too large",
            names[i],
        )
    eig, vec = np.linalg.eigh(mass)
    if eig[0] > max(abs(eig[-1]), 1e-300) / MAX_CONDITION:
        return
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
