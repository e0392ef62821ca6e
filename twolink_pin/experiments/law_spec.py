r"""A learning law of an experiment by name, with its options: :class:`LawSpec`.

The ``model-based`` laws take the input-change weight scaled with the model arm's inertia by
default (:func:`~twolink_pin.learning.model_based.default_r_weight`, the default of
:class:`~twolink_pin.learning.model_based.ModelBasedILC` itself): measured with a fixed
:math:`R = 10^{-8}`, a UR5 carrying 1.5 kg at ``tool0`` stalls at 1.2e-5 rad RMS in 10 trials
(x1e4), with the scaled default it reaches 5.3e-7 rad (x2.2e5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from twolink_pin._validation import as_choice
from twolink_pin.exceptions import InputError

if TYPE_CHECKING:  # pragma: no cover
    import ilc
    from twolink_pin._validation import FloatArray
    from twolink_pin.model.arm import Arm


class LawContext(Protocol):
    """What a law needs of its experiment (:class:`~twolink_pin.ILCSetup` is one, and what
    :meth:`~twolink_pin.ILCSetup.resolve` hands a law as it is built): the grid, the plant kind,
    the PD gains and the LTI model of the loop."""

    @property
    def plant(self) -> str: ...

    @property
    def dt(self) -> float: ...

    @property
    def n_samples(self) -> int: ...

    def feedback_gains(self, model: Arm) -> tuple[FloatArray, FloatArray]: ...

    def linear_model(self, arm: Arm, model: Arm | None = None) -> ilc.LinearPlant: ...


LAWS = (
    "p", "d", "pd", "norm-optimal", "model-based", "model-based-constrained",
    "model-based-clipped", "model-based-decreasing", "model-based-averaging",
    "norm-optimal-decreasing", "norm-optimal-averaging", "model-based-task", "inverse-jacobian",
)  # fmt: skip
#: the laws that take ``u_max`` / ``du_max``
LIMITED = ("model-based-constrained", "model-based-clipped")
#: laws that relinearise the model arm along each trial (nonlinear plant only)
MODEL_BASED = tuple(name for name in LAWS if name.startswith("model-based"))
#: the model ``model-based-task`` learns with: ``"auto"`` the elastic joints of the set-up's
#: effects (the rigid arm without), ``"elastic"`` (those joints, required), ``"rigid"``
TASK_MODELS = ("auto", "elastic", "rigid")
#: Default ``gain`` per model-free law (tuned on the default set-up, docs/nonlinear-ilc.md).
DEFAULT_GAINS = {"p": 1.0, "d": 2.0, "pd": 1.0}


def _is_real(x: object) -> bool:
    """A real number (not text, not a boolean: ``"5"`` and ``True`` are refused)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(
        x, (bool, np.bool_)
    )


def _items(x: object) -> tuple[Any, ...]:
    """The items of a list, tuple or 1-D array (``()`` for anything else, e.g. text)."""
    if isinstance(x, (list, tuple)) or (isinstance(x, np.ndarray) and x.ndim == 1):
        return tuple(x)
    return ()


