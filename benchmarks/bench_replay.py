"""Size (and build time) of HTML replays: the paper arm, a UR5 with a payload and a Panda.

Run from the repository root::

    python benchmarks/bench_replay.py                   # this tree vs the baseline revision
    python benchmarks/bench_replay.py --baseline HEAD~3 --trials 10

Each replay holds ``--trials`` trials (10 by default: what ``twolink-ilc run --html`` writes for
a 10-trial run) of 2 s and of 8 s at 1 ms, with the reference drawn as the ghost arm. The
trajectories are synthetic (a quintic move plus a per-trial error that shrinks): a replay's size
depends on the lengths and the arm, not on the values. "before" is the same script run on the
``--baseline`` revision (extracted with ``git archive`` into a temporary directory, run in a
child process), "after" is this tree, in the same run. Issue 10 asks for at most 8 MB for a
Panda 8 s replay; before, every mesh file was embedded as text twice (arm and ghost) and every
key frame as JSON text.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: the revision before the compact replay (issue 10): meshes embedded as text, JSON key frames
DEFAULT_BASELINE = "bae719e"
DT = 1e-3
DURATIONS = (2.0, 8.0)
ARMS = ("paper", "ur5_robot+payload", "panda")


def make_arm(name: str) -> Any:
    from twolink_pin import Arm
    from twolink_pin.model.example_robots import example_robot_urdf

    if name == "paper":
        return Arm.paper()
    if name == "ur5_robot+payload":
        return Arm.from_urdf(example_robot_urdf("ur5_robot")).with_payload(1.0, "tool0")
    fingers = ["panda_finger_joint1", "panda_finger_joint2"]
    return Arm.from_urdf(example_robot_urdf("panda"), locked_joints=fingers)


def trajectories(nq: int, duration: float, trials: int) -> tuple[list[np.ndarray], np.ndarray]:
    """``trials`` trajectories of ``duration`` at :data:`DT`, and the reference (quintic)."""
    t = np.arange(round(duration / DT) + 1) * DT
    s = t / duration
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    start = np.linspace(-0.5, 0.5, nq)
    reference = start + np.outer(blend, np.full(nq, 0.8))
    error = np.outer(np.sin(np.pi * s), np.linspace(0.1, 0.2, nq))
    return [reference + 0.5**k * error for k in range(trials)], reference


def measure(trials: int, repeats: int) -> dict[str, dict[str, float]]:
    """Size [bytes] and median build time [s] of each replay, built with the importable code."""
    from twolink_pin.viewer import Replay

    out: dict[str, dict[str, float]] = {}
    for name in ARMS:
        arm = make_arm(name)
        for duration in DURATIONS:
            qs, ref = trajectories(arm.nq, duration, trials)
            seconds, size = [], 0
            for _ in range(repeats):
                start = time.perf_counter()
                size = len(Replay(arm, qs, DT, reference=ref).html().encode("utf-8"))
                seconds.append(time.perf_counter() - start)
            out[f"{name} {duration:g} s"] = {"bytes": size, "seconds": statistics.median(seconds)}
    return out


def baseline(revision: str, trials: int, repeats: int) -> dict[str, dict[str, float]] | None:
    """:func:`measure` on ``revision``'s code, in a child process (None if git cannot)."""
    try:
        tar = subprocess.run(
            ["git", "-C", str(ROOT), "archive", revision, "twolink_pin", "urdf"],
            check=True, capture_output=True,
        ).stdout  # fmt: skip
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"baseline {revision!r} not measured: {exc}", file=sys.stderr)
        return None
    with tempfile.TemporaryDirectory() as tmp:
        with tarfile.open(fileobj=io.BytesIO(tar)) as archive:
            archive.extractall(tmp, filter="data")
        env = dict(os.environ, PYTHONPATH=tmp)
        cmd = [sys.executable, __file__, "--child", "--trials", str(trials)]
        cmd += ["--repeats", str(repeats)]
        done = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env, cwd=tmp)
    result: dict[str, dict[str, float]] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def breakdown(trials: int) -> None:
    """Where the bytes of this tree's Panda 8 s replay go."""
    from twolink_pin.viewer import Replay
    from twolink_pin.viewer.html import meshcat_js

    arm = make_arm("panda")
    qs, ref = trajectories(arm.nq, 8.0, trials)
    replay = Replay(arm, qs, DT, reference=ref)
    meshes = sum(len(json.dumps(m.encoded())) for m in replay.scene.meshes)
    blocks, _ = replay.key_frame_blocks()
    frames = sum(len(json.dumps(b)) for b in blocks)
    tris = sum(m.n_triangles for m in replay.scene.meshes)
    source = sum(m.source_triangles for m in replay.scene.meshes)
    print(
        f"panda 8 s: meshcat viewer {len(meshcat_js()) / 1e6:.2f} MB, "
        f"{len(replay.scene.meshes)} meshes {meshes / 1e6:.2f} MB "
        f"({tris} triangles, from {source}), key frames {frames / 1e6:.2f} MB "
        f"({len(blocks)} blocks)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=DEFAULT_BASELINE, help="git revision for before")
    parser.add_argument("--trials", type=int, default=10, help="trials per replay (default 10)")
    parser.add_argument("--repeats", type=int, default=3, help="builds timed per replay")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:  # measure the code on sys.path, print JSON
        print(json.dumps(measure(args.trials, args.repeats)))
        return
    sys.path.insert(0, str(ROOT))
    before = baseline(args.baseline, args.trials, args.repeats)
    after = measure(args.trials, args.repeats)
    print(f"{args.trials} trials + reference ghost each, dt = {DT:g} s; before = {args.baseline}")
    print(f"{'replay':24s} {'before':>10s} {'after':>10s} {'ratio':>7s} | build before, after")
    for key, now in after.items():
        old = None if before is None else before.get(key)
        size = f"{old['bytes'] / 1e6:8.2f} MB" if old else f"{'-':>10s}"
        ratio = f"{old['bytes'] / now['bytes']:6.1f}x" if old else f"{'-':>7s}"
        build = f"{old['seconds']:.2f} s, " if old else ""
        print(
            f"{key:24s} {size} {now['bytes'] / 1e6:7.2f} MB {ratio} | {build}{now['seconds']:.2f} s"
        )
    breakdown(args.trials)


if __name__ == "__main__":
    main()
