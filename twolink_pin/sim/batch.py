"""Many rollouts at once: :func:`simulate_batch` (B trials of one arm, or of B arm variants).

Each trial is exactly the rollout :func:`~twolink_pin.simulate` computes with the same
arguments (the tests hold them equal to 1e-12); the compiled path splits the trials into chunks
run by ``threads`` Python threads, each a compiled loop that releases the GIL (no Python in the
time loop, no numba thread pool), the Pinocchio fallback one trial after the other. Trials are
independent: one that diverges is flagged (``on_divergence="flag"``, the default here) and the
others complete.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin.exceptions import InputError, SimulationError
from twolink_pin.sim.options import RolloutOptions
from twolink_pin.sim.records import (
    OnDivergence,
    PDFeedback,
    SimResult,
    check_on_divergence,
    check_seed,
)


def default_threads() -> int:
    """The default thread count of :func:`simulate_batch`: every core of this machine."""
    return max(1, os.cpu_count() or 1)


def trial_seeds(seed: Any, n_trials: int) -> list[Any]:
    """The noise seed of each trial of a batch.

    A sequence of ``B`` seeds is used as given; otherwise ``seed`` (an int, ``None``, a
    ``SeedSequence`` or a ``Generator``) is split into ``B`` independent child streams with
    ``spawn``. Trial ``b`` of ``simulate_batch(..., seed=s)`` equals
    ``simulate(..., seed=trial_seeds(s, B)[b])``.

    Args:
        seed: the batch's seed.
        n_trials: the batch size B.

    Returns:
        ``B`` seeds (``SeedSequence`` or ``Generator`` objects, or the given ones).
    """
    if isinstance(seed, (list, tuple)):
        if len(seed) != n_trials:
            raise InputError(
                f"seed: expected {n_trials} seeds (one per trial), got {len(seed)}", "seed"
            )
        for b, s in enumerate(seed):
            check_seed(s, f"seed[{b}]")
        return list(seed)
    check_seed(seed)
    if isinstance(seed, np.random.Generator):
        return list(seed.spawn(n_trials))
    sequence = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return list(sequence.spawn(n_trials))


def simulate_batch(
    arm_or_arms: Any,
    U: ArrayLike,
    dt: float,
    q0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    feedback: PDFeedback | None = None,
    reference: Any = None,
    *,
    options: RolloutOptions | None = None,
    seed: Any = None,
    on_divergence: OnDivergence = "flag",
    threads: int | None = None,
) -> SimResult:
    """Roll B trials in parallel; arguments as :func:`~twolink_pin.simulate`, with a batch axis.

    Args:
        arm_or_arms: one arm for every trial, or a sequence of B arms of the same structure
            (e.g. ``Arm.from_params`` variants).
        U: feedforward torques ``(B, N, nv)`` [N m].
        dt: sample time [s], > 0.
        q0: initial positions ``(nq,)`` shared or ``(B, nq)`` [rad].
        v0: initial velocities ``(nv,)`` or ``(B, nv)`` [rad/s].
        feedback: PD feedback shared by the trials.
        reference: a reference shared by the trials, or positions ``(B, N+1, nq)`` [rad].
        options: the :class:`~twolink_pin.sim.options.RolloutOptions` of every trial; with
            noise, each trial draws from its own stream (see :func:`trial_seeds`).
        seed: the batch seed, or a sequence of B seeds.
        on_divergence: ``"flag"`` (default: the other trials complete) or ``"raise"``.
        threads: worker threads, >= 1 (at most B are used); default every core.

    Returns:
        A :class:`~twolink_pin.SimResult` with a leading batch axis: ``q`` of shape
        ``(B, N+1, nq)``, ``status`` and ``diverged_at`` tuples of B; ``result.trial(b)`` is
        trial ``b`` alone.

    Raises:
        InputError: bad arguments (B arms for another number of trials, B = 0, threads < 1,
            and everything :func:`~twolink_pin.simulate` rejects).
        SimulationError: a trial diverged and ``on_divergence="raise"``.
            Its ``argument`` is ``"U"`` when the torques alone are past what the integration
            can take (:mod:`twolink_pin.sim.divergence`), else ``None``.
    """
    from twolink_pin.sim import prepare as setup

    if isinstance(arm_or_arms, (list, tuple)):
        arms: Sequence[Any] = list(arm_or_arms)
        if not arms:
            raise InputError(
                "arm_or_arms: expected an arm or a non-empty list of arms, got []", "arm_or_arms"
            )
    else:
        arms = [arm_or_arms]
    if threads is None:
        n_threads = default_threads()
    elif isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise InputError(f"threads: expected an integer >= 1, got {threads!r}", "threads")
    else:
        n_threads = int(threads)
    check_on_divergence(on_divergence, ("raise", "flag"))
    shape = np.shape(U)
    if len(shape) != 3 or shape[0] < 1:
        raise InputError(f"U: expected shape (B, N, nv) with B >= 1, got shape {shape}", "U")
    n_trials = int(shape[0])
    if len(arms) not in (1, n_trials):
        raise InputError(
            f"arm_or_arms: expected one arm or B = {n_trials} arms (one per trial of U), "
            f"got {len(arms)}",
            "arm_or_arms",
        )
    seeds = trial_seeds(seed, n_trials)
    problem = setup.prepare(
        arms, U, dt, q0, v0, feedback, reference, options, seeds=seeds, batched=True
    )
    result = setup.run(problem, threads=n_threads)
    if result.diverged and on_divergence == "raise":
        assert isinstance(result.diverged_at, tuple)
        bad = [b for b, at in enumerate(result.diverged_at) if at is not None]
        first = result.diverged_at[bad[0]]
        assert first is not None
        from twolink_pin.sim.divergence import blamed_input_error

        where = f"simulate_batch: trial {bad[0]} of {n_trials}: "
        blamed = blamed_input_error(problem, bad[0], first, float(result.t[first]), where)
        if blamed is not None:
            raise blamed
        raise SimulationError(
            f"simulate_batch: {len(bad)} of {n_trials} trials diverged (first: trial {bad[0]} "
            f"at sample {result.diverged_at[bad[0]]}); pass on_divergence='flag' to keep them",
            result.diverged_at[bad[0]],
        )
    return result
