"""The :class:`~twolink_pin.exceptions.SimulationError` of a rollout that diverged, naming the
argument to blame when the input itself is beyond what the integration can take.

A rollout diverges when its state turns non-finite or a joint speed passes ``max_speed``; that
may be the feedback gains, the sample time or the arm, so the error names no argument by
default. It names ``U`` when the feedforward torque alone explains it: a torque above
:func:`torque_bound`, held for one sample, accelerates the arm past ``max_speed`` even along its
heaviest direction at the start (``|tau| dt / lambda_max(M(q0)) > max_speed``), whatever the
other torques of the loop are (the bound has a factor :data:`MARGIN` for gravity, damping and
feedback).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from twolink_pin.exceptions import SimulationError

#: how far past the one-sample bound a torque must be for U to be blamed [-]
MARGIN = 10.0


def torque_bound(model: Any, q0: np.ndarray, dt: float, max_speed: float) -> float:
    """The torque [N m] that, held for one sample from rest at ``q0``, drives even the heaviest
    direction of ``model`` to ``max_speed`` [rad/s] (``inf`` when ``max_speed`` is)."""
    data = model.createData()
    mass = pin.crba(model, data, np.asarray(q0, dtype=float))
    heaviest = float(np.linalg.eigvalsh(mass, UPLO="U")[-1])
    return heaviest * max_speed / dt


def _velocity_names(model: Any) -> list[str]:
    """One name per velocity coordinate (a joint's name, with ``[i]`` past its first)."""
    names: list[str] = []
    for joint, name in zip(model.joints[1:], model.names[1:], strict=True):
        names += [name if i == 0 else f"{name}[{i}]" for i in range(joint.nv)]
    return names


def blamed_torque(
    model: Any, q0: np.ndarray, u: np.ndarray, dt: float, max_speed: float, step: int
) -> str | None:
    """Why ``U`` is to blame for a divergence detected at sample ``step``, or ``None``.

    Args:
        model: the trial's ``pin.Model``.
        q0: its initial positions ``(nq,)`` [rad].
        u: its feedforward torques ``(N, nv)`` [N m].
        dt: sample time [s].
        max_speed: the rollout's speed bound [rad/s].
        step: the sample at which the divergence was detected.

    Returns:
        The message of a :class:`SimulationError` naming ``U`` (what it holds, what the
        integration can take), or ``None`` when ``U`` stays within the bound.
    """
    if not math.isfinite(max_speed) or u.size == 0:
        return None
    window = np.abs(u[: max(step, 1)])
    if not np.all(np.isfinite(window)):
        return None  # refused before the rollout; nothing to say here
    bound = MARGIN * torque_bound(model, q0, dt, max_speed)
    if not np.any(window > bound):
        return None
    i, j = np.unravel_index(int(np.argmax(window)), window.shape)
    joint = _velocity_names(model)[int(j)]
    return (
        f"U: expected torques the integration can take (below about {bound:.3g} N m here; "
        f"a tenth of that, held for one sample of {dt:g} s, already drives the arm to "
        f"max_speed = {max_speed:g} rad/s), got {window[i, j]:.3g} N m at sample {int(i)} "
        f"on {joint!r}"
    )


def blamed_input_error(
    problem: Any, trial: int, step: int, t: float, prefix: str = ""
) -> SimulationError | None:
    """The error naming ``U`` when trial ``trial`` of ``problem`` (a
    :class:`~twolink_pin.sim.prepare.Problem`) diverged at sample ``step`` (time ``t`` [s])
    because of its torques (:func:`blamed_torque`), else ``None`` (the caller's own message).
    ``prefix`` starts the message (e.g. ``"simulate_batch: trial 3 of 8: "``)."""
    settings = problem.settings
    model = problem.models[trial if len(problem.models) > 1 else 0]
    why = blamed_torque(
        model, problem.q0[trial], problem.inputs.u[trial], settings.dt, settings.max_speed, step
    )
    if why is None:
        return None
    message = f"{why}; the rollout diverged at sample {step} (t = {t:g} s)"
    return SimulationError(prefix + message, step, argument="U")
