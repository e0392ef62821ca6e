"""``twolink-ilc run``: results.json, every law name, the replay, bad options."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from twolink_pin.cli import main

SHORT = ["--horizon", "1.0", "--dt", "0.004", "--quiet"]


#: every (law, plant) pair that runs: the model-based law needs the nonlinear plant
RUNNABLE = [
    (law, plant)
    for plant in ("nonlinear", "linear")
    for law in ("p", "d", "pd", "norm-optimal", "model-based")
    if (law, plant) != ("model-based", "linear")
]


@pytest.mark.parametrize(("law", "plant"), RUNNABLE)
def test_every_law_writes_results_json(tmp_path: Path, law: str, plant: str) -> None:
    out = tmp_path / "out"
    rc = main(["run", "--law", law, "--plant", plant, "--trials", "4", "--out", str(out), *SHORT])
    assert rc == 0
    data = json.loads((out / "results.json").read_text())
    assert data["law"] == law
    assert data["status"] in ("converged", "max_trials")
    assert len(data["rms_error"]) == len(data["max_error"]) == data["trials"] <= 4
    assert all(r <= m for r, m in zip(data["rms_error"], data["max_error"], strict=True))
    params = data["parameters"]
    assert params["plant"] == plant and params["law"]["name"] == law
    assert params["reference"] == ("quintic" if plant == "nonlinear" else "step")
    assert params["n_samples"] == 250


def test_model_based_with_mismatch_learns_and_records_the_parameters(tmp_path: Path) -> None:
    rc = main(["run", "--law", "model-based", "--true", "m1=1.3,m2=1.3,payload=0.2",
               "--trials", "3", "--out", str(tmp_path), *SHORT])  # fmt: skip
    assert rc == 0
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["parameters"]["true_params"] == {"m1": 1.3, "m2": 1.3, "payload": 0.2}
    assert data["parameters"]["model_params"] == {}
    assert data["rms_error"][-1] < data["rms_error"][0] / 10
    assert data["wall_time_per_trial_s"] > 0


def test_html_replay_is_written(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    html = tmp_path / "replay.html"
    rc = main(["run", "--law", "pd", "--trials", "2", "--out", str(tmp_path),
               "--html", str(html), *SHORT])  # fmt: skip
    assert rc == 0
    text = html.read_text()
    assert text.startswith("<!DOCTYPE html>") and "trial 1: rms" in text
    assert "trial 2: rms" in text and "trial 0: rms" not in text  # labels 1-based
    assert "replay:" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--true", "m1=heavy"], "--true: expected key=number items"),
        (["--true", "mass=1"], "true_params: unknown arm parameter 'mass'"),
        (["--true", "m1=-1"], "m1: expected a value > 0"),
        (["--q-cutoff", "400"], "--q-cutoff: 400 Hz is at or above the Nyquist frequency 125"),
        (["--dt", "0.5"], "--q-cutoff: 2 Hz is at or above the Nyquist frequency 1 Hz of --dt 0.5"),
        (["--gain", "nan"], "--gain: expected a finite number >= 0, got nan"),
        (["--kd", "-1"], "--kd: expected a finite number >= 0, got -1"),
        (["--r-weight", "0"], "--r-weight: expected a finite number > 0, got 0"),
        (["--tol", "-1"], "--tol: expected a finite number > 0, got -1"),
        (["--fb-kd", "inf"], "--fb-kd: expected a finite number >= 0, got inf"),
    ],
)
def test_bad_options_exit_1_with_a_reason(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: list[str], message: str
) -> None:
    rc = main(["run", "--law", "pd", "--trials", "2", "--out", str(tmp_path), *SHORT, *option])
    assert rc == 1
    assert message in capsys.readouterr().err


def test_unknown_law_is_an_argparse_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["run", "--law", "ilc-magic"])
    assert info.value.code == 2
    assert "invalid choice: 'ilc-magic'" in capsys.readouterr().err


def _no_run(*args: object, **kwargs: object) -> None:
    raise AssertionError("the experiment ran before the options were checked")


@pytest.mark.parametrize("kind", ["out-file", "html-dir", "tol", "gain"])
def test_options_and_paths_are_checked_before_any_computation(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    kind: str,
) -> None:
    from twolink_pin.experiments.setup import ILCSetup

    monkeypatch.setattr(ILCSetup, "run", _no_run)
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    option, message = {
        "out-file": (["--out", str(a_file)], "--out: expected a directory, got the file"),
        "html-dir": (["--html", str(tmp_path)], "--html: expected a file, got the directory"),
        "tol": (["--tol", "nan"], "--tol: expected a finite number > 0, got nan"),
        "gain": (["--gain", "inf"], "--gain: expected a finite number >= 0, got inf"),
    }[kind]
    argv = ["run", "--law", "pd", "--trials", "2", *SHORT]
    if kind != "out-file":
        argv += ["--out", str(tmp_path / "out")]
    rc = main([*argv, *option])
    assert rc == 1
    assert message in capsys.readouterr().err
    assert a_file.read_text() == "x"


def test_unstable_sampled_pd_is_rejected_up_front_naming_dt_and_fb_kd(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from twolink_pin.experiments.setup import ILCSetup

    monkeypatch.setattr(ILCSetup, "run", _no_run)
    rc = main(["run", "--law", "pd", "--dt", "0.01", "--trials", "2", "--out", str(tmp_path)])
    assert rc == 1
    err = capsys.readouterr().err
    assert "spectral radius" in err and "(--fb-kd, --dt)" in err
    assert len(err.strip().splitlines()) == 1


def test_stability_check_passes_the_default_loop_and_flags_a_large_kd() -> None:
    from twolink_pin.exceptions import InputError
    from twolink_pin.experiments.setup import ILCSetup

    setup = ILCSetup(horizon=1.0)
    true, _ = setup.arms()
    assert 0.9 < setup.check_feedback(true) < 1.0
    assert ILCSetup(horizon=1.0, feedback=False).check_feedback(true) == 0.0
    with pytest.raises(InputError, match=r"dt, kd: the sampled PD feedback .* unstable"):
        ILCSetup(horizon=1.0, kd=(50.0, 20.0)).check_feedback(true)
    # the linear plant's PD loop is continuous (closed before discretising): stable at 10 ms
    linear = ILCSetup(plant="linear", reference="step", horizon=1.0, dt=0.01)
    assert linear.check_feedback(true) < 1.0


def test_a_first_trial_that_diverges_gives_exit_2_and_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from twolink_pin.experiments.setup import ILCSetup

    # bypass the up-front check: the loop at dt = 10 ms is unstable, trial 1 diverges
    monkeypatch.setattr(ILCSetup, "check_feedback", lambda self, arm, *args, **kwargs: 0.0)
    rc = main(["run", "--law", "pd", "--dt", "0.01", "--horizon", "2", "--trials", "2",
               "--out", str(tmp_path), "--quiet"])  # fmt: skip
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "diverged before any trial was recorded" in err[0]
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["status"] == "diverged" and data["trials"] == 0
    assert data["rms_error"] == data["max_error"] == []
    assert data["reduction"] is None and data["best_trial"] is None
    assert data["wall_time_per_trial_s"] is None
    assert data["setup_time_s"] == data["wall_time_s"] > 0


def test_trial_lines_are_1_based_and_the_summary_is_honest(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["run", "--law", "p", "--trials", "3", "--out", str(tmp_path),
               "--horizon", "1.0", "--dt", "0.004"])  # fmt: skip
    assert rc == 0
    captured = capsys.readouterr()
    lines = [ln for ln in captured.err.splitlines() if ln.startswith("trial ")]
    assert [ln.split(":")[0] for ln in lines] == ["trial 1", "trial 2", "trial 3"]
    assert "after 3 trials" in captured.out and "first -> last" in captured.out
    data = json.loads((tmp_path / "results.json").read_text())
    rms = data["rms_error"]
    assert data["reduction"] == pytest.approx(rms[0] / rms[-1])
    assert data["reduction_best"] == pytest.approx(rms[0] / min(rms))
    assert rms[data["best_trial"] - 1] == data["best_rms_error"] == min(rms)
    assert f"best {min(rms):.3e} at trial {data['best_trial']}" in captured.out
    # per-trial time excludes the set-up: intervals between trials are inside the total
    assert 0 < data["setup_time_s"] < data["wall_time_s"]
    assert (
        0 < 2 * data["wall_time_per_trial_s"] <= data["wall_time_s"] - data["setup_time_s"] + 1e-9
    )


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root writes anywhere")
def test_an_unwritable_out_or_html_directory_is_rejected_up_front(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        for option, flag in ((["--out", str(locked)], "--out"),
                             (["--html", str(locked / "r.html")], "--html")):  # fmt: skip
            argv = ["run", "--law", "pd", "--out", str(tmp_path / "o"), *SHORT, *option]
            assert main(argv) == 1
            assert (
                f"{flag}: the directory {str(locked)!r} is not writable" in capsys.readouterr().err
            )
    finally:
        locked.chmod(0o700)


def test_check_out_file_accepts_a_new_file_in_a_new_directory(tmp_path: Path) -> None:
    from twolink_pin.cli._common import check_out_file

    target = tmp_path / "new" / "replay.html"
    assert check_out_file(target) == target and target.parent.is_dir() and not target.exists()
