"""The pieces of the paper experiment: step metrics, open loop, integral PID, ILC, report."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from twolink_pin import paper
from twolink_pin.exceptions import InputError
from twolink_pin.paper import dtype_gain, plants, report
from twolink_pin.paper import ilc_laws as paper_ilc
from twolink_pin.paper.open_loop import open_loop, paper_bands, settling_hypotheses
from twolink_pin.paper.pid import integral_control
from twolink_pin.paper.step_metrics import (
    settling_time,
    step_metrics,
    step_problem,
    step_response,
)


def test_settling_time_of_a_first_order_lag() -> None:
    t = np.linspace(0.0, 20.0, 20001)
    y = 1.0 - np.exp(-t)
    for band in (0.02, 0.05):
        expected = math.log(1.0 / band)  # |y - 1| = exp(-t) < band
        for norm in ("final", "peak_error", "setpoint"):
            assert settling_time(t, y, 1.0, band, norm) == pytest.approx(expected, abs=2e-3)
    assert step_metrics(t, y, 1.0).settling_time_s == pytest.approx(math.log(50), abs=2e-3)
    assert settling_time(t[:100], y[:100], 1.0) == math.inf  # not settled within the data


def test_settling_time_rejects_bad_arguments() -> None:
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(InputError, match=r"band: expected a fraction in \(0, 1\), got 2"):
        settling_time(t, t, 1.0, band=2)
    with pytest.raises(InputError, match="relative_to: expected one of"):
        settling_time(t, t, 1.0, relative_to="peak")  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"y: expected the shape of t \(11,\), got \(3,\)"):
        settling_time(t, t[:3], 1.0)


def test_step_problem_defaults_to_eq8_and_checks_its_arguments() -> None:
    a, b, c, t = step_problem(None, None, None, 2.0, 0.1)
    np.testing.assert_array_equal(a, paper.A)
    np.testing.assert_array_equal(b, paper.B)
    np.testing.assert_array_equal(c, paper.C)
    assert t.shape == (21,) and t[0] == 0.0 and t[-1] == 2.0 and t[3] == 0.3
    _, b2, _, _ = step_problem(None, paper.B[:, :1], None, 2.0, 0.1)
    assert b2.shape == (4, 1)
    with pytest.raises(InputError, match=r"a: expected shape \(4, 4\), got shape \(4, 3\)"):
        step_problem(np.zeros((4, 3)), None, None, 2.0, 0.1)
    with pytest.raises(InputError, match=r"b: expected shape \(4, N\), got shape \(3, 2\)"):
        step_problem(None, np.zeros((3, 2)), None, 2.0, 0.1)
    with pytest.raises(InputError, match=r"c: expected finite values"):
        step_problem(None, None, np.full((2, 4), np.nan), 2.0, 0.1)
    with pytest.raises(InputError, match=r"t_final: expected a value > 0, got -1"):
        step_problem(None, None, None, -1.0, 0.1)
    with pytest.raises(InputError, match=r"dt: expected a value <= t_final = 2, got 3"):
        step_problem(None, None, None, 2.0, 3.0)


def test_step_response_matches_python_control() -> None:
    import control as ct

    t = np.linspace(0.0, 10.0, 1001)
    ours = step_response(paper.A, paper.B, paper.C, t)
    theirs = ct.step_response(ct.ss(paper.A, paper.B, paper.C, paper.D), T=t, squeeze=False)
    np.testing.assert_allclose(ours, np.moveaxis(theirs.outputs, 2, 0), atol=1e-9)


def test_open_loop_steady_state_errors_reproduce_and_settling_times_do_not() -> None:
    ol = open_loop()
    dc = paper.C @ np.linalg.solve(-paper.A, paper.B)
    for i in range(2):
        for ch in ("diagonal", "both"):
            sse = ol.metrics[ch][i].steady_state_error
            assert abs(sse - paper.OPEN_LOOP_STEADY_STATE_ERROR[i]) < 0.01, (ch, i)
        assert ol.metrics["diagonal"][i].steady_state_value == pytest.approx(dc[i, i])
        assert ol.metrics["diagonal"][i].overshoot_pct > 25  # "high overshoot"
    assert np.all(ol.poles.real < 0)  # "a stable system"
    rows = settling_hypotheses(ol)
    assert len(rows) == 12
    # the documented finding: no single definition gives both of the paper's settling times
    assert not any(r["link1_matches"] and r["link2_matches"] for r in rows)


def test_no_single_band_gives_both_open_loop_settling_times() -> None:
    bands = paper_bands(open_loop())
    for i, link in enumerate(("link1", "link2")):
        assert abs(bands[link]["settling_time_s"] - paper.OPEN_LOOP_SETTLING_TIME_S[i]) < 0.5
        # the band that fits one link misses the other by more than 3 s
        other = paper.OPEN_LOOP_SETTLING_TIME_S[1 - i]
        assert abs(bands[link]["other_link_s"] - other) > 3.0
    assert bands["link1"]["band"] != bands["link2"]["band"]


def test_integral_pid_reproduces_the_paper() -> None:
    pid = integral_control()
    assert pid.stable == {"siso": True, "mimo": True}
    for loop in ("siso", "mimo"):
        for i in range(2):
            m2 = pid.metrics[(loop, 0.02)][i]
            m5 = pid.metrics[(loop, 0.05)][i]
            assert abs(m2.settling_time_s - paper.PID_SETTLING_TIME_S[i]) < 0.5, (loop, i)
            assert m5.settling_time_s < m2.settling_time_s
            assert m2.steady_state_error < 1e-9
            assert m2.overshoot_pct < 1e-6


def test_lifted_plant_simulates_like_the_linear_plant() -> None:
    import ilc

    fast = plants.eq8_plant()
    slow = ilc.LinearPlant(paper.A, paper.B, paper.C, dt=paper.DT_S, N=paper.N_SAMPLES)
    u = np.random.default_rng(7).normal(size=(paper.N_SAMPLES, 2))
    np.testing.assert_allclose(fast.simulate(u), slow.simulate(u), atol=1e-12)
    with pytest.raises(ilc.ShapeError, match="u"):
        fast.simulate(np.zeros((3, 2)))


def test_pinocchio_operating_point_gives_eq8_b() -> None:
    a, b = plants.pinocchio_matrices()
    np.testing.assert_allclose(b, paper.B, atol=0.01)
    assert np.all(np.abs(np.linalg.eigvals(a).real) < 1e-9)  # undamped: eq. 3 has no damping


def test_literal_dtype_converges_to_zero_output() -> None:
    """The fixed point of the D-type with e(t0) = 1 in its derivative is y = 0."""
    import ilc

    spec = next(s for s in paper_ilc.paper_laws() if s.key == "dtype_literal")
    plant = plants.eq8_plant()
    r, u0 = paper_ilc.reference_and_first_input()
    res = ilc.run(
        plant, r, spec.make(plant, 0.1), u0=u0, max_trials=3000, warn_initial=False, stop="max"
    )
    assert not res.converged
    assert np.abs(res.y[-1]).max() < 1e-3
    assert res.max_error[-1] == pytest.approx(1.0, abs=1e-3)


def test_unaligned_dtype_has_unit_spectral_radius() -> None:
    import ilc

    plant = plants.eq8_plant()
    for gain in (0.05, 0.3):
        an = ilc.analyze(plant, ilc.DType(gain, derivative="backward", lead=0))
        assert an.spectral_radius == pytest.approx(1.0, abs=1e-12)
        assert not an.converges


def test_progress_numbers_trials_from_one() -> None:
    """The progress callback counts trials as results.json and the table do: 1, 2, ..., n."""
    spec = next(s for s in paper_ilc.paper_laws() if s.key == "inverse")
    seen: list[tuple[str, int, float]] = []
    run = paper_ilc.run_law(
        plants.eq8_plant(), spec, progress=lambda *a: seen.append(a), label="inv"
    )
    n = run.summary()["trials"]
    assert [k for _, k, _ in seen] == list(range(1, n + 1)) and n == 2
    assert {lbl for lbl, _, _ in seen} == {"inv"}
    assert [e for _, _, e in seen] == run.summary()["max_error"]


def test_run_paper_rejects_bad_options() -> None:
    from twolink_pin.paper.experiment import run_paper

    with pytest.raises(InputError, match="gain"):
        run_paper(gain=float("nan"))
    with pytest.raises(InputError, match=r"dtype_max_trials: expected an integer >= 1, got 0"):
        run_paper(dtype_max_trials=0)


@pytest.mark.slow
def test_default_gain_is_the_gain_table_pick() -> None:
    rows = dtype_gain.gain_table()
    assert dtype_gain.largest_gain_without_blowup(rows) == paper_ilc.DEFAULT_GAIN
    by_gain = {r["gain"]: r for r in rows}
    assert all(r["spectral_radius"] < 1 and not r["monotonic_norm"] < 1 for r in rows)
    assert by_gain[0.15]["peak_over_first"] > 100  # the transient blow-up just above it


def test_write_text_is_atomic(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    dest = tmp_path / "results.json"
    report.write_json(dest, {"a": np.float64(1.5), "b": np.arange(2), "c": math.inf})
    assert json.loads(dest.read_text()) == {"a": 1.5, "b": [0, 1], "c": "inf"}
    umask = os.umask(0)
    os.umask(umask)
    assert dest.stat().st_mode & 0o777 == 0o666 & ~umask  # as open() would, not mkstemp's 0600
    nested = report.write_text(tmp_path / "new" / "table.txt", "x\n")  # directory created
    assert nested.read_text() == "x\n"
    (tmp_path / "new" / "table.txt").unlink()
    (tmp_path / "new").rmdir()

    def interrupted(src: str, dst: str) -> None:
        raise KeyboardInterrupt

    from twolink_pin import _io

    monkeypatch.setattr(_io.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        report.write_json(dest, {"a": 2})
    assert json.loads(dest.read_text())["a"] == 1.5  # the old file, intact
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]  # no temp file left


def test_format_table_wraps_notes() -> None:
    rows = [("q", "1 s", "2 s", "a long note " * 10)]
    text = report.format_table(rows, width=60)
    lines = text.splitlines()
    assert lines[0].startswith("quantity | paper | reproduced | note")
    assert all(len(line) <= 60 for line in lines)
    assert len(lines) > 3
