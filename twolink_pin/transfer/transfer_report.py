"""How well each part of a :class:`~twolink_pin.transfer.FeedforwardModel` explains the
trials it was fitted on, held out: :class:`TransferReport`."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any


@dataclass(frozen=True)
class TransferReport:
    """Per-joint RMS torques [N m] over every trial's samples.

    Attributes:
        joint_names: the joints.
        folds: how the regularization was cross-validated (``"leave-one-trial-out"`` or
            ``"K time blocks"``).
        feedforward: RMS of the converged feedforwards.
        nominal: RMS of what the nominal model arm's inverse dynamics misses of them.
        rigid: RMS of what the identified arm's inverse dynamics misses (fitted on all trials:
            in-sample).
        held_out: RMS of what the identified arm plus the residual misses, each sample
            predicted by the residual fitted without its fold.
        parts: RMS of each residual part's contribution (``friction``, ``lag``, ``inertia``),
            per joint.
        regularization: the cross-validated ridge weight per joint.
    """

    joint_names: tuple[str, ...]
    folds: str
    feedforward: tuple[float, ...]
    nominal: tuple[float, ...]
    rigid: tuple[float, ...]
    held_out: tuple[float, ...]
    parts: dict[str, tuple[float, ...]]
    regularization: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TransferReport:
        """The inverse of :meth:`to_dict`."""
        tup = ("joint_names", "feedforward", "nominal", "rigid", "held_out", "regularization")
        kw = {k: tuple(d[k]) for k in tup}
        return cls(folds=str(d["folds"]), parts={k: tuple(v) for k, v in d["parts"].items()},
                   **kw)  # fmt: skip

    def text(self) -> str:
        """A plain-text table, one line per joint."""
        head = (f"{'joint':22s} {'feedforward':>11s} {'nominal':>9s} {'identified':>10s} "
                f"{'+residual':>9s}  (RMS torque missed [N m]; residual held out, "
                f"{self.folds})")  # fmt: skip
        lines = [head]
        for i, name in enumerate(self.joint_names):
            lines.append(
                f"{name:22s} {self.feedforward[i]:11.4g} {self.nominal[i]:9.3g} "
                f"{self.rigid[i]:10.3g} {self.held_out[i]:9.3g}"
            )
        for part, values in self.parts.items():
            lines.append(f"part {part:17s} " + " ".join(f"{x:.3g}" for x in values))
        lines.append("regularization " + " ".join(f"{x:.2g}" for x in self.regularization))
        return "\n".join(lines)
