"""The cost of the robot runner's loop body per control cycle, against the bare libfranka loop.

Run from the repository root (franky-sim and pylibfranka installed: the ``test`` extra)::

    python benchmarks/bench_runner.py                 # 3000 cycles of each loop
    python benchmarks/bench_runner.py --cycles 10000

The script starts ``franky-sim --simulator mujoco`` on 127.0.0.1 in a subprocess (and kills it
at the end), connects with ``pylibfranka.Robot(..., RealtimeConfig.kIgnore)`` and runs, in one
run, two torque-control motions of ``--cycles`` cycles each, holding the robot's start with
a PD law:

- **bare**: ``readOnce`` -> build the PD command with plain numpy -> ``writeOnce``;
- **ours**: ``readOnce`` -> :meth:`TorqueLoop.step <twolink_pin.robots.torque_loop.TorqueLoop.
  step>` (feedforward, PD, torque and rate clipping, tracking check, the log row) ->
  ``writeOnce``, as :class:`~twolink_pin.robots.franka.FrankaRunner` runs it.

For each it times the body (from ``readOnce``'s return to ``writeOnce``'s call,
``perf_counter_ns``) and the whole cycle, and prints medians and 99.9th percentiles in µs and
our body's cost over the bare one. The whole cycle is paced by the simulator's 1 kHz step and
by the machine's load, so it is printed for context only. Issue 18 asks for at most 100 µs
(median) and 300 µs (99.9th percentile) over the bare loop.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np

HOST = "127.0.0.1"
KP = np.array([300.0, 300.0, 300.0, 300.0, 100.0, 60.0, 30.0])
KD = np.array([30.0, 30.0, 30.0, 20.0, 6.0, 4.0, 2.0])


def start_server() -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "franky_sim.run_server", "--simulator", "mujoco",
         "--hostname", HOST],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    assert proc.stdout is not None
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if "Connect to the server" in line:
            return proc
        if not line and proc.poll() is not None:
            break
    proc.kill()
    raise SystemExit("franky-sim did not start")


def bare(robot, pf, q0: np.ndarray, cycles: int) -> tuple[np.ndarray, np.ndarray]:
    body, whole = np.zeros(cycles, dtype=np.int64), np.zeros(cycles, dtype=np.int64)
    ctl = robot.start_torque_control()
    cmd = pf.Torques([0.0] * 7)
    last = time.perf_counter_ns()
    for i in range(cycles):
        state, _ = ctl.readOnce()
        t0 = time.perf_counter_ns()
        tau = KP * (q0 - np.asarray(state.q)) - KD * np.asarray(state.dq)
        cmd.tau_J = tau
        t1 = time.perf_counter_ns()
        if i == cycles - 1:
            cmd.motion_finished = True
        ctl.writeOnce(cmd)
        body[i], whole[i], last = t1 - t0, t1 - last, t1
    return body, whole


def ours(robot, pf, q0: np.ndarray, cycles: int) -> tuple[np.ndarray, np.ndarray]:
    from twolink_pin.robots.franka import FR3_TORQUE_LIMIT, FR3_TORQUE_RATE
    from twolink_pin.robots.torque_loop import TorqueLoop

    n = cycles + 1
    ref = np.tile(q0, (n, 1))
    loop = TorqueLoop(
        1e-3, np.zeros((n, 7)), ref, np.zeros((n, 7)), KP, KD, FR3_TORQUE_LIMIT,
        FR3_TORQUE_RATE, 0.25,
    )  # fmt: skip
    body, whole = np.zeros(cycles, dtype=np.int64), np.zeros(cycles, dtype=np.int64)
    ctl = robot.start_torque_control()
    cmd = pf.Torques([0.0] * 7)
    state, _ = ctl.readOnce()
    start = state.time.to_sec()
    last = time.perf_counter_ns()
    for i in range(cycles):
        if i:
            state, _ = ctl.readOnce()
        t0 = time.perf_counter_ns()
        loop.step(state.time.to_sec() - start, state.q, state.dq, state.tau_J, 0)
        cmd.tau_J = loop.tau
        t1 = time.perf_counter_ns()
        if i == cycles - 1:
            cmd.motion_finished = True
        ctl.writeOnce(cmd)
        body[i], whole[i], last = t1 - t0, t1 - last, t1
    return body, whole


def figures(ns: np.ndarray) -> tuple[float, float]:
    us = ns[1:] / 1e3
    return float(np.median(us)), float(np.percentile(us, 99.9))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cycles", type=int, default=3000)
    args = parser.parse_args()
    import pylibfranka as pf

    proc = start_server()
    try:
        robot = pf.Robot(HOST, pf.RealtimeConfig.kIgnore)
        q0 = np.array(robot.read_once().q)
        results = {
            "bare": bare(robot, pf, q0, args.cycles),
            "ours": ours(robot, pf, q0, args.cycles),
        }
        del robot
    finally:
        proc.kill()
        proc.wait()
    print(f"{args.cycles} cycles each, franky-sim on {HOST}, RealtimeConfig.kIgnore")
    head = ("loop", "body median", "body p99.9", "cycle median", "cycle p99.9")
    print(f"{head[0]:6} {head[1]:>12} {head[2]:>11} {head[3]:>13} {head[4]:>12}  [µs]")
    for name, (body, whole) in results.items():
        bm, bp = figures(body)
        cm, cp = figures(whole)
        print(f"{name:6} {bm:12.1f} {bp:11.1f} {cm:13.1f} {cp:12.1f}")
    (bm0, bp0), (bm1, bp1) = figures(results["bare"][0]), figures(results["ours"][0])
    print(f"ours over bare: median {bm1 - bm0:+.1f} µs, 99.9th percentile {bp1 - bp0:+.1f} µs "
          f"(limits: 100 µs, 300 µs)")  # fmt: skip


if __name__ == "__main__":
    main()
