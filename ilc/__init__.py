"""ilc: iterative learning control for any plant that repeats a trial (knows nothing of robots).

Interface in brief (read the module docstrings for details):

- plant: any object with ``n_samples`` (N), ``n_inputs`` (m), ``n_outputs`` (p), ``dt`` [s]
  and ``simulate(u (N, m)) -> y (N, p)`` (:class:`Plant`); optional ``initial_output()``,
  ``relative_degree``, ``lifted()``. :class:`LinearPlant` is the LTI one.
- law: a :class:`LearningLaw` subclass; :func:`run` calls ``law.setup(plant, reference)``
  once, then ``u_next = law.update(u, e, trial)`` after each trial (``trial`` is a
  :class:`Trial`: index, u, y, e, reference, plant, mask).
- :func:`run` returns an :class:`ILCResult` (``u``, ``y``, ``e`` of shape (trials, N, .),
  ``max_error``, ``rms_error``, ``status`` in {"converged", "max_trials", "diverged"}, ``reason``).
- laws: :class:`PType`, :class:`DType` (the paper's), :class:`PDType`, :class:`QFilter` (wraps
  any law), :class:`NormOptimal`, :class:`Gradient`, :class:`ModelInverse`; model-based ones take
  ``model=`` (a :class:`LinearPlant`) and default to the plant when it is linear.
  :func:`norm_optimal_step` is the (LTV-capable) norm-optimal update, its back end chosen by
  ``method=`` (compiled Riccati, NumPy Riccati or lifted).
- :class:`ConstrainedNormOptimal` adds input amplitude/rate limits (a sparse QP;
  :func:`constrained_norm_optimal_step` is its LTI/LTV step); :class:`DecreasingGain` and
  :class:`TrialAveraging` wrap any law against measurement noise (:class:`NoisyPlant` adds it).
- :func:`analyze` predicts convergence on the lifted model (``noise_sigma=``: also the
  stationary error covariance, :func:`noise_covariance`); :func:`pick_gain` tunes P/D/PD gains.
"""

from __future__ import annotations

from ilc.analysis import Analysis, analyze
from ilc.averaging import TrialAveraging
from ilc.constrained.clarabel_solver import ClarabelSolver
from ilc.constrained.law import ConstrainedNormOptimal
from ilc.constrained.solve import QPSolveError, WarmStart
from ilc.constrained.step import StepInfo, constrained_norm_optimal_step
from ilc.decreasing_gain import DecreasingGain
from ilc.exceptions import (
    ILCError,
    ILCValueError,
    ILCWarning,
    InitialOutputWarning,
    MemoryBudgetError,
    ModelRequiredError,
    NoMonotonicGainError,
    NonFiniteError,
    NotSetUpError,
    ShapeError,
)
from ilc.gradient import Gradient
from ilc.law import LearningLaw, Trial
from ilc.limits import InputLimits, input_limits
from ilc.linear import LinearPlant
from ilc.model import resolve_model
from ilc.model_free import ModelFree
from ilc.model_inverse import ModelInverse
from ilc.noise import NoiseCovariance, noise_covariance
from ilc.noisy_plant import NoisyPlant
from ilc.norm_optimal import NormOptimal
from ilc.optimal_step import norm_optimal_step
from ilc.pd import DType, PDType, PType
from ilc.plant import Plant, influence_mask, plant_relative_degree
from ilc.qfilter import QFilter
from ilc.runner import ILCResult, run
from ilc.tuning import GainChoice, pick_gain

__version__ = "0.1.0"

__all__ = [
    "Analysis",
    "ClarabelSolver",
    "ConstrainedNormOptimal",
    "DType",
    "DecreasingGain",
    "GainChoice",
    "Gradient",
    "ILCError",
    "ILCResult",
    "ILCValueError",
    "ILCWarning",
    "InitialOutputWarning",
    "InputLimits",
    "LearningLaw",
    "LinearPlant",
    "MemoryBudgetError",
    "ModelFree",
    "ModelInverse",
    "ModelRequiredError",
    "NoMonotonicGainError",
    "NoiseCovariance",
    "NoisyPlant",
    "NonFiniteError",
    "NormOptimal",
    "NotSetUpError",
    "PDType",
    "PType",
    "Plant",
    "QFilter",
    "QPSolveError",
    "ShapeError",
    "StepInfo",
    "Trial",
    "TrialAveraging",
    "WarmStart",
    "__version__",
    "analyze",
    "constrained_norm_optimal_step",
    "influence_mask",
    "input_limits",
    "noise_covariance",
    "norm_optimal_step",
    "pick_gain",
    "plant_relative_degree",
    "resolve_model",
    "run",
]
