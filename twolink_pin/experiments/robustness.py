r"""Which law survives what: :func:`robustness`, every law under every effect of the true arm.

Each law of the study runs on the experiment of an :class:`~twolink_pin.experiments.setup.ILCSetup`
with the true arm carrying one effect (:data:`EFFECTS`), none (``"none"``, the baseline) or all
at once (``"all"``), on ``samples`` seeded variations: variation 0 has the nominal levels of
:class:`EffectLevels`, the others scale every level (but the delay) by a factor drawn from
:math:`U(0.5, 1.5)`, and each draws its own noise and initial states. A run reports per trial
the *true* RMS error (of the true joint angles, not the measured ones, on the samples the input
can influence), the trials until it fell below the tolerance, and the largest demanded torque
:math:`|u + K (x_{ref} - \tilde x)|` (before the actuator's clip) against the actuator limit
(:data:`LIMIT_FRACTION` of the peak of the model arm's inverse dynamics along the reference;
applied to the true arm only under ``"limits"`` and ``"all"``, where the constrained and
clipped laws are given it; elsewhere they run without limits, i.e. as ``model-based``). Runs go
through any :class:`concurrent.futures.Executor`, as :func:`~twolink_pin.experiments.sweeps.sweep`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from twolink_pin._validation import as_int, as_scalar
from twolink_pin.exceptions import ExecutorLost, InputError
from twolink_pin.experiments.law_spec import LAWS
from twolink_pin.experiments.robustness_report import CaseOutcome
from twolink_pin.experiments.run_stream import stream_runs
from twolink_pin.experiments.setup import ILCSetup

#: the effects of the study, in table order
EFFECTS = ("friction", "lag", "delay", "quantization", "noise", "initial-state", "limits")
#: the cases: the rigid arm, each effect alone, every effect at once
CASES = ("none", *EFFECTS, "all")
#: the actuator limit as a fraction of the peak inverse-dynamics torque [-]
LIMIT_FRACTION = 0.8


@dataclass(frozen=True)
class EffectLevels:
    """Nominal levels of the effects (variation 0).

    Attributes:
        coulomb: Coulomb friction on every joint [N m].
        lag: actuator time constant [s].
        delay: command delay [samples].
        counts: encoder counts per revolution.
        noise: measurement noise on the joint angles [rad].
        q_sigma: spread of the initial angles [rad].
        limit_fraction: actuator limit as a fraction of the peak inverse-dynamics torque.
    """

    coulomb: float = 0.5
    lag: float = 5e-3
    delay: int = 1
    counts: float = 2.0**16
    noise: float = 1e-4
    q_sigma: float = 1e-3
    limit_fraction: float = LIMIT_FRACTION

    def __post_init__(self) -> None:
        """Check the levels: finite, >= 0, angles within pi (a spread or noise of more than
        pi rad is no physical variation: 1e308 gave trials with no sample at all)."""
        for name in ("coulomb", "lag", "noise", "q_sigma"):
            as_scalar(name, getattr(self, name), low=0.0)
        as_int("delay", self.delay, minimum=0)
        as_scalar("counts", self.counts, low=0.0, strict=True)
        as_scalar("limit_fraction", self.limit_fraction, low=0.0, strict=True)
        for name in ("noise", "q_sigma"):
            if getattr(self, name) > math.pi:
                raise InputError(
                    f"{name}: expected an angle from 0 to pi [rad], got {getattr(self, name):g}",
                    name,
                )


def check_effects(names: Iterable[str]) -> list[str]:
    """The effect names, checked (``"all"`` may be among them; the study adds it anyway).

    Raises:
        InputError: an unknown name (the message lists the valid ones) or none.
    """
    out = [str(n) for n in names]
    for name in out:
        if name not in (*EFFECTS, "all"):
            raise InputError(
                f"effects: expected names from {', '.join(EFFECTS)} (or all), got {name!r}",
                "effects",
            )
    if not out:
        raise InputError(f"effects: expected at least one of {', '.join(EFFECTS)}", "effects")
    return [n for n in EFFECTS if n in out]


def check_laws(names: Iterable[str]) -> list[str]:
    """The law names, checked (the message lists the valid ones)."""
    out = [str(n) for n in names]
    for name in out:
        if name not in LAWS:
            raise InputError(f"laws: expected names from {', '.join(LAWS)}, got {name!r}", "laws")
    if not out:
        raise InputError(f"laws: expected at least one of {', '.join(LAWS)}", "laws")
    return out


def rollout_options(case: str, effects: Sequence[str], levels: EffectLevels, scale: float,
                    limit: np.ndarray) -> Any:  # fmt: skip
    """The :class:`~twolink_pin.RolloutOptions` of the true arm in ``case`` (levels times
    ``scale``; ``"all"``: every effect of ``effects``)."""
    from twolink_pin.sim.effects import (
        ActuatorLag,
        Effects,
        Friction,
        InitialStateVariation,
        Quantization,
    )
    from twolink_pin.sim.options import RolloutOptions, TorqueLimit
    from twolink_pin.sim.records import Noise

    on = set(effects) if case == "all" else {case}
    parts: dict[str, Any] = {}
    if "friction" in on:
        parts["friction"] = Friction(coulomb=levels.coulomb * scale)
    if "lag" in on:
        parts["lag"] = ActuatorLag(levels.lag * scale)
    if "delay" in on:
        parts["delay"] = int(levels.delay)
    if "quantization" in on:
        parts["quantization"] = Quantization(levels.counts / scale)
    if "initial-state" in on:
        parts["initial_state"] = InitialStateVariation(q_sigma=levels.q_sigma * scale)
    return RolloutOptions(
        torque_limit=TorqueLimit(limit) if "limits" in on else None,
        noise=Noise(position=levels.noise * scale) if "noise" in on else None,
        effects=Effects(**parts) if parts else None,
    )


def torque_limit(setup: ILCSetup, fraction: float) -> np.ndarray:
    """``fraction`` times the peak of the model arm's inverse dynamics per joint [N m]."""
    tau = setup.inverse_dynamics(setup.model_arm())
    return np.asarray(fraction * np.max(np.abs(tau), axis=0), dtype=float)


