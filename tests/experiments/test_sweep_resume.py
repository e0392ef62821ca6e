"""A sweep's journal, ``resume=True``, its output set and its memory check (library level)."""

from __future__ import annotations

import json
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from twolink_pin.exceptions import InputError
from twolink_pin.experiments.setup import ILCSetup, LawSpec
from twolink_pin.experiments.sweep_journal import MAGIC, Journal
from twolink_pin.experiments.sweep_outputs import (
    clean_temporaries,
    clear_outputs,
    sweep_lock,
    write_outputs,
)
from twolink_pin.experiments.sweeps import SweepResult, sweep

#: 0.4 s at 4 ms, 2 trials: a run takes a few milliseconds
TINY = ILCSetup(horizon=0.4, dt=4e-3, trials=2, tol=1e-4)
RANGES = {"m1": (1.0, 1.5), "payload": (0.0, 0.2)}
LAWS = [LawSpec("pd"), LawSpec("p")]


class _Counting(ThreadPoolExecutor):
    """A thread pool that counts submissions and the most runs in flight at once."""

    def __init__(self) -> None:
        super().__init__(2)
        self.submitted = 0
        self.in_flight = 0
        self.most = 0
        self._lock = threading.Lock()

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def]
        with self._lock:
            self.submitted += 1
            self.in_flight += 1
            self.most = max(self.most, self.in_flight)
        future: Future[Any] = super().submit(fn, *args, **kwargs)
        future.add_done_callback(self._done)
        return future

    def _done(self, _: Future[Any]) -> None:
        with self._lock:
            self.in_flight -= 1


def _run(journal: Path | None, resume: bool = False, **kw: Any) -> tuple[SweepResult, _Counting]:
    pool = _Counting()
    with pool:
        args: dict[str, Any] = {"samples": 3, "seed": 5, "laws": LAWS} | kw
        res = sweep(TINY, RANGES, executor=pool, progress=False, journal=journal, resume=resume,
                    **args)  # fmt: skip
    return res, pool


def _comparable(res: SweepResult) -> dict[str, Any]:
    """sweep.json's content without the wall times."""
    data = json.loads(json.dumps(res.to_dict()))
    for outcome in data["outcomes"]:
        outcome.pop("wall_time_s")
    return data  # type: ignore[no-any-return]


@pytest.fixture(scope="module")
def reference() -> dict[str, Any]:
    return _comparable(_run(None)[0])


def test_journal_has_a_header_naming_the_sweep_then_one_line_per_run(tmp_path: Path) -> None:
    journal = tmp_path / "runs.jsonl"
    _run(journal)
    head, *runs = [json.loads(line) for line in journal.read_text().splitlines()]
    assert head["journal"] == MAGIC and head["format"] == 1
    assert head["sweep"]["samples"] == 3 and head["sweep"]["seed"] == 5
    assert head["sweep"]["ranges"] == {"m1": [1.0, 1.5], "payload": [0.0, 0.2]}
    assert list(head["sweep"]["laws"]) == ["pd", "p"]
    assert len(runs) == 6 and all(run["seed"] == 5 for run in runs)
    assert {(run["law"], run["index"]) for run in runs} == {
        (law, i) for law in ("pd", "p") for i in range(3)
    }


def test_resume_runs_only_the_missing_runs_and_gives_the_same_result(
    tmp_path: Path, reference: dict[str, Any]
) -> None:
    journal = tmp_path / "runs.jsonl"
    _run(journal)
    lines = journal.read_text().splitlines()
    # a stopped sweep: two runs in, the third cut short mid-line by the kill
    journal.write_text("\n".join(lines[:3]) + "\n" + lines[3][: len(lines[3]) // 2])
    res, pool = _run(journal, resume=True)
    assert pool.submitted == 4 and res.resumed == 2  # 6 runs, 2 kept
    assert _comparable(res) == reference
    rewritten = [json.loads(line) for line in journal.read_text().splitlines()]
    assert len(rewritten) == 7  # header + 6 whole lines
    again, pool = _run(journal, resume=True)
    assert pool.submitted == 0 and _comparable(again) == reference


def test_failed_runs_and_runs_off_the_draw_run_again(
    tmp_path: Path, reference: dict[str, Any]
) -> None:
    journal = tmp_path / "runs.jsonl"
    _run(journal)
    head, *runs = journal.read_text().splitlines()
    failed = json.loads(runs[0]) | {"status": "failed", "error": "BrokenProcessPool()"}
    moved = json.loads(runs[1])
    moved["params"] = {k: v + 0.01 for k, v in moved["params"].items()}
    journal.write_text("\n".join([head, json.dumps(failed), json.dumps(moved), *runs[2:]]) + "\n")
    res, pool = _run(journal, resume=True)
    assert pool.submitted == 2
    assert _comparable(res) == reference


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"samples": 4}, r"samples: 3 in the journal, 4 now"),
        ({"seed": 6}, r"seed: 5 in the journal, 6 now"),
        ({"laws": [LawSpec("pd", q_cutoff=3.0)]}, r"laws.p: gone; laws.pd.q_cutoff: 2.0 in the"),
    ],
)
def test_resume_of_another_sweep_is_refused_saying_what_differs(
    tmp_path: Path, change: dict[str, Any], message: str
) -> None:
    journal = tmp_path / "runs.jsonl"
    _run(journal)
    before = journal.read_text()
    with pytest.raises(InputError, match=r"resume: '.*runs.jsonl' is the journal of another "
                       r"sweep \(" + message) as info:  # fmt: skip
        _run(journal, resume=True, **change)
    assert info.value.argument == "resume"
    assert journal.read_text() == before  # untouched


