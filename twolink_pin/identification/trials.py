"""The data an identification reads: one trial's joint positions and applied torques.

A :class:`TrialData` holds what a trial records, simulated or measured: positions at the
sample times :math:`t_k = k\\,\\Delta t`, the applied torque, and optionally velocities and
accelerations. Two torque timings are understood:

- **held** (zero-order hold, what :func:`~twolink_pin.simulate` and a digital controller do):
  ``len(tau) == len(q) - 1``, ``tau[k]`` acts over :math:`[t_k, t_{k+1})`;
- **sampled**: ``len(tau) == len(q)``, ``tau[k]`` is the torque at :math:`t_k` (e.g. a
  measured torque, or inverse dynamics along a known motion).

:func:`as_trials` turns what :func:`~twolink_pin.identification.identify` is given (one trial
or a sequence; :class:`TrialData` or :class:`~twolink_pin.SimResult`) into checked records.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from twolink_pin._validation import FloatArray, as_matrix, as_scalar
from twolink_pin.exceptions import InputError


@dataclass(frozen=True, eq=False)
class TrialData:
    """One trial's recorded signals.

    Attributes:
        q: joint positions ``(N+1, nv)`` (or ``(N, nv)`` with sampled torque) [rad].
        tau: applied joint torques ``(N, nv)`` held over each sample, or ``(N+1, nv)`` sampled
            at the position samples [N m].
        dt: sample time [s], > 0.
        v: joint velocities, same shape as ``q`` [rad/s], or ``None`` (differentiated from
            ``q``).
        a: joint accelerations, same shape as ``q`` [rad/s^2], or ``None`` (differentiated).
            Only with sampled torque.
    """

    q: FloatArray
    tau: FloatArray
    dt: float
    v: FloatArray | None = None
    a: FloatArray | None = None

    def __post_init__(self) -> None:
        dt = scalar("dt", self.dt, strict=True)
        q = as_matrix("q", self.q, (None, None))
        nv = q.shape[1]
        tau = as_matrix("tau", self.tau, (None, nv))
        if tau.shape[0] not in (q.shape[0] - 1, q.shape[0]):
            raise InputError(
                f"tau: expected {q.shape[0] - 1} (held) or {q.shape[0]} (sampled) rows for q of "
                f"{q.shape[0]} rows, got {tau.shape[0]}",
                "tau",
            )
        v = None if self.v is None else as_matrix("v", self.v, q.shape)
        a = None if self.a is None else as_matrix("a", self.a, q.shape)
        if a is not None and tau.shape[0] != q.shape[0]:
            raise InputError("a: accelerations are taken with sampled torque only", "a")
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "tau", tau)
        object.__setattr__(self, "v", v)
        object.__setattr__(self, "a", a)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    @property
    def held(self) -> bool:
        """Whether the torque is held over each sample (``len(tau) == len(q) - 1``)."""
        return bool(self.tau.shape[0] == self.q.shape[0] - 1)

    @classmethod
    def from_sim(cls, result: Any, *, measured: bool = True, velocity: bool = False) -> TrialData:
        """A trial from a :class:`~twolink_pin.SimResult` (its applied torque ``tau``).

        Args:
            result: a single-rollout ``SimResult`` that did not diverge.
            measured: use the measured positions ``q_meas`` (with the output noise), else the
                true ``q``.
            velocity: also take the (measured) velocities; by default they are differentiated
                from the positions, as with encoders.

        Raises:
            InputError: a batch result, or a rollout that diverged.
        """
        if getattr(result, "batch_size", None) is not None:
            raise InputError("trials: a batch SimResult; pass result.trial(b) per trial", "trials")
        if getattr(result, "diverged", False):
            raise InputError(
                f"trials: the rollout diverged at sample {result.diverged_at}", "trials"
            )
        q = result.q_meas if measured else result.q
        v = (result.v_meas if measured else result.v) if velocity else None
        return cls(q=np.asarray(q), tau=np.asarray(result.tau), dt=float(result.dt), v=v)


def scalar(name: str, x: object, *, low: float = 0.0, strict: bool = False) -> float:
    """:func:`~twolink_pin._validation.as_scalar` raising :class:`InputError` with
    ``argument=name``."""
    try:
        return as_scalar(name, x, low=low, strict=strict, error=InputError)
    except InputError as exc:
        raise InputError(str(exc), name) from None


def as_trials(trials: Any, nv: int) -> list[TrialData]:
    """Checked trials from one trial or a sequence of them.

    Args:
        trials: a :class:`TrialData`, a ``SimResult`` (read with :meth:`TrialData.from_sim`'s
            defaults), or a non-empty sequence of them.
        nv: the arm's joint count.

    Raises:
        InputError: anything else, an empty sequence, or a trial with another joint count.
    """
    items: Sequence[Any]
    items = [trials] if _is_trial(trials) else trials
    if isinstance(items, (str, bytes)) or not isinstance(items, Sequence) or not items:
        raise InputError(
            f"trials: expected a TrialData, a SimResult or a non-empty sequence of them, got "
            f"{type(trials).__name__}",
            "trials",
        )
    out = []
    for i, item in enumerate(items):
        if isinstance(item, TrialData):
            trial = item
        elif _is_sim_result(item):
            trial = TrialData.from_sim(item)
        else:
            raise InputError(
                f"trials[{i}]: expected a TrialData or a SimResult, got {type(item).__name__}",
                "trials",
            )
        if trial.nv != nv:
            raise InputError(
                f"trials[{i}]: expected {nv} joints (the model arm's), got {trial.nv}", "trials"
            )
        out.append(trial)
    return out


def _is_sim_result(x: Any) -> bool:
    return all(hasattr(x, name) for name in ("q_meas", "tau", "dt", "status"))


def _is_trial(x: Any) -> bool:
    return isinstance(x, TrialData) or _is_sim_result(x)
