r"""The paper's ILC experiment: its D-type law as written, then the laws that reach its claim.

The pseudocode: t = 0 .. 8 s at 0.1 s (N = 81), a unit step reference on both links, a unit
step on both torques as the first input, ``u_{k+1} = u_k + L de_k/dt``, stop when
``max(error) < 0.05``. Eq. 8 is sampled with a zero-order hold (:class:`ilc.LinearPlant`).
Two facts decide what that law can do:

- With ``x_0 = 0``, ``y(t_0) = 0`` every trial while ``r(t_0) = 1``: ``e(t_0) = 1`` can never
  change. The stop rule is therefore applied to the samples the input can influence
  (:func:`ilc.influence_mask`); over all samples it is unreachable by any law.
- A D-type law is driven by error *differences*, so its fixed point is
  :math:`e(t_j) = e(t_0)` for all :math:`j`. Read literally (``e(t_0) = 1`` in the
  derivative: law ``"dtype_literal"``), it converges, if at all, to :math:`y \equiv 0`, the
  opposite of tracking. With Arimoto's assumption :math:`e_k(0) = 0` (law ``"dtype"``: the
  uninfluenceable sample is zeroed before differencing) the fixed point is :math:`e = 0`, but
  the learning gain :math:`L P(z) (z - 1)/\Delta t` vanishes at DC, where a step's error lives,
  so convergence takes thousands of trials.

The derivative's alignment matters too: ``u(t_j)`` first shows in ``y(t_{j+1})``, so the law
must read :math:`(e_{j+1} - e_j)/\Delta t` (MATLAB's ``diff(e)/dt`` applied to
``u(1:end-1)``); the same-sample backward difference (``"dtype_unaligned"``) has a unit
lower-triangular error map, spectral radius exactly 1, and cannot converge.

Every law runs on the same plant, reference, first input and stop rule; :func:`run_laws` also
runs them on the Pinocchio linearization of the bundled URDF.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from twolink_pin.paper import constants as paper

if TYPE_CHECKING:  # pragma: no cover
    import ilc

FloatArray = NDArray[np.float64]

#: the D-type learning factor used by default (see :mod:`twolink_pin.paper.dtype_gain`)
DEFAULT_GAIN = 0.1
#: gains :func:`gain_table` analyses
GAIN_GRID = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
#: a D-type run is capped at this many trials by default
DTYPE_MAX_TRIALS = 10000
#: the literal D-type converges to its (wrong) fixed point long before this
LITERAL_MAX_TRIALS = 300
#: cap of the D-type with the monotonic gain of ``ilc.pick_gain``
PICKED_MAX_TRIALS = 1000
#: model-based laws are capped here; the done-when asks for <= 10
MODEL_MAX_TRIALS = 50
#: input-change weight of the norm-optimal law [1/(N m)^2] against q = 1 [1/rad^2]: the first
#: Markov parameters of eq. 8 sampled at 0.1 s are 0.05 .. 0.5 rad/(N m), so r must be far
#: below their square for the law to act nearly as the model inverse (1e-4: > 50 trials;
#: 1e-5: ~20; 1e-6: 4 on both plants; 1e-7: 2)
NORM_OPTIMAL_R = 1e-6
#: a run, and its prediction by ``ilc.analyze``, stop as "diverged" once max |e| exceeds this
#: times the first trial's (the same rule for both, so the prediction matches the run). It is
#: large because the Arimoto D-type on the undamped Pinocchio plant passes through a
#: ~0.74e12-fold transient (peak max |e| 1.01e12, first trial 1.37) before it converges
DIVERGENCE_FACTOR = 1e12
Progress = Callable[[str, int, float], None]


@dataclass(frozen=True)
class PaperLaw:
    """One law of the paper's experiment (not :class:`twolink_pin.LawSpec`, a law of
    ``twolink-ilc run`` on the arm).

    Attributes:
        key: short name (the key in ``results.json``).
        title: one-line description for the table.
        make: ``make(plant, gain)`` builds a fresh :class:`ilc.LearningLaw` for ``plant``, or,
            when ``picks_gain``, the :class:`ilc.GainChoice` whose ``law`` runs.
        max_trials: trial cap.
        note: what the row shows, for the table.
        picks_gain: ``make`` returns an :class:`ilc.GainChoice`; when its ``monotonic`` is
            False the row is titled ``title_not_monotonic`` and noted ``note_not_monotonic``.
        title_not_monotonic: title of a ``picks_gain`` row whose gain is not monotonic.
        note_not_monotonic: note of such a row.
    """

    key: str
    title: str
    make: Callable[[ilc.LinearPlant, float], Any]
    max_trials: int
    note: str
    picks_gain: bool = False
    title_not_monotonic: str = ""
    note_not_monotonic: str = ""


def paper_laws(dtype_max_trials: int = DTYPE_MAX_TRIALS) -> list[PaperLaw]:
    """The laws of the experiment, the paper's D-type first.

    Args:
        dtype_max_trials: trial cap of the Arimoto D-type run.

    Returns:
        The :class:`PaperLaw` list.
    """
    import ilc

    return [
        PaperLaw(
            "dtype_literal",
            "D-type as written (e(t0)=1 in de/dt)",
            lambda _, g: ilc.DType(g, derivative="backward", lead=1, exclude_uninfluenceable=False),
            LITERAL_MAX_TRIALS,
            "fixed point e = e(t0) = 1, i.e. y = 0",
        ),
        PaperLaw(
            "dtype_unaligned",
            "D-type, same-sample backward de/dt",
            lambda _, g: ilc.DType(g, derivative="backward", lead=0),
            LITERAL_MAX_TRIALS,
            "error map unit lower-triangular: rho = 1",
        ),
        PaperLaw(
            "dtype",
            "D-type, Arimoto e(0)=0, aligned de/dt",
            lambda _, g: ilc.DType(g, derivative="backward", lead=1),
            dtype_max_trials,
            "learns nothing at DC: slow",
        ),
        PaperLaw(
            "dtype_monotonic",
            "D-type, monotonic gain by ilc.pick_gain",
            lambda plant, _: _picked_dtype(plant),
            PICKED_MAX_TRIALS,
            "best D gain's ||T|| is ~1: crawls",
            picks_gain=True,
            title_not_monotonic="D-type, best gain by ilc.pick_gain (not monotonic)",
            note_not_monotonic="no D gain gives ||T|| < 1",
        ),
        PaperLaw(
            "norm_optimal",
            f"norm-optimal (q=1, r={NORM_OPTIMAL_R:g})",
            lambda _, g: ilc.NormOptimal(q=1.0, r=NORM_OPTIMAL_R),
            MODEL_MAX_TRIALS,
            "model-based, monotonic",
        ),
        PaperLaw(
            "inverse",
            "model inverse (beta=1)",
            lambda _, g: ilc.ModelInverse(beta=1.0),
            MODEL_MAX_TRIALS,
            "dead-beat on an exact model",
        ),
        PaperLaw(
            "gradient",
            "gradient (adjoint), beta auto",
            lambda _, g: ilc.Gradient(),
            MODEL_MAX_TRIALS,
            "monotonic but ill-conditioned: slow",
        ),
    ]


def _picked_dtype(plant: ilc.LinearPlant) -> ilc.GainChoice:
    """The :class:`ilc.GainChoice` of the D-type law whose error map has the smallest 2-norm on
    ``plant`` (``ilc.pick_gain``; ``monotonic`` False when even that norm is >= 1)."""
    import ilc

    return ilc.pick_gain(plant, kind="D", lead=1, derivative="backward", strict=False)


def reference_and_first_input() -> tuple[FloatArray, FloatArray]:
    """The unit step reference and the unit step first input, both ``(81, 2)``."""
    ones = np.ones((paper.N_SAMPLES, 2))
    return ones, ones.copy()


def analysis_summary(analysis: Any) -> dict[str, Any]:
    """The scalar findings of an :class:`ilc.Analysis`, for JSON and the table."""
    return {
        "spectral_radius": float(analysis.spectral_radius),
        "monotonic_norm": float(analysis.monotonic_norm),
        "converges": bool(analysis.converges),
        "monotonic": bool(analysis.monotonic),
        "predicted_trials": analysis.predicted_trials,
        "predicted_status": analysis.predicted_status,
        "trials_bound": analysis.trials_bound,
        "fixed_point_error": analysis.fixed_point_error,
        "frequency_norm": analysis.frequency_norm,
    }


@dataclass
class LawRun:
    """One law's run and its analysis.

    Attributes:
        spec: the law.
        gain: the learning factor passed to ``spec.make``.
        law: the law object that ran (its ``repr`` names its gains).
        result: the :class:`ilc.ILCResult`.
        analysis: :func:`analysis_summary` of :func:`ilc.analyze` on the same plant.
        title: the row's title (``spec.title``, or ``spec.title_not_monotonic``).
        note: the row's note.
        gain_choice: ``monotonic`` and ``monotonic_norm`` of the :class:`ilc.GainChoice` when
            ``spec.picks_gain``, else None.
    """

    spec: PaperLaw
    gain: float
    law: Any
    result: Any
    analysis: dict[str, Any]
    title: str = ""
    note: str = ""
    gain_choice: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        self.title = self.title or self.spec.title
        self.note = self.note or self.spec.note

    def summary(self) -> dict[str, Any]:
        """What ``results.json`` records of this run (per-trial lists included)."""
        res = self.result
        out = {
            "title": self.title,
            "note": self.note,
            "gain": self.gain,
            "law": repr(self.law),
            "trials": int(res.n_trials),
            "converged": bool(res.converged),
            "status": res.status,
            "reason": res.reason,
            "max_trials": self.spec.max_trials,
            "max_error": [float(x) for x in res.max_error],
            "rms_error": [float(x) for x in res.rms_error],
            "peak_max_error": float(np.max(res.max_error)),
            "max_abs_input": float(np.abs(res.u[-1]).max()),
            "max_abs_output": float(np.abs(res.y[-1]).max()),
            "analysis": self.analysis,
        }
        if self.gain_choice is not None:
            out["pick_gain"] = self.gain_choice
        return out


def run_law(
    plant: ilc.LinearPlant,
    spec: PaperLaw,
    gain: float = DEFAULT_GAIN,
    progress: Progress | None = None,
    label: str = "",
) -> LawRun:
    """Run one law on ``plant`` with the paper's reference, first input and stop rule.

    Args:
        plant: a linear plant (:func:`eq8_plant` or :func:`pinocchio_plant`).
        spec: the law.
        gain: learning factor (used by the D-type laws).
        progress: called as ``progress(label, trial, max_error)`` after every trial.
        label: name passed to ``progress``.

    Returns:
        The :class:`LawRun`.
    """
    import ilc

    r, u0 = reference_and_first_input()
    built = spec.make(plant, gain)
    title, note, choice = spec.title, spec.note, None
    if spec.picks_gain:
        law = built.law
        choice = {"monotonic": bool(built.monotonic), "monotonic_norm": float(built.monotonic_norm)}
        if not built.monotonic:
            title, note = spec.title_not_monotonic, spec.note_not_monotonic
    else:
        law = built
    analysis = ilc.analyze(
        plant,
        law,
        reference=r,
        u0=u0,
        tol=paper.TOL,
        max_trials=spec.max_trials,
        divergence_factor=DIVERGENCE_FACTOR,
    )
    callback = None
    if progress is not None:
        report = progress

        def callback(trial: Any, emax: float, erms: float) -> None:
            report(label or spec.key, int(trial.index) + 1, emax)

    result = ilc.run(
        plant,
        r,
        law,
        u0=u0,
        max_trials=spec.max_trials,
        tol=paper.TOL,
        callback=callback,
        warn_initial=False,
        divergence_factor=DIVERGENCE_FACTOR,
        stop="max",
    )
    return LawRun(spec, gain, law, result, analysis_summary(analysis), title, note, choice)


def run_laws(
    plant: ilc.LinearPlant,
    gain: float = DEFAULT_GAIN,
    dtype_max_trials: int = DTYPE_MAX_TRIALS,
    progress: Progress | None = None,
    prefix: str = "",
) -> dict[str, LawRun]:
    """Every law of :func:`paper_laws` on ``plant``.

    Args:
        plant: a linear plant.
        gain: the D-type learning factor.
        dtype_max_trials: trial cap of the Arimoto D-type run.
        progress: per-trial callback (see :func:`run_law`).
        prefix: prepended to the progress label.

    Returns:
        Law key -> :class:`LawRun`, in the order of :func:`paper_laws`.
    """
    return {
        s.key: run_law(plant, s, gain, progress, f"{prefix}{s.key}")
        for s in paper_laws(dtype_max_trials)
    }
