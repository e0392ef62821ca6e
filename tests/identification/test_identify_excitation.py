"""The excitation check: singular values reported, a poor motion warned about by name."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from ident_setups import DT, random_two_link

from twolink_pin import Arm, Noise, PDFeedback, RolloutOptions, quintic_reference, simulate
from twolink_pin.exceptions import IdentificationWarning, ModelWarning
from twolink_pin.identification import identify

TRUE = random_two_link(0)


def _trial(goal: list[float]) -> object:
    ref = quintic_reference([-np.pi / 2, 0.0], goal, N=6000, dt=DT, duration=4.0)
    return simulate(
        TRUE, np.zeros((6000, 2)), DT, feedback=PDFeedback([50.0, 20.0], [5.0, 2.0]),
        reference=ref, options=RolloutOptions(noise=Noise(position=1e-4)), seed=0,
    )  # fmt: skip


def test_a_rich_motion_excites_every_base_parameter_without_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)
        result = identify(Arm.paper(), _trial([0.0, np.pi / 2]), "links")
    assert result.excitation.sufficient and result.base_identified.all()
    s = result.singular_values
    assert s.shape == (6,) and np.all(np.diff(s) <= 0) and s[-1] > 1e-3 * s[0]
    assert np.isfinite(result.base_standard_errors).all()


def test_holding_still_warns_naming_the_directions_it_cannot_see() -> None:
    with pytest.warns(
        IdentificationWarning, match=r"hardly excite.*lean on the prior: .*link1\.mc_x"
    ):
        result = identify(Arm.paper(), _trial([-np.pi / 2, 0.0]), "links")
    assert issubclass(IdentificationWarning, ModelWarning)
    assert len(result.excitation.unexcited) == 2
    assert result.excitation.directions.shape == (2, 6)
    assert set(result.excitation.unexcited) <= set(result.unidentifiable)
    assert result.condition_number > 1e3
    # hanging still, gravity sees link1.mc_z, hardly link1.mc_x (cos q1 ~ 0): its standard
    # error is ten thousand times the rich motion's (the prior's, nearly)
    rich = identify(Arm.paper(), _trial([0.0, np.pi / 2]), "links")
    se, se_rich = result.base_standard_errors, rich.base_standard_errors
    assert se[0] > 1e4 * se_rich[0]
    prior_se = np.sqrt(0.3**2 + 0.3**2)  # link1.mc_x + 0.3 link2.m, scales m l and m
    assert 0.1 * prior_se < se[0] < prior_se


def test_without_a_prior_unexcited_directions_have_infinite_errors() -> None:
    with pytest.warns(IdentificationWarning):
        result = identify(Arm.paper(), _trial([-np.pi / 2, 0.0]), "links", prior_weight=0.0)
    assert np.isinf(result.base_standard_errors[0]) and not result.base_identified[0]
    assert np.isinf(result.standard_errors).any()  # the consistent fit has no prior either


def test_the_threshold_sets_what_counts_as_excited() -> None:
    trial = _trial([-np.pi / 2, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)
        result = identify(Arm.paper(), trial, "links", threshold=1e-6)
    assert result.excitation.sufficient
