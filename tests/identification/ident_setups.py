"""Shared set-ups of the identification tests: arms, payloads and trials (all seeded)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from twolink_pin import Arm, Noise, PDFeedback, RolloutOptions, SimResult, quintic_reference
from twolink_pin import simulate as _simulate
from twolink_pin.identification._arm_update import arm_with, dynamic_parameters
from twolink_pin.identification.parameters import random_body
from twolink_pin.identification.trials import TrialData

DT = 1e-3

#: the UR5's default move: a quintic between two configurations, then a hold
UR5_START = np.array([0.0, -1.5, 1.0, -1.0, -1.5, 0.0])
UR5_GOAL = np.array([1.2, -0.7, 1.8, -2.0, -0.5, 1.0])
UR5_KP = np.array([800.0, 800.0, 400.0, 100.0, 100.0, 50.0])
UR5_KD = np.array([40.0, 40.0, 20.0, 5.0, 5.0, 2.0])

#: the 2 kg payload at tool0 the UR5 model does not know: COM 5 cm out along z
PAYLOAD = pin.Inertia(2.0, np.array([0.0, 0.0, 0.05]), np.diag([0.004, 0.004, 0.002]))


def with_payload(arm: Arm, frame: str, payload: pin.Inertia) -> Arm:
    """``arm`` with ``payload`` (expressed in ``frame``) added to the frame's parent joint."""
    f = arm.model.frames[arm.frame_id(frame)]
    pi = dynamic_parameters(arm)
    pi[f.parentJoint - 1] += f.placement.act(payload).toDynamicParameters()
    return arm_with(arm, pi)


def ur5_trial(true: Arm, model: Arm, seed: int, sigma: float = 1e-4, N: int = 6000) -> SimResult:
    """A UR5 trial: quintic over ``N - 1000`` samples, the model's inverse dynamics as
    feedforward, PD feedback, output noise ``sigma`` [rad] on q."""
    ref = quintic_reference(UR5_START, UR5_GOAL, N=N, dt=DT, duration=(N - 1000) * DT)
    u = np.array(
        [pin.rnea(model.model, model.data, ref.q[k], ref.v[k], ref.a[k]) for k in range(N)]
    )
    return _simulate(
        true, u, DT, feedback=PDFeedback(UR5_KP, UR5_KD), reference=ref,
        options=RolloutOptions(noise=Noise(position=sigma)), seed=seed,
    )  # fmt: skip


def random_two_link(seed: int, **kwargs: Any) -> Arm:
    """The paper's arm with random consistent link inertias (masses about 1 kg)."""
    rng = np.random.default_rng(seed)
    return arm_with(Arm.paper(), np.array([random_body(rng, 1.0, 0.3) for _ in range(2)]), **kwargs)


def two_link_trial(true: Arm, seed: int = 0, sigma: float = 0.0, N: int = 8000) -> SimResult:
    """The default two-link move: quintic from hanging down to (0, pi/2) over 6 s, PD."""
    ref = quintic_reference([-np.pi / 2, 0.0], [0.0, np.pi / 2], N=N, dt=DT, duration=6.0)
    return _simulate(
        true, np.zeros((N, 2)), DT, feedback=PDFeedback([50.0, 20.0], [5.0, 2.0]),
        reference=ref, options=RolloutOptions(noise=Noise(position=sigma)), seed=seed,
    )  # fmt: skip


def exact_trial(
    arm: Arm, seed: int, N: int = 600, dt: float = 1e-2, extra: Any = None
) -> TrialData:
    """Sampled torque by inverse dynamics along a random sum of sines: exact data.

    ``extra(v, a)`` adds torques the arm does not model (e.g. Coulomb friction).
    """
    rng = np.random.default_rng(seed)
    t = np.arange(N + 1)[:, None] * dt
    nv = arm.nv
    amp, freq, phase = (
        rng.uniform(0.3, 1.0, (3, nv)),
        rng.uniform(0.2, 1.0, (3, nv)),
        rng.uniform(0, 6, (3, nv)),
    )
    w = 2 * np.pi * freq
    q = sum(amp[i] * np.sin(w[i] * t + phase[i]) for i in range(3))
    v = sum(amp[i] * w[i] * np.cos(w[i] * t + phase[i]) for i in range(3))
    a = sum(-amp[i] * w[i] ** 2 * np.sin(w[i] * t + phase[i]) for i in range(3))
    tau = np.array([pin.rnea(arm.model, arm.data, q[k], v[k], a[k]) for k in range(N + 1)])
    tau += arm.damping * v
    if extra is not None:
        tau += extra(v, a)
    return TrialData(q=q, tau=tau, dt=dt, v=v, a=a)


def link_phi(arm: Arm) -> np.ndarray:
    """The ``"links"`` unknowns' values of ``arm``."""
    return dynamic_parameters(arm).reshape(-1)
