"""``session record`` on a long session vs a short one: the history check stays cheap.

A UR5 session at dt = 2 ms over 4 s (about 2 MB of files per trial) is recorded once for real
(P-type law, so that the law's own update is cheap and the store's cost shows); then copies of
that trial make a 10-trial and a 500-trial session (each copy with its own trial record, as a
real commit writes it). Each session then records one more trial, in a fresh process each time
(``twolink-ilc session record``, as a user runs it): the first ``record`` after the copies
hashes every file once (the cache of checked hashes is empty), the next ones only ``stat`` the
files already checked. Printed: the medians and the difference, 500 vs 10 trials.

    python benchmarks/bench_session_verify.py [--trials 500] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from twolink_pin import ILCSetup, LawSpec, LearningSession
from twolink_pin.session.feedforward_io import write_feedforward
from twolink_pin.session.stand_in import StandInRobot, simulate_next

ROOT = Path(__file__).resolve().parents[1]


def _grow(source: Path, target: Path, trials: int) -> None:
    """``target``: ``source`` (one recorded trial) with trial 1 copied up to ``trials``."""
    shutil.copytree(source, target)
    (target / ".verified").unlink(missing_ok=True)
    manifest = json.loads((target / "manifest.json").read_text())
    first = manifest["trials"][1]
    for k in range(2, trials + 1):
        name = f"trial_{k:04d}"
        shutil.copytree(target / "trial_0001", target / name)
        entry = dict(first, index=k, dir=name)
        record = {"config_sha256": manifest["config_sha256"], **entry}
        (target / name / ".trial.json").write_text(json.dumps(record, indent=2, sort_keys=True))
        manifest["trials"].append(entry)
    (target / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True))


def _record(directory: Path, log: Path) -> float:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    start = time.perf_counter()
    argv = ["session", "record", str(directory), str(log), "--allow-repeat"]
    subprocess.run([sys.executable, "-m", "twolink_pin.cli", *argv], check=True, env=env,
                   capture_output=True)  # fmt: skip
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        setup = ILCSetup(robot="ur5_robot", horizon=4.0, dt=2e-3, law=LawSpec("p"), trials=2)
        with LearningSession.create(root / "one", setup) as session:
            robot = StandInRobot.for_session(session)
            simulate_next(session, robot)
            u = write_feedforward(root / "u.csv", session.next_input())
            log = robot.run_file(u, root / "log.csv", trial=2)
        size = sum(p.stat().st_size for p in (root / "one" / "trial_0001").iterdir())
        print(f"one trial: {size / 1e6:.2f} MB of files")
        results = {}
        for n in (10, args.trials):
            _grow(root / "one", root / f"s{n}", n)
            cold = _record(root / f"s{n}", log)  # hashes every file once
            warm = [_record(root / f"s{n}", log) for _ in range(args.repeats)]
            results[n] = (cold, statistics.median(warm))
            print(f"{n:4d} trials: first record {cold:.2f} s (hashes all), then median "
                  f"{results[n][1]:.2f} s over {args.repeats}")  # fmt: skip
        small, big = results[10][1], results[args.trials][1]
        print(f"record, {args.trials} vs 10 trials: +{big - small:.2f} s ({big / small:.2f}x)")


if __name__ == "__main__":
    main()
