"""The paper's numbers beside ours: the terminal table and an atomically written ``results.json``.

:func:`table_rows` turns the nested results of
:func:`~twolink_pin.paper.experiment.run_paper` into rows ``quantity | paper | reproduced |
note``, :func:`format_table` lays them out in fixed-width columns, and :func:`write_json`
writes ``results.json`` atomically (:mod:`twolink_pin._io`: a temporary file, then
:func:`os.replace`), so an interrupted run never leaves a half-written file behind.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

Row = tuple[str, str, str, str]

#: column headers of the table
HEADER: Row = ("quantity", "paper", "reproduced", "note")


def _s(x: float, digits: int = 1) -> str:
    return "inf" if math.isinf(x) else f"{x:.{digits}f} s"


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _ilc_cell(law: Mapping[str, Any]) -> str:
    trials = int(law["trials"])
    last = float(law["max_error"][-1]) if law["max_error"] else float("nan")
    if law["converged"]:
        return f"{trials} trials"
    return f"no: {last:.4g} after {trials}"


def _near_one(x: float) -> str:
    """``0.9999968`` as ``1-3.2e-06`` (and ``1.0000002`` as ``1+2.0e-07``), else 4 digits."""
    d = x - 1.0
    if d != 0.0 and abs(d) < 1e-3:
        return f"1{'+' if d > 0 else '-'}{abs(d):.1e}"
    return f"{x:.4g}"


def _analysis_note(law: Mapping[str, Any]) -> str:
    an = law["analysis"]
    pred = an["predicted_trials"]
    if pred is not None:
        predicted = f"{pred}"
    elif an.get("predicted_status") == "diverged":
        predicted = "to diverge"
    else:
        predicted = f"> {law['max_trials']}"
    note = (
        f"rho {_near_one(an['spectral_radius'])}, ||T|| {_near_one(an['monotonic_norm'])}, "
        f"predicted {predicted}"
    )
    if an.get("trials_bound") is not None:
        note += f", bound {an['trials_bound']}"
    first = law["max_error"][0] if law["max_error"] else 1.0
    if law["peak_max_error"] > 10 * first:
        note += f"; peak max|e| {law['peak_max_error']:.3g}"
    return note


def table_rows(results: Mapping[str, Any]) -> list[Row]:
    """The side-by-side rows of the paper's numbers and ours.

    Args:
        results: the nested results dict (the content of ``results.json``).

    Returns:
        ``(quantity, paper, reproduced, note)`` string tuples, in the paper's order.
    """
    rows: list[Row] = []
    ol = results["open_loop"]
    both = ol["both_torques"]
    for i, link in ((1, "link1"), (2, "link2")):
        r = ol[link]
        b = both[link]
        rows.append(
            (
                f"open loop: settling time, link {i}",
                _s(r["paper_settling_time_s"]),
                _s(r["settling_time_s"], 2),
                f"step on tau{i}, 2 % band; both torques {_s(b['settling_time_s'], 2)}; "
                f"{ol['closest_note'][link]}",
            )
        )
    for i, link in ((1, "link1"), (2, "link2")):
        r = ol[link]
        rows.append(
            (
                f"open loop: steady-state error, link {i}",
                _pct(r["paper_steady_state_error"]),
                _pct(r["steady_state_error"]),
                f"|1 - y_ss|, step on tau{i}; both torques "
                f"{_pct(both[link]['steady_state_error'])}",
            )
        )
    for i, link in ((1, "link1"), (2, "link2")):
        rows.append(
            (
                f"open loop: overshoot, link {i}",
                "'high'",
                f"{ol[link]['overshoot_pct']:.1f} %",
                f"both torques {both[link]['overshoot_pct']:.1f} %",
            )
        )
    pid = results["pid"]
    for i, link in ((1, "link1"), (2, "link2")):
        r = pid[link]
        rows.append(
            (
                f"PID (ki only): settling time, link {i}",
                _s(r["paper_settling_time_s"]),
                _s(r["settling_time_s"], 2),
                f"SISO loop, 2 % band; MIMO {_s(r['mimo_settling_time_s'], 2)}; "
                f"5 % band {_s(r['settling_time_5pct_s'], 2)}",
            )
        )
    rows.append(
        (
            "PID (ki only): steady-state error",
            "0",
            f"{_pct(pid['link1']['steady_state_error'])}, "
            f"{_pct(pid['link2']['steady_state_error'])}",
            f"overshoot {pid['link1']['overshoot_pct']:.1f} %, "
            f"{pid['link2']['overshoot_pct']:.1f} %",
        )
    )
    for law in results["ilc"].values():
        rows.append(
            (
                f"ILC eq. 8: {law['title']}",
                law.get("paper_claim", "-"),
                _ilc_cell(law),
                f"{law['note']}; {_analysis_note(law)}",
            )
        )
    for key, law in results.get("ilc_pinocchio", {}).items():
        eq8 = results["ilc"].get(key)
        rows.append(
            (
                f"ILC Pinocchio: {law['title']}",
                "-",
                _ilc_cell(law),
                f"{_analysis_note(law)}; eq. 8: " + (_ilc_cell(eq8) if eq8 else "-"),
            )
        )
    return rows


def format_table(rows: Sequence[Row], width: int = 0) -> str:
    """Rows as a fixed-width text table with a header and a rule.

    Args:
        rows: ``(quantity, paper, reproduced, note)`` tuples.
        width: wrap the note column to fit this total width; 0 leaves notes unwrapped.

    Returns:
        The table, lines joined by newlines (no trailing newline).
    """
    all_rows = [HEADER, *rows]
    w = [max(len(r[c]) for r in all_rows) for c in range(3)]
    lead = sum(w) + 9
    note_w = max(width - lead, 24) if width else 0
    lines = []
    for n, r in enumerate(all_rows):
        cells = f"{r[0]:<{w[0]}} | {r[1]:<{w[1]}} | {r[2]:<{w[2]}} | "
        note = r[3]
        if note_w and len(note) > note_w:
            parts = _wrap(note, note_w)
            lines.append(cells + parts[0])
            lines.extend(" " * (len(cells) - 2) + "| " + p for p in parts[1:])
        else:
            lines.append(cells + note)
        if n == 0:
            lines.append("-" * min(max(len(x) for x in lines), width or 10**6))
    return "\n".join(line.rstrip() for line in lines)


def _wrap(text: str, width: int) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) or [""]


def _jsonable(x: Any) -> Any:
    """NumPy scalars and arrays, tuples and non-finite floats made JSON-safe."""
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "tolist"):
        return _jsonable(x.tolist())
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return x


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` atomically with the shared
    :func:`twolink_pin._io.atomic_write_text` (a unique temporary file in the same directory,
    then :func:`os.replace`: readers see the old file or the new one, never a half-written one).

    Args:
        path: destination file (its directory is created if missing).
        text: content, written as UTF-8.

    Returns:
        The path written.
    """
    from twolink_pin._io import atomic_write_text

    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_text(dest, text)


def write_json(path: str | os.PathLike[str], results: Mapping[str, Any]) -> Path:
    """Write ``results`` as indented JSON, atomically (see :func:`write_text`).

    Non-finite floats become ``"inf"`` / ``"-inf"`` / ``null`` so the file is strict JSON.

    Args:
        path: destination file.
        results: nested dicts, lists, numbers, strings and NumPy values.

    Returns:
        The path written.
    """
    text = json.dumps(_jsonable(results), indent=2, allow_nan=False)
    return write_text(path, text + "\n")
