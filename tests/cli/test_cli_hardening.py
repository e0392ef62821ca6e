"""Hostile options of ``twolink-ilc run`` and ``sweep``: each refused up front, in one line that
names the flag (issue 14, "CLI")."""

from __future__ import annotations

import os
import tracemalloc
from pathlib import Path
from typing import Any

import pytest

from twolink_pin.cli import main
from twolink_pin.exceptions import InputError
from twolink_pin.experiments.experiment import Experiment
from twolink_pin.experiments.memory_budget import (
    format_size,
    machine_memory,
    memory_budget,
    parse_size,
    run_bytes,
)
from twolink_pin.experiments.setup import ILCSetup, LawSpec

BUDGET = "(TWOLINK_ILC_MEMORY_BUDGET=8G; set TWOLINK_ILC_MEMORY_BUDGET, e.g. to 16G, to change it)"


@pytest.fixture(autouse=True)
def _nothing_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every case here is refused before a reference is built or a run starts, with a budget
    that does not depend on the machine."""

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("computed before the options were checked")

    monkeypatch.setenv("TWOLINK_ILC_MEMORY_BUDGET", "8G")
    monkeypatch.setattr(ILCSetup, "run", refuse)
    monkeypatch.setattr(Experiment, "run", refuse)
    import twolink_pin.experiments.sweeps

    monkeypatch.setattr(twolink_pin.experiments.sweeps, "sweep", refuse)


def _error(capsys: pytest.CaptureFixture[str], argv: list[str], tmp_path: Path) -> str:
    if argv[0] == "sweep":
        argv = [*argv, "--no-progress"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err  # one line, no traceback, no warning
    return err.rstrip("\n")


SIZES = [
    (["run", "--law", "pd", "--dt", "1e-7"],
     "twolink-ilc run: error: --dt: a run of N = --horizon / --dt = 8 s / 1e-07 s = 8e+07 "
     "samples on 2 joints, 10 trials of law 'pd', needs about 125 GiB, over the memory budget "
     f"of 8 GiB {BUDGET}; at most about 5,113,056 samples fit: raise --dt or shorten --horizon "
     "(or lower --trials)"),
    (["run", "--law", "pd", "--dt", "1e-300"],
     "twolink-ilc run: error: --dt: a run of N = --horizon / --dt = 8 s / 1e-300 s = 8e+300 "
     "samples on 2 joints, 10 trials of law 'pd', needs about 1.34e+304 bytes, over the memory "
     f"budget of 8 GiB {BUDGET}; at most about 5,113,056 samples fit: raise --dt or shorten "
     "--horizon (or lower --trials)"),
    (["run", "--law", "pd", "--horizon", "1e300"],
     "twolink-ilc run: error: --horizon: a run of N = --horizon / --dt = 1e+300 s / 0.001 s = "
     "1e+303 samples on 2 joints, 10 trials of law 'pd', needs about 1.68e+306 bytes, over the "
     f"memory budget of 8 GiB {BUDGET}; at most about 5,113,056 samples fit: raise --dt or "
     "shorten --horizon (or lower --trials)"),
    (["run", "--law", "pd", "--horizon", "1e300", "--dt", "1e-300"],
     "twolink-ilc run: error: --dt: --horizon / --dt = 1e+300 s / 1e-300 s is not a finite "
     "number of samples; raise --dt or shorten --horizon"),
    (["run", "--law", "model-based", "--trials", "100000"],
     "twolink-ilc run: error: --trials: a run of N = --horizon / --dt = 8 s / 0.001 s = 8,000 "
     "samples on 2 joints, 100000 trials of law 'model-based', needs about 95.4 GiB, over the "
     f"memory budget of 8 GiB {BUDGET}; at most about 8,372 trials fit: lower --trials (or "
     "raise --dt, or shorten --horizon)"),
    (["sweep", "--samples", "1000000000", "--workers", "2"],
     "twolink-ilc sweep: error: --samples: 2,000,000,000 runs (2 laws) of 10 trials each, kept "
     f"for the summary, needs about 17.1 TiB, over the memory budget of 8 GiB {BUDGET}; at most "
     "about 879,682 runs fit: lower --samples or --trials"),
    (["sweep", "--workers", "4", "--dt", "1e-5", "--horizon", "10"],
     "twolink-ilc sweep: error: --workers: a sweep of 4 workers each running N = 1,000,000 "
     "samples on 2 joints (3.18 GiB per worker and run) needs about 12.7 GiB, over the memory "
     "budget of "
     f"8 GiB {BUDGET}; use fewer --workers, or shorter runs (--dt, --horizon, --trials)"),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "line"), SIZES)
def test_sizes_that_cannot_fit_are_refused_with_the_estimate_and_the_flag(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    argv: list[str],
    line: str,
) -> None:
    def no_reference(*args: object, **kwargs: object) -> None:
        raise AssertionError("the reference was built before the size was checked")

    monkeypatch.setattr(ILCSetup, "make_reference", no_reference)
    assert _error(capsys, argv, tmp_path) == line


LAW_OPTIONS = [
    (["run", "--law", "p", "--lead", "100000000"],
     "twolink-ilc run: error: --lead: expected fewer samples than a trial's N = 8000 (--horizon "
     "8 s / --dt 0.001 s), got 100000000: the error it reads lies past the trial's end, so "
     "nothing would be learned"),
    (["run", "--law", "pd", "--lead", "-1"],
     "twolink-ilc run: error: --lead: expected an integer >= 0, got -1"),
    (["run", "--law", "p", "--q-order", "100"],
     "twolink-ilc run: error: --q-order: an order-100 Q-filter at --q-cutoff 2 Hz and --dt "
     "0.001 s over 8000 samples cannot be used (orders above 20 are not tried); expected at "
     "most 4 here, or --q-cutoff 0 for none"),
    (["run", "--law", "p", "--q-order", "5"],
     "twolink-ilc run: error: --q-order: an order-5 Q-filter at --q-cutoff 2 Hz and --dt 0.001 "
     "s over 8000 samples cannot be used (it is numerically broken: it passes a constant 1 as "
     "0.25 at worst); expected at most 4 here, or --q-cutoff 0 for none"),
    (["run", "--law", "pd", "--q-order", "3", "--dt", "0.004", "--horizon", "0.05"],
     "twolink-ilc run: error: --q-order: an order-3 Q-filter at --q-cutoff 2 Hz and --dt 0.004 "
     "s over 12 samples cannot be used (plant.n_samples: expected more than 12 samples for an "
     "order-3 zero-phase filter, got 12); expected at most 2 here, or --q-cutoff 0 for none"),
    (["run", "--law", "pd", "--q-order", "0"],
     "twolink-ilc run: error: --q-order: expected an integer >= 1, got 0"),
    (["run", "--law", "d", "--gain", "1e308"],
     "twolink-ilc run: error: --gain: 1e+308 times the feedback gains (kd up to 5) overflows "
     "for law 'd'; expected a gain below 3.6e+307"),
    (["sweep", "--laws", "model-based,pd", "--gain", "1e308"],
     "twolink-ilc sweep: error: --gain: 1e+308 times the feedback gains (kp up to 50) "
     "overflows for law 'pd'; expected a gain below 3.6e+306"),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "line"), LAW_OPTIONS)
def test_law_options_are_checked_against_the_experiment(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], line: str
) -> None:
    assert _error(capsys, argv, tmp_path) == line


def test_a_law_that_ignores_an_option_is_not_refused_for_it() -> None:
    from twolink_pin.cli._law_options import check_law_options

    setup = ILCSetup(law=LawSpec("model-based", lead=10**8, q_order=100), horizon=1.0, dt=4e-3)
    check_law_options(setup, setup.feedback_gains(setup.model_arm()), ["model-based"])


RANGES = [
    (["--payload", "-1"],
     "twolink-ilc sweep: error: --payload: the range's min -1 gives no valid true arm (payload: "
     "expected a value >= 0, got -1); every run drawn there would fail"),
    (["--m1", "0:1.2"],
     "twolink-ilc sweep: error: --m1: the range's min 0 gives no valid true arm (m1: expected "
     "a value > 0, got 0); every run drawn there would fail"),
    (["--m2", "1:1e309"],
     "twolink-ilc sweep: error: --m2: expected MIN:MAX numbers, got '1:1e309'"),
    (["--vary", "l2=0.3:-0.1"],
     "twolink-ilc sweep: error: --vary: l2: expected MIN <= MAX, got '0.3:-0.1' (0.3 > -0.1)"),
    (["--vary", "l2=-0.3:0.3"],
     "twolink-ilc sweep: error: --vary l2: the range's min -0.3 gives no valid true arm (l2: "
     "expected a value > 0, got -0.3); every run drawn there would fail"),
]  # fmt: skip


@pytest.mark.parametrize(("ranges", "line"), RANGES)
def test_ranges_are_checked_at_both_ends_before_the_first_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], ranges: list[str], line: str
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.json").write_text("{}\n")  # an earlier sweep's: left alone
    argv = ["sweep", "--laws", "pd", "--samples", "2", *ranges]
    assert _error(capsys, argv, tmp_path) == line
    assert sorted(p.name for p in out.iterdir()) == ["sweep.json"]
    assert (out / "sweep.json").read_text() == "{}\n"


def test_an_html_target_that_cannot_be_written_is_refused_before_computing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fifo = tmp_path / "pipe.html"
    os.mkfifo(fifo)
    assert _error(capsys, ["run", "--law", "pd", "--html", str(fifo)], tmp_path) == (
        f"twolink-ilc run: error: --html: expected a regular file, got {str(fifo)!r}, which is "
        "not one (a device, a pipe or a socket would be replaced)"
    )
    assert fifo.exists() and not fifo.is_file()  # not replaced
    if not Path("/proc/self").exists():  # pragma: no cover - Linux only
        return
    expected = (
        "twolink-ilc run: error: --html: cannot write files in '/proc': No such file or directory"
        if os.geteuid() == 0
        else "twolink-ilc run: error: --html: the directory '/proc' is not writable"
    )
    assert _error(capsys, ["run", "--law", "pd", "--html", "/proc/x.html"], tmp_path) == expected


def test_a_bad_budget_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("TWOLINK_ILC_MEMORY_BUDGET", "lots")
    assert _error(capsys, ["run", "--law", "pd"], tmp_path) == (
        "twolink-ilc run: error: TWOLINK_ILC_MEMORY_BUDGET: expected a size in bytes, e.g. 8G "
        "or 500M (K, M, G, T: powers of 1024), got 'lots'"
    )


# ------------------------------------------------------------------ the estimate and the budget
@pytest.mark.parametrize(
    ("text", "size"),
    [("8G", 8 * 2**30), ("500M", 500 * 2**20), ("1.5GiB", int(1.5 * 2**30)), ("123", 123),
     ("2tb", 2 * 2**40), (" 64k ", 64 * 2**10)],
)  # fmt: skip
def test_parse_size(text: str, size: int) -> None:
    assert parse_size(text) == size


@pytest.mark.parametrize("text", ["", "lots", "-1G", "nanG", "0", "infG", "8X"])
def test_bad_sizes_are_refused(text: str) -> None:
    with pytest.raises(InputError, match="TWOLINK_ILC_MEMORY_BUDGET: expected a size in bytes"):
        parse_size(text)


def test_format_size_and_the_default_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    assert format_size(1.5 * 2**30) == "1.5 GiB" and format_size(512) == "512 bytes"
    assert format_size(1e300) == "1e+300 bytes" and format_size(float("inf")) == (
        "an unbounded amount"
    )
    monkeypatch.delenv("TWOLINK_ILC_MEMORY_BUDGET")
    total = machine_memory()
    assert total is not None and total > 2**28
    budget, source = memory_budget()
    assert budget == total // 2 and source == f"half of this machine's {format_size(total)}"


@pytest.mark.parametrize("law", ["pd", "model-based", "norm-optimal"])
def test_the_estimate_bounds_the_measured_peak(law: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.undo()  # runs for real here
    setup = ILCSetup(law=LawSpec(law), horizon=3.0, dt=1e-3, trials=3, tol=1e-12)
    setup.run()  # compile and cache outside the measurement
    tracemalloc.start()
    try:
        setup.run()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    estimate = run_bytes(setup.n_samples, 2, setup.trials, law)
    assert peak <= estimate <= 4 * peak


def test_the_library_refuses_what_cannot_fit(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(InputError, match=r"^dt: a run of N = horizon / dt = 8 s / 1e-07 s") as info:
        ILCSetup(dt=1e-7).check_size(2)
    assert info.value.argument == "dt"
    monkeypatch.undo()
    monkeypatch.setenv("TWOLINK_ILC_MEMORY_BUDGET", "1M")
    with pytest.raises(InputError, match=r"^trials: a run of N = horizon / dt = 8 s / 0.001 s"):
        ILCSetup(trials=100).build()  # build() checks before it allocates
    with pytest.raises(
        InputError, match=r"dt: horizon / dt = 1e\+300 s / 1e-300 s is not a finite"
    ):
        ILCSetup(horizon=1e300, dt=1e-300)
    with pytest.raises(InputError, match=r"horizon: expected a finite number \[s\], got inf"):
        ILCSetup(horizon=float("inf"))


ARMS_AND_GAINS = [
    (["run", "--law", "pd", "--true", "m1=-1"],
     "twolink-ilc run: error: --true: m1: expected a value > 0, got -1"),
    (["run", "--law", "pd", "--model", "m1=0"],
     "twolink-ilc run: error: --model: m1: expected a value > 0, got 0"),
    (["run", "--law", "pd", "--fb-wn", "1e308"],
     "twolink-ilc run: error: --fb-wn: wn: expected a natural frequency up to 1e+06 rad/s, "
     "got 1e+308"),
    (["run", "--law", "pd", "--fb-zeta", "1e308"],
     "twolink-ilc run: error: --fb-zeta: the PD gains designed with --fb-wn 10 rad/s and "
     "--fb-zeta 1e+308 are not finite (kp [23.999999999999996, 3.0], kd [inf, inf]); expected "
     "a smaller --fb-zeta"),
    (["sweep", "--laws", "pd", "--vary", "m1=0.5:1e308"],
     "twolink-ilc sweep: error: --vary m1: the range's max 1e+308 gives no valid true arm (mass "
     "matrix is ill-conditioned at the neutral configuration: condition number 1e+308 (at most "
     "1e+12); eigenvalues 0.03 to 3e+306 [kg m^2] (weakest direction 'joint2' +1.00); every "
     "joint moves inertia, from 0.03 ('joint2') to 3e+306 ('joint1') [kg m^2]: bring the "
     "masses, lengths and inertias to closer scales); every run drawn there would fail"),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "line"), ARMS_AND_GAINS)
def test_arms_and_designed_gains_that_cannot_be_built_name_their_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], line: str
) -> None:
    assert _error(capsys, argv, tmp_path) == line


class _Accepted(Exception):
    """Raised in place of a run: the options passed every check."""


#: hostile values per flag (the arm's own ``g=1e308`` and ``damping=1e308`` are the URDF
#: loader's to refuse and are left out here)
HOSTILE = {
    "--trials": ["0", "-5", "99999999999999999999"], "--tol": ["0", "nan", "-1", "1e308"],
    "--dt": ["0", "-1", "nan", "inf", "1e308", "0.3", "1e-300"],
    "--horizon": ["0", "nan", "inf", "0.004", "1e-300", "1e300"],
    "--fb-kp": ["inf", "nan", "-1", "1e308", "1,2,3"], "--fb-kd": ["1e308", "nan"],
    "--fb-wn": ["0", "inf", "1e308"], "--fb-zeta": ["0", "1e308"],
    "--gain": ["-1", "nan", "inf", "1e308"], "--kp": ["1e308", "nan"], "--kd": ["1e308"],
    "--q-cutoff": ["-1", "nan", "inf", "1e308", "124"], "--q-order": ["0", "5", "10**20"],
    "--lead": ["-1", "49", "50", "99999999999999999999"],
    "--r-weight": ["0", "-1", "inf", "1e308"], "--q-start": ["nan", "1e308", "1,2,3"],
    "--q-goal": ["inf", "100"], "--true": ["m1=-1", "m1=nan", "m1=1e308", "payload=1e308", "m1"],
    "--model": ["m1=0", "l1=1e308"], "--reference-file": ["/nonexistent", "/tmp"],
}  # fmt: skip


def _fuzz_cases(n: int = 60, seed: int = 14) -> list[list[str]]:
    import numpy as np

    rng = np.random.default_rng(seed)
    flags = sorted(HOSTILE)
    cases = []
    for _ in range(n):
        law = str(rng.choice(["p", "d", "pd", "norm-optimal", "model-based"]))
        picked = rng.choice(flags, size=int(rng.integers(1, 3)), replace=False)
        argv = ["run", "--law", law, "--horizon", "0.2", "--dt", "0.004"]
        for flag in picked:
            argv.append(
                f"{flag}={rng.choice(HOSTILE[str(flag)]).replace('10**20', '1' + '0' * 20)}"
            )
        cases.append(argv)
    return cases


@pytest.mark.parametrize("argv", _fuzz_cases(), ids=lambda a: " ".join(a[2:3] + a[7:]))
def test_seeded_hostile_options_are_refused_in_one_named_line_or_accepted(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
    argv: list[str],
) -> None:  # fmt: skip
    import warnings

    def accepted(*args: object, **kwargs: object) -> None:
        raise _Accepted

    monkeypatch.setattr(Experiment, "run", accepted)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            rc = main([*argv, "--out", str(tmp_path / "out")])
        except _Accepted:
            return
    err = capsys.readouterr().err.strip().splitlines()
    assert not caught, [str(w.message) for w in caught]
    assert rc == 1 and len(err) == 1, err
    assert err[0].startswith("twolink-ilc run: error: --"), err[0]


# -- issue 19: the set-up's and the law's arguments, typed, each naming itself ----------------

SETUP_CALLS = [
    (lambda: ILCSetup(horizon=float("nan")), "horizon", r"^horizon: expected a finite number"),
    (lambda: ILCSetup(wn=1e308), "wn", r"^wn: expected a natural frequency up to 1e\+06 rad/s"),
    (lambda: ILCSetup(feedback="no"), "feedback", r"^feedback: expected True or False, got 'no'"),
    (lambda: ILCSetup(law=3), "law", r"^law: expected a LawSpec or a law name, got 3"),
    (lambda: ILCSetup(dt=1e-9, horizon=100).make_reference(), "dt",
     r"^dt: a run of N = horizon / dt = 100 s / 1e-09 s = 1e\+11 samples"),
    (lambda: ILCSetup(horizon=1e300).make_reference(), "horizon",
     r"^horizon: a run of N = horizon / dt = 1e\+300 s"),
    (lambda: LawSpec("p", gain="x"), "gain", r"^gain: expected a finite number >= 0, got 'x'"),
    (lambda: LawSpec("p", q_cutoff="x"), "q_cutoff", r"^q_cutoff: expected >= 0 \[Hz\], got 'x'"),
    (lambda: LawSpec("model-based", r_weight="x"), "r_weight",
     r"^r_weight: expected a finite number > 0, got 'x'"),
    (lambda: LawSpec("pd", kd=[1.0]), "kd", r"^kd: expected a finite number >= 0, got \[1\.0\]"),
    (lambda: LawSpec("pd", gain=True), "gain", r"^gain: expected a finite number >= 0, got True"),
    (lambda: LawSpec("model-based-constrained", u_max="5"), "u_max",
     r"^u_max: expected finite numbers > 0 \[N m\], got '5'"),
    (lambda: LawSpec("model-based-task", task_model="x"), "task_model",
     r"^task_model: expected 'auto', 'elastic' or 'rigid', got 'x'"),
    (lambda: LawSpec("model-based", task_model="rigid"), "task_model",
     r"^task_model: only the law 'model-based-task' takes a model choice, got law 'model-based'"),
]  # fmt: skip


@pytest.mark.parametrize(("call", "argument", "message"), SETUP_CALLS)
def test_setup_and_law_arguments_are_typed_and_named(
    call: Any, argument: str, message: str
) -> None:
    with pytest.raises(InputError, match=message) as info:
        call()
    assert info.value.argument == argument
