"""Model-free P-, D- and PD-type laws (Arimoto's D-type is the seed paper's eq. 7).

All three are one update, with gains ``K_p``, ``K_d`` scalar (times identity) or ``(m, p)``:

.. math::

    u_{k+1}(t_j) = u_k(t_j) + K_p \\tilde e_k(t_{j+\\ell}) + K_d \\dot{\\tilde e}_k(t_{j+\\ell}),

where ``ell`` is the **lead** (samples) and ``\\dot{\\tilde e}`` the chosen difference of the
error ``\\tilde e``. ``\\tilde e`` is ``e`` with the samples no input can influence set to 0 (option
``exclude_uninfluenceable``, default True). Samples past the horizon count as 0.

Why the defaults (``lead=1``, ``derivative="backward"``, uninfluenceable samples zeroed):

- Under a zero-order hold ``u(t_j)`` first shows in ``y(t_{j+1})`` (first Markov parameter
  ``C B_d``, nonzero even when the continuous plant has relative degree 2, as eq. 8 with
  ``y = theta`` has: ``C B_d ~ C A B dt^2 / 2``). With ``lead=0`` the lifted update reads only
  errors at or before ``t_j``, the trial-to-trial error map ``I - G L`` is unit lower
  triangular, its spectral radius is exactly 1 and the law cannot converge (the paper's literal
  ``u_{k+1}(t) = u_k(t) + L de_k(t)/dt`` sampled on the same grid is this case).
- ``lead=1`` with the backward difference gives ``(e_{j+1} - e_j)/dt``, the forward difference
  at ``t_j``: the error map's diagonal blocks are ``I - C B_d K_d / dt``, so the law converges
  (asymptotically) iff all their eigenvalues lie in the unit disc.
- A D-type law only learns error *changes*: its fixed point is ``e(t_j) = e(t_0)`` for all j.
  With a step reference from rest ``e(t_0) = r(t_0) - y(t_0)`` is fixed by ``x_0`` (1 rad on
  eq. 8), so the D-type would converge to ``y = 0``. Zeroing the uninfluenceable samples (the
  usual ``e_k(0) = 0`` assumption of Arimoto's theory, i.e. re-basing the reference at the
  initial output) removes that fixed point.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.law import LearningLaw, Trial
from ilc.model import quiet
from ilc.plant import Plant

DERIVATIVES = ("backward", "forward", "central")


class PDType(LearningLaw):
    """PD-type law ``u_{k+1}(t_j) = u_k(t_j) + K_p e(t_{j+l}) + K_d de/dt(t_{j+l})``.

    O(N m p) per update. See the module docstring for the options and defaults.

    Args:
        kp: proportional gain, scalar or ``(m, p)`` [input units / output units].
        kd: derivative gain, scalar or ``(m, p)`` [input units s / output units].
        derivative: ``"backward"`` ``(e_j - e_{j-1})/dt`` (default), ``"forward"``
            ``(e_{j+1} - e_j)/dt`` or ``"central"`` (``numpy.gradient``).
        lead: samples by which the error leads the input, >= 0 (default 1).
        exclude_uninfluenceable: zero the error where the input has no influence (default True).
    """

    _kp_name = "kp"  # the argument names in messages (PType and DType call theirs "gain")
    _kd_name = "kd"

    def __init__(
        self,
        kp: Any = 0.0,
        kd: Any = 0.0,
        derivative: str = "backward",
        lead: int = 1,
        exclude_uninfluenceable: bool = True,
    ) -> None:
        # subclasses name their one gain "gain": messages must name the argument the user gave
        self._kp_raw = v.gain_value(self._kp_name, kp)
        self._kd_raw = v.gain_value(self._kd_name, kd)
        self.derivative = v.as_choice("derivative", derivative, DERIVATIVES)
        self.lead = v.as_int("lead", lead, minimum=0)
        self.exclude_uninfluenceable = v.as_flag("exclude_uninfluenceable", exclude_uninfluenceable)
        self.kp = np.zeros((0, 0))
        self.kd = np.zeros((0, 0))

    def setup(self, plant: Plant, reference: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind to the plant; checks the gains' shape ``(m, p)``."""
        super().setup(plant, reference, mask)
        self.kp = v.gain(self._kp_name, self._kp_raw, self.n_inputs, self.n_outputs)
        self.kd = v.gain(self._kd_name, self._kd_raw, self.n_inputs, self.n_outputs)

    def _shifted(self, x: np.ndarray) -> np.ndarray:
        if self.lead == 0:
            return x
        out = np.zeros_like(x)
        if self.lead < x.shape[0]:
            out[: x.shape[0] - self.lead] = x[self.lead :]
        return out

    def _difference(self, e: np.ndarray) -> np.ndarray:
        d = np.zeros_like(e)
        if self.derivative == "backward":
            d[1:] = e[1:] - e[:-1]
        elif self.derivative == "forward":
            d[:-1] = e[1:] - e[:-1]
        else:
            return np.asarray(np.gradient(e, self.dt, axis=0))
        return d / self.dt

    @quiet()
    def correction(self, e: np.ndarray) -> np.ndarray:
        """The input change ``K_p e(t_{j+l}) + K_d de/dt(t_{j+l})`` ``(N, m)``."""
        self._require_setup()
        ee = self._error(e)
        if self.exclude_uninfluenceable:
            ee[~self.mask] = 0.0
        out = np.zeros((self.n_samples, self.n_inputs))
        if np.any(self.kp):
            out += self._shifted(ee) @ self.kp.T
        if np.any(self.kd):
            out += self._shifted(self._difference(ee)) @ self.kd.T
        return out

    def update(self, u: np.ndarray, e: np.ndarray, trial: Trial) -> np.ndarray:
        """``u + correction(e)``."""
        return self._input(u) + self.correction(e)

    def frequency_response(self, w: np.ndarray) -> np.ndarray:
        """``L(z) = z^l (K_p + K_d D(z))`` at ``z = e^{j w}``, ``(len(w), m, p)``."""
        self._require_setup()
        z = np.exp(1j * v.finite_array("w", w, ndim=1))
        if self.derivative == "backward":
            dz = (1 - 1 / z) / self.dt
        elif self.derivative == "forward":
            dz = (z - 1) / self.dt
        else:
            dz = (z - 1 / z) / (2 * self.dt)
        lead = z**self.lead
        return lead[:, None, None] * (self.kp[None] + dz[:, None, None] * self.kd[None])

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(kp={self._kp_raw.tolist()}, kd={self._kd_raw.tolist()}, "
            f"derivative={self.derivative!r}, lead={self.lead})"
        )