def run_case(setup: ILCSetup, case: str, effects: Sequence[str], levels: EffectLevels,
             sample: int, scale: float, seed: int,
             limit: Sequence[float]) -> CaseOutcome:  # fmt: skip
    """Run ``setup``'s law on its true arm under ``case``; the task :func:`robustness`
    distributes (plain values only: ``limit`` is the actuator limit per joint [N m])."""
    import ilc
    from twolink_pin.learning.arm_plant import ArmPlant

    start = time.perf_counter()
    u_limit = np.asarray(limit, dtype=float)
    spec = setup.law
    limited = case == "limits" or (case == "all" and "limits" in effects)
    if limited and spec.name in ("model-based-constrained", "model-based-clipped"):
        spec = replace(spec, u_max=tuple(u_limit.tolist()))  # the actuator's limit, known
    experiment = replace(setup, law=spec).resolve()
    base: Any = experiment.plant  # an ArmPlant: the study runs the nonlinear plant
    ref, law = experiment.target, experiment.law
    plant: Any = ArmPlant(
        base.arm, base.dt, base.n_samples, q0=base.q0, feedback=base.feedback,
        reference=base.reference, options=rollout_options(case, effects, levels, scale, u_limit),
        seed=seed,
    )  # fmt: skip
    n = plant.n_samples
    rms: list[float] = []
    peaks: list[float] = []
    kp, kd = (np.zeros(plant.n_inputs),) * 2 if plant.feedback is None else (
        plant.feedback.gains(plant.n_inputs))  # fmt: skip
    r_q, r_v = plant.reference.q[:n], plant.reference.v[:n]

    def record(trial: Any, *_: float) -> None:
        res = plant.last_result
        e = ref[1:] - res.q[1:n]  # the samples the input can influence
        rms.append(float(np.sqrt(np.mean(e * e))))
        demand = trial.u + kp * (r_q - res.q_meas[:n]) + kd * (r_v - res.v_meas[:n])
        peaks.append(float(np.max(np.abs(demand) / u_limit)))

    result = ilc.run(
        plant, ref, law, experiment.u0, max_trials=setup.trials, tol=np.finfo(float).tiny,
        stop="rms", callback=record,
    )  # fmt: skip
    below = [k for k, r in enumerate(rms) if r < setup.tol]
    return CaseOutcome(
        law=setup.law.name, case=case, sample=sample, scale=scale, status=result.status,
        rms_true=rms, trials_to_tol=below[0] + 1 if below else None,
        peak_ratio=max(peaks, default=math.nan), wall_time_s=time.perf_counter() - start,
    )  # fmt: skip


