"""Benchmark: one trial of the two-link arm (8 s at 1 ms, RK4, from rest hanging down) and
batches of them, against the naive Python loop, the C++ ABA floor, MuJoCo and Robotics Toolbox.

Run on demand (not part of the test suite)::

    python benchmarks/bench_rollout.py            # everything (RTB's RK4 loop takes seconds)
    python benchmarks/bench_rollout.py --quick    # fewer repeats, no RTB, smaller sweeps
    python benchmarks/bench_rollout.py --rtb-fdyn # also RTB's fdyn (about a minute)

Every figure is the median of interleaved repeats measured in this one run, so the ratios hold
on a noisy machine. MuJoCo (``pip install mujoco``) and Robotics Toolbox
(``pip install roboticstoolbox-python``) are optional peers: a missing one is reported and
skipped. The C++ floor is ``pin.abaInParallel`` on one thread over a large batch, per ABA call,
times the 32,000 calls of a trial (4 per RK4 step).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))

import twolink_pin as tp

DT = 1e-3
HANG = np.array([-np.pi / 2, 0.0])
PINOCCHIO = tp.RolloutOptions(method="pinocchio")


def torques(n: int, b: int | None = None, seed: int = 0) -> np.ndarray:
    """A smooth seeded torque pattern (N, 2), or B of them."""
    rng = np.random.default_rng(seed)
    trials = 1 if b is None else b
    freq = rng.uniform(0.2, 1.0, (trials, 1, 2))
    amp = rng.uniform(0.2, 0.6, (trials, 1, 2))
    t = (np.arange(n) * DT)[None, :, None]
    u = np.ascontiguousarray(amp * np.sin(2 * np.pi * freq * t))
    return u[0] if b is None else u


def naive_pinocchio(model: Any, u: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """The naive way: a Python RK4 loop of four ``pin.aba`` calls per step."""
    data = model.createData()
    q, v = q0.copy(), np.zeros(model.nv)
    out = np.empty((len(u) + 1, model.nq))
    out[0] = q
    h = DT
    for k in range(len(u)):
        tau = u[k]
        a1 = pin.aba(model, data, q, v, tau)
        v2 = v + 0.5 * h * a1
        a2 = pin.aba(model, data, q + 0.5 * h * v, v2, tau)
        v3 = v + 0.5 * h * a2
        a3 = pin.aba(model, data, q + 0.5 * h * v2, v3, tau)
        v4 = v + h * a3
        a4 = pin.aba(model, data, q + h * v3, v4, tau)
        q = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        out[k + 1] = q
    return out


def median_times(cases: dict[str, Callable[[], Any]], repeats: int) -> dict[str, float]:
    """Median wall time [s] of each case over ``repeats`` interleaved rounds."""
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, fn in cases.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: statistics.median(ts) for name, ts in times.items()}


def aba_floor(model: Any, repeats: int, batch: int = 8192) -> float:
    """Per-call cost [s] of Pinocchio's C++ ABA: ``abaInParallel`` on 1 thread, large batch."""
    pool = pin.ModelPool(model, 1)
    rng = np.random.default_rng(3)
    q = np.asfortranarray(HANG[:, None] + rng.normal(0, 1, (2, batch)))
    v, tau = (
        np.asfortranarray(rng.normal(0, 1, (2, batch))),
        np.asfortranarray(rng.normal(0, 1, (2, batch))),
    )
    a = np.asfortranarray(np.zeros((2, batch)))
    pin.abaInParallel(1, pool, q, v, tau, a)
    t = median_times({"floor": lambda: pin.abaInParallel(1, pool, q, v, tau, a)}, repeats)
    return t["floor"] / batch


class MuJoCoPeer:
    """``mujoco.rollout`` of the same arm (MJCF from :mod:`peers.mujoco_two_link`)."""

    def __init__(self) -> None:
        import mujoco
        from mujoco import rollout
        from mujoco_two_link import render_mjcf

        self.mujoco, self.rollout = mujoco, rollout
        self.model = mujoco.MjModel.from_xml_string(render_mjcf(dt=DT))
        self.datas = [mujoco.MjData(self.model) for _ in range(2)]
        data = self.datas[0]
        data.qpos[:] = HANG
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state0 = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, data, self.state0, spec)
        self.pool = rollout.Rollout(nthread=2)

    def run(self, u: np.ndarray, threads: int = 1) -> np.ndarray:
        """States (B, N, nstate) for controls (B, N, 2)."""
        if threads == 1:
            state, _ = self.rollout.rollout(self.model, self.datas[0], self.state0[None], u)
        else:
            state, _ = self.pool.rollout(self.model, self.datas[:threads], self.state0[None], u)
        return state