@dataclass(frozen=True)
class LawSpec:
    """A learning law by name, with its options.

    Gains of the model-free laws scale the feedback gains: ``p`` learns with
    :math:`L = \\text{gain}\\,\\mathrm{diag}(K_p)`, ``d`` with :math:`\\text{gain}\\,
    \\mathrm{diag}(K_d)`, ``pd`` with both (or absolute ``kp``/``kd`` when given).

    Attributes:
        name: ``"p"``, ``"d"``, ``"pd"``, ``"norm-optimal"`` or ``"model-based"`` (nonlinear
            plant only).
        gain: scale of the feedback gains for p/d/pd [-]; ``None``: :data:`DEFAULT_GAINS`.
        kp: absolute proportional learning gain [N m/rad] (overrides ``gain`` for p/pd).
        kd: absolute derivative learning gain [N m s/rad] (overrides ``gain`` for d/pd).
        q_cutoff: Q-filter cut-off [Hz] for p/d/pd; 0 for none.
        q_order: Butterworth order of one Q-filter pass.
        lead: samples the error leads the input (p/d/pd).
        r_weight: input-change weight of norm-optimal/model-based [1/(N m)^2]; ``None``: the
            law's default (model-based: the scaled
            :func:`~twolink_pin.learning.model_based.default_r_weight`).
        u_max: torque limit [N m] of ``model-based-constrained`` (the predicted applied torque,
            :class:`~twolink_pin.learning.constrained.ConstrainedModelBasedILC`) and
            ``model-based-clipped`` (its feedforward merely clipped), one or one per joint;
            ``None``: none.
        du_max: their torque-rate limit [N m per sample]; ``None``: none.
        gamma_delay: ``*-decreasing``: trials at the full gain before it decreases as
            :math:`1/(k - k_0 + 1)` (:class:`ilc.DecreasingGain`).
        average: ``*-averaging``: trials averaged per update (:class:`ilc.TrialAveraging`).
        adapt: model-based only: the model arm's unknowns to re-identify after every trial
            (:func:`twolink_pin.identify`'s words, e.g. ``("payload@tool0",)``); ``None``: a
            fixed model (:class:`~twolink_pin.learning.adaptive.AdaptiveModel`).
        task_model: ``model-based-task`` only: the model it linearises, one of
            :data:`TASK_MODELS`; ``"rigid"`` learns with the rigid arm on an arm with elastic
            joints (14 states instead of 28 on 7 joints: a trial costs about half, it takes a
            few more trials; ``docs/task-space.md``).
    """

    name: str = "model-based"
    gain: float | None = None
    kp: float | None = None
    kd: float | None = None
    q_cutoff: float = 2.0
    q_order: int = 2
    lead: int = 1
    r_weight: float | None = None
    u_max: tuple[float, ...] | None = None
    du_max: tuple[float, ...] | None = None
    gamma_delay: int = 3
    average: int = 3
    adapt: tuple[str, ...] | None = None
    task_model: str = "auto"

    def __post_init__(self) -> None:
        as_choice("law", self.name, LAWS)
        as_choice("task_model", self.task_model, TASK_MODELS)
        if self.task_model != "auto" and self.name != "model-based-task":
            raise InputError(
                f"task_model: only the law 'model-based-task' takes a model choice, got law "
                f"{self.name!r} with task_model {self.task_model!r}",
                "task_model",
            )
        if self.adapt is not None:
            from twolink_pin.learning.adaptive import as_parameters

            object.__setattr__(self, "adapt", as_parameters(self.adapt))
            if self.name != "model-based":
                raise InputError(
                    f"adapt: only the model-based law adapts its model, got law {self.name!r}",
                    "adapt",
                )
        if not _is_real(self.q_cutoff) or not self.q_cutoff >= 0:
            raise InputError(f"q_cutoff: expected >= 0 [Hz], got {self.q_cutoff!r}", "q_cutoff")
        for name in ("gain", "kp", "kd", "r_weight"):
            value = getattr(self, name)
            if value is None:
                continue
            low_ok = _is_real(value) and (value > 0 if name == "r_weight" else value >= 0)
            if not (low_ok and math.isfinite(value)):
                bound = "> 0" if name == "r_weight" else ">= 0"
                raise InputError(f"{name}: expected a finite number {bound}, got {value!r}", name)
        for name in ("u_max", "du_max"):
            value = getattr(self, name)
            if value is None:
                continue
            values = (value,) if _is_real(value) else _items(value)
            if not values or not all(_is_real(x) and math.isfinite(x) and x > 0 for x in values):
                raise InputError(f"{name}: expected finite numbers > 0 [N m], got {value!r}", name)
            object.__setattr__(self, name, tuple(float(x) for x in values))
            if self.name not in LIMITED:
                raise InputError(
                    f"{name}: only the laws {', '.join(map(repr, LIMITED))} take a torque "
                    f"limit, got law {self.name!r}",
                    name,
                )
        for name, low in (("gamma_delay", 0), ("average", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InputError(f"{name}: expected an integer >= {low}, got {value!r}", name)

    def check_plant(self, plant: str) -> None:
        """Raise unless this law runs on ``plant`` (the model-based law needs ``"nonlinear"``).

        Raises:
            InputError: the model-based law on the linear plant, which has no trajectory to
                relinearise along (the message names the law, the plant and what to use).
        """
        if self.name in MODEL_BASED and plant != "nonlinear":
            raise InputError(
                f"law: {self.name!r} needs plant 'nonlinear' (it relinearises the model arm "
                f"along each trial), got plant {plant!r}; on the linear plant use law "
                "'norm-optimal', the LTI law on the model arm's linearisation",
                "law",
            )

    def check_adapt(self, setup: LawContext, model_arm: Arm) -> None:
        """Raise unless :attr:`adapt` names unknowns of ``model_arm`` that a trial of
        ``setup`` is long enough to identify (nothing to check without ``adapt``).

        Raises:
            InputError: an unknown word, link or frame (the valid frames listed), or a
                horizon too short for the identification (argument ``adapt``).
        """
        if self.adapt is None:
            return
        from twolink_pin.exceptions import FrameNotFound
        from twolink_pin.learning.adaptive import AdaptiveModel

        try:
            AdaptiveModel(model_arm, self.adapt).setup(setup.n_samples, setup.dt)
        except FrameNotFound as exc:
            raise InputError(f"adapt: payload {exc}", "adapt") from None
        except InputError as exc:
            text = str(exc)
            message = text if text.startswith("adapt") else f"adapt: {text}"
            raise InputError(message, "adapt") from None

    def build(self, setup: LawContext, model_arm: Arm) -> ilc.LearningLaw:
        """The :class:`ilc.LearningLaw` for ``setup``, learning with ``model_arm``.

        Raises:
            InputError: a law that cannot run on ``setup.plant`` (:meth:`check_plant`).
        """
        import ilc

        self.check_plant(setup.plant)
        if self.name.endswith(("-decreasing", "-averaging")):
            base = replace(self, name=self.name.rsplit("-", 1)[0]).build(setup, model_arm)
            if self.name.endswith("-decreasing"):
                return ilc.DecreasingGain(base, 1.0, 1.0, delay=self.gamma_delay)
            return ilc.TrialAveraging(base, self.average)
        if self.name in ("model-based-constrained", "model-based-clipped"):
            from twolink_pin.learning.constrained import ClippedILC, ConstrainedModelBasedILC

            r = self.r_weight  # None: the law's scaled default, at the plant's start
            u_max = None if self.u_max is None else np.array(self.u_max)
            du_max = None if self.du_max is None else np.array(self.du_max)
            if self.name == "model-based-clipped":
                from twolink_pin.learning.model_based import ModelBasedILC

                inner = ModelBasedILC(model_arm, r_weight=r)
                return ClippedILC(inner, u_max=u_max, du_max=du_max)
            return ConstrainedModelBasedILC(model_arm, u_max=u_max, du_max=du_max, r_weight=r)
        if self.name in ("model-based-task", "inverse-jacobian"):
            from twolink_pin.experiments.task_setup import build_task_law

            return build_task_law(setup, model_arm, self.name, self.r_weight, self.task_model)
        if self.name == "model-based":
            from twolink_pin.learning.model_based import ModelBasedILC

            return ModelBasedILC(model_arm, r_weight=self.r_weight, adapt=self.adapt)
        if self.name == "norm-optimal":
            # the model arm linearised at q0 with the PD loop: an LTI model (O(N) Riccati path)
            return ilc.NormOptimal(r=self.r_weight, model=setup.linear_model(model_arm))
        kp_fb, kd_fb = (np.diag(g) for g in setup.feedback_gains(model_arm))
        gain = DEFAULT_GAINS.get(self.name, 1.0) if self.gain is None else self.gain
        kp = gain * kp_fb if self.kp is None else self.kp
        kd = gain * kd_fb if self.kd is None else self.kd
        law: Any
        if self.name == "p":
            law = ilc.PType(kp, lead=self.lead)
        elif self.name == "d":
            law = ilc.DType(kd, lead=self.lead)
        else:
            law = ilc.PDType(kp=kp, kd=kd, lead=self.lead)
        if self.q_cutoff > 0:
            law = ilc.QFilter(law, cutoff=self.q_cutoff, order=self.q_order)
        return law
