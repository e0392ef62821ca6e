"""``twolink-ilc session``: new, next, record, status, replay and simulate through files; bad
input gives one line on stderr, exit status 1, and leaves the session as it was."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pytest

from twolink_pin.cli import main
from twolink_pin.session.feedforward_io import read_feedforward
from twolink_pin.session.learning_session import LearningSession
from twolink_pin.session.stand_in import StandInRobot
from twolink_pin.session.trial_io import read_trial, write_trial

NEW = ["--horizon", "0.5", "--dt", "0.002"]


def _snapshot(directory: Path) -> dict[str, str]:
    return {
        str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.rglob("*"))
        if p.is_file() and p.name not in (".lock", ".verified")  # the lock, a cache
    }


@pytest.fixture
def session_dir(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    directory = tmp_path / "s"
    assert main(["session", "new", str(directory), *NEW]) == 0
    out = capsys.readouterr().out
    assert "robot paper, law model-based, 2 joints, N=250 at dt=0.002 s" in out
    return directory


def test_the_loop_through_the_cli(
    tmp_path: Path, session_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    u = tmp_path / "u.csv"
    assert main(["session", "next", str(session_dir), "--out", str(u)]) == 0
    assert capsys.readouterr().out.startswith("trial 1: wrote")
    ff = read_feedforward(u)
    assert ff.joint_names == ("joint1", "joint2") and ff.tau_ff.shape == (250, 2)
    # a "real" log: the stand-in as another program would run it, from the file next wrote
    with LearningSession.open(session_dir, writable=False) as session:
        robot = StandInRobot.for_session(session, session.setup.with_true({"m1": 1.3}).arms()[0])
    log = robot.run_file(u, tmp_path / "measured.csv", trial=1)
    assert main(["session", "record", str(session_dir), str(log)]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("trial 1: rms ") and " max " in line
    for _ in range(3):
        assert main(["session", "simulate", str(session_dir), "--true", "m1=1.3"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split(":")[0] for ln in lines] == ["trial 2", "trial 3", "trial 4"]

    npz = tmp_path / "u.npz"
    assert main(["session", "next", str(session_dir), "--out", str(npz)]) == 0
    assert "trial 5: wrote" in capsys.readouterr().out
    assert read_feedforward(npz).tau_ff.shape == (250, 2)

    plot = tmp_path / "errors.png"
    assert main(["session", "status", str(session_dir), "--json", "--plot", str(plot)]) == 0
    text = capsys.readouterr().out
    info = json.loads(text[: text.rindex("}") + 1])
    assert info["trials_recorded"] == 4 and info["next_trial"] == 5
    rms = [t["rms_error"] for t in info["trials"]]
    assert rms == sorted(rms, reverse=True) and rms[-1] < rms[0] / 20
    assert info["trials"][1]["files"] == ["aligned.npz", "measured.csv", "next_input.csv"]
    assert plot.stat().st_size > 0
    assert main(["session", "status", str(session_dir)]) == 0
    assert "trials recorded: 4; next: trial 5" in capsys.readouterr().out

    html = tmp_path / "replay.html"
    assert main(["session", "replay", str(session_dir), "--html", str(html)]) == 0
    page = html.read_text()
    assert page.startswith("<!DOCTYPE html>") and "trial 4: rms" in page


def test_simulate_keeps_its_log_and_takes_noise_without_torque(
    tmp_path: Path, session_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "sim.csv"
    args = ["--noise", "position=1e-4,velocity=1e-3", "--seed", "3", "--no-torque"]
    assert main(["session", "simulate", str(session_dir), "--log", str(log), *args]) == 0
    trial = read_trial(log)
    assert trial.tau is None and trial.v is not None and trial.n_samples == 250
    with LearningSession.open(session_dir, writable=False) as session:
        meta = session.store.trial(1).meta
        assert meta["tau_from_log"] is False and meta["v_from_log"] is True
        kept = session.store.read_bytes(1, "measured.csv")
    assert kept == log.read_bytes()  # the session keeps the log as given


def _bad_log(tmp_path: Path, directory: Path) -> Path:
    with LearningSession.open(directory, writable=False) as session:
        trial = StandInRobot.for_session(session).run(session.next_input(), 1)
    q = trial.q.copy()
    q[17, 1] = np.nan
    return write_trial(tmp_path / "nan.csv", type(trial)(trial.t, q, trial.joint_names))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["record", "{dir}", "{nan}"], r"nan\.csv: q:joint2: non-finite value nan at sample 17"),
        (["record", "{dir}", "{u}"], r"u\.csv: unexpected column 'tau_ff:joint1'"),
        (["record", "{dir}", "{tmp}/none.csv"], r"path: .*none\.csv. is missing"),
        (["record", "{tmp}/nowhere", "{u}"], r"is not a session directory"),
        (
            ["new", "{dir}", "--horizon", "0.5"],
            r"already holds a session \(manifest\.json\): continue it with .twolink-ilc session",
        ),
        (["next", "{dir}", "--out", "{tmp}"], r"--out: expected a file, got the directory"),
        (["status", "{dir}", "--plot", "{tmp}/p.txt"], r"--plot: expected a \.png, \.svg or"),
        (["simulate", "{dir}", "--noise", "loud=1"], r"--noise: expected items key=number"),
        (["simulate", "{dir}", "--true", "m1=heavy"], r"--true: expected"),
        (["simulate", "{dir}", "--log", "{tmp}/log.txt"], r"--log: expected a \.csv or \.npz"),
        (["replay", "{dir}", "--html", "{tmp}/r.html"], r"no trial recorded yet"),
    ],
)
def test_bad_input_one_line_exit_1_session_untouched(
    tmp_path: Path,
    session_dir: Path,
    capsys: pytest.CaptureFixture[str],
    args: list[str],
    message: str,
) -> None:
    u = tmp_path / "u.csv"
    assert main(["session", "next", str(session_dir), "--out", str(u)]) == 0
    names = {"dir": session_dir, "tmp": tmp_path, "u": u, "nan": _bad_log(tmp_path, session_dir)}
    capsys.readouterr()
    before = _snapshot(session_dir)
    assert main(["session", *(a.format(**names) for a in args)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("twolink-ilc session: error: ")
    assert re.search(message, err), err
    assert _snapshot(session_dir) == before


def test_a_second_recorder_is_refused(
    tmp_path: Path, session_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with LearningSession.open(session_dir) as session:
        log = StandInRobot.for_session(session).run_file(
            _next(tmp_path, session), tmp_path / "m.csv"
        )
        capsys.readouterr()
        assert main(["session", "record", str(session_dir), str(log)]) == 1
        err = capsys.readouterr().err
        assert "is locked by process" in err and err.count("\n") == 1
        assert session.n_trials == 0
    assert main(["session", "record", str(session_dir), str(log)]) == 0


def _next(tmp_path: Path, session: LearningSession) -> Path:
    from twolink_pin.session.feedforward_io import write_feedforward

    return write_feedforward(tmp_path / "u.csv", session.next_input())
