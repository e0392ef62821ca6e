"""The transfer experiment of ``docs/transfer.md``: learn one UR5 move, start five others from
the prediction of a :class:`~twolink_pin.transfer.FeedforwardModel`.

The true UR5 carries 1.5 kg at ``tool0`` the model does not know, Coulomb friction 0.5 N m per
joint and a 5 ms actuator lag. The default 4 s move is learnt for ``--train`` trials from the
model's computed torque (model-based law); a model is fitted to that trial (identifying
``payload@tool0``). Five moves never learnt (start, goal and duration drawn from ``--seed``)
then run from ``--u0 model``, from the identified rigid arm's computed torque, and from the
prediction; the table gives the first trial's RMS error and the trials to reach ``--tol``.

    python benchmarks/transfer_moves.py [--train 10] [--max-trials 12] [--seed 1]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from typing import Any

import numpy as np

from twolink_pin.experiments.setup import ILCSetup, LawSpec
from twolink_pin.transfer import FeedforwardModel, trial_from_result

#: the true arm: the issue's payload, friction and lag (``--true payload=1.5@tool0 --effects
#: friction=0.5,lag=0.005``)
BASE = ILCSetup(law=LawSpec("model-based"), robot="ur5_robot",
                true_params={"payload@tool0": 1.5}, effects="friction=0.5,lag=0.005",
                horizon=4.0)  # fmt: skip


def run(setup: ILCSetup, u0: Any, trials: int, tol: float) -> Any:
    """ILC on the true arm from ``u0`` (``"model"`` or an array), up to ``trials``."""
    setup = replace(setup, trials=trials, tol=tol, u0="model" if isinstance(u0, str) else "zero")
    return setup.run(u0=None if isinstance(u0, str) else u0)


def reached(result: Any, tol: float) -> int | None:
    """1-based trial at which the RMS error first fell to ``tol`` (``None``: never)."""
    hits = np.flatnonzero(np.asarray(result.rms_error) <= tol)
    return int(hits[0]) + 1 if hits.size else None


def moves(setup: ILCSetup, n: int, seed: int) -> list[ILCSetup]:
    """``n`` moves never learnt: start, goal and duration drawn from ``seed``."""
    model = setup.model_arm()
    start = setup.endpoints(model)[0]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        s = start + rng.uniform(-0.3, 0.3, model.nv)
        g = s + rng.uniform(-0.6, 0.6, model.nv)
        h = float(rng.choice([3.0, 3.5, 4.5, 5.0]))
        out.append(replace(setup, q_start=tuple(s), q_goal=tuple(g), horizon=h))
    return out


def cli(args: argparse.Namespace) -> int:
    """The same experiment through ``twolink-ilc run`` (printed commands, read results.json)."""
    import json
    import shlex
    import subprocess
    import tempfile
    from pathlib import Path

    root = Path(args.out or tempfile.mkdtemp(prefix="transfer-"))
    common = ["--robot", "ur5_robot", "--true", "payload=1.5@tool0", "--effects",
              "friction=0.5,lag=0.005", "--law", "model-based", "--quiet"]  # fmt: skip

    def run_cli(out: Path, *extra: str) -> dict[str, Any]:
        cmd = ["twolink-ilc", "run", *common, *extra, "--out", str(out)]
        print("$", shlex.join(cmd), flush=True)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        return dict(json.loads((out / "results.json").read_text()))

    train = root / "train"
    run_cli(train, "--horizon", "4", "--u0", "model", "--trials", str(args.train), "--tol",
            "1e-12", "--save-transfer")  # fmt: skip
    rows = []
    for k, setup in enumerate(moves(BASE, args.moves, args.seed), start=1):
        move = [f"--q-start={','.join(f'{x:.6f}' for x in setup.q_start or ())}",
                f"--q-goal={','.join(f'{x:.6f}' for x in setup.q_goal or ())}",
                "--horizon", f"{setup.horizon:g}", "--tol", f"{args.tol:g}"]  # fmt: skip
        m = run_cli(root / f"move{k}-model", *move, "--u0", "model", "--trials",
                    str(args.model_trials))  # fmt: skip
        t = run_cli(root / f"move{k}-transfer", *move, "--u0", f"transfer:{train}",
                    "--transfer-params", "payload@tool0", "--trials",
                    str(args.max_trials))  # fmt: skip
        rows.append((k, setup.horizon, m, t))
    print("| move | duration [s] | first RMS: --u0 model | --u0 transfer | x | trials to tol: "
          "model | transfer |\n|---|---|---|---|---|---|---|")  # fmt: skip
    for k, h, m, t in rows:
        never_m, never_t = f">{args.model_trials}", f">{args.max_trials}"
        n_m = len(m["rms_error"]) if m["status"] == "converged" else never_m
        n_t = len(t["rms_error"]) if t["status"] == "converged" else never_t
        e_m, e_t = m["rms_error"][0], t["rms_error"][0]
        print(f"| {k} | {h:g} | {e_m:.2e} | {e_t:.2e} | {e_m / e_t:.0f} | {n_m} | {n_t} |")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--train", type=int, default=10)
    p.add_argument("--max-trials", type=int, default=12)
    p.add_argument("--tol", type=float, default=1e-5)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--moves", type=int, default=5)
    p.add_argument("--cli", action="store_true", help="run it through twolink-ilc run")
    p.add_argument("--model-trials", type=int, default=60, help="--cli: trials from --u0 model")
    p.add_argument("--out", default=None, help="--cli: where the runs go (default: a temp dir)")
    args = p.parse_args(argv)
    if args.cli:
        return cli(args)
    t0 = time.perf_counter()
    train = run(BASE, "model", args.train, 1e-12)
    trial = trial_from_result(BASE, train)
    print(f"training move: RMS {train.rms_error[0]:.3e} -> {train.rms_error[-1]:.3e} rad in "
          f"{len(train.rms_error)} trials", flush=True)  # fmt: skip
    ff = FeedforwardModel.fit(BASE.model_arm(), [trial], "payload@tool0")
    print(ff.report.text())
    print(
        "actuator lag [s]",
        " ".join(f"{x:.4g}" for x in (ff.actuator_lag if ff.actuator_lag is not None else [])),
    )
    print(
        "| move | duration [s] | first RMS: --u0 model | identified rigid | transfer | "
        "x vs model | x vs rigid | trials to tol: model | transfer |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for k, setup in enumerate(moves(BASE, args.moves, args.seed), start=1):
        parts = ff.parts(setup.make_reference(setup.model_arm()))
        nominal = run(setup, "model", args.max_trials, args.tol)
        rigid = run(setup, parts["rigid"], 1, args.tol)
        transfer = run(setup, sum(parts.values()), args.max_trials, args.tol)
        e_m, e_r, e_t = (float(r.rms_error[0]) for r in (nominal, rigid, transfer))
        n_m, n_t = reached(nominal, args.tol), reached(transfer, args.tol)
        never = f">{args.max_trials}"
        print(f"| {k} | {setup.horizon:g} | {e_m:.2e} | {e_r:.2e} | {e_t:.2e} | {e_m / e_t:.1f} | "
              f"{e_r / e_t:.1f} | {n_m or never} | {n_t or never} |", flush=True)  # fmt: skip
    print(f"wall time {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
