"""``--effects`` on ``run``, ``sweep`` and ``session simulate``: the true arm carries them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from twolink_pin import InputError
from twolink_pin.cli import main
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.session.setup_config import setup_from_dict, setup_to_dict
from twolink_pin.sim.effects_spec import effects_options, parse_effects

SHORT = ["--horizon", "1.0", "--dt", "0.004", "--quiet", "--trials", "2"]


def _run(tmp_path: Path, name: str, *extra: str) -> dict[str, object]:
    out = tmp_path / name
    assert main(["run", "--law", "model-based", "--out", str(out), *SHORT, *extra]) == 0
    data: dict[str, object] = json.loads((out / "results.json").read_text())
    return data


def test_run_takes_effects_into_the_true_arm_and_records_them(tmp_path: Path) -> None:
    rigid = _run(tmp_path, "rigid")
    rough = _run(tmp_path, "rough", "--effects", "friction=0.2,smoothing=0.2,lag=0.008,delay=1")
    assert "effects" not in rigid["parameters"]  # type: ignore[operator]
    assert rough["parameters"]["effects"] == "friction=0.2,smoothing=0.2,lag=0.008,delay=1"  # type: ignore[index]
    first_rigid, first_rough = rigid["rms_error"][0], rough["rms_error"][0]  # type: ignore[index]
    assert abs(first_rough - first_rigid) > 1e-3 * first_rigid  # the friction shows


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--effects", "lag=-1"], r"--effects: lag.time_constant: expected a scalar"),
        (["--effects", "grip=1"], r"--effects: unknown effect 'grip'"),
        (["--effects", "friction=0.1:0.2:0.3"], r"--effects: friction.coulomb: expected a scal"),
        (["--effects", "delay=1", "--plant", "linear"], r"effects: act on the nonlinear plant"),
        (["--effects", "lag=0.001"], r"--effects: lag.time_constant: expected 0 or >= the RK4"),
    ],
)
def test_bad_effects_exit_1_naming_the_flag_before_any_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    out = tmp_path / "out"
    rc = main(["run", "--law", "pd", "--out", str(out), *SHORT, *args])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1
    assert err.startswith("twolink-ilc run: error: ")
    assert re.search(message, err), err
    assert not (out / "results.json").exists()


def test_sweep_takes_effects(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    args = ["--laws", "pd", "--m1", "1.0:1.2", "--samples", "2", "--workers", "1"]
    args += ["--no-progress", "--out", str(out), "--effects", "friction=0.1", *SHORT[:4]]
    rc = main(["sweep", *args])
    assert rc == 0
    runs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    header, body = runs[0], runs[1:]
    assert header["sweep"]["setup"]["effects"] == "friction=0.1" and len(body) == 2


def test_the_setup_field_is_checked_and_survives_a_session_config() -> None:
    setup = ILCSetup(effects="friction=0.5,delay=1", horizon=0.5, dt=0.005)
    assert effects_options(setup.effects).effects == parse_effects("friction=0.5,delay=1")
    assert effects_options(ILCSetup().effects).effects is None
    again = setup_from_dict(setup_to_dict(setup))
    assert again.effects == setup.effects and setup_to_dict(again) == setup_to_dict(setup)
    with pytest.raises(InputError, match=r"^effects: expected a text such as") as info:
        ILCSetup(effects=0.5)  # type: ignore[arg-type]
    assert info.value.argument == "effects"
    with pytest.raises(InputError, match=r"^effects: unknown effect 'x'"):
        ILCSetup(effects="x=1")


def test_session_simulate_takes_effects(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import numpy as np

    new = ["--horizon", "0.5", "--dt", "0.005"]
    logs = []
    for name, extra in (("a", []), ("b", ["--effects", "friction=0.3,smoothing=0.5"])):
        directory, log = tmp_path / name, tmp_path / f"{name}.npz"
        assert main(["session", "new", str(directory), *new]) == 0
        assert main(["session", "simulate", str(directory), "--log", str(log), *extra]) == 0
        with np.load(log) as data:
            logs.append({k: data[k] for k in data.files})
    plain, rough = logs
    assert plain.keys() == rough.keys()
    assert np.max(np.abs(plain["q"] - rough["q"])) > 1e-4  # the same first trial, with friction
    rc = main(["session", "simulate", str(tmp_path / "a"), "--effects", "lag=x"])
    err = capsys.readouterr().err
    assert rc == 1 and "--effects: lag: expected a number" in err
