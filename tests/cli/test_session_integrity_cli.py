"""``session verify``, ``rollback`` and ``recover``; ``new`` never deletes trials; ``status``
shows the tolerance; a broken pipe ends quietly."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from twolink_pin.cli import main

REPO = Path(__file__).resolve().parents[2]
NEW = ["--horizon", "0.1", "--dt", "0.002", "--tol", "0.5"]


@pytest.fixture(scope="module")
def two_trials(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("integrity") / "s"
    assert main(["session", "new", str(directory), *NEW]) == 0
    for _ in range(2):
        assert main(["session", "simulate", str(directory), "--true", "m1=1.3"]) == 0
    return directory


@pytest.fixture
def session(two_trials: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "s"
    shutil.copytree(two_trials, copy, symlinks=True)
    return copy


def _err(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err


def test_verify_names_every_damaged_file_and_rollback_drops_them(
    session: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["session", "verify", str(session)]) == 0
    assert "trials 0 to 2 verify (7 files checked)" in capsys.readouterr().out
    (session / "trial_0002" / "aligned.npz").write_bytes(b"edited")
    (session / "trial_0002" / "measured.csv").unlink()
    assert main(["session", "verify", str(session)]) == 1
    captured = capsys.readouterr()
    assert captured.out.splitlines() == [
        f"{session}/trial_0002/aligned.npz does not match its checksum (it changed after it "
        "was committed)",
        f"{session}/trial_0002/measured.csv is missing",
    ]
    assert captured.err.count("\n") == 1
    assert main(["session", "record", str(session), str(session / "trial_0001" / "measured.csv")])
    err = _err(capsys)
    assert "trial_0002/aligned.npz does not match its checksum" in err
    assert f"'twolink-ilc session rollback {session} 1'" in err
    assert main(["session", "rollback", str(session), "0"]) == 0  # 0..0 verify: fine
    assert "back at trial 0 (deleted trials 1 to 2)" in capsys.readouterr().out
    assert main(["session", "verify", str(session)]) == 0
    assert main(["session", "rollback", str(session), "3"]) == 1
    assert "K: expected a trial number from 0 to 0, got 3" in _err(capsys)


def test_rollback_refuses_to_keep_a_damaged_trial(
    session: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (session / "trial_0001" / "next_input.csv").write_text("t\n")
    assert main(["session", "rollback", str(session), "1"]) == 1
    assert "trial_0001/next_input.csv does not match its checksum" in _err(capsys)
    assert sorted(p.name for p in session.iterdir() if p.name.startswith("trial_")) == [
        "trial_0000", "trial_0001", "trial_0002",
    ]  # fmt: skip


def test_new_never_deletes_trials_and_recover_rebuilds_the_manifest(
    session: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    manifest = json.loads((session / "manifest.json").read_text())
    (session / "manifest.json").unlink()
    assert main(["session", "new", str(session), *NEW]) == 1
    err = _err(capsys)
    assert "holds measured trials (2 trials: trial_0001, trial_0002) but no manifest.json" in err
    assert "nothing was deleted" in err and f"'twolink-ilc session recover {session}'" in err
    assert main(["session", "status", str(session)]) == 1
    assert "rebuild it from the trials with 'twolink-ilc session recover" in _err(capsys)
    assert main(["session", "recover", str(session)]) == 0
    assert "manifest rebuilt from trials 0 to 2; next: trial 3" in capsys.readouterr().out
    assert json.loads((session / "manifest.json").read_text())["trials"] == manifest["trials"]
    assert main(["session", "recover", str(session)]) == 1
    assert "its manifest.json is intact, nothing to recover" in _err(capsys)
    # a damaged trial is named; the trials before it can be recovered
    (session / "manifest.json").write_text("{broken")
    (session / "trial_0002" / "aligned.npz").write_bytes(b"edited")
    assert main(["session", "recover", str(session)]) == 1
    err = _err(capsys)
    assert "trial 2 cannot be recovered: its file 'aligned.npz' does not match its checksum" in err
    assert "trials 0 to 1 can be recovered: move trial_0002" in err
    assert list(session.glob("manifest.damaged-*.json"))  # the damaged manifest is kept aside


def test_a_manifest_short_of_its_last_trial_moves_it_aside_and_says_how_to_restore_it(
    session: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    manifest = json.loads((session / "manifest.json").read_text())
    kept = {p.name: p.read_bytes() for p in (session / "trial_0002").iterdir()}
    short = dict(manifest, trials=manifest["trials"][:2])  # as an interrupted commit leaves it
    (session / "manifest.json").write_text(json.dumps(short))
    assert main(["session", "next", str(session), "--out", str(tmp_path / "u.csv")]) == 0
    assert (session / "trial_0002").is_dir()  # a read-only command moves nothing
    assert main(["session", "simulate", str(session)]) == 0  # opens for writing: trial 2 again
    err = _err(capsys)
    (moved,) = (session / ".uncommitted").iterdir()
    assert err == (
        f"twolink-ilc session: note: {session / 'trial_0002'} is not in manifest.json (an "
        f"interrupted commit, or a manifest that lost its last trial): moved it, unchanged, to "
        f"{moved}; to restore it as a trial, move manifest.json away, move it back to "
        f"{session / 'trial_0002'} and run 'twolink-ilc session recover {session}'\n"
    )
    assert {p.name: p.read_bytes() for p in moved.iterdir()} == kept  # byte for byte
    # the way back the note gives (after dropping the trial simulated meanwhile)
    assert main(["session", "rollback", str(session), "1"]) == 0
    (session / "manifest.json").rename(tmp_path / "manifest.json")
    moved.rename(session / "trial_0002")
    assert main(["session", "recover", str(session)]) == 0
    assert "manifest rebuilt from trials 0 to 2" in capsys.readouterr().out
    assert json.loads((session / "manifest.json").read_text())["trials"] == manifest["trials"]


def test_manifest_a_directory_gets_messages_that_agree(
    session: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (session / "manifest.json").unlink()
    (session / "manifest.json").mkdir()
    assert main(["session", "status", str(session)]) == 1
    assert "manifest.json is a directory, not a regular file" in _err(capsys)
    assert main(["session", "new", str(session), *NEW]) == 1
    assert "already holds a session (manifest.json)" in _err(capsys)
    assert main(["session", "recover", str(session)]) == 1
    assert "manifest.json is a directory: move it away, then run recover again" in _err(capsys)


def test_status_shows_the_tolerance_and_convergence(
    session: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["session", "status", str(session), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["tolerance"] == 0.5
    rms = [t["rms_error"] for t in info["trials"]]
    assert info["converged"] == (min(rms) < 0.5)
    assert info["converged_at"] == next((k for k, e in enumerate(rms, 1) if e < 0.5), None)
    assert main(["session", "status", str(session), "--plot", str(tmp_path / "p.png")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[3].startswith("tolerance: rms 5.000e-01 rad; ")
    at = f"converged at trial {info['converged_at']}"
    assert lines[3].endswith(at if info["converged"] else "not converged yet")
    assert info["converged"]  # the tolerance was chosen loose: trial 2 reaches it


def test_a_broken_pipe_ends_quietly(session: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    code = (
        "import sys\n"
        "from twolink_pin.cli import main\n"
        "sys.stdout.close = lambda: None\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "session", "status", str(session)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
    )  # fmt: skip
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader (`| head`) is gone before the first line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert err == ""


def test_a_cold_kernel_cache_gets_one_line_on_a_terminal(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from twolink_pin.sim._kernels import compile_notice

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "empty"))
    assert not compile_notice.kernels_cached()
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main(["run", "--law", "p", "--horizon", "-1"]) == 1
    first, *rest = capsys.readouterr().err.splitlines()
    assert (
        first == "twolink-ilc run: compiling the simulation kernels, once per machine (about 20 s)"
    )
    assert len(rest) == 1 and "--horizon" in rest[0]
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)  # not a terminal: nothing
    assert main(["run", "--law", "p", "--horizon", "-1"]) == 1
    assert "compiling" not in capsys.readouterr().err


def test_paper_locks_its_out_and_no_lock_is_written_through_a_link(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from twolink_pin.experiments.sweep_outputs import sweep_lock

    out = tmp_path / "out"
    out.mkdir()
    with sweep_lock(out, "--out", who="another paper run", name=".paper.lock"):
        assert main(["paper", "--out", str(out), "--quiet", "--no-figures"]) == 1
    err = _err(capsys)
    assert f"--out: another paper run is writing into {str(out)!r}" in err
    assert not (out / "results.json").exists()
    victim = tmp_path / "victim.txt"
    victim.write_text("keep\n")
    (out / ".paper.lock").unlink()
    (out / ".paper.lock").symlink_to(victim)
    assert main(["paper", "--out", str(out), "--quiet", "--no-figures"]) == 1
    assert "cannot be opened without following a link" in _err(capsys)
    assert victim.read_text() == "keep\n"
    session_lock = tmp_path / "s"
    assert main(["session", "new", str(session_lock), *NEW]) == 0
    capsys.readouterr()
    (session_lock / ".lock").unlink()
    (session_lock / ".lock").symlink_to(victim)
    assert main(["session", "simulate", str(session_lock)]) == 1
    assert "its lock file" in _err(capsys) and victim.read_text() == "keep\n"
