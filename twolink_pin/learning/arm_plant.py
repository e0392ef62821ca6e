r"""The nonlinear arm as an :mod:`ilc` plant: :class:`ArmPlant`.

One trial is one :func:`~twolink_pin.simulate` rollout of ``N`` samples from the same initial
state, with the ILC input ``u`` as the feedforward torque (the PD loop, limits and noise inside).
The output is the *measured* joint angles on the ILC samples:

.. math::
    y_j = \tilde q(t_{j + o}), \qquad j = 0 \dots N-1,

with ``offset`` :math:`o`. The default :math:`o = 0` is :class:`ilc.LinearPlant`'s convention
(:math:`y_j = C x_j`): :math:`y_0 = q_0` is fixed, input :math:`u_j` (held over
:math:`[t_j, t_{j+1})`) first shows in :math:`y_{j+1}` (relative degree 1) and the last input
:math:`u_{N-1}` shows in no output. With :math:`o = 1`, :math:`y_j = \tilde q(t_{j+1})`, every
input counts, and the plant has no fixed initial output.

Divergence: a rollout that blows up (see :func:`~twolink_pin.simulate`) is recorded in
:attr:`ArmPlant.last_result` with ``status == "diverged"`` and, by default, the output samples
from the divergence on are NaN, which :func:`ilc.run` reports as status ``"diverged"`` (the
simulated states themselves stay finite). With ``on_divergence="raise"`` the plant raises
:class:`~twolink_pin.exceptions.SimulationError` instead (pass ``catch=(SimulationError,)`` to
:func:`ilc.run`). Why the defaults of the three simulation entry points differ is in
:mod:`twolink_pin.sim.rollout`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray, as_matrix, as_scalar
from twolink_pin.exceptions import InputError, ModelWarning, SimulationError
from twolink_pin.sim.options import RolloutOptions, as_options
from twolink_pin.sim.records import PDFeedback, SimResult, check_on_divergence, check_seed
from twolink_pin.sim.references import Reference, ReferenceWarning, array_reference
from twolink_pin.sim.rollout import simulate


class ArmPlant:
    """An arm rolled out by :func:`~twolink_pin.simulate` each trial (an :class:`ilc.Plant`).

    Args:
        arm: the true arm (an :class:`~twolink_pin.Arm`).
        dt: ILC sample time [s] (the feedforward is held over each sample).
        N: samples per trial.
        q0: initial positions [rad]; default the reference's first sample, else zeros.
        v0: initial velocities [rad/s]; default zeros (at rest).
        feedback: PD feedback inside each trial, or ``None`` (then ``reference`` is optional).
        reference: a :class:`~twolink_pin.sim.references.Reference` or positions ``(N+1, nq)``
            [rad] for the feedback; :attr:`output_reference` gives the ILC reference from it.
        options: the :class:`~twolink_pin.sim.options.RolloutOptions` of every trial (torque
            limit, noise, effects of the true arm, sub-steps, speed guard, path, strictness);
            ``None`` for the defaults. With noise or random effects (initial-state spread, a
            random load), every trial draws fresh from one stream of ``seed``.
        seed: seed of the noise stream.
        offset: 0 (default, ``y_j = q(t_j)``) or 1 (``y_j = q(t_{j+1})``).
        on_divergence: ``"nan"`` (NaN outputs from the divergence on) or ``"raise"``.

    Attributes:
        last_result: the :class:`~twolink_pin.SimResult` of the last trial (``None`` before the
            first): its ``q``, ``v`` and ``tau`` are what a model-based law linearises along.
        trials_run: number of trials simulated so far.
        q0: the nominal initial positions of every trial [rad]; ``v0`` the velocities (a trial
            starts there plus its draw of ``options.effects.initial_state``, if any).
        options: the rollout options of every trial.
    """

    def __init__(
        self,
        arm: Any,
        dt: float,
        N: int,
        q0: ArrayLike | None = None,
        v0: ArrayLike | None = None,
        feedback: PDFeedback | None = None,
        reference: Reference | ArrayLike | None = None,
        *,
        options: RolloutOptions | None = None,
        seed: int | np.random.SeedSequence | np.random.Generator | None = None,
        offset: Literal[0, 1] = 0,
        on_divergence: Literal["nan", "raise"] = "nan",
    ) -> None:
        from twolink_pin.sim.prepare import arm_parts, prepare

        model, _ = arm_parts(arm)
        self.arm = arm
        self._nq, self._nv = int(model.nq), int(model.nv)
        self._dt = as_scalar("dt", dt, low=0.0, strict=True)
        if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 2:
            raise InputError(f"N: expected an integer >= 2, got {N!r}", "N")
        self._n = int(N)
        if offset not in (0, 1):
            raise InputError(f"offset: expected 0 or 1, got {offset!r}", "offset")
        check_on_divergence(on_divergence, ("nan", "raise"))
        check_seed(seed)
        self.offset: Literal[0, 1] = offset
        self.on_divergence = on_divergence
        self.reference: Reference | None = None
        if reference is not None:
            ref = (
                reference if isinstance(reference, Reference) else array_reference(reference, dt=dt)
            )
            if ref.q.shape != (self._n + 1, self._nq):
                raise InputError(
                    f"reference: expected shape ({self._n + 1}, {self._nq}) (N+1 samples), got "
                    f"{ref.q.shape}; a reference made with the plant's N has N+1 samples (or use "
                    "ArmPlant.from_reference)",
                    "reference",
                )
            self.reference = ref
        self.feedback = feedback
        self.options = as_options(options)
        self._rng = (
            np.random.default_rng(seed) if not isinstance(seed, np.random.Generator) else seed
        )
        self.last_result: SimResult | None = None
        self.trials_run = 0
        # check every option once (errors name the argument) and fix q0 / v0
        problem = prepare(
            [arm], np.zeros((self._n, self._nv)), self._dt, q0, v0, feedback, self.reference,
            self.options, seeds=[0], batched=False,
        )  # fmt: skip
        self.q0: FloatArray = problem.q0[0].copy()  # nominal: a trial adds its variation
        self.v0: FloatArray = problem.v0[0].copy()
        if feedback is None:
            _warn_if_it_falls(model, self.q0)

    @classmethod
    def from_reference(cls, arm: Any, reference: Reference, **kwargs: Any) -> ArmPlant:
        """The plant a :class:`~twolink_pin.sim.references.Reference` is made for.

        ``dt`` and ``N`` are the reference's (``N + 1`` samples -> ``N`` per trial); the other
        arguments are :class:`ArmPlant`'s, by keyword.

        Raises:
            InputError: ``reference`` is not a :class:`~twolink_pin.sim.references.Reference`.
        """
        if not isinstance(reference, Reference):
            raise InputError(
                f"reference: expected a Reference, got {type(reference).__name__}", "reference"
            )
        return cls(arm, reference.dt, reference.n_samples, reference=reference, **kwargs)

    # -- ilc.Plant protocol ----------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Samples per trial N."""
        return self._n

    @property
    def n_inputs(self) -> int:
        """Inputs m: one torque per joint."""
        return self._nv

    @property
    def n_outputs(self) -> int:
        """Outputs p: one angle per joint."""
        return self._nq

    @property
    def dt(self) -> float:
        """ILC sample time [s]."""
        return self._dt

    @property
    def relative_degree(self) -> int:
        """1 with ``offset=0`` (``u_j`` first shows in ``y_{j+1}``), 0 with ``offset=1``."""
        return 1 - self.offset

    @property
    def initial_output(self) -> Callable[[], FloatArray] | None:
        """With ``offset=0``, a function giving the fixed ``y_0 = q0``; else ``None``."""
        if self.offset != 0:
            return None
        q0 = self.q0
        return lambda: q0.copy()

    @property
    def output_reference(self) -> FloatArray:
        """The ``(N, nq)`` reference for :func:`ilc.run`: reference positions on the outputs."""
        if self.reference is None:
            raise InputError("reference: this plant was built without a reference", "reference")
        return self.reference.outputs(self.offset)

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """One trial: feedforward ``u`` ``(N, nv)`` [N m] -> measured angles ``y`` ``(N, nq)``.

        Raises:
            InputError: ``u`` of the wrong shape or non-finite.
            SimulationError: the rollout diverged and ``on_divergence="raise"``.
        """
        u_ = as_matrix("u", u, (self._n, self._nv))
        with warnings.catch_warnings():  # a reference away from q0 was reported at construction
            warnings.simplefilter("ignore", ReferenceWarning)
            result = simulate(
                self.arm, u_, self._dt, self.q0, self.v0, self.feedback, self.reference,
                options=self.options, seed=self._rng, on_divergence="flag",
            )  # fmt: skip
        self.last_result = result
        self.trials_run += 1
        y = np.array(result.q_meas[self.offset : self.offset + self._n])
        at = result.diverged_at
        if isinstance(at, int):
            if self.on_divergence == "raise":
                raise SimulationError(
                    f"ArmPlant: trial {self.trials_run} diverged at sample {at} (t = "
                    f"{at * self._dt:g} s)",
                    at,
                )
            y[max(at - self.offset, 0) :] = np.nan
        return y


#: gravity torque at the start [N m] above which an arm without feedback is said to fall
FALLS_ABOVE = 1e-6


def _warn_if_it_falls(model: Any, q0: FloatArray) -> None:
    """A :class:`~twolink_pin.ModelWarning` when gravity moves the arm at ``q0``: with no
    feedback and a zero first feedforward, the first trial falls."""
    import pinocchio as pin

    torque = np.asarray(pin.computeGeneralizedGravity(model, model.createData(), q0), dtype=float)
    worst = float(np.max(np.abs(torque))) if torque.size else 0.0
    if worst > FALLS_ABOVE:
        warnings.warn(
            f"feedback: none, on an arm that gravity moves at q0 (gravity torque up to "
            f"{worst:.3g} N m): from a zero feedforward the first trial will fall and may "
            "diverge; add feedback "
            "(feedback=PDFeedback(kp, kd), e.g. the gains of "
            "twolink_pin.learning.feedback_design.design_pd) or start from the inverse "
            "dynamics (ILCSetup(u0='model'))",
            ModelWarning,
            stacklevel=3,
        )
