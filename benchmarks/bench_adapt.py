"""Adaptive against fixed-model model-based ILC: issue 13's UR5 target, both curves in one run.

Run from the repository root::

    python benchmarks/bench_adapt.py                   # 20 trials each, noise 1e-4 rad
    python benchmarks/bench_adapt.py --trials 10 --sigma 0 --payload 1.5

The set-up is ``twolink-ilc run --robot ur5_robot --true payload=2.0@tool0 --law model-based``
(the default UR5 move: a quintic from mid-limits moving every joint by up to 0.5 rad over 6 s
of an 8 s trial at 1 ms; PD feedback designed from the model's mass matrix; the model arm does
not know the 2 kg point mass at ``tool0``), with output noise ``--sigma`` [rad] on the
measured joint angles (fresh every trial, seeded). Both laws see the same noise stream and
start from zero feedforward; the adaptive one re-identifies ``payload@tool0`` after every
trial from the trials so far (``ModelBasedILC(model, adapt="payload@tool0")``).

Variants (``--variants``, comma-separated): ``fixed`` (the fixed model, full step),
``fixed-0.3`` (the fixed model, step 0.3: slower, and it averages the noise), ``adaptive-measured``
(re-identified, the step on the measured error: ``adapt_options={"error": "measured"}``) and
``adaptive`` (re-identified, the step on the identified arm's predicted error plus the trials'
mean residual, the default; :mod:`twolink_pin.learning.adaptive_step`).

Per trial it prints the *true* RMS error of each variant (reference minus the arm's actual
angles, which the noise does not reach) and the RMS error the laws see (reference minus the
*measured* angles: with noise it cannot fall below about sigma), over the samples the input
can influence, and the adaptive law's payload mass estimate with its standard error. Then the
first trial at which each true RMS falls below ``--target`` (1e-5 rad) and the ratio of the
adaptive law's to the fixed law's (issue 13: at most one half). BLAS runs single-threaded.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

import ilc
from twolink_pin import Noise, RolloutOptions
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.learning.arm_plant import ArmPlant
from twolink_pin.learning.model_based import ModelBasedILC, default_r_weight
from twolink_pin.sim.records import PDFeedback

VARIANTS: dict[str, dict[str, Any]] = {
    "fixed": {},
    "fixed-0.3": {"step": 0.3},
    "adaptive-measured": {"adapt": "payload@tool0", "adapt_options": {"error": "measured"}},
    "adaptive": {"adapt": "payload@tool0"},
}


def run_law(
    setup: ILCSetup, sigma: float, variant: dict[str, Any], trials: int, seed: int
) -> dict[str, Any]:
    """One run: measured and true RMS per trial, the estimates, the wall time."""
    true_arm, model = setup.arms()
    ref = setup.make_reference(model)
    options = RolloutOptions(noise=Noise(position=sigma)) if sigma > 0 else None
    plant = ArmPlant(
        true_arm, setup.dt, setup.n_samples, q0=ref.q[0],
        feedback=PDFeedback(*setup.feedback_gains(model)), reference=ref, options=options,
        seed=seed,
    )  # fmt: skip
    law = ModelBasedILC(model, r_weight=default_r_weight(model, ref.q[0]), **variant)
    target = plant.output_reference
    true_rms: list[float] = []

    def callback(trial: Any, max_error: float, rms_error: float) -> None:
        result = plant.last_result
        assert result is not None
        e = (target - result.q[: setup.n_samples])[trial.mask]
        true_rms.append(float(np.sqrt(np.mean(e**2))))

    t0 = time.perf_counter()
    result = ilc.run(
        plant, target, law, None, max_trials=trials, tol=1e-12, stop="rms", callback=callback
    )
    return {
        "measured": [float(x) for x in result.rms_error],
        "true": true_rms,
        "estimates": law.estimates,
        "wall": time.perf_counter() - t0,
        "status": result.status,
    }


def first_below(curve: list[float], target: float) -> int | None:
    """1-based trial at which ``curve`` first falls below ``target`` (None: never)."""
    return next((k + 1 for k, x in enumerate(curve) if x < target), None)


def _table(runs: dict[str, dict[str, Any]], key: str, mass: bool) -> None:
    names = list(runs)
    print(f"{key} RMS error [rad]")
    print(f"{'trial':>5} " + " ".join(f"{n:>17}" for n in names)
          + (f" {'adaptive mass [kg]':>23}" if mass else ""))  # fmt: skip
    for k in range(max(len(r[key]) for r in runs.values())):
        cells = [f"{r[key][k]:.3e}" if k < len(r[key]) else "-" for r in runs.values()]
        line = f"{k + 1:>5} " + " ".join(f"{c:>17}" for c in cells)
        est = runs.get("adaptive", {}).get("estimates", [])
        if mass and k < len(est):
            m, se = (
                est[k]["values"]["payload@tool0.m"],
                est[k]["standard_errors"]["payload@tool0.m"],
            )
            line += f" {m:.6f} +- {se:.1e}"
        print(line)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--sigma", type=float, default=1e-4, help="output noise on q [rad]")
    p.add_argument("--payload", type=float, default=2.0, help="unknown mass at tool0 [kg]")
    p.add_argument("--target", type=float, default=1e-5, help="true RMS to reach [rad]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--variants", default="fixed,fixed-0.3,adaptive-measured,adaptive")
    args = p.parse_args(argv)
    names = [n.strip() for n in args.variants.split(",") if n.strip()]
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        p.error(f"--variants: unknown {unknown}; expected some of {list(VARIANTS)}")
    setup = ILCSetup(robot="ur5_robot", true_params={"payload@tool0": args.payload})
    runs = {}
    with threadpool_limits(1):
        for name in names:
            runs[name] = run_law(setup, args.sigma, VARIANTS[name], args.trials, args.seed)
    print(f"UR5, {args.payload:g} kg at tool0 unknown to the model, sigma = {args.sigma:g} rad, "
          f"N = {setup.n_samples}, {args.trials} trials, seed {args.seed}")  # fmt: skip
    _table(runs, "true", mass=True)
    _table(runs, "measured", mass=False)
    hits = {name: first_below(run["true"], args.target) for name, run in runs.items()}
    for name, run in runs.items():
        per_trial = run["wall"] / len(run["true"])
        print(f"{name}: true RMS < {args.target:g} rad at trial {hits[name] or 'never'}; best "
              f"true {min(run['true']):.3e}, best measured {min(run['measured']):.3e}; wall "
              f"{run['wall']:.1f} s ({per_trial:.2f} s per trial)")  # fmt: skip
    fixed, adaptive = hits.get("fixed"), hits.get("adaptive")
    if fixed and adaptive:
        print(f"adaptive / fixed trials to {args.target:g} rad: {adaptive / fixed:.2f}")
    elif adaptive and "fixed" in hits:
        print(f"the fixed law never reaches {args.target:g} rad in {args.trials} trials")
    return 0


if __name__ == "__main__":
    sys.exit(main())