def variations(samples: int, seed: int | None) -> list[tuple[float, int]]:
    """``(scale, rollout seed)`` per variation: scale 1 first, then draws from U(0.5, 1.5)."""
    rng = np.random.default_rng(seed)
    scales = [1.0, *rng.uniform(0.5, 1.5, size=samples - 1).tolist()]
    seeds = rng.integers(0, 2**31 - 1, size=samples).tolist()
    return [(float(s), int(k)) for s, k in zip(scales, seeds, strict=True)]


def robustness(
    setup: ILCSetup,
    *,
    laws: Iterable[str] = ("model-based", "model-based-constrained", "pd"),
    effects: Iterable[str] = EFFECTS,
    samples: int = 1,
    seed: int | None = 0,
    levels: EffectLevels | None = None,
    executor: Executor | None = None,
    progress: bool = False,
) -> Any:
    """Run every law under every case (none, each effect, all) on ``samples`` variations.

    Args:
        setup: the experiment (robot, reference, horizon, feedback, trials K, tolerance).
        laws: law names (:data:`~twolink_pin.experiments.law_spec.LAWS`; the nonlinear plant).
        effects: names from :data:`EFFECTS`.
        samples: seeded variations per case, >= 1.
        seed: seed of the variations.
        levels: the nominal levels (default :class:`EffectLevels`).
        executor: any ``concurrent.futures.Executor``; default a local process pool
            (:func:`~twolink_pin.experiments.sweeps.sweep`'s), shut down afterwards.
        progress: show a tqdm progress bar (one step per law, case and variation).

    Returns:
        The :class:`~twolink_pin.experiments.robustness_report.RobustnessResult`.

    Raises:
        InputError: an unknown law or effect (listing the valid ones), bad samples or seed,
            a law that cannot run on the plant.
    """
    from twolink_pin.experiments.robustness_report import RobustnessResult
    from twolink_pin.experiments.sweep_pool import default_executor

    names = check_laws(laws)
    chosen = check_effects(effects)
    samples = as_int("samples", samples, minimum=1)
    seed = None if seed is None else int(as_int("seed", seed, minimum=0))
    levels = EffectLevels() if levels is None else levels
    specs = [replace(setup.law, name=name) for name in names]
    for spec in specs:
        spec.check_plant(setup.plant)
    limit = torque_limit(setup, levels.limit_fraction)
    cases = ["none", *chosen, "all"]
    tasks = [
        (replace(setup, law=spec), case, i, scale, rseed)
        for spec in specs
        for case in cases
        for i, (scale, rseed) in enumerate(variations(samples, seed))
    ]
    own = executor is None
    pool = default_executor() if executor is None else executor
    found: dict[int, CaseOutcome] = {}

    def args_of(k: int) -> tuple[Any, ...]:
        s, case, i, scale, rseed = tasks[k]
        return (s, case, chosen, levels, i, scale, rseed, tuple(limit.tolist()))

    try:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(tasks), desc="robustness", unit="run", disable=not progress)
        with bar:
            for k, future in stream_runs(pool, run_case, range(len(tasks)), args_of):
                try:
                    found[k] = future.result()
                except ExecutorLost:
                    raise
                except Exception as exc:  # a failed run is reported, the others go on
                    s, case, i, scale, _ = tasks[k]
                    found[k] = CaseOutcome(s.law.name, case, i, scale, "failed", error=repr(exc))
                bar.update(1)
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    return RobustnessResult(
        setup=setup, laws=names, cases=cases, samples=samples, seed=seed,
        levels=asdict(levels), limit=limit.tolist(), outcomes=[found[k] for k in sorted(found)],
    )  # fmt: skip
