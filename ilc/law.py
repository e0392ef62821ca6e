"""The learning-law interface: :class:`LearningLaw` and the :class:`Trial` record it is given.

A law turns the last trial into the next input. :func:`ilc.run` calls ``law.setup(plant,
reference)`` once before the first trial, then after every trial k

.. math:: u_{k+1} = \\text{law.update}(u_k, e_k, \\text{trial}_k), \\qquad e_k = r - y_k.

``trial`` carries the trial index, ``u``, ``y``, ``e``, the reference, the plant and the stop
rule's samples, so a model-based law can query the plant (e.g. its last state
trajectory). Subclasses implement :meth:`LearningLaw.update` (and, optionally,
:meth:`LearningLaw.setup` calling ``super().setup(...)`` first, and
:meth:`LearningLaw.frequency_response` for LTI laws). A law must be linear in ``(u, e)`` for
:func:`ilc.analyze`, which probes it through :meth:`LearningLaw.lifted_update`.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from ilc import _validate as v
from ilc.exceptions import NotSetUpError
from ilc.plant import Plant, as_plant, influence_mask


@dataclass(frozen=True)
class Trial:
    """What a learning law sees of one trial.

    Attributes:
        index: 0-based trial index k (0 for the first; ``ILCResult.reason`` and ``n_trials``
            count from 1, so this is trial ``index + 1`` there).
        u: input ``(N, m)``.
        y: output ``(N, p)``.
        e: error ``r - y`` ``(N, p)``.
        reference: ``r`` ``(N, p)``.
        plant: the plant that ran the trial (a :class:`ilc.Plant`).
        mask: ``(N, p)`` bool, the samples the stop rule reads (by default those the input can
            influence).
    """

    index: int
    u: np.ndarray
    y: np.ndarray
    e: np.ndarray
    reference: np.ndarray
    plant: Plant
    mask: np.ndarray


class LearningLaw(abc.ABC):
    """Base class of learning laws ``u_{k+1} = f(u_k, e_k)``.

    After :meth:`setup` the attributes ``plant``, ``reference`` ``(N, p)``, ``mask`` ``(N, p)``,
    ``n_samples``, ``n_inputs``, ``n_outputs`` and ``dt`` [s] are set.
    """

    #: True when the law has the form ``u_{k+1} = u_k + L e_k`` (analysis uses the error map).
    input_identity: bool = True

    plant: Plant
    reference: np.ndarray
    mask: np.ndarray
    n_samples: int
    n_inputs: int
    n_outputs: int
    dt: float

    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind the law to a plant and reference; called once by :func:`ilc.run`.

        Args:
            plant: a :class:`ilc.Plant`.
            reference: ``(N, p)``.
            mask: ``(N, p)`` bool influenceable samples; from the plant's relative degree when
                None.
        """
        self.plant = as_plant("plant", plant)
        self.n_samples = int(plant.n_samples)
        self.n_inputs = int(plant.n_inputs)
        self.n_outputs = int(plant.n_outputs)
        self.dt = float(plant.dt)
        self.reference = v.trajectory("reference", reference, self.n_samples, self.n_outputs)
        if mask is None:
            mask = influence_mask(plant)
        shape = (self.n_samples, self.n_outputs)
        try:
            arr = np.asarray(mask)
        except (TypeError, ValueError):  # ragged nested lists
            arr = np.asarray(None)
        if arr.dtype.kind not in "biu" or arr.size != shape[0] * shape[1]:
            raise v.ShapeError(
                f"mask: expected a bool array of shape {shape} (n_samples, n_outputs), got "
                f"{arr.dtype} {arr.shape}",
                "mask",
            )
        self.mask = arr.astype(bool, copy=False).reshape(shape)
        self._is_setup = True

    def setup_bytes(self, n_samples: int, n_inputs: int, n_outputs: int, n_states: int) -> float:
        """Memory [bytes] that :meth:`setup` and the updates allocate beyond the O(N (m + p))
        working arrays :func:`ilc.run` counts itself (:mod:`ilc.memory`); a float, so an
        absurd size stays finite or ``inf``.

        The default: nothing more, or the inner law's for a wrapper (a law with a ``law``
        attribute, e.g. :class:`ilc.QFilter`). Laws with lifted matrices override it.
        """
        inner = getattr(self, "law", None)
        if isinstance(inner, LearningLaw):
            return inner.setup_bytes(n_samples, n_inputs, n_outputs, n_states)
        return 0.0

    @property
    def dead_inputs(self) -> np.ndarray:
        """``(N,)`` bool: input samples that influence no sample of :attr:`mask` (the tail).

        Input ``u(t_k)`` reaches output ``i`` from ``t_{k + r_i}`` on, ``r_i`` its relative
        degree (the first True row of ``mask[:, i]``), so samples ``k >= N - min_i r_i`` reach
        nothing within the horizon.
        """
        self._require_setup()
        first = [int(np.argmax(col)) if col.any() else self.n_samples for col in self.mask.T]
        return np.arange(self.n_samples) >= self.n_samples - min(first)

    @property
    def is_setup(self) -> bool:
        """Whether :meth:`setup` has been called."""
        return getattr(self, "_is_setup", False)

    @property
    def _model_argument(self) -> str:
        """Where a model-based law's model came from, for messages: ``"model"`` or ``"plant"``."""
        return "plant" if getattr(self, "model_arg", None) is None else "model"

    def _input(self, u: object) -> np.ndarray:
        """A trial input ``(N, m)`` checked (real, finite, of the plant's shape); a law not set
        up yet raises :class:`~ilc.exceptions.NotSetUpError`."""
        self._require_setup()
        return v.trajectory("u", u, self.n_samples, self.n_inputs)

    def _error(self, e: object) -> np.ndarray:
        """A trial error ``(N, p)`` checked (real, finite, of the plant's shape)."""
        return v.trajectory("e", e, self.n_samples, self.n_outputs)

    def _require_setup(self) -> None:
        if not self.is_setup:
            raise NotSetUpError(
                f"{type(self).__name__}: call setup(plant, reference) (ilc.run does) before update"
            )

    @abc.abstractmethod
    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """Next trial's input.

        Args:
            u: this trial's input ``(N, m)``.
            e: this trial's error ``(N, p)``.
            trial: the full record of this trial.

        Returns:
            ``u_{k+1}`` ``(N, m)``.
        """

    def frequency_response(self, w: np.ndarray) -> np.ndarray | None:
        """``L(e^{j w})`` ``(len(w), m, p)`` for an LTI law ignoring edge effects, else None.

        Args:
            w: frequencies [rad/sample].
        """
        return None

    def q_response(self, w: np.ndarray) -> np.ndarray | None:
        """Magnitude of the Q-filter ``(len(w),)``, for laws wrapped in one; None otherwise."""
        return None

    def lifted_update(self) -> tuple[np.ndarray, np.ndarray]:
        """Matrices ``(T_u, T_e)`` with ``u_{k+1} = T_u u_k + T_e e_k`` (flattened row-major).

        The default probes :meth:`update` with unit vectors (exact for linear laws; ``N (m + p)``
        updates, O(N^2) memory). ``T_u`` is the identity when :attr:`input_identity`.
        """
        self._require_setup()
        n, m, p = self.n_samples, self.n_inputs, self.n_outputs
        zu, ze = np.zeros((n, m)), np.zeros((n, p))
        base = self._probe(zu, ze)
        te = np.empty((n * m, n * p))
        for c in range(n * p):
            ec = ze.copy().reshape(-1)
            ec[c] = 1.0
            te[:, c] = self._probe(zu, ec.reshape(n, p)) - base
        if self.input_identity:
            return np.eye(n * m), te
        tu = np.empty((n * m, n * m))
        for c in range(n * m):
            uc = zu.copy().reshape(-1)
            uc[c] = 1.0
            tu[:, c] = self._probe(uc.reshape(n, m), ze) - base
        return tu, te

    def _probe(self, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        y = self.reference - e
        trial = Trial(0, u, y, e, self.reference, self.plant, self.mask)
        out = v.real_array("law.update()", self.update(u, e, trial))
        return out.reshape(-1)
