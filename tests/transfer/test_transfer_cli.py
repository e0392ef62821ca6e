"""``run --save-transfer``, ``run --u0 transfer:DIR`` and ``session new --from DIR``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from twolink_pin.cli import main

SHORT = ["--horizon", "2.5", "--dt", "0.004", "--quiet"]
TRUE = ["--true", "m2=1.2,payload=0.2"]


@pytest.fixture(scope="module")
def learnt(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("learnt")
    rc = main(["run", "--law", "model-based", *TRUE, "--u0", "model", "--trials", "5",
               "--save-transfer", "--out", str(out), *SHORT])  # fmt: skip
    assert rc == 0 and (out / "transfer_trial.npz").is_file()
    return out


def test_run_starts_a_new_move_from_the_prediction(tmp_path: Path, learnt: Path) -> None:
    common = ["run", "--law", "model-based", *TRUE, "--trials", "1", "--q-goal=-0.3,1.2", *SHORT]
    assert main([*common, "--u0", "model", "--out", str(tmp_path / "m")]) == 0
    assert main([*common, "--u0", f"transfer:{learnt}", "--transfer-params", "links",
                 "--out", str(tmp_path / "t")]) == 0  # fmt: skip
    model = json.loads((tmp_path / "m" / "results.json").read_text())
    transfer = json.loads((tmp_path / "t" / "results.json").read_text())
    assert model["u0_source"] == {"kind": "model"}
    src = transfer["u0_source"]
    assert src["kind"] == "transfer" and src["directories"] == [str(learnt)]
    assert transfer["parameters"]["u0"] == f"transfer:{learnt}"
    assert transfer["rms_error"][0] < model["rms_error"][0] / 3


def test_session_new_from_a_run(
    tmp_path: Path, learnt: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = tmp_path / "s"
    rc = main(["session", "new", str(d), "--from", str(learnt), "--q-goal=-0.3,1.2", *SHORT[:4]])
    assert rc == 0
    capsys.readouterr()
    assert main(["session", "status", str(d), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["u0_source"]["kind"] == "transfer"
    assert main(["session", "status", str(d)]) == 0
    assert f"first input: transfer from {learnt}" in capsys.readouterr().out


def test_bad_transfer_directories_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["run", "--law", "pd", "--u0", f"transfer:{tmp_path}", "--out",
               str(tmp_path / "o"), *SHORT])  # fmt: skip
    assert rc == 1
    assert "--u0: trials:" in capsys.readouterr().err
    rc = main(["run", "--law", "pd", "--u0", "transfer:", "--out", str(tmp_path / "o"), *SHORT])
    assert rc == 1
    assert "expected transfer:DIR" in capsys.readouterr().err


def test_trials_of_another_robot_are_a_one_line_error(
    tmp_path: Path, learnt: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["run", "--law", "pd", "--robot", "ur5_robot", "--u0", f"transfer:{learnt}",
               "--out", str(tmp_path / "o"), *SHORT])  # fmt: skip
    assert rc == 1
    err = capsys.readouterr().err
    assert "--u0: trials[0]: recorded on robot 'paper'" in err and "expected the model arm's" in err
    rc = main(["session", "new", str(tmp_path / "s"), "--robot", "ur5_robot", "--from",
               str(learnt), *SHORT[:4]])  # fmt: skip
    assert rc == 1
    assert "--from: trials[0]: recorded on robot 'paper'" in capsys.readouterr().err


def test_a_session_directory_is_a_source(tmp_path: Path) -> None:
    d = tmp_path / "s"
    assert main(["session", "new", str(d), "--u0", "model", *SHORT[:4]]) == 0
    for _ in range(2):
        assert main(["session", "simulate", str(d), "--true", "m2=1.2"]) == 0
    out = tmp_path / "o"
    rc = main(["run", "--law", "model-based", "--true", "m2=1.2", "--trials", "1",
               "--q-goal=-0.3,1.2", "--u0", f"transfer:{d}", "--out", str(out),
               *SHORT])  # fmt: skip
    assert rc == 0
    src = json.loads((out / "results.json").read_text())["u0_source"]
    assert src["kind"] == "transfer" and src["directories"] == [str(d)]


def test_sweep_and_robustness_refuse_a_transfer_start(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for cmd in (["sweep", "--laws", "pd"], ["robustness", "--laws", "pd"]):
        rc = main([*cmd, "--u0", f"transfer:{tmp_path}", "--out", str(tmp_path / "o")])
        assert rc == 1
        assert "--u0: expected zero or model for" in capsys.readouterr().err


def test_a_saved_model_is_a_source(tmp_path: Path, learnt: Path) -> None:
    from twolink_pin import Arm
    from twolink_pin.transfer import FeedforwardModel, load_trials

    model = FeedforwardModel.fit(Arm.paper(), load_trials([learnt]), "links")
    model.save(tmp_path / "m")
    out = tmp_path / "o"
    rc = main(["run", "--law", "model-based", *TRUE, "--trials", "1", "--q-goal=-0.3,1.2",
               "--u0", f"transfer:{tmp_path / 'm'}", "--out", str(out), *SHORT])  # fmt: skip
    assert rc == 0
    src = json.loads((out / "results.json").read_text())["u0_source"]
    assert src["kind"] == "transfer" and src["parameters"] == ["links"]
