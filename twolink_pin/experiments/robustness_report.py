"""The robustness study's records: :class:`CaseOutcome` (one run), :class:`RobustnessResult`
(the summary, markdown table, JSON and PNG).

Per law and case the summary takes, over the variations, the worst (largest) final true RMS
error, the median trials to tolerance (None when a variation never reached it), the fraction
that converged (final true RMS below the tolerance) and the largest demanded torque over the
actuator limit. :meth:`RobustnessResult.worst_cases` names, per law, the effect that raised
its final error most over the rigid arm's.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from twolink_pin._io import atomic_write_text
from twolink_pin.experiments.setup import ILCSetup


def _fmt(x: float | None, spec: str = ".2e") -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, spec)


@dataclass
class CaseOutcome:
    """One run: a law under one case on one variation.

    Attributes:
        law, case, sample: what ran.
        scale: the factor on the levels.
        status: ``ilc.run``'s status, or ``"failed"`` (raised; ``error`` says why).
        rms_true: true RMS error per trial [rad].
        trials_to_tol: first trial with ``rms_true < tol``, or None.
        peak_ratio: largest demanded torque over the limit, over joints and trials [-].
        error: the exception of a failed run.
        wall_time_s: the run's wall time [s].
    """

    law: str
    case: str
    sample: int
    scale: float
    status: str
    rms_true: list[float] = field(default_factory=list)
    trials_to_tol: int | None = None
    peak_ratio: float = math.nan
    error: str | None = None
    wall_time_s: float = 0.0

    @property
    def final_rms(self) -> float:
        """True RMS error of the last trial [rad] (NaN for a failed run)."""
        return self.rms_true[-1] if self.rms_true else math.nan


@dataclass
class RobustnessResult:
    """Every run of a robustness study.

    Attributes:
        setup: the experiment (its law is the first's).
        laws: law names, in order.
        cases: ``"none"``, the effects, ``"all"``.
        samples: variations per case.
        seed: seed of the variations.
        levels: the nominal effect levels.
        limit: the actuator limit per joint [N m].
        outcomes: one :class:`~twolink_pin.experiments.robustness.CaseOutcome` per run.
    """

    setup: ILCSetup
    laws: list[str]
    cases: list[str]
    samples: int
    seed: int | None
    levels: dict[str, Any]
    limit: list[float]
    outcomes: list[CaseOutcome]

    def cell(self, law: str, case: str) -> dict[str, Any]:
        """The summary of one law under one case."""
        runs = [o for o in self.outcomes if o.law == law and o.case == case]
        ok = [o for o in runs if o.status != "failed"]
        finals = [o.final_rms for o in ok]
        trials = [o.trials_to_tol for o in ok]
        reached = [t for t in trials if t is not None]
        tol = self.setup.tol
        return {
            "runs": len(runs),
            "failed": len(runs) - len(ok),
            "final_rms_worst": max(finals) if finals else None,
            "first_rms": max((o.rms_true[0] for o in ok), default=None),
            "trials_to_tol": float(np.median(reached)) if len(reached) == len(ok) and ok else None,
            "converged": (sum(f < tol for f in finals) / len(runs)) if runs else 0.0,
            "peak_ratio": max((o.peak_ratio for o in ok), default=None),
        }

    def summary(self) -> dict[str, dict[str, dict[str, Any]]]:
        """``{law: {case: cell}}``."""
        return {law: {case: self.cell(law, case) for case in self.cases} for law in self.laws}

    def worst_cases(self) -> dict[str, tuple[str, float]]:
        """Per law, the effect whose worst final RMS is the largest multiple of the rigid
        arm's, and that multiple."""
        out: dict[str, tuple[str, float]] = {}
        for law in self.laws:
            base = self.cell(law, "none")["final_rms_worst"] or math.nan
            ratios = {
                c: (self.cell(law, c)["final_rms_worst"] or math.inf) / base
                for c in self.cases
                if c not in ("none", "all")
            }
            if ratios:
                worst = max(ratios, key=lambda c: ratios[c])
                out[law] = (worst, ratios[worst])
        return out

    def markdown(self) -> str:
        """The table: one row per law and case (the output the docs paste)."""
        k = self.setup.trials
        lines = [
            f"| law | effect | true RMS trial 1 [rad] | true RMS trial {k} [rad] | trials to "
            f"{self.setup.tol:g} | converged | peak torque / limit |",
            "|---|---|---|---|---|---|---|",
        ]
        for law in self.laws:
            for case in self.cases:
                c = self.cell(law, case)
                fail = f" ({c['failed']} failed)" if c["failed"] else ""
                lines.append(
                    f"| {law} | {case} | {_fmt(c['first_rms'])} | {_fmt(c['final_rms_worst'])}"
                    f"{fail} | {_fmt(c['trials_to_tol'], '.0f')} | {c['converged']:.0%} | "
                    f"{_fmt(c['peak_ratio'], '.2f')} |"
                )
        worst = self.worst_cases()
        lines.append("")
        for law, (case, ratio) in worst.items():
            lines.append(
                f"- {law}: hurt most by {case} (final RMS x{_fmt(ratio, '.3g')} the rigid arm's)"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """Everything, JSON-ready (NaN as null)."""
        base = self.setup.to_dict()
        base.pop("law")

        def clean(x: Any) -> Any:
            if isinstance(x, float) and not math.isfinite(x):
                return None
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items()}
            if isinstance(x, list):
                return [clean(v) for v in x]
            return x

        return clean({
            "setup": base, "laws": self.laws, "cases": self.cases, "samples": self.samples,
            "seed": self.seed, "levels": self.levels, "limit": self.limit,
            "summary": self.summary(),
            "worst_cases": {k: list(v) for k, v in self.worst_cases().items()},
            "outcomes": [asdict(o) for o in self.outcomes],
        })  # fmt: skip

    def to_json(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_dict` to ``path``."""
        return atomic_write_text(path, json.dumps(self.to_dict(), indent=2) + "\n")

    def plot(self, path: str | os.PathLike[str]) -> Path:
        """A heat map of log10 of the worst final true RMS, laws x cases (a PNG)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        grid = np.array([
            [self.cell(law, c)["final_rms_worst"] or np.nan for c in self.cases]
            for law in self.laws
        ], dtype=float)  # fmt: skip
        fig, ax = plt.subplots(figsize=(1.1 * len(self.cases) + 2, 0.6 * len(self.laws) + 1.5))
        image = ax.imshow(np.log10(grid), cmap="viridis_r", aspect="auto")
        ax.set_xticks(range(len(self.cases)), self.cases, rotation=30, ha="right")
        ax.set_yticks(range(len(self.laws)), self.laws)
        for (i, j), value in np.ndenumerate(grid):
            ax.text(j, i, _fmt(value, ".1e"), ha="center", va="center", fontsize=7, color="w")
        fig.colorbar(image, ax=ax, label=f"log10 true RMS after {self.setup.trials} trials [rad]")
        ax.set_title("ILC laws under the true arm's effects")
        fig.tight_layout()
        out = Path(path)
        tmp = out.with_name(out.name + ".tmp.png")
        fig.savefig(tmp, dpi=100)
        plt.close(fig)
        os.replace(tmp, out)
        return out
