"""``twolink-ilc session run``'s limit and homing flags: each reaches the runner, each bad value
is one line naming its flag (exit status 1) before any robot is contacted, the session left as
it was. No server is needed: the runner is a SimulatedRunner standing in for FrankaRunner."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from twolink_pin.cli import main
from twolink_pin.robots import HomingOptions, SafetyLimits, SimulatedRunner
from twolink_pin.session.learning_session import LearningSession

NEW = ["--horizon", "0.3", "--dt", "0.002", "--u0", "model"]


@pytest.fixture
def session_dir(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    directory = tmp_path / "s"
    assert main(["session", "new", str(directory), *NEW]) == 0
    capsys.readouterr()
    return directory


@pytest.fixture
def fake_franka(session_dir: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """FrankaRunner replaced by a SimulatedRunner of the session's arm; the keyword arguments
    the CLI gave it are kept."""
    import twolink_pin.robots.franka as franka

    with LearningSession.open(session_dir, writable=False) as session:
        arm = session.setup.arms()[0]
    seen: dict[str, Any] = {}

    def runner(host: str, **kwargs: Any) -> SimulatedRunner:
        seen.update(kwargs, host=host)
        return SimulatedRunner(
            arm, kwargs["kp"], kwargs["kd"], gravity_compensated=False,
            limits=kwargs["limits"], homing=kwargs["homing"],
        )  # fmt: skip

    monkeypatch.setattr(franka, "FrankaRunner", runner)
    return seen


def snapshot(directory: Path) -> dict[str, bytes]:
    """Every file of the session but the lock and the verification cache."""
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(directory.rglob("*"))
        if p.is_file() and p.name not in (".lock", ".verified")
    }


def run(session_dir: Path, *flags: str) -> int:
    return main(["session", "run", str(session_dir), "--franka", "127.0.0.1", *flags])


def test_the_flags_reach_the_runner_and_the_trial_runs(
    session_dir: Path, fake_franka: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    flags = [
        "--trials", "2", "--realtime", "ignore", "--tracking-bound", "0.2",
        "--torque-limit", "150,60", "--torque-rate", "5000",
        "--collision-torque", "30", "--collision-force", "40,40,40,50,50,50",
        "--homing-kp", "90", "--homing-kd", "4.5,0.6", "--homing-speed", "0.8",
        "--homing-min-duration", "0.5", "--homing-q-tol", "1e-4", "--homing-v-tol", "2e-3",
        "--homing-settle", "0.1", "--homing-timeout", "4", "--homing-integral", "2",
    ]  # fmt: skip
    assert run(session_dir, *flags) == 0
    out = capsys.readouterr().out
    assert re.findall(r"^trial (\d): rms \S+ rad", out, re.M) == ["1", "2"], out
    assert fake_franka["realtime"] == "ignore" and fake_franka["host"] == "127.0.0.1"
    assert fake_franka["limits"] == SafetyLimits(0.2, (150.0, 60.0), 5000.0)
    assert fake_franka["homing"] == HomingOptions(
        speed=0.8, min_duration=0.5, q_tol=1e-4, v_tol=2e-3, settle=0.1, timeout=4.0,
        integral=2.0, kp=(90.0, 90.0), kd=(4.5, 0.6),
    )  # fmt: skip
    force = (40.0, 40.0, 40.0, 50.0, 50.0, 50.0)
    assert fake_franka["collision_thresholds"] == ((30.0, 30.0), (30.0, 30.0), force, force)


def test_left_out_the_defaults_hold(
    session_dir: Path, fake_franka: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    assert run(session_dir, "--realtime", "ignore") == 0
    assert fake_franka["limits"] == SafetyLimits()
    assert fake_franka["homing"] == HomingOptions()
    assert fake_franka["collision_thresholds"] is None


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--retries", "-1"], r"--retries: expected an integer >= 0, got -1"),
        (["--tracking-bound", "0"], r"--tracking-bound: expected a finite number > 0, got 0"),
        (["--tracking-bound", "nan"], r"--tracking-bound: expected a finite number > 0, got nan"),
        (["--torque-rate", "-5"], r"--torque-rate: expected a finite number > 0, got -5"),
        (["--torque-limit", "87,87,87"], r"--torque-limit: expected 1 or 2 values, got 3"),
        (["--torque-limit", "87,-1"], r"--torque-limit: expected a finite number > 0, got -1"),
        (["--homing-kp", "1,2,3"], r"--homing-kp: expected 1 or 2 values, got 3"),
        (["--homing-kd", "inf"], r"--homing-kd: expected a finite number > 0, got inf"),
        (["--homing-speed", "0"], r"--homing-speed: expected a finite number > 0, got 0"),
        (["--homing-min-duration", "-1"], r"--homing-min-duration: expected a finite number > 0"),
        (["--homing-q-tol", "0"], r"--homing-q-tol: expected a finite number > 0, got 0"),
        (["--homing-v-tol", "-0.1"], r"--homing-v-tol: expected a finite number > 0"),
        (["--homing-settle", "0"], r"--homing-settle: expected a finite number > 0, got 0"),
        (["--homing-timeout", "nan"], r"--homing-timeout: expected a finite number > 0"),
        (["--homing-integral", "-1"], r"--homing-integral: expected a finite number >= 0"),
        (["--collision-torque", "20"], r"--collision-torque: expected --collision-force too"),
        (["--collision-force", "20"], r"--collision-force: expected --collision-torque too"),
        (["--collision-torque", "20", "--collision-force", "1,2"],
         r"--collision-force: expected 1 or 6 values, got 2"),
        (["--collision-torque", "0", "--collision-force", "20"],
         r"--collision-torque: expected a finite number > 0, got 0"),
    ],
)  # fmt: skip
def test_a_bad_value_is_one_line_naming_its_flag(
    session_dir: Path,
    fake_franka: dict[str, Any],
    capsys: pytest.CaptureFixture[str],
    flags: list[str],
    message: str,
) -> None:
    before = snapshot(session_dir)
    assert run(session_dir, *flags) == 1
    err = capsys.readouterr().err
    assert re.search(rf"^twolink-ilc session: error: {message}", err, re.M), err
    assert "host" not in fake_franka  # refused before the robot was contacted
    assert snapshot(session_dir) == before


def test_a_value_that_is_not_a_number_is_refused_by_the_parser(
    session_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        run(session_dir, "--homing-kp", "stiff")
    assert exc.value.code == 2
    assert re.search(r"--homing-kp: expected numbers separated by commas, got 'stiff'",
                     capsys.readouterr().err)  # fmt: skip
