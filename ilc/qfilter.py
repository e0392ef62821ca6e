"""Zero-phase Q-filter around any learning law: :class:`QFilter`.

.. math:: u_{k+1} = Q\\big(\\text{law}(u_k, e_k)\\big)

e.g. ``u_{k+1} = Q(u_k + L e_k)`` for a P/D-type inner law, with ``Q`` a Butterworth low-pass
run forward and backward (``scipy.signal.filtfilt``, Gustafsson's edge initialisation, which
keeps the finite-horizon operator closest to its frequency response): zero phase, magnitude
``|H(e^{jw})|^2``. Input samples that influence no output in the horizon (the last ``r``
samples, ``r`` the relative degree) are set to 0 after filtering: otherwise the filter, which
passes DC, would carry them from trial to trial with an eigenvalue ~1 that no error can correct.
A Q-filter trades zero asymptotic error for robustness: the LTI frequency-domain condition
``sup_w sigma_max(Q (I - L P)) < 1`` (:func:`ilc.analyze`) can hold where ``I - L P`` alone
exceeds 1 at high frequency, and the learned input stays smooth.
"""

from __future__ import annotations

import warnings

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError, ShapeError
from ilc.law import LearningLaw, Trial
from ilc.model import quiet
from ilc.plant import Plant


class QFilter(LearningLaw):
    """Wrap a law in a zero-phase Butterworth low-pass Q-filter. O(N m) per update.

    Args:
        law: the inner :class:`ilc.LearningLaw`.
        cutoff: -3 dB frequency of one pass [Hz], below the Nyquist ``1 / (2 dt)``.
        order: Butterworth order (>= 1) of one pass; the zero-phase filter has twice the order.
    """

    input_identity = False

    def __init__(self, law: LearningLaw, cutoff: float, order: int = 2) -> None:
        self.law: LearningLaw = v.as_instance("law", law, LearningLaw)
        self.cutoff = v.positive("cutoff", cutoff)
        self.order = v.as_int("order", order, minimum=1)

    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind the inner law and design the filter for the plant's sample time."""
        super().setup(plant, reference, mask)
        self.law.setup(plant, reference, self.mask)
        nyquist = 0.5 / self.dt
        if not self.cutoff < nyquist:
            raise ILCValueError(
                f"cutoff: expected a frequency below the Nyquist {nyquist:g} Hz, "
                f"got {self.cutoff:g}",
                "cutoff",
            )
        self.min_samples = 3 * (self.order + 1)  # filtfilt's padding: 3 max(len(a), len(b))
        if self.n_samples <= self.min_samples:
            raise ShapeError(
                f"plant.n_samples: expected more than {self.min_samples} samples for an order-"
                f"{self.order} zero-phase filter, got {self.n_samples}",
                "n_samples",
            )
        import scipy.signal  # lazy: keeps `import ilc` cheap

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # overflow: checked below
            try:
                self.b, self.a = scipy.signal.butter(self.order, self.cutoff, fs=1.0 / self.dt)
            except ValueError as exc:  # e.g. 5e-324 Hz: the normalized frequency underflows
                raise ILCValueError(
                    f"cutoff: expected a frequency the filter can be designed for, got "
                    f"{self.cutoff:g} Hz ({exc})",
                    "cutoff",
                ) from None
        if not (np.all(np.isfinite(self.a)) and np.all(np.isfinite(self.b))):
            raise ILCValueError(
                f"order: expected an order whose Butterworth coefficients are finite, got "
                f"{self.order} (they overflow); use a lower order",
                "order",
            )
        self._dead = self.dead_inputs

    def filter(self, x: np.ndarray) -> np.ndarray:
        """Apply ``Q`` along time to ``x`` ``(N, k)``."""
        self._require_setup()
        xx = v.finite_array("x", x, ndim=2)
        if xx.shape[0] != self.n_samples:
            raise ShapeError(f"x: expected shape ({self.n_samples}, k), got {xx.shape}", "x")
        import scipy.signal  # lazy: keeps `import ilc` cheap

        return np.asarray(scipy.signal.filtfilt(self.b, self.a, xx, axis=0, method="gust"))

    @quiet()
    def setup_bytes(self, n_samples: int, n_inputs: int, n_outputs: int, n_states: int) -> float:
        """The inner law's, and the zero-phase filter's padded working arrays (measured: 3.4 KB
        per sample at N = 10^4, m = p = 1) [bytes]."""
        inner = self.law.setup_bytes(n_samples, n_inputs, n_outputs, n_states)
        return inner + 4096.0 * float(n_samples) * float(max(n_inputs, n_outputs))

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """``Q(law.update(u, e, trial))``, dead input samples set to 0.

        A non-finite inner update is returned unfiltered (:func:`ilc.run` reports divergence).
        """
        self._require_setup()
        inner = v.real_array("law.update()", self.law.update(u, e, trial))
        if not np.all(np.isfinite(inner)):  # scipy's filter would raise a raw ValueError
            return inner
        out = self.filter(inner)
        out[self._dead] = 0.0
        return out

    def frequency_response(self, w: np.ndarray) -> np.ndarray | None:
        """The inner law's ``L(e^{j w})`` (None if it is not LTI)."""
        return self.law.frequency_response(w)

    def q_response(self, w: np.ndarray) -> np.ndarray:
        """``|H(e^{j w})|^2`` ``(len(w),)``, the zero-phase filter's (real) response."""
        self._require_setup()
        import scipy.signal  # lazy: keeps `import ilc` cheap

        _, h = scipy.signal.freqz(self.b, self.a, worN=v.finite_array("w", w, ndim=1))
        return np.asarray(np.abs(h) ** 2)

    def __repr__(self) -> str:
        return f"QFilter({self.law!r}, cutoff={self.cutoff:g}, order={self.order})"
