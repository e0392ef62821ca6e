"""The trial loop: :func:`run` and its :class:`ILCResult`.

Every trial k: simulate ``y_k = plant.simulate(u_k)``, form ``e_k = r - y_k``, measure it on
the stop-rule samples, stop if the rule holds (the paper's ``max |e| < tol``, or RMS), else
``u_{k+1} = law.update(u_k, e_k, trial_k)``. The stop-rule samples default to those the input
can influence (:func:`ilc.influence_mask`): with ``x_0`` fixed, ``y(t_0)`` is the same every
trial, so a step reference with ``r(t_0) != y(t_0)`` would make ``max |e| < tol`` unreachable.

Divergence: a trial whose output (or a law's next input) is not finite, or whose error exceeds
the bound, ends the run with status ``"diverged"``; non-finite trials are not recorded, so the
returned arrays are always finite. Floating-point warnings inside the plant and the law are
suppressed during the run (divergence is reported through the status instead).

The stop rule is ``stop`` with tolerance ``tol``: ``tol`` always bounds the error measure that
``stop`` names, ``"max"`` (``max |e|``, the paper's rule) or ``"rms"``. ``twolink_pin``'s
``ILCSetup(tol=)`` and the CLI's ``--tol`` bound the RMS: the rule ``"rms"``, whose default
tolerance is the same there and here (:data:`TOLERANCES`). ``run`` called without ``stop``
still uses ``"max"`` but warns (:class:`DeprecationWarning`): the default will become ``"rms"``.

Trial numbers in :attr:`ILCResult.reason` are 1-based, like :attr:`ILCResult.n_trials`: "trial k"
is the k-th trial run (``Trial.index`` is ``k - 1``).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError, InitialOutputWarning, ShapeError
from ilc.law import LearningLaw, Trial
from ilc.memory import check_run_size
from ilc.model import quiet
from ilc.plant import Plant, as_plant, influence_mask, initial_output, plant_relative_degree

#: What a learning law is, for the message when ``law`` is something else.
LAW_HINT = " (a learning law such as ilc.PType(0.5), with setup(plant, reference) and update())"

STOP_RULES = ("max", "rms")
#: the default ``tol`` of each stop rule (output units): the paper's 0.05 rad on ``max |e|``,
#: and on the RMS that of ``twolink_pin``'s ``ILCSetup`` and the CLI's ``--tol``
TOLERANCES = {"max": 0.05, "rms": 1e-6}
#: the stop rule of a run called without ``stop`` (deprecated: it will become ``"rms"``)
DEPRECATED_DEFAULT_STOP = "max"
STATUSES = ("converged", "max_trials", "diverged")


@dataclass
class ILCResult:
    """Every trial of a run.

    Attributes:
        u: inputs ``(K, N, m)`` of the K recorded trials.
        y: outputs ``(K, N, p)``.
        e: errors ``r - y`` ``(K, N, p)``.
        max_error: ``max |e_k|`` over the stop-rule samples ``(K,)``.
        rms_error: RMS of ``e_k`` over the stop-rule samples ``(K,)``.
        status: ``"converged"``, ``"max_trials"`` or ``"diverged"``.
        reason: a human-readable account of the status.
        mask: ``(N, p)`` bool stop-rule samples.
        tol: tolerance of the stop rule.
        stop: ``"max"`` or ``"rms"``.
        reference: ``(N, p)``.
    """

    u: np.ndarray
    y: np.ndarray
    e: np.ndarray
    max_error: np.ndarray
    rms_error: np.ndarray
    status: str
    reason: str
    mask: np.ndarray
    tol: float
    stop: str
    reference: np.ndarray
    extra: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        last = f"{self.max_error[-1]:.3g}" if self.max_error.size else "-"
        return (
            f"ILCResult(status={self.status!r}, n_trials={self.n_trials}, "
            f"final max_error={last}, stop={self.stop!r}, tol={self.tol:g}, "
            f"u {self.u.shape}, y {self.y.shape}; {self.reason})"
        )

    @property
    def n_trials(self) -> int:
        """Recorded trials K."""
        return int(self.u.shape[0])

    @property
    def converged(self) -> bool:
        """Whether the stop rule was met."""
        return self.status == "converged"

    @property
    def trials_to_converge(self) -> int | None:
        """Trials run up to and including the first that met the stop rule, or None."""
        return self.n_trials if self.converged else None

    def trials_to(self, tol: float, stop: str | None = None) -> int | None:
        """Trials needed to reach another tolerance on the recorded run (None if never).

        Args:
            tol: tolerance.
            stop: ``"max"`` or ``"rms"`` (the run's rule by default).
        """
        tol = v.positive("tol", tol)
        rule = self.stop if stop is None else v.as_choice("stop", stop, STOP_RULES)
        metric = self.max_error if rule == "max" else self.rms_error
        hit = np.flatnonzero(metric < tol)
        return int(hit[0]) + 1 if hit.size else None


def _metrics(e: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    sel = np.abs(e[mask])
    mx = float(np.max(sel))
    if mx == 0.0 or not np.isfinite(mx):
        return mx, mx
    return mx, mx * float(np.sqrt(np.mean((sel / mx) ** 2)))  # scaled: no overflow


def run(
    plant: Plant,
    reference: Any,
    law: LearningLaw,
    u0: Any = None,
    max_trials: int = 100,
    tol: float | None = None,
    *,
    stop: str | None = None,
    samples: Any = "influenceable",
    divergence_factor: float = 1e6,
    divergence_bound: float | None = None,
    callback: Callable[[Trial, float, float], None] | None = None,
    warn_initial: bool = True,
    catch: tuple[type[BaseException], ...] = (FloatingPointError, OverflowError),
    max_bytes: float | None = None,
) -> ILCResult:
    """Run ILC trials until the stop rule holds, the law diverges, or ``max_trials``.

    Args:
        plant: a :class:`ilc.Plant`.
        reference: ``r`` ``(N, p)`` (``(N,)`` when p = 1).
        law: a :class:`ilc.LearningLaw`; ``law.setup(plant, reference)`` is called first.
        u0: first input ``(N, m)``, zeros by default.
        max_trials: trials at most, >= 1.
        tol: stop-rule tolerance on the measure ``stop`` names, > 0 (output units); None: the
            rule's default in :data:`TOLERANCES` (0.05 for ``"max"``, the paper's rad; 1e-6 for
            ``"rms"``, as ``ILCSetup`` and the CLI's ``--tol``).
        stop: ``"max"`` (``max |e| < tol``, the paper's) or ``"rms"`` (``RMS(e) < tol``).
            Not given: ``"max"`` with a :class:`DeprecationWarning` (the default will become
            ``"rms"``, the meaning ``tol`` has in ``ILCSetup`` and the CLI); pass it.
        samples: ``"influenceable"`` (default), ``"all"`` or an ``(N, p)`` bool mask.
        divergence_factor: diverged when the error measure exceeds this times the first trial's.
        divergence_bound: absolute bound instead (output units).
        callback: ``callback(trial, max_error, rms_error)`` after each recorded trial.
        warn_initial: warn (:class:`ilc.InitialOutputWarning`) if ``r(t_0)`` differs from the
            plant's initial output (``plant.initial_output()``, or, for plants without it, the
            first trial's ``y(t_0)`` on the outputs the input cannot change there).
        catch: exceptions from ``plant.simulate`` that mean divergence (the run stops with
            status ``"diverged"`` instead of raising).
        max_bytes: memory budget of the run [bytes], checked before anything of its size is
            allocated (:mod:`ilc.memory`); ``None``: the environment variable
            ``TWOLINK_ILC_MEMORY_BUDGET``, else half the machine's memory.

    Returns:
        The :class:`ILCResult`.

    Raises:
        ShapeError: reference, u0 or samples of the wrong shape (message names the argument), or
            a plant output or law update of the wrong shape.
        NonFiniteError: NaN/inf in reference or u0.
        ILCValueError: a plant that is not an :class:`ilc.Plant`, a law that is not an
            :class:`ilc.LearningLaw`, a callback that is not callable; bad tol, max_trials, stop,
            samples or catch; a plant output or law update that is not a real array.
        MemoryBudgetError: the run's arrays (the trial record, the law's lifted matrices)
            would not fit the memory budget; nothing was allocated.
    """
    plant = as_plant("plant", plant)
    law = v.as_instance("law", law, LearningLaw, LAW_HINT)
    if callback is not None:
        callback = v.as_callable("callback", callback, "callback(trial, max_error, rms_error)")
    warn_initial = v.as_flag("warn_initial", warn_initial)
    catch = _exception_types(catch)
    n, m, p = int(plant.n_samples), int(plant.n_inputs), int(plant.n_outputs)
    max_trials = v.as_int("max_trials", max_trials, minimum=1)
    check_run_size(plant, law, max_trials, max_bytes)  # before anything of size N
    r = v.trajectory("reference", reference, n, p)
    u = np.zeros((n, m)) if u0 is None else v.trajectory("u0", u0, n, m)
    if stop is None:
        warnings.warn(
            "ilc.run: stop not given; it means 'max' (max |e| < tol) now and will mean 'rms' "
            "(RMS(e) < tol, as tol in ILCSetup and --tol); pass stop='max' (the paper's rule) "
            "or stop='rms'",
            DeprecationWarning,
            stacklevel=2,
        )
        stop = DEPRECATED_DEFAULT_STOP
    stop = v.as_choice("stop", stop, STOP_RULES)
    tol = v.positive("tol", TOLERANCES[stop] if tol is None else tol)
    divergence_factor = v.positive("divergence_factor", divergence_factor)
    if divergence_bound is not None:
        divergence_bound = v.positive("divergence_bound", divergence_bound)
    with quiet():  # the plant's own computations (relative degree, x0) may overflow
        mask = stop_mask(plant, samples, n, p)
        y0 = initial_output(plant) if warn_initial else None
        fixed = ~influence_mask(plant)[0]  # outputs whose y(t_0) no input can change
    if y0 is not None and fixed.any():
        _warn_initial(r[0, fixed], y0[fixed], mask[0, fixed])
    with quiet():
        law.setup(plant, r)  # the law's mask: the plant's influenceable samples, not the rule's
    us: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    es: list[np.ndarray] = []
    maxe: list[float] = []
    rmse: list[float] = []
    status, reason = "max_trials", f"stop rule not met in {max_trials} trials"
    bound = np.inf
    with quiet():
        for k in range(max_trials):
            try:
                y = v.real_array("plant.simulate(u)", plant.simulate(u))
            except catch as exc:
                status, reason = "diverged", f"trial {k + 1}: plant.simulate raised {exc!r}"
                break
            if y.shape != (n, p):
                raise ShapeError(
                    f"plant.simulate: expected output shape ({n}, {p}), got {y.shape}", "plant"
                )
            if not np.all(np.isfinite(y)):
                status, reason = "diverged", f"trial {k + 1}: non-finite output (not recorded)"
                break
            e = r - y
            emax, erms = _metrics(e, mask)
            us.append(u.copy())
            ys.append(y)
            es.append(e)
            maxe.append(emax)
            rmse.append(erms)
            trial = Trial(k, us[-1], y, e, r, plant, mask)
            if callback is not None:
                callback(trial, emax, erms)
            measure = emax if stop == "max" else erms
            if k == 0:
                bound = divergence_bound or divergence_factor * max(measure, tol)
                if warn_initial and y0 is None and fixed.any():
                    # no initial_output(): the first trial's y(t_0) on the fixed outputs
                    _warn_initial(r[0, fixed], y[0, fixed], mask[0, fixed])
            if measure < tol:
                status = "converged"
                reason = f"{stop} |e| = {measure:.3g} < tol = {tol:g} at trial {k + 1}"
                break
            if not np.isfinite(measure) or measure > bound:
                status = "diverged"
                reason = f"trial {k + 1}: {stop} |e| = {measure:.3g} exceeds the bound {bound:.3g}"
                break
            if k == max_trials - 1:
                reason = f"{stop} |e| = {measure:.3g} >= tol = {tol:g} after {max_trials} trials"
                break
            u_next = v.real_array("law.update()", law.update(u, e, trial))
            if u_next.shape != (n, m):
                raise ShapeError(
                    f"{type(law).__name__}.update: expected shape ({n}, {m}), got {u_next.shape}",
                    "law",
                )
            if not np.all(np.isfinite(u_next)):
                status = "diverged"
                reason = f"after trial {k + 1}: the law gave a non-finite input (trial {k + 2})"
                break
            u = u_next
    return ILCResult(
        u=np.array(us).reshape(len(us), n, m),
        y=np.array(ys).reshape(len(ys), n, p),
        e=np.array(es).reshape(len(es), n, p),
        max_error=np.array(maxe),
        rms_error=np.array(rmse),
        status=status,
        reason=reason,
        mask=mask,
        tol=tol,
        stop=stop,
        reference=r,
    )


def _warn_initial(r0: np.ndarray, y0: np.ndarray, included: np.ndarray) -> None:
    if not np.allclose(r0, y0, rtol=1e-9, atol=1e-12):
        warnings.warn(
            f"reference[0] = {r0.tolist()} differs from the plant's initial output "
            f"{y0.tolist()}: the error there cannot change (fixed x0); the stop rule "
            f"{'includes' if included.all() else 'excludes'} those samples",
            InitialOutputWarning,
            stacklevel=3,
        )


def _exception_types(catch: Any) -> tuple[type[BaseException], ...]:
    """``catch`` checked: a tuple of exception classes (one class accepted too)."""
    if isinstance(catch, type) and issubclass(catch, BaseException):
        return (catch,)
    if isinstance(catch, tuple) and all(
        isinstance(c, type) and issubclass(c, BaseException) for c in catch
    ):
        return catch
    raise ILCValueError(
        f"catch: expected a tuple of exception classes (e.g. (FloatingPointError,)), got "
        f"{v.short(catch)}",
        "catch",
    )


def stop_mask(plant: Plant, samples: Any, n: int, p: int) -> np.ndarray:
    """The ``(N, p)`` bool mask of the stop rule's samples (``samples`` as in :func:`run`)."""
    if isinstance(samples, str):
        v.as_choice("samples", samples, ("influenceable", "all"))
        mask = influence_mask(plant) if samples == "influenceable" else np.ones((n, p), bool)
    else:
        try:
            mask = np.asarray(samples)
        except (TypeError, ValueError):  # ragged nested lists
            mask = np.asarray(None)
        if mask.dtype != bool or mask.shape != (n, p):
            raise ShapeError(
                f"samples: expected 'influenceable', 'all' or a bool array of shape ({n}, {p}), "
                f"got {mask.dtype} {mask.shape}",
                "samples",
            )
    if not mask.any():
        why = (
            f": no input influences any output within the N = {n} samples (the plant's "
            f"relative degree is {plant_relative_degree(plant)})"
            if isinstance(samples, str)
            else ""
        )
        raise ILCValueError(
            f"samples: expected at least one sample in the stop rule, got none{why}", "samples"
        )
    return mask
