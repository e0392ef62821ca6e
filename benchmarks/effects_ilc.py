"""The model-based law against the true arm's effects (issue 12, first Done-when bullet).

The default experiment (``ILCSetup()``: the paper's arm, quintic move, 8 s at 1 ms, default PD,
model-based law, 10 trials) with the true arm carrying Coulomb friction of 0.5 N m on both
joints, a 5 ms actuator lag and a 1-sample delay (``--effects`` picks others), printed per
trial; run on demand::

    python benchmarks/effects_ilc.py                 # friction + lag + delay
    python benchmarks/effects_ilc.py --each          # also each effect alone, and none
    python benchmarks/effects_ilc.py --trials 30 --known  # also a model that knows lag, delay

The learning model is the rigid-body model arm: the effects are the true arm's only; with
``--known`` a second run gives the model-based law the lag and the delay
(``ModelBasedILC(lag=..., delay=...)``), never the friction.
"""

from __future__ import annotations

import argparse
import time

import ilc
import twolink_pin as tp
from twolink_pin.learning.arm_plant import ArmPlant
from twolink_pin.learning.model_based import ModelBasedILC, default_r_weight
from twolink_pin.sim.effects import ActuatorLag, Effects, Friction


def run(effects: Effects | None, trials: int, known: bool = False) -> list[float]:
    """Per-trial RMS error [rad] of the default model-based experiment on the affected arm."""
    setup = tp.ILCSetup(trials=trials, tol=1e-12)
    plant, ref, model = setup.build()
    assert isinstance(plant, ArmPlant)
    options = tp.RolloutOptions(effects=effects)
    true = ArmPlant(
        plant.arm, plant.dt, plant.n_samples, q0=plant.q0, feedback=plant.feedback,
        reference=plant.reference, options=options, seed=0,
    )  # fmt: skip
    law = setup.law.build(setup, model)
    if known and effects is not None:
        r = default_r_weight(model, plant.q0)
        lag = None if effects.lag is None else effects.lag.time_constant
        law = ModelBasedILC(model, r_weight=r, lag=lag, delay=effects.delay)
    result = ilc.run(true, ref, law, max_trials=trials, tol=1e-12, stop="rms")
    return [float(r) for r in result.rms_error]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--each", action="store_true", help="also each effect alone")
    parser.add_argument("--known", action="store_true", help="also a model with lag and delay")
    args = parser.parse_args()
    friction, lag = Friction(coulomb=0.5), ActuatorLag(5e-3)
    cases: dict[str, Effects | None] = {}
    if args.each:
        cases["rigid"] = None
        cases["friction 0.5 N m"] = Effects(friction=friction)
        cases["lag 5 ms"] = Effects(lag=lag)
        cases["delay 1 sample"] = Effects(delay=1)
    cases["friction + lag + delay"] = Effects(friction=friction, lag=lag, delay=1)
    if args.known:
        cases["friction + lag + delay, lag and delay in the model"] = cases[
            "friction + lag + delay"
        ]
    for name, eff in cases.items():
        t0 = time.perf_counter()
        rms = run(eff, args.trials, known="in the model" in name)
        print(f"\n{name} ({time.perf_counter() - t0:.1f} s)")
        for k, r in enumerate(rms, start=1):
            print(f"  trial {k:2d}: RMS {r:.3e} rad")
        print(f"  reduction trial 1 / trial {len(rms)}: {rms[0] / rms[-1]:.3g}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
