"""Issue 13: with noise, the true base parameters lie within 3 standard errors in >= 95 % of
100 seeded runs (two-link arm, all 20 link parameters unknown, q noise 1e-4 rad)."""

from __future__ import annotations

import numpy as np
import pytest
from ident_setups import link_phi, random_two_link, two_link_trial

from twolink_pin import Arm
from twolink_pin.identification import identify


def _z_scores(n_runs: int) -> np.ndarray:
    true, model = random_two_link(3), Arm.paper()
    phi = link_phi(true)
    z = []
    for seed in range(n_runs):
        result = identify(model, two_link_trial(true, seed=seed, sigma=1e-4), "links")
        z.append((result.base_estimates - result.base_values(phi)) / result.base_standard_errors)
    return np.array(z)


@pytest.mark.slow
def test_true_values_lie_within_three_standard_errors_in_95_percent_of_100_runs() -> None:
    z = _z_scores(100)  # about 60 s: 100 rollouts of 8000 samples and their identification
    assert np.isfinite(z).all()
    inside = np.abs(z) < 3.0
    assert inside.mean(axis=0).min() >= 0.95  # every base parameter
    assert np.abs(z.mean(axis=0)).max() < 0.5  # no bias worth a standard error


def test_a_few_runs_are_within_four_standard_errors() -> None:
    z = _z_scores(3)
    assert np.abs(z).max() < 4.0
