"""The frequency-domain condition of :func:`ilc.analyze` for LTI plants and laws.

For a plant ``P(z)``, a law ``L(z)`` and an optional zero-phase Q-filter ``|Q(w)|`` (edge
effects of the finite horizon ignored),

.. math::

    \\|T\\| \\le \\sup_{w \\in [0, \\pi]} \\sigma_{\\max}\\big(Q(w) (I - L P)(e^{j w})\\big),

so a value below 1 is sufficient for monotonic convergence. A pole of ``P`` on the unit circle
(an integrator at ``w = 0``) makes the supremum infinite.
"""

from __future__ import annotations

import numpy as np

from ilc.exceptions import NonFiniteError
from ilc.law import LearningLaw
from ilc.model import FrequencyModel, sigma_max
from ilc.plant import LiftedPlant


def frequency_norm(plant: LiftedPlant, law: LearningLaw, n_frequencies: int) -> float | None:
    """``sup_w sigma_max(Q (I - L P))`` on ``n_frequencies`` points of ``[0, pi]``.

    Args:
        plant: the plant (None is returned unless it has ``frequency_response``).
        law: a set-up law (None is returned unless it is LTI: ``frequency_response``).
        n_frequencies: grid size >= 1.

    Returns:
        The supremum on the grid; inf with a pole of ``P`` on it; None when not LTI.

    Raises:
        NonFiniteError: the law's response, or its product with the plant's, overflows.
    """
    if not isinstance(plant, FrequencyModel):
        return None
    w = np.linspace(0.0, np.pi, n_frequencies)
    lz = law.frequency_response(w)
    if lz is None:
        return None
    pz = plant.frequency_response(w)  # (nw, p, m); inf at a pole on the unit circle
    qz = law.q_response(w)
    if qz is None:
        mat = np.eye(plant.n_outputs)[None] - pz @ lz  # (nw, p, p)
    else:
        mat = qz[:, None, None] * (np.eye(plant.n_inputs)[None] - lz @ pz)
    pole = ~np.isfinite(pz).all(axis=(1, 2))
    bad = ~np.isfinite(mat).all(axis=(1, 2)) & ~pole
    if bad.any():
        raise NonFiniteError(
            f"law: expected a finite frequency response of Q (I - L P), got NaN/inf at "
            f"{int(bad.sum())} of {w.size} frequencies from {law!r} on {plant!r} (the gain is "
            f"too large for the plant's response); use a smaller gain",
            "law",
        )
    if pole.any():
        return float("inf")
    return float(sigma_max(mat).max())
