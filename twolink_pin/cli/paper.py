"""``twolink-ilc paper``: the seed paper's whole experiment, every number beside the paper's.

Writes ``results.json``, ``table.txt`` and the PNG figures into ``--out`` (default
``results/paper/``) and prints the table. The files are written as one set
(:class:`twolink_pin._io.OutputSet`): staged in a hidden ``.paper-staging-*`` directory inside
``--out``, then moved in together, ``results.json`` last, replacing the previous run's set whole
(a figure that ``--no-figures`` no longer writes is removed). A run killed at any point leaves
the previous set intact and never a truncated file; the next run removes (or, if it was killed
while moving the files in, finishes) what it left. A progress line runs on stderr while trials run,
unless ``--quiet`` or stderr is not a terminal. Exit status: 0 on success; 1 with a one-line
reason on stderr when an option value is rejected (``--gain``, ``--max-trials``), ``--out`` is
not a writable directory, or no law reaches the paper's stop rule on eq. 8; 2 on a usage error
(unknown option, non-numeric value), reported by argparse.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from twolink_pin.cli._common import (
    add_out_argument,
    check_count,
    check_number,
    check_out_dir,
    report,
)
from twolink_pin.exceptions import InputError

#: default output directory
DEFAULT_OUT = Path("results") / "paper"

#: the files every run writes besides the figures (``results.json`` is moved in last)
OUTPUTS = ("table.txt", "results.json")


class _ProgressLine:
    """A single self-overwriting status line on a terminal, at most ~10 updates a second."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self._last = 0.0
        self._width = 0

    def __call__(self, label: str, trial: int, max_error: float) -> None:
        now = time.monotonic()
        if now - self._last < 0.1 and trial > 1:
            return
        self._last = now
        text = f"  {label}: trial {trial}, max |e| = {max_error:.3g}"
        self._width = max(self._width, len(text))
        self.stream.write("\r" + text.ljust(self._width))
        self.stream.flush()

    def close(self) -> None:
        if self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()


def add_parser(subparsers: Any) -> None:
    """Register the ``paper`` sub-command on an ``argparse`` sub-parser collection."""
    from twolink_pin.paper.ilc_laws import DEFAULT_GAIN, DTYPE_MAX_TRIALS

    p = subparsers.add_parser(
        "paper",
        help="reproduce the seed paper's experiment: table, results.json, figures",
        description="Run the seed paper's experiment (open loop, integral-only PID, D-type ILC "
        "and the laws that reach its claim, on eq. 8 and on the Pinocchio linearization) and "
        "print every number beside the paper's.",
    )
    add_out_argument(p, DEFAULT_OUT)
    p.add_argument(
        "--gain",
        type=float,
        default=DEFAULT_GAIN,
        metavar="L",
        help=f"D-type learning factor L (default: {DEFAULT_GAIN}, see docs/reproduction.md)",
    )
    p.add_argument(
        "--max-trials",
        type=int,
        default=DTYPE_MAX_TRIALS,
        metavar="N",
        help=f"trial cap of the Arimoto D-type run (default: {DTYPE_MAX_TRIALS})",
    )
    p.add_argument("--no-pinocchio", action="store_true", help="skip the Pinocchio linearization")
    p.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    p.add_argument(
        "--quiet", action="store_true", help="no progress line and no table on the terminal"
    )
    p.set_defaults(func=run)


def _check_options(args: argparse.Namespace) -> None:
    """Reject bad option values by their flag names, before anything is computed or created.

    Raises:
        InputError: ``--gain`` not a finite number > 0, or ``--max-trials`` below 1.
    """
    check_number("--gain", args.gain, strict=True)
    check_count("--max-trials", args.max_trials)


def _outputs(out: Path) -> Any:
    """The :class:`~twolink_pin._io.OutputSet` of this command in ``out``, created up front
    (so an unusable ``--out`` is refused before anything is computed)."""
    from twolink_pin._io import OutputSet
    from twolink_pin.paper.figures import FIGURES

    try:
        return OutputSet(out, "paper", known=(*OUTPUTS, *FIGURES), last=("results.json",))
    except OSError as exc:
        raise InputError(
            f"--out: cannot write files in {str(out)!r}: {exc.strerror or exc}", "--out"
        ) from None


def run(args: argparse.Namespace) -> int:
    """Handler of ``twolink-ilc paper``; returns the exit status."""
    from twolink_pin.paper.experiment import run_paper, to_results
    from twolink_pin.paper.report import format_table, table_rows, write_json, write_text

    start = time.perf_counter()
    _check_options(args)
    out = check_out_dir(Path(args.out))
    show = not args.quiet and sys.stderr.isatty()
    progress = _ProgressLine(sys.stderr) if show else None
    from twolink_pin.experiments.sweep_outputs import sweep_lock

    with (
        sweep_lock(out, "--out", who="another paper run", name=".paper.lock"),
        _outputs(out) as staged,
    ):
        try:
            result = run_paper(
                gain=args.gain,
                dtype_max_trials=args.max_trials,
                pinocchio=not args.no_pinocchio,
                progress=progress,
            )
        finally:
            if progress is not None:
                progress.close()
        results = to_results(result)
        figures: list[Path] = []
        try:
            if not args.no_figures:
                t0 = time.perf_counter()
                from twolink_pin.paper.figures import write_figures

                figures = write_figures(result, staged.staging)
                results["seconds"]["figures"] = time.perf_counter() - t0
            results["figures"] = [p.name for p in figures]
            results["seconds"]["total"] = time.perf_counter() - start
            write_text(staged.path("table.txt"), format_table(table_rows(results)) + "\n")
            write_json(staged.path("results.json"), results)
            staged.commit()  # results.json last: once it is new, the whole set is
        except OSError as exc:
            where = exc.filename or out
            raise InputError(
                f"--out: cannot write {str(where)!r}: {exc.strerror or exc}", "--out"
            ) from None
    width = shutil.get_terminal_size((120, 24)).columns if sys.stdout.isatty() else 0
    if not args.quiet:
        print(format_table(table_rows(results), width))
        print(
            f"\nwrote {out / 'results.json'}, {out / 'table.txt'} and {len(figures)} figures "
            f"in {results['seconds']['total']:.1f} s"
        )
    reached = [k for k, law in results["ilc"].items() if law["converged"]]
    if not reached:
        report("paper", "error: no law reached max |e| < 0.05 on eq. 8")
        return 1
    return 0
