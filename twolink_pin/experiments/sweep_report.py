"""Summaries of a robustness sweep: per-law statistics, a text table and a plot.

Used by :class:`twolink_pin.experiments.sweeps.SweepResult`; matplotlib is imported only by
:func:`plot_sweep`.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from twolink_pin._io import atomic_write_bytes


def _stats(values: Sequence[float]) -> dict[str, float | None]:
    if not values:
        return {"median": None, "max": None}
    arr = np.asarray(values, dtype=float)
    return {"median": float(np.median(arr)), "max": float(arr.max())}


def summarize(outcomes: Sequence[Any], laws: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Per law: ``runs``, ``failed``, ``diverged``, ``fraction_converged`` (over all runs),
    ``trials_to_tol`` and ``final_rms`` [rad, m on a prismatic joint or for a task-space law]
    (median and max over the runs that have one); on a tool path also ``final_tool_rms_mm``
    (the last trial's tool RMS distance to the path [mm], median and max).

    Args:
        outcomes: :class:`~twolink_pin.experiments.sweeps.Outcome` objects.
        laws: the law names, in report order.
    """
    out: dict[str, dict[str, Any]] = {}
    for law in laws:
        runs = [o for o in outcomes if o.law == law]
        done = [o for o in runs if o.status != "failed"]
        out[law] = {
            "runs": len(runs),
            "failed": len(runs) - len(done),
            "diverged": sum(o.status == "diverged" for o in runs),
            "fraction_converged": (
                sum(o.status == "converged" for o in runs) / len(runs) if runs else 0.0
            ),
            "trials_to_tol": _stats([o.trials_to_tol for o in done if o.trials_to_tol]),
            "final_rms": _stats([o.final_rms for o in done if o.final_rms is not None]),
        }
        tool = [o.tool_rms_mm[-1] for o in done if getattr(o, "tool_rms_mm", None)]
        if tool:
            out[law]["final_tool_rms_mm"] = _stats(tool)
    return out


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def table(
    summary: dict[str, dict[str, Any]], tol: float, units: Mapping[str, str] | None = None
) -> str:
    """The summary as a fixed-width text table (one row per law).

    Args:
        summary: :func:`summarize`'s.
        tol: the RMS tolerance, in each law's unit.
        units: the unit of each law's error (``"rad"``, ``"m"``, ``"rad or m"``: see
            :func:`~twolink_pin.experiments.sweep_report.error_unit`); default ``"rad"``. One
            unit for all laws goes in the header, else each row ends with its own.
    """
    units = {law: (units or {}).get(law, "rad") for law in summary}
    shared = set(units.values())
    unit = shared.pop() if len(shared) == 1 else None
    tool = any("final_tool_rms_mm" in s for s in summary.values())
    rms_head = "final RMS med" + (f" [{unit}]" if unit else "")
    wide = max([14, *(len(law) + 1 for law in summary)])  # a long law name keeps its column
    head = (
        f"{'law':<{wide}}{'runs':>6}{'failed':>8}{'diverged':>10}{'converged':>11}"
        f"{'trials (med/max)':>18}{rms_head:>21}{'final RMS max':>15}"
        + (f"{'tool RMS med [mm]':>19}{'tool RMS max':>14}" if tool else "")
        + ("  unit" if unit is None else "")
    )
    where = unit if unit else "in each law's unit"
    lines = [f"converged: RMS error < {tol:g} {where}", head, "-" * len(head)]
    for law, s in summary.items():
        t, f = s["trials_to_tol"], s["final_rms"]
        trials = f"{_fmt(t['median'], '.1f')}/{_fmt(t['max'], '.0f')}"
        row = (
            f"{law:<{wide}}{s['runs']:>6}{s['failed']:>8}{s['diverged']:>10}"
            f"{s['fraction_converged']:>10.0%} {trials:>18}"
            f"{_fmt(f['median'], '.3e'):>21}{_fmt(f['max'], '.3e'):>15}"
        )
        if tool:
            m = s.get("final_tool_rms_mm", {"median": None, "max": None})
            row += f"{_fmt(m['median'], '.4f'):>19}{_fmt(m['max'], '.4f'):>14}"
        lines.append(row + ("" if unit else f"  {units[law]}"))
    return "\n".join(lines)


def error_unit(law: str, model: Any) -> str:
    """The unit of law ``law``'s ILC error on an arm of ``pinocchio.Model`` ``model``: ``"m"``
    for a task-space law (the tool's position), else the joints'
    (:func:`~twolink_pin.model.joint_units.positions_unit`: ``"rad"``, ``"m"`` or
    ``"rad or m"``)."""
    from twolink_pin.experiments.task_setup import TASK_LAWS
    from twolink_pin.model.joint_units import positions_unit

    return "m" if law in TASK_LAWS else positions_unit(model)


def plot_sweep(
    outcomes: Sequence[Any], laws: Sequence[str], tol: float, path: Path, unit: str = "rad"
) -> Path:
    """RMS error [``unit``] against trial, every run thin, the median bold; one panel per law.

    Returns:
        ``path``, a PNG.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        1, len(laws), figsize=(4.5 * len(laws), 3.6), squeeze=False, sharey=True
    )
    for ax, law in zip(axes[0], laws, strict=True):
        curves = [o.rms_error for o in outcomes if o.law == law and o.rms_error]
        for c in curves:
            ax.semilogy(np.arange(1, len(c) + 1), c, color="tab:blue", alpha=0.3, lw=0.8)
        if curves:
            k = max(len(c) for c in curves)
            padded = np.array([np.pad(c, (0, k - len(c)), constant_values=np.nan) for c in curves])
            ax.semilogy(np.arange(1, k + 1), np.nanmedian(padded, axis=0), color="k", lw=2,
                        label="median")  # fmt: skip
        ax.axhline(tol, color="tab:red", ls="--", lw=1, label=f"tol {tol:g}")
        ax.set_title(f"{law} ({len(curves)} runs)")
        ax.set_xlabel("trial")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel(f"RMS error [{unit}]")
    axes[0][0].legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return atomic_write_bytes(path, buffer.getvalue())
