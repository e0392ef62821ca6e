r"""The two stability limits of an arm with elastic joints (:class:`~twolink_pin.JointElasticity`),
checked when an experiment is set up: a :class:`~twolink_pin.exceptions.ModelWarning` names the
joint and what to change when a configuration breaks one.

- **The sampled PD loop on the motors.** At high frequency the spring decouples the motor from
  its link, so the motor's derivative loop alone sees the motor inertia :math:`B`: sampled
  every ``dt`` (held over the sample) it is stable only for :math:`k_d\,dt / B < 2` (the
  discrete pole :math:`1 - k_d\,dt/B`). A loop much faster than the grid (``continuous``) is
  integrated by RK4 at the step :math:`h`, stable for :math:`k_d\,h / B <` :data:`RK4_LIMIT`.
- **RK4 on the spring.** The fastest spring mode :math:`\omega` (the largest
  :math:`\sqrt{\lambda}` of :math:`\mathrm{diag}(M(q), B)^{-1} K_s`, :math:`K_s` the springs
  between links and motors) needs :math:`h\,\omega <` :data:`RK4_LIMIT` (RK4's stability
  interval on the imaginary axis is :math:`2\sqrt2 \approx 2.83`), ``h = dt / substeps``.

docs/task-space.md measures both: the designed PD of a Panda or UR5 with
``motor_inertia=0.05`` is stable at 1 ms and diverges in the first trial at 2 ms.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin.exceptions import ModelWarning

__all__ = ["PD_LIMIT", "RK4_LIMIT", "elastic_limit_messages", "warn_elastic_limits"]

#: the largest ``kd dt / B`` of a sampled PD loop on a motor
PD_LIMIT = 2.0
#: the largest ``h w`` (and ``kd h / B``) RK4 integrates stably (2 sqrt(2) = 2.83, rounded down)
RK4_LIMIT = 2.8


def elastic_limit_messages(
    model: Any,
    elasticity: Any,
    configurations: Sequence[ArrayLike],
    kd: ArrayLike | None,
    dt: float,
    *,
    substeps: int = 1,
    feedback_mode: str = "sampled",
) -> list[str]:
    """What breaks the limits (the module docstring), one message per limit broken.

    Args:
        model: the true arm's ``pinocchio.Model``.
        elasticity: its :class:`~twolink_pin.JointElasticity`.
        configurations: link positions ``(nq,)`` to check the spring modes at (e.g. along
            the reference) [rad or m].
        kd: the PD loop's derivative gains ``(nv,)`` [N m s/rad], or ``None`` (no feedback).
        dt: the sample time [s].
        substeps: RK4 steps per sample.
        feedback_mode: ``"sampled"`` or ``"continuous"``.
    """
    import pinocchio as pin

    from twolink_pin.model.joint_units import linear_joints

    nv = int(model.nv)
    names = [str(n) for n in model.names[1:]]
    joint_of = [names[j] for j in range(model.njoints - 1)
                for _ in range(model.joints[j + 1].nv)]  # fmt: skip
    k = np.broadcast_to(np.asarray(elasticity.stiffness, dtype=float), (nv,))
    b = np.broadcast_to(np.asarray(elasticity.motor_inertia, dtype=float), (nv,))
    linear = linear_joints(model)
    h = dt / max(int(substeps), 1)
    out: list[str] = []
    if kd is not None:
        step, limit = (dt, PD_LIMIT) if feedback_mode == "sampled" else (h, RK4_LIMIT)
        gains = np.broadcast_to(np.asarray(kd, dtype=float), (nv,))
        ratio = gains * step / b
        j = int(np.argmax(ratio))
        if ratio[j] >= limit:
            kg = "kg" if linear[j] else "kg m^2"
            what = "dt" if feedback_mode == "sampled" else "h"
            out.append(
                f"elasticity: joint {joint_of[j]!r}: the {feedback_mode} PD loop on its motor has "
                f"kd {what} / motor_inertia = {gains[j]:.4g} * {step:g} s / {b[j]:g} {kg} = "
                f"{ratio[j]:.3g} >= {limit:g}: it diverges; lower --dt, lower kd (--fb-kd, "
                f"--fb-wn) or raise motor_inertia above {gains[j] * step / limit:.3g} {kg}"
            )
    data = model.createData()
    spring = np.block([[np.diag(k), -np.diag(k)], [-np.diag(k), np.diag(k)]])
    worst, at = 0.0, 0
    for q in configurations:
        m = pin.crba(model, data, np.asarray(q, dtype=float))
        m = np.triu(m) + np.triu(m, 1).T
        mass = np.block([[m, np.zeros((nv, nv))], [np.zeros((nv, nv)), np.diag(b)]])
        values, vectors = np.linalg.eig(np.linalg.solve(mass, spring))
        i = int(np.argmax(values.real))
        if values[i].real > worst:
            worst = float(values[i].real)
            shape = np.abs(vectors[:, i])
            at = int(np.argmax(shape[:nv] + shape[nv:]))
    w = float(np.sqrt(worst))
    if h * w >= RK4_LIMIT:
        out.append(
            f"elasticity: joint {joint_of[at]!r}: the fastest spring mode w = {w:.4g} rad/s "
            f"(stiffness {k[at]:g}, motor_inertia {b[at]:g}) needs RK4 steps h = dt / substeps "
            f"below {RK4_LIMIT:g} / w = {RK4_LIMIT / w:.3g} s, got h w = {h:g} s * {w:.4g} "
            f"rad/s = {h * w:.3g} >= {RK4_LIMIT:g}: the rollout diverges; lower --dt (or raise "
            "the substeps), or lower the stiffness or raise motor_inertia"
        )
    return out


def warn_elastic_limits(
    model: Any,
    elasticity: Any,
    configurations: Sequence[ArrayLike],
    kd: ArrayLike | None,
    dt: float,
    *,
    substeps: int = 1,
    feedback_mode: str = "sampled",
) -> list[str]:
    """Warn (:class:`~twolink_pin.exceptions.ModelWarning`) for each limit broken
    (:func:`elastic_limit_messages`, the same arguments); returns the messages. Nothing
    without ``elasticity``."""
    if elasticity is None:
        return []
    messages = elastic_limit_messages(model, elasticity, configurations, kd, dt,
                                      substeps=substeps, feedback_mode=feedback_mode)  # fmt: skip
    for message in messages:
        warnings.warn(message, ModelWarning, stacklevel=2)
    return messages
