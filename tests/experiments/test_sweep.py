"""Robustness sweeps: seeded draws, per-law summaries, failures reported, executors agree."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from twolink_pin.exceptions import InputError
from twolink_pin.experiments.setup import ILCSetup, LawSpec
from twolink_pin.experiments.sweeps import Outcome, parse_range, sample_arms, sweep

#: a short set-up: 1 s at 4 ms, 4 trials
SMALL = ILCSetup(horizon=1.0, dt=4e-3, trials=4, tol=1e-4)


def _key(outcomes: list[Outcome]) -> list[tuple[object, ...]]:
    """What must agree between executors (everything but the wall time)."""
    return [
        (o.law, o.index, o.params, o.status, o.rms_error, o.max_error, o.trials_to_tol, o.error)
        for o in outcomes
    ]


def test_draws_are_seeded_sorted_and_inside_the_ranges() -> None:
    ranges = {"payload": (0.0, 0.3), "m1": (1.0, 1.5), "l2": (0.3, 0.3)}
    a = sample_arms(ranges, 50, seed=7)
    assert a == sample_arms(ranges, 50, seed=7)
    assert a != sample_arms(ranges, 50, seed=8)
    assert all(list(p) == ["l2", "m1", "payload"] for p in a)
    assert all(1.0 <= p["m1"] <= 1.5 and 0.0 <= p["payload"] <= 0.3 for p in a)
    assert {p["l2"] for p in a} == {0.3}


@pytest.mark.parametrize(
    ("ranges", "message"),
    [
        ({"m1": (1.5, 1.0)}, r"ranges\['m1'\]: expected min <= max, got min 1.5 > max 1"),
        ({"mass": (1.0, 2.0)}, "ranges: unknown arm parameter 'mass'"),
        ({"m2": (1.0, float("nan"))}, r"ranges\['m2'\]: expected finite \(min, max\)"),
    ],
)
def test_bad_ranges_are_named(ranges: dict[str, tuple[float, float]], message: str) -> None:
    with pytest.raises(InputError, match=message):
        sweep(SMALL, ranges, samples=2, executor=ThreadPoolExecutor(1), progress=False)


def test_parse_range() -> None:
    assert parse_range("1.0:1.5") == (1.0, 1.5)
    assert parse_range("0.2") == (0.2, 0.2)
    with pytest.raises(InputError, match=r"--m1: expected MIN <= MAX, got '2:1'"):
        parse_range("2:1", "m1")
    with pytest.raises(InputError, match="--m2: expected MIN:MAX numbers, got 'a:b'"):
        parse_range("a:b", "m2")
    with pytest.raises(InputError, match="samples: expected an integer >= 1, got 0"):
        sample_arms({"m1": (1.0, 1.1)}, 0)


def test_sweep_summarises_every_law_on_the_same_arms(tmp_path: Path) -> None:
    journal = tmp_path / "runs.jsonl"
    with ThreadPoolExecutor(2) as pool:
        res = sweep(SMALL, {"m1": (1.0, 1.5), "payload": (0.0, 0.3)}, samples=3, seed=1,
                    laws=["model-based", LawSpec("pd", q_cutoff=5.0)], executor=pool,
                    progress=False, journal=journal)  # fmt: skip
    assert [(o.law, o.index) for o in res.outcomes] == [
        (law, i) for law in ("model-based", "pd") for i in range(3)
    ]
    by_law = {law: [o.params for o in res.outcomes if o.law == law] for law in res.laws}
    assert by_law["model-based"] == by_law["pd"]
    summary = res.summary()
    mb = summary["model-based"]
    assert mb["runs"] == 3 and mb["failed"] == 0
    assert 0.0 <= mb["fraction_converged"] <= 1.0
    assert mb["final_rms"]["median"] <= mb["final_rms"]["max"]
    for o in res.outcomes:
        if o.status == "converged":
            assert o.trials_to_tol == len(o.rms_error) and o.rms_error[-1] < SMALL.tol
    # model-based learns faster than pd on every arm of this draw
    assert summary["model-based"]["final_rms"]["max"] < summary["pd"]["final_rms"]["median"]
    assert "model-based" in res.table() and "converged" in res.table()
    data = json.loads(res.to_json(tmp_path / "sweep.json").read_text())
    assert data["summary"] == json.loads(json.dumps(summary))
    assert data["ranges"] == {"m1": [1.0, 1.5], "payload": [0.0, 0.3]} and data["seed"] == 1
    assert res.plot(tmp_path / "sweep.png").read_bytes()[:4] == b"\x89PNG"
    assert len(journal.read_text().splitlines()) == 1 + 6  # the header, then one line per run


def test_a_failing_run_is_reported_with_its_parameters_and_the_others_complete() -> None:
    # m1 <= 0 is not a valid arm: those runs raise ModelError inside the task
    with ThreadPoolExecutor(2) as pool:
        res = sweep(SMALL, {"m1": (-1.0, 1.5)}, samples=6, seed=3, laws=["pd"], executor=pool,
                    progress=False)  # fmt: skip
    failed = res.failures()
    invalid = [o for o in failed if o.params["m1"] <= 0]
    assert invalid and all("m1: expected a value > 0" in str(o.error) for o in invalid)
    # a very light arm (m1 = 0.08) makes the sampled PD loop at 4 ms unstable: refused up front
    assert all("spectral radius" in str(o.error) for o in failed if o.params["m1"] > 0)
    ok = [o for o in res.outcomes if o.status != "failed"]
    assert ok and all(o.params["m1"] > 0 and len(o.rms_error) >= 1 for o in ok)
    assert res.summary()["pd"]["failed"] == len(failed)


def test_default_process_pool_gives_the_same_numbers_as_threads() -> None:
    ranges = {"m2": (1.0, 1.4)}
    local = sweep(SMALL, ranges, samples=2, seed=5, laws=["model-based"], progress=False)
    with ThreadPoolExecutor(1) as pool:
        threads = sweep(SMALL, ranges, samples=2, seed=5, laws=["model-based"], executor=pool,
                        progress=False)  # fmt: skip
    assert _key(local.outcomes) == _key(threads.outcomes)


class _FlakyExecutor(ThreadPoolExecutor):
    """Refuses every second submission, as a broken pool or a lost worker would."""

    def __init__(self) -> None:
        super().__init__(1)
        self.calls = 0

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def]
        self.calls += 1
        if self.calls % 2 == 0:
            raise RuntimeError("worker lost")
        return super().submit(fn, *args, **kwargs)


def test_an_executor_that_fails_tasks_loses_nothing_else(tmp_path: Path) -> None:
    journal = tmp_path / "runs.jsonl"
    with _FlakyExecutor() as pool:
        res = sweep(SMALL, {"m1": (1.0, 1.5)}, samples=4, seed=2, laws=["pd"], executor=pool,
                    progress=False, journal=journal)  # fmt: skip
    assert [o.index for o in res.outcomes] == [0, 1, 2, 3]
    assert [o.status == "failed" for o in res.outcomes] == [False, True, False, True]
    assert all("worker lost" in str(o.error) for o in res.failures())
    assert len(journal.read_text().splitlines()) == 1 + 4  # the header, then one line per run


def test_a_negative_seed_is_named() -> None:
    with pytest.raises(InputError, match="seed: expected an integer >= 0 or None, got -1"):
        sample_arms({"m1": (1.0, 1.1)}, 2, seed=-1)
    with pytest.raises(InputError, match="seed: expected an integer >= 0"):
        sweep(SMALL, {"m1": (1.0, 1.1)}, samples=2, seed=-3, executor=ThreadPoolExecutor(1),
              progress=False)  # fmt: skip


_SCRIPT = """
import sys
{threads}
from twolink_pin import ILCSetup
from twolink_pin.experiments.sweeps import sweep

print("body runs", flush=True)
res = sweep(ILCSetup(trials=2, horizon=0.2, dt=4e-3), {{"m1": (1.0, 1.5)}}, laws=["pd"],
            samples=2, progress=False)
print("failed", len(res.failures()), "runs", len(res.outcomes), flush=True)
"""


def test_default_pool_works_from_a_plain_script_without_a_main_guard(tmp_path: Path) -> None:
    import subprocess
    import sys

    script = tmp_path / "plain.py"
    script.write_text(_SCRIPT.format(threads=""))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("body runs") == 1  # the workers did not re-run the script
    assert "failed 0 runs 2" in done.stdout


def test_without_fork_a_script_without_guard_fails_loudly(tmp_path: Path) -> None:
    import subprocess
    import sys

    # a running thread makes fork unsafe: the pool falls back to forkserver/spawn
    threads = "import threading; threading.Thread(target=__import__('time').sleep, args=(60,), "
    threads += "daemon=True).start()"
    script = tmp_path / "threaded.py"
    script.write_text(_SCRIPT.format(threads=threads))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)  # fmt: skip
    assert done.returncode != 0
    assert 'must do it under `if __name__ == "__main__":`' in done.stderr
    assert "failed 0" not in done.stdout
