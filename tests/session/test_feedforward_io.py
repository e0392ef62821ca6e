"""twolink_pin.session.feedforward_io: the controller's next-input file, CSV and .npz."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.session.feedforward_io import Feedforward, read_feedforward, write_feedforward

NAMES = ("shoulder_pan_joint", "elbow_joint")


def _ff(N: int = 50) -> Feedforward:
    rng = np.random.default_rng(8)
    t = np.arange(N) * 0.002
    return Feedforward(
        t, rng.normal(size=(N, 2)), rng.normal(size=(N, 2)), rng.normal(size=(N, 2)), NAMES
    )


@pytest.mark.parametrize("fmt", ["csv", "npz"])
def test_round_trip_is_exact_in_both_formats(tmp_path: Path, fmt: str) -> None:
    ff = _ff()
    path = write_feedforward(tmp_path / f"u.{fmt}", ff)
    back = read_feedforward(path)
    assert back.joint_names == NAMES and back.dt == pytest.approx(0.002)
    for name in ("t", "tau_ff", "q_ref", "v_ref"):
        assert np.array_equal(getattr(back, name), getattr(ff, name)), name
    swapped = read_feedforward(path, NAMES[::-1])
    assert np.array_equal(swapped.tau_ff, ff.tau_ff[:, ::-1])
    assert np.array_equal(swapped.v_ref, ff.v_ref[:, ::-1])
    assert [p.name for p in tmp_path.iterdir()] == [f"u.{fmt}"]


def test_csv_header_and_format_flag(tmp_path: Path) -> None:
    path = write_feedforward(tmp_path / "u.csv", _ff())
    header = path.read_text(encoding="utf-8").splitlines()[0]
    assert header == (
        "t,tau_ff:shoulder_pan_joint,tau_ff:elbow_joint,q_ref:shoulder_pan_joint,"
        "q_ref:elbow_joint,v_ref:shoulder_pan_joint,v_ref:elbow_joint"
    )
    npz = write_feedforward(tmp_path / "u.bin", _ff(), format="npz")
    with np.load(npz) as arrays:
        assert sorted(arrays.files) == ["joint_names", "q_ref", "t", "tau_ff", "v_ref"]
        assert arrays["tau_ff"].shape == (50, 2)


def test_bad_files_and_records_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "u.csv"
    path.write_text("t,tau_ff:a,q_ref:a\n0,1,2\n", encoding="utf-8")
    with pytest.raises(TrialLogError, match=r"expected columns v_ref:<joint> for every joint"):
        read_feedforward(path)
    path.write_text("t,tau_ff:a,q_ref:a,v_ref:a\n0,1,2,3\n0,1,2,3\n", encoding="utf-8")
    with pytest.raises(
        TrialLogError, match=r"u\.csv: t: expected increasing times, got t\[1\] <= t\[0\]"
    ):
        read_feedforward(path)
    with pytest.raises(TrialLogError, match=r"missing joints b"):
        read_feedforward(path, ["a", "b"])
    with pytest.raises(InputError, match=r"tau_ff: expected finite values"):
        Feedforward(np.arange(2.0), [[np.nan], [0.0]], np.zeros((2, 1)), np.zeros((2, 1)), ("a",))
    with pytest.raises(InputError, match=r"q_ref: expected shape \(2, 1\), got shape \(2, 2\)"):
        Feedforward(np.arange(2.0), np.zeros((2, 1)), np.zeros((2, 2)), np.zeros((2, 1)), ("a",))
