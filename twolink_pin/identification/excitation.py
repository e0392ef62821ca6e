r"""How well a motion excites the base parameters: singular values of the weighted regressor.

The base regressor :math:`A_\beta` of the given trials, rows weighted by the joints' residual
deviations and columns scaled to unit norm (so units do not matter), has singular values
:math:`\sigma_1 \ge \dots \ge \sigma_r`; its condition number is
:math:`\kappa = \sigma_1 / \sigma_r`. A right singular vector whose
:math:`\sigma_i < \text{threshold} \cdot \sigma_1` is a combination of base parameters the
motion hardly changes the torques along: estimated from the data alone it would be noise, so
:func:`~twolink_pin.identification.identify` warns
(:class:`~twolink_pin.exceptions.IdentificationWarning`) naming it, and its estimate leans on
the prior there (:mod:`~twolink_pin.identification.base_fit`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twolink_pin._validation import FloatArray
from twolink_pin.identification.base_parameters import combination

#: default relative singular value below which a direction counts as not excited
DEFAULT_THRESHOLD = 1e-3

#: terms of a direction smaller than this (relative to its largest) are left out of its name
_TERM_CUTOFF = 0.05


@dataclass(frozen=True)
class Excitation:
    """The excitation of the base parameters by the given motion.

    Attributes:
        singular_values: of the weighted, column-scaled base regressor, largest first.
        condition_number: largest over smallest singular value (``inf`` if one is zero).
        threshold: relative singular value below which a direction is not excited.
        unexcited: each direction not excited, as a combination of base parameters (largest
            coefficient 1), with its relative singular value.
        directions: ``(k, n_base)`` those directions (unit vectors in unscaled units).
    """

    singular_values: FloatArray
    condition_number: float
    threshold: float
    unexcited: tuple[str, ...]
    directions: FloatArray

    @property
    def sufficient(self) -> bool:
        """Whether every base parameter direction is excited."""
        return not self.unexcited


@dataclass(frozen=True)
class Decomposition:
    """The SVD of the weighted, column-scaled base regressor ``A_w diag(1/scale) = U S V^T``."""

    u: FloatArray
    s: FloatArray
    vt: FloatArray
    scale: FloatArray


def decompose(a_w: FloatArray) -> Decomposition:
    """SVD of ``a_w`` (rows weighted) after scaling its columns to unit norm."""
    scale = np.linalg.norm(a_w, axis=0)
    scale[scale == 0.0] = 1.0
    u, s, vt = np.linalg.svd(a_w / scale, full_matrices=False)
    return Decomposition(u, s, vt, scale)


def excitation(dec: Decomposition, base_names: tuple[str, ...], threshold: float) -> Excitation:
    """The :class:`Excitation` report of a decomposition of the base regressor."""
    s = dec.s
    top = float(s[0]) if s.size else 0.0
    cond = float(top / s[-1]) if s.size and s[-1] > 0 else float("inf")
    bad = np.flatnonzero(s < threshold * top) if s.size else np.zeros(0, int)
    names, dirs = [], []
    for i in bad:
        d = dec.vt[i] / dec.scale  # direction in the unscaled base parameters
        d = d / np.linalg.norm(d)
        lead = d / d[np.argmax(np.abs(d))]
        lead[np.abs(lead) < _TERM_CUTOFF] = 0.0
        rel = float(s[i] / top) if top > 0 else 0.0
        names.append(f"{combination(lead, base_names)} (relative singular value {rel:.2g})")
        dirs.append(d)
    directions = np.array(dirs) if dirs else np.zeros((0, len(base_names)))
    return Excitation(s.copy(), cond, threshold, tuple(names), directions)
