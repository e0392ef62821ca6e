"""Time ``FeedforwardModel.fit`` on ten 4 s trials of the Panda (7 joints) and ``predict`` on a
new 4 s move, against one inverse-dynamics pass over the ten trials measured in the same run.

    python benchmarks/bench_transfer.py [--repeats 3]

Targets (issue 21): fit <= 2 s, predict <= 0.2 s.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from twolink_pin import Arm, example_robot_urdf, quintic_reference
from twolink_pin.transfer import FeedforwardModel, TransferTrial
from twolink_pin.transfer.basis import inverse_dynamics

DT, N = 1e-3, 4000


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    arm = Arm.from_urdf(
        example_robot_urdf("panda"), locked_joints=["panda_finger_joint1", "panda_finger_joint2"]
    )
    true = arm.with_payload(1.0, "panda_hand_tcp")
    rng = np.random.default_rng(0)
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    mid = (lo + hi) / 2

    def move() -> object:
        start = mid + rng.uniform(-0.3, 0.3, arm.nv)
        return quintic_reference(start, start + rng.uniform(-0.5, 0.5, arm.nv), N=N, dt=DT)

    refs = [move() for _ in range(10)]
    trials = []
    for ref in refs:
        tau = inverse_dynamics(true, ref.q, ref.v, ref.a) + 0.5 * np.tanh(ref.v / 0.05)
        u = (tau + 0.005 * np.gradient(tau, DT, axis=0))[:-1]
        trials.append(TransferTrial("panda", tuple(arm.joint_names), DT, ref.q, ref.v, ref.a, u,
                                    ref.q[:-1]))  # fmt: skip
    new = move()

    def timed(f: object) -> float:
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            f()  # type: ignore[operator]
            times.append(time.perf_counter() - t0)
        return statistics.median(times)

    base = timed(lambda: [inverse_dynamics(arm, r.q, r.v, r.a) for r in refs])
    model = FeedforwardModel.fit(arm, trials, "payload@panda_hand_tcp")
    fit = timed(lambda: FeedforwardModel.fit(arm, trials, "payload@panda_hand_tcp"))
    pred = timed(lambda: model.predict(new))
    print(f"baseline: inverse dynamics over 10 x {N} samples (7 joints): {base:.3f} s")
    print(f"fit (10 trials, payload@panda_hand_tcp): {fit:.3f} s = {fit / base:.1f} x baseline "
          f"(target 2 s)")  # fmt: skip
    print(f"predict (one 4 s move): {pred:.3f} s = {pred / base:.2f} x baseline (target 0.2 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
