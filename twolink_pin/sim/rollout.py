r"""Rolling the nonlinear arm: :func:`simulate`, its :class:`SimResult`, PD feedback and noise.

The arm :math:`M(q)\ddot q + C(q, \dot q) + G(q) = \tau - D\dot q` is integrated from a fixed
initial state over ``N`` samples :math:`t_k = k\,\Delta t` by fixed-step RK4 (``substeps`` steps
per sample), the torque held over each sample (zero-order hold):

.. math::
    \tau_k = \operatorname{clip}\big(u_k + K_p (r_k - \tilde q_k) + K_d (\dot r_k - \tilde v_k),
    \; -\tau_{max},\; \tau_{max}\big) + w_k,

with the feedforward :math:`u_k` (the ILC input), optional PD feedback on a reference
:math:`r` (feedback + feedforward ILC as in Tayebi 2004), optional torque limits, measured state
:math:`\tilde q_k = q_k + n^q_k`, :math:`\tilde v_k = v_k + n^v_k` and process noise
:math:`w_k` (a torque disturbance), all noise Gaussian and seeded. With
``PDFeedback(mode="continuous")`` the PD term is evaluated on the state at every RK4 stage
instead of once per sample. The effects of a real arm beyond the rigid body (friction,
actuator lag, command delay, encoder quantization, torque-rate limit, trial-to-trial variation
of the initial state and of a load) are ``RolloutOptions(effects=Effects(...))``
(:mod:`twolink_pin.sim.effects`, ``docs/effects.md``).

Arguments: the everyday ones (arm, input, sample time, initial state, feedback, reference) are
arguments of :func:`simulate`; the rest (torque limit, noise, ``substeps``, ``max_speed``,
``method``, ``strict``) is one frozen :class:`~twolink_pin.sim.options.RolloutOptions`, shared
by :func:`simulate`, :func:`~twolink_pin.simulate_batch` and :class:`~twolink_pin.ArmPlant`.
``seed`` and ``on_divergence`` stay arguments of each entry point: their meaning and default
differ (a seed of one rollout, of a batch or of a stream of trials; see the policy below).

Fast path: a compiled (numba) rollout for trees of revolute/prismatic joints, the same
algorithm as the reference Python RK4 over ``pin.aba`` (``RolloutOptions(method="pinocchio")``),
equal to it to rounding in each step; any other model falls back to Pinocchio. Over a whole
rollout the two agree to 1e-12 when the motion is stable (under PD feedback or damping; tested
on a full 8 s trial at 1 ms), but an undamped open-loop swing of the double pendulum is chaotic:
a 1e-15 difference grows to about 3e-9 over 8000 steps, for either path against a perturbed copy
of itself. Divergence (a non-finite state or a joint speed past ``max_speed``) gives
``status == "diverged"`` with the states from the first invalid sample on held at the last
valid one (never NaN), or a :class:`~twolink_pin.exceptions.SimulationError` with
``on_divergence="raise"`` (the default of :func:`simulate`).

The compiled kernel is built on first use and cached on disk by numba: the first rollout on a
machine (or after the kernel's source changes) costs a compile of about 8 s; a new process then
loads it in about 0.5 s (numba's import included).

Divergence policy: :func:`simulate` raises by default (one rollout that blew up is an error
the caller should see), :func:`~twolink_pin.simulate_batch` flags by default (the other trials
of the batch must complete), and :class:`~twolink_pin.ArmPlant` turns the outputs from the
divergence on into NaN (``"nan"``): the :class:`ilc.Plant` protocol has
no other channel, and :func:`ilc.run` stops with status ``"diverged"`` on a non-finite output.
All three accept ``"raise"``.

Gains: a sampled PD loop is a discrete controller; with the light second link of the paper's arm
(smallest eigenvalue of :math:`M` about 0.006 kg m^2) a large :math:`K_d \Delta t` relative to
the inertia makes the loop itself unstable and the rollout diverges.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin.exceptions import SimulationError
from twolink_pin.sim.options import RolloutOptions, as_options
from twolink_pin.sim.records import (
    Noise,
    OnDivergence,
    PDFeedback,
    SimResult,
    check_on_divergence,
    check_seed,
)

__all__ = ["Noise", "PDFeedback", "RolloutOptions", "SimResult", "simulate"]


def simulate(
    arm: Any,
    U: ArrayLike,
    dt: float,
    q0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    feedback: PDFeedback | None = None,
    reference: Any = None,
    *,
    options: RolloutOptions | None = None,
    seed: int | np.random.SeedSequence | np.random.Generator | None = None,
    on_divergence: OnDivergence = "raise",
) -> SimResult:
    """Roll the nonlinear arm over ``N = len(U)`` samples (RK4, ZOH input, damping included).

    Args:
        arm: an :class:`~twolink_pin.Arm` (or anything with ``.model`` and ``.damping``), or a
            ``pin.Model`` (damping from ``model.damping``).
        U: feedforward torques ``(N, nv)`` [N m], held over each sample.
        dt: sample time [s], > 0.
        q0: initial positions ``(nq,)`` [rad]; default the reference's first sample, else the
            model's neutral configuration (zeros: for the paper's arm, horizontal).
        v0: initial velocities ``(nv,)`` [rad/s]; default zeros (at rest).
        feedback: PD feedback on ``reference`` inside the loop, or ``None``.
        reference: a :class:`~twolink_pin.sim.references.Reference` or positions ``(N+1, nq)``
            (or ``(N, nq)``) [rad] on the sample times; velocities by finite differences when
            only positions are given. Required with ``feedback``.
        options: torque limit, noise, RK4 sub-steps, speed guard, path and strictness (a
            :class:`~twolink_pin.sim.options.RolloutOptions`); ``None`` for the defaults.
        seed: seed of the noise (an int, a ``SeedSequence`` or a ``Generator``).
        on_divergence: ``"raise"`` a :class:`SimulationError`, or ``"flag"`` it in the result.

    Returns:
        A :class:`SimResult`.

    Raises:
        InputError: a bad argument (named in the message): wrong shapes, non-finite values,
            a feedback without reference, a reference away from ``q0`` with ``strict``.
        SimulationError: the rollout diverged and ``on_divergence="raise"``.
            Its ``argument`` is ``"U"`` when the torques alone are past what the integration
            can take (:mod:`twolink_pin.sim.divergence`), else ``None``.
    """
    from twolink_pin.sim import prepare as setup

    check_on_divergence(on_divergence, ("raise", "flag"))
    check_seed(seed)
    opts = as_options(options)
    problem = setup.prepare(
        [arm], U, dt, q0, v0, feedback, reference, opts, seeds=[seed], batched=False
    )
    result = setup.run(problem, threads=1).trial(0)
    step = result.diverged_at
    if isinstance(step, int) and on_divergence == "raise":
        from twolink_pin.sim.divergence import blamed_input_error

        blamed = blamed_input_error(problem, 0, step, float(result.t[step]))
        if blamed is not None:
            raise blamed
        raise SimulationError(
            f"simulation diverged at sample {step} (t = {result.t[step]:g} s): non-finite state "
            f"or a joint speed above max_speed = {opts.max_speed:g}; pass "
            "on_divergence='flag' to get the truncated result",
            step,
        )
    return result