def test_resume_refuses_a_file_that_is_not_a_journal_and_needs_a_journal(tmp_path: Path) -> None:
    old = tmp_path / "runs.jsonl"
    old.write_text('{"law": "pd", "index": 0}\n')  # an old journal: runs only, no header
    with pytest.raises(
        InputError, match=r"resume: .* is not a sweep journal \(no 'twolink-ilc sweep' header"
    ):
        _run(old, resume=True)
    with pytest.raises(InputError, match="resume: expected a journal to resume from"):
        _run(None, resume=True)
    _, pool = _run(tmp_path / "none.jsonl", resume=True)  # no file yet: a new journal
    assert pool.submitted == 6 and (tmp_path / "none.jsonl").exists()


def test_at_most_two_runs_per_worker_are_in_flight() -> None:
    _, pool = _run(None, samples=12, laws=["pd"])
    assert pool.submitted == 12 and pool.most <= 4


def test_a_sweep_too_large_for_memory_is_refused_before_any_run(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("TWOLINK_ILC_MEMORY_BUDGET", "1M")
    with pytest.raises(InputError, match=r"samples: 2,000 runs \(2 laws\) of 2 trials each, kept "
                       r"for the summary, needs about 12 MiB, over the memory budget of 1 MiB "
                       r"\(TWOLINK_ILC_MEMORY_BUDGET=1M;") as info:  # fmt: skip
        _run(None, samples=1000)
    assert info.value.argument == "samples"


def test_outputs_are_one_set_written_json_last(tmp_path: Path) -> None:
    res, _ = _run(None)
    order: list[str] = []
    import twolink_pin._io as io_module

    real = io_module.os.replace

    def replace(src: Any, dst: Any) -> None:
        order.append(Path(dst).name)
        real(src, dst)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(io_module.os, "replace", replace)
        write_outputs(res, tmp_path)
    assert order == ["table.txt", "sweep.png", "sweep.json"]
    stray = [tmp_path / ".sweep.json.abc123.tmp", tmp_path / ".runs.jsonl.x.tmp"]
    for path in stray:
        path.write_text("half")
    (tmp_path / ".other.tmp").write_text("not ours")
    assert sorted(clean_temporaries(tmp_path)) == sorted(stray)
    assert (tmp_path / ".other.tmp").exists()
    clear_outputs(tmp_path)
    assert not any((tmp_path / n).exists() for n in ("table.txt", "sweep.png", "sweep.json"))


def test_two_sweeps_never_write_into_one_directory(tmp_path: Path) -> None:
    with (
        sweep_lock(tmp_path, "--out"),
        pytest.raises(InputError, match="--out: another sweep is writing into"),
        sweep_lock(tmp_path, "--out"),
    ):
        pass
    with sweep_lock(tmp_path, "--out"):  # released
        pass


def test_journal_lines_are_whole_and_appended(tmp_path: Path) -> None:
    journal = Journal.start(tmp_path / "j.jsonl", {"samples": 1})
    journal.append({"law": "pd", "index": 0, "params": {}, "status": "converged"})
    journal.close()
    journal.close()  # idempotent
    lines = (tmp_path / "j.jsonl").read_text().splitlines()
    assert json.loads(lines[0])["sweep"] == {"samples": 1}
    assert json.loads(lines[1])["law"] == "pd"
