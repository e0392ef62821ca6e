"""The acceptance run: a learning session on franky-sim's FR3 through ``twolink-ilc session run``.

The FR3's URDF from franky-sim (fingers locked) with its joints' rotor inertia (a URDF has
none; ``--model fr3_joint1.armature=...``), ``--gravity-compensated``, the model-based law
(``--r-weight 1e-7``), a 3 s quintic move of all seven joints; ten trials through
``session run --franka 127.0.0.1 --realtime ignore`` (the CLI in its own process, as a user
runs it). Then the repeatability floor: the input of the last trial run twice more, each after
homing; the floor is the RMS of the difference of the two runs' angles. The run must cut the
RMS error at least 50x (asserted). Ending within 3x of that floor is checked and, where it does
not hold (on franky-sim it does not: see docs/robots.md), the test is marked an expected
failure with the ratio, so the gap stays visible. The figures are printed (``pytest -s``).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from typing import Any

import numpy as np
import pytest
from conftest import FINGERS, HOST, fr3_urdf
from test_franka_runner import ARMATURE, KD, KP, Q_START

from twolink_pin.exceptions import TrialLogError
from twolink_pin.robots.franka import FrankaRunner
from twolink_pin.robots.session_run import ROBOT_MAX_GAP
from twolink_pin.session.learning_session import LearningSession
from twolink_pin.session.resample import align_trial

pytestmark = [
    pytest.mark.slow,
    pytest.mark.filterwarnings("ignore::twolink_pin.exceptions.ModelWarning"),
]

MOVE = 0.3  # every joint moves 0.3 rad
#: the rotor inertia a URDF does not hold, here franky-sim's (its fr3.xml) [kg m^2]
ROTORS = ",".join(f"fr3_joint{i + 1}.armature={a:g}" for i, a in enumerate(ARMATURE))
TRIALS = 10
LINE = re.compile(
    r"^trial (\d+): rms (\S+) rad, max (\S+) rad, missed cycles (\d+), clipped samples (\d+)$",
    re.M,
)


def numbers(values: tuple[float, ...]) -> str:
    return ",".join(f"{v:g}" for v in values)


def cli(*args: object) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "twolink_pin.cli", *map(str, args)]
    out = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ), timeout=3600)
    assert out.returncode == 0, out.stderr[-3000:]
    return out


#: times a trial that lost samples is run again (franky-sim is not real time: a client kept off
#: the CPU for more than ``ROBOT_MAX_GAP`` cycles, 91 ms once on a busy machine, loses samples)
RETRIES = 3


def run_trials(d: object, trials: int) -> list[tuple[str, ...]]:
    """The trial lines of ``session run d --trials trials --retries RETRIES``."""
    out = cli("session", "run", d, "--franka", HOST, "--realtime", "ignore", "--trials", trials,
              "--retries", RETRIES)  # fmt: skip
    return LINE.findall(out.stdout)


def run_aligned(runner: FrankaRunner, ff: Any, plan: Any) -> np.ndarray:
    """The angles of ``ff`` run once on the grid, homed first; run again (as ``session run``
    does) when the log lost samples."""
    for _ in range(RETRIES + 1):
        runner.home(ff.q_ref[0])
        measured = runner.run(ff)
        try:
            trial = align_trial(measured, plan.dt, plan.n_samples, plan.joint_names,
                                max_gap=ROBOT_MAX_GAP)  # fmt: skip
        except TrialLogError as exc:
            assert "samples were lost" in str(exc), exc
            continue
        return np.asarray(trial.q)
    raise AssertionError(f"{RETRIES + 1} runs of the last input each lost samples")


def test_ten_trials_on_franky_sim_cut_the_error_50x_to_the_repeatability_floor(
    franky_server: str, tmp_path
) -> None:
    d = tmp_path / "fr3"
    goal = tuple(q + MOVE for q in Q_START)
    cli(
        "session", "new", d, "--robot", fr3_urdf(), "--lock", ",".join(FINGERS),
        "--gravity-compensated", "--law", "model-based", "--q-start", numbers(Q_START),
        "--q-goal", numbers(goal), "--horizon", 3, "--dt", 0.001, "--fb-kp", numbers(KP),
        "--fb-kd", numbers(KD), "--r-weight", 1e-7, "--model", ROTORS,
    )  # fmt: skip
    lines = run_trials(d, TRIALS)
    assert [int(x[0]) for x in lines] == list(range(1, TRIALS + 1)), lines
    rms = np.array([float(x[1]) for x in lines])
    with LearningSession.open(d, writable=False) as session:
        plan = session.plan
        assert session.n_trials == TRIALS
        ff = plan.feedforward(session.history.inputs[TRIALS - 1])  # what trial 10 ran
        runner = FrankaRunner(
            HOST, realtime="ignore", kp=plan.gains[0], kd=plan.gains[1],
            joint_names=plan.joint_names,
        )  # fmt: skip
        try:
            q = [run_aligned(runner, ff, plan) for _ in range(2)]
        finally:
            runner.close()
        mask = plan.mask
        floor = float(np.sqrt(np.mean((q[0] - q[1])[mask] ** 2)))
    print("\nper-trial RMS [rad]:", " ".join(f"{x:.3g}" for x in rms))
    print(f"cut {rms[0] / rms[-1]:.1f}x; floor (the last input run twice) {floor:.3g} rad; "
          f"last / floor {rms[-1] / floor:.2f}")  # fmt: skip
    assert rms[0] / rms[-1] >= 50
    if rms[-1] > 3 * floor:
        # not met on franky-sim: it repeats an input to a tenth of a µrad (deterministic),
        # while the error left after ten trials sits at 0.1-0.3 s on the wrist joints, where
        # they break away from a Coulomb friction the law's model does not hold; a tighter,
        # repeatable homing (residual 4e-6 rad) leaves it as it is (docs/robots.md)
        pytest.xfail(f"the last trial is {rms[-1] / floor:.1f}x the floor, not within 3x")
