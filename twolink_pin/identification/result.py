"""What :func:`~twolink_pin.identification.identify` returns: :class:`Identification`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError
from twolink_pin.identification.base_parameters import BaseParameters
from twolink_pin.identification.excitation import Excitation


@dataclass(frozen=True, eq=False)
class Identification:
    """An identified arm, its parameter estimates and how much to trust them.

    Attributes:
        arm: the identified :class:`~twolink_pin.Arm` (the model arm with the estimates:
            physically consistent inertias, viscous friction as its damping, armature);
            Coulomb friction, which an ``Arm`` does not model, is only in :attr:`estimates`.
        names: the unknowns' names (:mod:`~twolink_pin.identification.unknowns`).
        estimates: their physically consistent estimates ``(n,)`` [SI units].
        standard_errors: ``(n,)`` from the regularised normal matrix: along directions the
            data do not determine they are the prior's deviation.
        prior: the model arm's values ``(n,)``.
        covariance: ``(n, n)`` of :attr:`estimates`.
        base: the base parameters (identifiable combinations) of the unknowns.
        base_estimates: least-squares estimates of the base parameters ``(n_base,)``, no
            prior except along directions the motion does not excite (there: the prior's).
        base_standard_errors: ``(n_base,)``; along unexcited directions the prior's
            deviation is included (``inf`` with ``prior_weight=0``).
        base_identified: ``(n_base,)`` bool, whether the motion identifies each (the prior's
            share of its variance at most one half).
        excitation: singular values and condition number of the base regressor.
        unidentifiable: the parameters the torques cannot determine alone (structural) and
            the combinations this motion does not excite.
        residual_rms: per joint, RMS of the (filtered) torque residual of :attr:`arm` on the
            trials [N m].
        residual_rms_prior: the same for the model arm [N m].
        residual_sigma: per joint, the residual deviation of the base fit used as weight [N m].
        n_points: torque-equation points used per trial.
        cutoff: low-pass cutoff per trial [Hz] (``None``: unfiltered).
        decimation: decimation per trial.
        success: whether the consistent solve met its tolerance.
        message: the solver's message.
    """

    arm: Any
    names: tuple[str, ...]
    estimates: FloatArray
    standard_errors: FloatArray
    prior: FloatArray
    covariance: FloatArray
    base: BaseParameters
    base_estimates: FloatArray
    base_standard_errors: FloatArray
    base_identified: NDArray[np.bool_]
    excitation: Excitation
    unidentifiable: tuple[str, ...]
    residual_rms: FloatArray
    residual_rms_prior: FloatArray
    residual_sigma: FloatArray
    n_points: tuple[int, ...]
    cutoff: tuple[float | None, ...]
    decimation: tuple[int, ...]
    success: bool
    message: str

    @property
    def singular_values(self) -> FloatArray:
        """Singular values of the weighted, column-scaled base regressor, largest first."""
        return self.excitation.singular_values

    @property
    def condition_number(self) -> float:
        """Condition number of the weighted, column-scaled base regressor."""
        return self.excitation.condition_number

    def estimate(self, name: str) -> tuple[float, float]:
        """``(estimate, standard error)`` of one unknown by name.

        Raises:
            InputError: no such unknown; the message lists them.
        """
        if name not in self.names:
            raise InputError(f"name: unknown {name!r}; unknowns: {', '.join(self.names)}", "name")
        i = self.names.index(name)
        return float(self.estimates[i]), float(self.standard_errors[i])

    def base_values(self, phi: FloatArray) -> FloatArray:
        """Base parameters ``B phi`` of values ``phi`` ``(n,)`` of the unknowns (e.g. a true
        arm's, to compare with :attr:`base_estimates`)."""
        phi = np.asarray(phi, float)
        if phi.shape != (len(self.names),):
            raise InputError(
                f"phi: expected shape ({len(self.names)},), got shape {phi.shape}", "phi"
            )
        return self.base.matrix @ phi

    def report(self) -> str:
        """A plain-text table: estimates, fit and excitation."""
        lines = [f"{'parameter':34s} {'prior':>12s} {'estimate':>12s} {'std. error':>11s}"]
        for name, p, e, s in zip(
            self.names, self.prior, self.estimates, self.standard_errors, strict=True
        ):
            lines.append(f"{name:34s} {p:12.6g} {e:12.6g} {s:11.3g}")
        lines.append(f"base parameters: {self.base.n} of {len(self.names)} unknowns")
        for combo, e, s in zip(
            self.base.combinations, self.base_estimates, self.base_standard_errors, strict=True
        ):
            lines.append(f"  {e:12.6g} +- {s:9.3g}  {combo}")
        lines.append(f"condition number {self.condition_number:.3g}")
        lines.append("torque residual RMS per joint [N m]: prior -> identified")
        for i, (p, r) in enumerate(zip(self.residual_rms_prior, self.residual_rms, strict=True)):
            lines.append(f"  joint {i + 1}: {p:.4g} -> {r:.4g}")
        if self.excitation.unexcited:
            lines.append("not excited by this motion (from the prior):")
            lines += [f"  {d}" for d in self.excitation.unexcited]
        return "\n".join(lines)
