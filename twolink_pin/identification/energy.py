r"""The energy formulation: the power balance integrated over windows, no accelerations.

Over a window :math:`[t_a, t_b]` of the trial the arm's energy
:math:`E = T(q, \dot q) + V(q)` changes by the work of the applied torque less friction:

.. math::

    \big[Y_T(q, \dot q) + Y_V(q)\big]_{t_a}^{t_b} \pi
    + \big[\tfrac12 I_a \dot q^2\big]_{t_a}^{t_b}
    + \int_{t_a}^{t_b} \big(F_v \dot q^2 + F_c |\dot q|\big) dt
    = \int_{t_a}^{t_b} \tau^T \dot q \, dt,

with Pinocchio's ``computeKineticEnergyRegressor`` and ``computePotentialEnergyRegressor``
(both linear in the links' dynamic parameters). With a **held** torque the work is exact:
:math:`\int_{t_k}^{t_{k+1}} \tau^T \dot q\, dt = \tau_k^T (q_{k+1} - q_k)`, so on
noise-free held-torque data (a simulation) only the friction integrals (trapezoidal) and the
velocities at the window ends are approximations, and with velocities recorded and no
friction the equations hold to the integrator's accuracy. It has one equation per window
instead of ``nv`` per point, and it is fragile with position noise under feedback: the torque
of a sample reacts to that sample's noise (``K_p n_k``), which the work term multiplies with
the same noise (``n_{k+1} - n_k``), a bias of about :math:`K_p \sigma^2` per sample and joint
(measured: a 2 kg UR5 payload read as 1.8 kg at 1e-4 rad). The torque formulation is the
default for that reason; this one is for clean data.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.signal import butter, sosfiltfilt

from twolink_pin._validation import FloatArray
from twolink_pin.identification.regressor import Equations
from twolink_pin.identification.signals import EDGE_PERIODS, FILTER_ORDER
from twolink_pin.identification.trials import TrialData
from twolink_pin.identification.unknowns import Layout


def energy_regressors(model: Any, data: Any, q: FloatArray, v: FloatArray) -> FloatArray:
    """Kinetic plus potential energy regressors at each of ``n`` samples: ``(n, 10 nv)``."""
    out = np.empty((q.shape[0], 10 * model.nv))
    for k in range(q.shape[0]):
        out[k] = pin.computeKineticEnergyRegressor(model, data, q[k], v[k])
        out[k] += pin.computePotentialEnergyRegressor(model, data, q[k])
    return out


def energy_equations(
    arm: Any, layout: Layout, trials: list[TrialData], cutoffs: list[float | None], window: int
) -> Equations:
    """Energy balance equations over windows of ``window`` samples, one row each.

    Args:
        arm: the model :class:`~twolink_pin.Arm`.
        layout: the unknowns.
        trials: the trials (held or sampled torque).
        cutoffs: per trial, a zero-phase low-pass cutoff [Hz] for the positions (and given
            velocities) before differentiating, or ``None``.
        window: samples per window, >= 1.
    """
    model = arm.model
    pi_model = np.concatenate(
        [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
    )
    rows_a, rows_b, counts = [], [], []
    for trial, cutoff in zip(trials, cutoffs, strict=True):
        q, v, dt = trial.q, trial.v, trial.dt
        edge = 0
        if cutoff is not None:
            edge = math.ceil(EDGE_PERIODS / (cutoff * dt))
            sos = butter(FILTER_ORDER, cutoff, fs=1.0 / dt, output="sos")
            q = sosfiltfilt(sos, q, axis=0)
            v = None if v is None else sosfiltfilt(sos, v, axis=0)
        if v is None:
            v = np.gradient(q, dt, axis=0)
        if trial.held:
            power = np.sum(trial.tau * np.diff(q, axis=0), axis=1)  # exact per held sample
        else:
            power = 0.5 * dt * np.sum((trial.tau[1:] + trial.tau[:-1]) * np.diff(q, axis=0), 1)
        work = np.concatenate([[0.0], np.cumsum(power)])
        ends = np.arange(edge, max(q.shape[0] - edge, edge), window)
        y_e = energy_regressors(model, arm.data, q[ends], v[ends])
        d_y = np.diff(y_e, axis=0)
        d_kin = np.diff(0.5 * v[ends] ** 2, axis=0)
        sq = _window_integral(v**2, ends, dt)
        ab = _window_integral(np.abs(v), ends, dt)
        signals = {"viscous": sq, "coulomb": ab, "armature": d_kin}
        parts = [d_y[:, 10 * (b.joint - 1) : 10 * b.joint] @ b.transform for b in layout.inertial]
        parts += [signals[kind] for kind in layout.joint_kinds]
        cols = np.concatenate(parts, axis=1) if parts else np.zeros((len(d_y), 0))
        known = d_y @ pi_model + d_kin @ np.asarray(model.armature) + sq @ arm.damping
        rows_a.append(cols)
        rows_b.append(np.diff(work[ends]) - known + cols @ layout.prior)
        counts.append(len(d_y))
    return Equations(np.concatenate(rows_a), np.concatenate(rows_b), tuple(counts))


def _window_integral(f: FloatArray, ends: np.ndarray, dt: float) -> FloatArray:
    """Trapezoidal integrals ``(n_windows, nv)`` of ``f`` between successive indices ``ends``."""
    cum = np.concatenate([np.zeros((1, f.shape[1])), np.cumsum(0.5 * dt * (f[1:] + f[:-1]), 0)])
    return np.diff(cum[ends], axis=0)