def lockstep_aba(model: Any, u: np.ndarray, threads: int) -> np.ndarray:
    """B trials in lock-step: a Python RK4 loop over ``pin.abaInParallel`` (the issue's recipe)."""
    pool = pin.ModelPool(model, threads)
    b, n, nv = u.shape
    q = np.asfortranarray(np.tile(HANG[:, None], (1, b)))
    v = np.asfortranarray(np.zeros((nv, b)))
    out = np.empty((n + 1, nv, b))
    out[0] = q
    h = DT
    for k in range(n):
        tau = np.asfortranarray(u[:, k, :].T)
        a1 = pin.abaInParallel(threads, pool, q, v, tau)
        v2 = v + 0.5 * h * a1
        a2 = pin.abaInParallel(threads, pool, q + 0.5 * h * v, v2, tau)
        v3 = v + 0.5 * h * a2
        a3 = pin.abaInParallel(threads, pool, q + 0.5 * h * v2, v3, tau)
        v4 = v + h * a3
        a4 = pin.abaInParallel(threads, pool, q + h * v3, v4, tau)
        q = np.asfortranarray(q + h / 6 * (v + 2 * v2 + 2 * v3 + v4))
        v = np.asfortranarray(v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4))
        out[k + 1] = q
    return out


LABELS = {
    "ours": "ours: `simulate` (compiled)",
    "ours_pin": "ours: `simulate(options=RolloutOptions(method='pinocchio'))`",
    "naive": "Python RK4 loop over `pin.aba` (the naive way)",
    "mujoco": "MuJoCo `rollout`, 1 thread",
    "rtb_rk4": "Robotics Toolbox, RK4 over `accel` (1 run)",
    "rtb_fdyn": "Robotics Toolbox, `fdyn` rtol 1e-8 (1 run)",
    "floor": "floor: 32,000 C++ ABA calls (`abaInParallel`, 1 thread)",
    "b_t1": "ours: `simulate_batch` B=64, threads=1, per trial",
    "b_t2": "ours: `simulate_batch` B=64, threads=2, per trial",
    "b_lock1": "lock-step `abaInParallel` B=64, 1 thread, per trial",
    "b_lock2": "lock-step `abaInParallel` B=64, 2 threads, per trial",
    "b_mj1": "MuJoCo `rollout`, 64 trials, 1 thread, per trial",
    "b_mj2": "MuJoCo `rollout`, 64 trials, 2 threads, per trial",
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, no RTB")
    parser.add_argument("--rtb-fdyn", action="store_true", help="also time RTB fdyn (slow)")
    parser.add_argument("--json", type=Path, help="write the figures to this JSON file")
    args = parser.parse_args()
    reps = 5 if args.quick else 15
    arm = tp.Arm.paper()
    n, b = 8000, 64
    u, ub = torques(n), torques(n, b)
    t0 = time.perf_counter()
    first = tp.simulate(arm, u, DT, q0=HANG)
    first_call = time.perf_counter() - t0  # a compile, or a load from numba's cache
    tp.simulate_batch(arm, ub[:4, :100], DT, q0=HANG, threads=2)
    try:
        peer: MuJoCoPeer | None = MuJoCoPeer()
    except ImportError as exc:
        print(f"MuJoCo: not installed ({exc}); skipped")
        peer = None

    def batch(threads: int) -> Any:
        return tp.simulate_batch(arm, ub, DT, q0=HANG, threads=threads)

    single: dict[str, Callable[[], Any]] = {
        "ours": lambda: tp.simulate(arm, u, DT, q0=HANG),
        "ours_pin": lambda: tp.simulate(arm, u, DT, q0=HANG, options=PINOCCHIO),
        "naive": lambda: naive_pinocchio(arm.model, u, HANG),
    }
    batched: dict[str, Callable[[], Any]] = {"b_t1": lambda: batch(1), "b_t2": lambda: batch(2)}
    if peer is not None:
        single["mujoco"] = lambda: peer.run(u[None], 1)
        batched["b_mj1"] = lambda: peer.run(ub, 1)
        batched["b_mj2"] = lambda: peer.run(ub, 2)
    if not args.quick:
        batched["b_lock1"] = lambda: lockstep_aba(arm.model, ub, 1)
        batched["b_lock2"] = lambda: lockstep_aba(arm.model, ub, 2)
    ms = {k: v * 1e3 for k, v in median_times(single, max(3, reps // 3)).items()}
    ms["floor"] = aba_floor(arm.model, reps) * 4 * n * 1e3
    rounds = 3 if args.quick else 5
    ms.update({k: v / b * 1e3 for k, v in median_times(batched, rounds).items()})

    checks = {
        "pinocchio path": np.abs(first.q - tp.simulate(arm, u, DT, q0=HANG, options=PINOCCHIO).q),
        "naive loop": np.abs(first.q - naive_pinocchio(arm.model, u, HANG)),
    }
    if peer is not None:
        checks["MuJoCo"] = np.abs(first.q[1:] - peer.run(u[None], 1)[0, :, 1:3])
    if not args.quick:
        _rtb(u, ms, checks, first.q, args.rtb_fdyn)

    print(f"\none trial: two-link arm, {n} samples at {DT * 1e3:g} ms, RK4, from rest hanging down")
    print(
        f"first simulate() call in this process: {first_call:.2f} s (numba compile or cache load)"
    )
    print("\n| method | ms per trial | / floor | / ours |\n|---|---|---|---|")
    for key, label in LABELS.items():
        if key in ms:
            print(f"| {label} | {ms[key]:.2f} | {ms[key] / ms['floor']:.2f} | "
                  f"{ms[key] / ms['ours']:.2f} |")  # fmt: skip
    print()
    ratios = {"ours single / floor": ms["ours"] / ms["floor"]}
    ratios["ours batch threads=1 per trial / floor (target <= 1.3)"] = ms["b_t1"] / ms["floor"]
    ratios["ours batch threads=2 / threads=1"] = ms["b_t2"] / ms["b_t1"]
    if peer is not None:
        ratios["ours single / MuJoCo 1 thread (target <= 1)"] = ms["ours"] / ms["mujoco"]
        ratios["ours batch threads=2 / MuJoCo 64 on 2 threads"] = ms["b_t2"] / ms["b_mj2"]
    for name, value in ratios.items():
        print(f"{name}: {value:.2f}")
    print("max |q - q_ours| over the trial [rad]: "
          + ", ".join(f"{k} {float(np.max(v)):.1e}" for k, v in checks.items()))  # fmt: skip
    results = {"first_call_s": first_call, "ms_per_trial": ms, "ratios": ratios}
    results["growth"] = _growth(arm, peer, args.quick)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


def _rtb(
    u: np.ndarray, ms: dict[str, float], checks: dict[str, Any], q_ours: np.ndarray, fdyn: bool
) -> None:
    """Robotics Toolbox: one RK4 rollout over ``accel`` (and ``fdyn`` if asked)."""
    try:
        from rtb_two_link import fdyn_rollout, make_robot, rk4_rollout

        robot = make_robot()
    except ImportError as exc:
        print(f"Robotics Toolbox: not installed ({exc}); skipped")
        return
    t0 = time.perf_counter()
    q = rk4_rollout(robot, u, DT, HANG)
    ms["rtb_rk4"] = (time.perf_counter() - t0) * 1e3
    checks["RTB RK4"] = np.abs(q - q_ours)
    if fdyn:
        t0 = time.perf_counter()
        traj = fdyn_rollout(robot, u, DT, HANG, 1e-8)
        ms["rtb_fdyn"] = (time.perf_counter() - t0) * 1e3
        checks["RTB fdyn (final q)"] = np.abs(np.asarray(traj.q)[-1] - q_ours[-1])


def _growth(arm: Any, peer: MuJoCoPeer | None, quick: bool) -> dict[str, Any]:
    """Cost against the horizon N (one trial) and the batch size B (per trial, N = 2000)."""
    out: dict[str, Any] = {"horizon": {}, "batch": {}}
    print("\ngrowth with the horizon N (one trial)")
    print("| N | ours ms | ours us/sample | MuJoCo ms | MuJoCo us/sample |\n|---|---|---|---|---|")
    for n in (1000, 10000, 100000):
        u = torques(n)
        cases: dict[str, Callable[[], Any]] = {"ours": lambda u=u: tp.simulate(arm, u, DT, q0=HANG)}
        if peer is not None:
            cases["mujoco"] = lambda u=u: peer.run(u[None], 1)
        t = {k: v * 1e3 for k, v in median_times(cases, 7 if n < 100000 else 3).items()}
        mj = t.get("mujoco", float("nan"))
        print(f"| {n} | {t['ours']:.2f} | {t['ours'] / n * 1e3:.3f} | {mj:.2f} | "
              f"{mj / n * 1e3:.3f} |")  # fmt: skip
        out["horizon"][n] = t
    n = 2000
    print(f"\ngrowth with the batch size B (N = {n} samples): ms per trial")
    print("| B | ours threads=1 | ours threads=2 | MuJoCo 2 threads |\n|---|---|---|---|")
    for b in (1, 4, 16, 64, 256) if quick else (1, 4, 16, 64, 256, 1024):
        ub = torques(n, b)
        cases = {
            "t1": lambda ub=ub: tp.simulate_batch(arm, ub, DT, q0=HANG, threads=1),
            "t2": lambda ub=ub: tp.simulate_batch(arm, ub, DT, q0=HANG, threads=2),
        }
        if peer is not None:
            cases["mujoco"] = lambda ub=ub: peer.run(ub, 2)
        t = {k: v / b * 1e3 for k, v in median_times(cases, 5 if b < 256 else 3).items()}
        print(f"| {b} | {t['t1']:.2f} | {t['t2']:.2f} | {t.get('mujoco', float('nan')):.2f} |")
        out["batch"][b] = t
    return out


if __name__ == "__main__":
    raise SystemExit(main())
