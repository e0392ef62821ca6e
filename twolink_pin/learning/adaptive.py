r"""The model arm of an adaptive model-based law, re-identified after every trial:
:class:`AdaptiveModel`.

After trial :math:`k` the unknown parameters (the
:func:`~twolink_pin.identification.identify` vocabulary: ``"payload@tool0"``, ``"links"``,
``"friction"``, ...) are identified from trials :math:`1 \dots k` (each trial's measured
positions and applied torques, as the plant recorded them), with the *original* model arm as
the prior, and the law's next step linearises the identified arm:

.. math::

    \hat\theta_k = \operatorname{identify}(\text{model}, \{q_i, \tau_i\}_{i \le k}), \qquad
    u_{k+1} = u_k + \Delta u(G_k(\hat\theta_k), e_k).

The state is the list of trials only (the estimate is a function of it), so a learning
session rebuilds it from its stored trials (:meth:`AdaptiveModel.restore`). Every trial's
estimate is recorded in :attr:`AdaptiveModel.estimates` (JSON-ready: values, standard errors,
the base regressor's condition number, the directions the motion does not excite).

Trials as the plants record them (``plant.last_result``): an :class:`~twolink_pin.ArmPlant`'s
``q_meas`` ``(N+1, n)`` and held ``tau`` ``(N, n)``; a session's
:class:`~twolink_pin.session.recorded_plant.RecordedPlant` has ``q`` and ``tau`` on the ILC
grid (``N`` rows each), read as ``q[:N]`` with the torques held over the first ``N - 1``
samples.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import IdentificationWarning, InputError

#: keyword options of :func:`~twolink_pin.identification.identify` an adaptive law passes on
IDENTIFY_OPTIONS = ("prior_weight", "cutoff", "decimation", "threshold", "formulation")
#: options of the step (:mod:`~twolink_pin.learning.adaptive_step`) and their defaults
STEP_OPTIONS: dict[str, Any] = {"error": "predicted", "iterations": 3, "residual_cutoff": "auto"}
ERRORS = ("predicted", "measured")


def as_parameters(adapt: Any) -> tuple[str, ...]:
    """``adapt`` (one word or a sequence of words) as a tuple of words.

    Raises:
        InputError: anything but a non-empty string or a non-empty sequence of them.
    """
    words = (adapt,) if isinstance(adapt, str) else adapt
    if (
        not isinstance(words, Sequence)
        or not words
        or not all(isinstance(w, str) and w.strip() for w in words)
    ):
        raise InputError(
            f"adapt: expected identification parameters ('payload@<frame>', 'links', "
            f"'friction', ...), got {adapt!r}",
            "adapt",
        )
    return tuple(w.strip() for w in words)


def trial_data(plant: Any) -> Any:
    """The identification record of the plant's last trial (:func:`trial_from_arrays`), or
    ``None`` when it has none or diverged."""
    result = getattr(plant, "last_result", None)
    if result is None or getattr(result, "diverged", False):
        return None
    return trial_from_arrays(result.q_meas, result.tau, int(plant.n_samples), float(plant.dt))


def trial_from_arrays(q: Any, tau: Any, n_samples: int, dt: float) -> Any:
    """A :class:`~twolink_pin.identification.TrialData` of measured positions ``q`` and
    applied torques ``tau``: ``N + 1`` positions and ``N`` held torques (a rollout), or both on
    the ILC grid (``N`` rows: the last torque moves no recorded position and is left out);
    ``None`` if they hold non-finite values."""
    from twolink_pin.identification import TrialData

    q_, tau_ = np.array(q, dtype=float), np.array(tau, dtype=float)
    n = int(n_samples)
    if q_.shape[0] > n:
        q_, tau_ = q_[: n + 1], tau_[:n]
    else:
        q_, tau_ = q_[:n], tau_[: n - 1]
    if not (np.all(np.isfinite(q_)) and np.all(np.isfinite(tau_))):
        return None
    return TrialData(q=q_, tau=tau_, dt=float(dt))


class AdaptiveModel:
    """The model arm re-identified from the trials so far (see the module docstring).

    Args:
        model_arm: the arm as modelled: the prior of the unknowns and everything else.
        parameters: what is unknown: ``"payload@<frame>"``, ``"links"``, ``"links:<a>,<b>"``,
            ``"friction"``, ``"viscous"``, ``"coulomb"``, ``"armature"``, ``"all"``, or a
            sequence of them.
        options: keyword options of :func:`~twolink_pin.identification.identify`
            (``prior_weight``, ``cutoff``, ``decimation``, ``threshold``, ``formulation``) and
            of the step (:mod:`~twolink_pin.learning.adaptive_step`): ``error``
            (``"predicted"``, default: the identified arm's predicted error plus the trials'
            mean residual; ``"measured"``: the measured error, as a fixed-model law),
            ``iterations`` (Gauss-Newton steps on the identified arm per trial, default 3)
            and ``residual_cutoff`` (low-pass of the residual [Hz]; ``"auto"``: the
            identification's cutoff; ``None``: unfiltered).

    Attributes:
        model_arm: the prior arm (unchanged).
        parameters: the unknowns' words.
        trials: the identification records of the trials so far.
        inputs: the feedforward ``(N, nu)`` [N m] each of them ran with.
        estimates: one JSON-ready dict per identification (after each trial): ``trial``
            (1-based), ``trials_used``, ``values`` and ``standard_errors`` (by name [SI]),
            ``condition_number``, ``unexcited``, ``residual_rms`` (torque, per joint [N m]),
            ``success`` and, with the predicted error, ``output_residual_rms`` (the mean
            residual per joint [rad]).
        last: the last :class:`~twolink_pin.identification.Identification` (``None`` before).

    Raises:
        InputError: bad parameters (an unknown word or link) or options.
        FrameNotFound: a payload frame the arm does not have (the valid frames listed).
    """

    def __init__(
        self, model_arm: Any, parameters: Any, options: Mapping[str, Any] | None = None
    ) -> None:
        from twolink_pin.identification.unknowns import parse

        self.model_arm = model_arm
        self.parameters = as_parameters(parameters)
        given = dict(options or {})
        unknown = sorted(set(given) - set(IDENTIFY_OPTIONS) - set(STEP_OPTIONS))
        if unknown:
            raise InputError(
                f"adapt_options: unknown {', '.join(unknown)}; expected some of "
                f"{', '.join((*IDENTIFY_OPTIONS, *STEP_OPTIONS))}",
                "adapt_options",
            )
        self.options = {k: v for k, v in given.items() if k in IDENTIFY_OPTIONS}
        step = {**STEP_OPTIONS, **{k: v for k, v in given.items() if k in STEP_OPTIONS}}
        if step["error"] not in ERRORS:
            raise InputError(
                f"adapt_options: error: expected 'predicted' or 'measured', got {step['error']!r}",
                "adapt_options",
            )
        iterations = step["iterations"]
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
            raise InputError(
                f"adapt_options: iterations: expected an integer >= 1, got {iterations!r}",
                "adapt_options",
            )
        self.error: str = step["error"]
        self.iterations: int = iterations
        self._residual_cutoff: Any = step["residual_cutoff"]
        self.residual_cutoff: float | None = None
        self._layout = parse(self.parameters, model_arm)
        self.trials: list[Any] = []
        self.inputs: list[FloatArray] = []
        self.estimates: list[dict[str, Any]] = []
        self.last: Any = None
        self._arm: Any = model_arm
        self._warned = False

    @property
    def arm(self) -> Any:
        """The arm the next step linearises: identified from :attr:`trials` (the prior arm
        before the first trial)."""
        if self._arm is None:
            self._arm = self._identify(None).arm
        return self._arm

    def setup(self, n_samples: int, dt: float) -> None:
        """Forget the trials, and check that a trial of ``n_samples`` at ``dt`` [s] is long
        enough to identify the unknowns from.

        Raises:
            InputError: the trial is too short for the filter or the unknowns (``adapt``).
        """
        self.reset()
        self.residual_cutoff = _residual_cutoff(self._residual_cutoff, self.options, dt)
        if self.options.get("formulation", "torque") != "torque":
            return
        try:
            _check_length(self.model_arm, self._layout, n_samples, dt, self.options)
        except InputError as exc:
            raise InputError(
                f"adapt: a trial of {n_samples} samples at dt = {dt:g} s is too short to "
                f"identify {', '.join(self.parameters)} from: {exc}; lengthen the horizon",
                "adapt",
            ) from None

    def reset(self) -> None:
        """Back to the prior arm, no trials."""
        self.trials, self.inputs, self.estimates, self.last = [], [], [], None
        self._arm = self.model_arm

    @property
    def predicts(self) -> bool:
        """Whether the next step takes the identified arm's predicted error (the ``error``
        option, once a trial has been identified)."""
        return self.error == "predicted" and bool(self.trials)

    def observe(self, plant: Any, trial: int, u: Any) -> Any:
        """Add the plant's last trial and re-identify from all trials so far.

        Args:
            plant: the plant that ran it (its ``last_result``).
            trial: the trial's 1-based number (recorded with the estimate).
            u: the feedforward it ran with ``(N, nu)`` [N m].

        Returns:
            The identified arm (also :attr:`arm`). A trial with non-finite values is left
            out (the estimate is then the previous one's).

        Raises:
            InputError: the identification failed (``adapt``; the message says why).
        """
        data = trial_data(plant)
        if data is not None:
            self.trials.append(data)
            self.inputs.append(np.array(u, dtype=float))
        if not self.trials:
            return self.model_arm
        result = self._identify(trial)
        self._arm = result.arm
        return self._arm

    def restore(
        self, trials: Sequence[Any], inputs: Sequence[Any],
        estimates: Sequence[Mapping[str, Any]] = (),
    ) -> None:  # fmt: skip
        """Set the state to what observing ``trials`` (identification records, in order) run
        with ``inputs`` would have given; ``estimates``: their recorded estimates (kept as
        they are). The arm is identified when first asked for."""
        if len(inputs) != len(trials):
            raise InputError(
                f"inputs: expected one per trial ({len(trials)}), got {len(inputs)}", "inputs"
            )
        self.trials = list(trials)
        self.inputs = [np.array(u, dtype=float) for u in inputs]
        self.estimates = [dict(e) for e in estimates]
        self.last = None
        self._arm = self.model_arm if not self.trials else None

    def note_residual(self, residual: FloatArray) -> None:
        """Record the mean residual's RMS per joint [rad] with the last estimate."""
        if self.estimates:
            rms = np.sqrt(np.mean(np.asarray(residual) ** 2, axis=0))
            self.estimates[-1]["output_residual_rms"] = [_number(r) for r in rms]

    def _identify(self, trial: int | None) -> Any:
        from twolink_pin.identification import identify

        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", IdentificationWarning)
                result = identify(self.model_arm, self.trials, self.parameters, **self.options)
        except InputError as exc:
            raise InputError(
                f"adapt: identifying {', '.join(self.parameters)} from {len(self.trials)} "
                f"trials failed: {exc}",
                "adapt",
            ) from None
        for w in caught:
            if not issubclass(w.category, IdentificationWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if result.excitation.unexcited and not self._warned:
            self._warned = True
            warnings.warn(
                "adapt: the trials hardly excite some directions of the unknowns (there the "
                "estimates stay the prior's; listed per trial in estimates['unexcited']): "
                + "; ".join(result.excitation.unexcited),
                IdentificationWarning,
                stacklevel=4,
            )
        self.last = result
        if trial is not None:
            self.estimates.append(_record(result, trial, len(self.trials)))
        return result


def _number(x: float) -> float | None:
    return float(x) if math.isfinite(float(x)) else None


def _record(result: Any, trial: int, used: int) -> dict[str, Any]:
    """The JSON-ready estimate of one identification."""
    return {
        "trial": int(trial),
        "trials_used": int(used),
        "values": {n: _number(v) for n, v in zip(result.names, result.estimates, strict=True)},
        "standard_errors": {
            n: _number(s) for n, s in zip(result.names, result.standard_errors, strict=True)
        },
        "condition_number": _number(result.condition_number),
        "unexcited": list(result.excitation.unexcited),
        "residual_rms": [_number(r) for r in result.residual_rms],
        "success": bool(result.success),
    }


def _residual_cutoff(value: Any, options: Mapping[str, Any], dt: float) -> float | None:
    """The residual's low-pass cutoff [Hz] (``"auto"``: the identification's)."""
    from twolink_pin.identification import signals

    if value == "auto":
        value = options.get("cutoff", "auto")
        if value == "auto":
            return signals.default_cutoff(dt)
    if value is None:
        return None
    nyquist = 0.5 / dt
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < nyquist:
        raise InputError(
            f"adapt_options: residual_cutoff: expected a frequency in (0, {nyquist:g}) Hz, "
            f"'auto' or None, got {value!r}",
            "adapt_options",
        )
    return float(value)


def _check_length(
    arm: Any, layout: Any, n_samples: int, dt: float, options: Mapping[str, Any]
) -> None:
    """Raise unless one trial of ``n_samples`` gives enough torque equations (as
    :func:`~twolink_pin.identification.identify` counts them) for the base parameters."""
    from twolink_pin.identification import TrialData, regressor, signals
    from twolink_pin.identification.base_parameters import base_parameters
    from twolink_pin.identification.identify import MIN_ROWS_PER_PARAMETER

    cutoff = options.get("cutoff", "auto")
    cut = signals.default_cutoff(dt) if cutoff == "auto" else cutoff
    decimation = options.get("decimation", "auto")
    dec = signals.default_decimation(cut, dt) if decimation == "auto" else int(decimation)
    zeros = TrialData(np.zeros((n_samples + 1, arm.nv)), np.zeros((n_samples, arm.nv)), dt)
    points = signals.prepare(zeros, cut, max(dec, 1)).q.shape[0]
    n_random = 2 * math.ceil(layout.n / arm.nv) + 20
    n_base = base_parameters(regressor.random_columns(arm, layout, n_random), layout.names).n
    if points * arm.nv < MIN_ROWS_PER_PARAMETER * max(n_base, 1):
        raise InputError(
            f"{points * arm.nv} torque equations after filtering and trimming for {n_base} "
            f"base parameters (need {MIN_ROWS_PER_PARAMETER} per parameter)",
            "adapt",
        )


def estimate_curve(estimates: Sequence[Mapping[str, Any]], name: str) -> FloatArray:
    """One unknown's estimate per recorded identification, ``(K,)`` (NaN where missing)."""
    out = [e.get("values", {}).get(name) for e in estimates]
    return np.array([np.nan if v is None else float(v) for v in out])
