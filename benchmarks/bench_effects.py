"""Benchmark: what each effect of the true arm costs a compiled rollout (two-link arm, 8 s at
1 ms, sampled PD loop on a quintic move), against the same rollout without effects.

Run on demand (not part of the test suite)::

    python benchmarks/bench_effects.py            # 15 interleaved rounds
    python benchmarks/bench_effects.py --quick    # 5

Every figure is the median of interleaved repeats in this one run; the ratios are against the
rollout without effects measured in the same rounds.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import twolink_pin as tp

DT, N = 1e-3, 8000
HANG = np.array([-np.pi / 2, 0.0])


def cases() -> dict[str, tp.Effects | None]:
    """The effects timed: none, each alone, all together."""
    every = {
        "friction": tp.Effects(friction=tp.Friction(0.5, static=0.7, viscous=0.05)),
        "lag": tp.Effects(lag=tp.ActuatorLag(5e-3)),
        "delay": tp.Effects(delay=1),
        "quantization": tp.Effects(quantization=tp.Quantization(4096)),
        "torque_rate": tp.Effects(torque_rate=tp.TorqueRateLimit(300.0)),
        "initial_state": tp.Effects(initial_state=tp.InitialStateVariation(1e-3, 1e-2)),
        "load": tp.Effects(load=tp.LoadDisturbance(amplitude=0.1, frequency=1.0, sigma=0.05)),
    }
    together = tp.Effects(
        friction=every["friction"].friction, lag=every["lag"].lag, delay=1,
        quantization=every["quantization"].quantization,
        torque_rate=every["torque_rate"].torque_rate,
        initial_state=every["initial_state"].initial_state, load=every["load"].load,
    )  # fmt: skip
    return {"none": None, **every, "all": together}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5 rounds instead of 15")
    args = parser.parse_args()
    rounds = 5 if args.quick else 15
    arm = tp.Arm.paper()
    ref = tp.quintic_reference(HANG, [0.0, np.pi / 2], N=N, dt=DT, duration=6.0)
    fb = tp.PDFeedback([50.0, 20.0], [5.0, 2.0])
    u = np.zeros((N, 2))
    options = {k: tp.RolloutOptions(effects=e) for k, e in cases().items()}

    def run(name: str) -> tp.SimResult:
        return tp.simulate(arm, u, DT, None, None, fb, ref, options=options[name], seed=1)

    for name in options:  # compile (or load) every specialisation first
        run(name)
    times: dict[str, list[float]] = {name: [] for name in options}
    for _ in range(rounds):
        for name in options:
            t0 = time.perf_counter()
            run(name)
            times[name].append(time.perf_counter() - t0)
    ms = {name: statistics.median(t) * 1e3 for name, t in times.items()}
    print(f"\none trial: two-link arm, {N} samples at {DT * 1e3:g} ms, sampled PD, compiled")
    print("\n| effects | ms per trial | / none |\n|---|---|---|")
    for name, value in ms.items():
        print(f"| {name} | {value:.2f} | {value / ms['none']:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