class PType(PDType):
    """P-type law ``u_{k+1}(t_j) = u_k(t_j) + L e_k(t_{j+l})`` (lead ``l = 1`` by default).

    Args:
        gain: ``L``, scalar or ``(m, p)``.
        lead: samples by which the error leads the input (default 1).
        exclude_uninfluenceable: zero the error where the input has no influence.
    """

    _kp_name = "gain"

    def __init__(self, gain: Any, lead: int = 1, exclude_uninfluenceable: bool = True) -> None:
        super().__init__(
            kp=gain, kd=0.0, lead=lead, exclude_uninfluenceable=exclude_uninfluenceable
        )

    def __repr__(self) -> str:
        return f"PType(gain={self._kp_raw.tolist()}, lead={self.lead})"


class DType(PDType):
    """Arimoto's D-type law (the paper's eq. 7), sampled: ``u_{k+1} = u_k + L de_k/dt``.

    .. math:: u_{k+1}(t_j) = u_k(t_j) + L\\, \\dot e_k(t_{j+l})

    Defaults ``lead=1``, ``derivative="backward"``: the forward difference
    ``(e_{j+1} - e_j)/dt`` at ``t_j``. ``DType(L, lead=0, exclude_uninfluenceable=False)`` is the
    paper's literal law on the sample grid; its error map has spectral radius 1 (see the module
    docstring).

    Args:
        gain: ``L``, scalar or ``(m, p)`` [input units s / output units].
        derivative: ``"backward"``, ``"forward"`` or ``"central"``.
        lead: samples by which the error leads the input (default 1).
        exclude_uninfluenceable: zero the error where the input has no influence.
    """

    _kd_name = "gain"

    def __init__(
        self,
        gain: Any,
        derivative: str = "backward",
        lead: int = 1,
        exclude_uninfluenceable: bool = True,
    ) -> None:
        super().__init__(
            kp=0.0,
            kd=gain,
            derivative=derivative,
            lead=lead,
            exclude_uninfluenceable=exclude_uninfluenceable,
        )

    def __repr__(self) -> str:
        return (
            f"DType(gain={self._kd_raw.tolist()}, derivative={self.derivative!r}, lead={self.lead})"
        )
