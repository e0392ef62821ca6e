"""What a Dask task carries (without a cluster): plain values, files by content; and the
``--dask`` option's errors."""

from __future__ import annotations

import sys
from pathlib import Path

import cloudpickle
import pytest

from twolink_pin.cli import main
from twolink_pin.exceptions import InputError
from twolink_pin.experiments.dask_executor import call_with_files, dask_executor, shipped_files
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.experiments.sweeps import run_one
from twolink_pin.model.example_robots import example_robot_urdf


def _task_bytes(setup: ILCSetup) -> int:
    args = (setup, 3)
    return len(cloudpickle.dumps((call_with_files, run_one, shipped_files(args), args, {})))


def test_a_sweep_task_is_its_setup_as_plain_values() -> None:
    paper = ILCSetup(horizon=0.4, dt=4e-3).with_true({"m1": 1.2, "payload": 0.1})
    ur5 = ILCSetup(robot="ur5_robot", horizon=0.4, dt=4e-3).with_true({"payload@tool0": 1.0})
    assert shipped_files((paper, 3)) == {} == shipped_files((ur5, 3))  # found by name
    assert _task_bytes(paper) < 4096 and _task_bytes(ur5) < 4096


def test_a_urdf_given_by_path_travels_with_the_task(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_bytes(example_robot_urdf("ur5_robot").read_bytes())
    setup = ILCSetup(robot=str(urdf), horizon=0.4, dt=4e-3)
    files = shipped_files((setup, 0))
    assert files == {str(urdf): urdf.read_bytes()}
    assert _task_bytes(setup) < len(files[str(urdf)]) + 4096
    nv = call_with_files(lambda s: s.model_arm().nv, files, (setup,), {})
    urdf.unlink()  # a worker where the path holds nothing: the task's copy is used
    seen: list[str] = []

    def robot_and_nv(s: ILCSetup) -> int:
        seen.append(s.robot)
        return int(s.model_arm().nv)

    assert call_with_files(robot_and_nv, files, (setup,), {}) == nv == 6
    assert seen[0] != str(urdf) and Path(seen[0]).read_bytes() == files[str(urdf)]


def test_without_distributed_the_error_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    with (
        pytest.raises(
            InputError,
            match=r"--dask: .*needs the 'distributed' package: pip "
            r"install 'twolink-ilc\[dask\]'",
        ),  # fmt: skip
        dask_executor("local:1"),
    ):
        pass


@pytest.mark.parametrize("spec", ["local:0", "local:x", " "])
def test_a_malformed_dask_option_is_refused(spec: str) -> None:
    with pytest.raises(InputError, match=r"--dask: expected") as info, dask_executor(spec):
        pass
    assert info.value.argument == "--dask"


def test_dask_and_workers_together_are_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "--dask", "local:1", "--workers", "2", "--samples", "1"]) == 1
    assert "--dask: give --dask (a cluster's workers) or --workers (local processes), not both" in (
        capsys.readouterr().err
    )
