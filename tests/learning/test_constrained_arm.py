"""ConstrainedModelBasedILC and ClippedILC on the paper arm (short horizons)."""

from __future__ import annotations

import numpy as np
import pytest

import ilc
import twolink_pin as tp
from twolink_pin.exceptions import InputError
from twolink_pin.learning.constrained import ClippedILC, ConstrainedModelBasedILC
from twolink_pin.learning.model_based import ModelBasedILC, default_r_weight


def _setup(horizon: float = 0.5):  # type: ignore[no-untyped-def]
    setup = tp.ILCSetup(horizon=horizon)
    plant, ref, model = setup.build()
    return plant, ref, model, default_r_weight(model, plant.q0)


def _limited(plant, limit):  # type: ignore[no-untyped-def]
    options = tp.RolloutOptions(torque_limit=tp.TorqueLimit(limit))
    return tp.ArmPlant(
        plant.arm, plant.dt, plant.n_samples, q0=plant.q0, feedback=plant.feedback,
        reference=plant.reference, options=options,
    )  # fmt: skip


def test_inactive_limits_equal_the_unconstrained_step() -> None:
    plant, ref, model, r = _setup()
    free = ilc.run(
        plant, ref, ModelBasedILC(model, r_weight=r), max_trials=3, tol=1e-300, stop="max"
    )
    law = ConstrainedModelBasedILC(model, r_weight=r, u_max=1e3, limit_on="feedforward")
    con = ilc.run(plant, ref, law, max_trials=3, tol=1e-300, stop="max")
    assert np.max(np.abs(con.u[-1] - free.u[-1])) < 1e-6


def test_feedforward_limits_hold_every_trial() -> None:
    plant, ref, model, r = _setup()
    free = ilc.run(
        plant, ref, ModelBasedILC(model, r_weight=r), max_trials=4, tol=1e-300, stop="max"
    )
    lim = 0.8 * np.abs(free.u[-1]).max(axis=0)
    law = ConstrainedModelBasedILC(model, r_weight=r, u_max=lim, du_max=0.05,
                                   limit_on="feedforward")  # fmt: skip
    res = ilc.run(plant, ref, law, max_trials=4, tol=1e-300, stop="max")
    for u in res.u:
        assert np.all(np.abs(u) <= lim + 1e-9)
        assert np.all(np.abs(np.diff(u, axis=0)) <= 0.05 + 1e-9)


def test_total_limits_beat_clipping_on_a_clipping_actuator() -> None:
    plant, ref, model, r = _setup(1.0)
    free = ilc.run(
        plant, ref, ModelBasedILC(model, r_weight=r), max_trials=5, tol=1e-300, stop="max"
    )
    lim = 0.8 * np.abs(free.u[-1]).max(axis=0)
    con = ilc.run(_limited(plant, lim), ref, ConstrainedModelBasedILC(model, r_weight=r, u_max=lim),
                  max_trials=5, tol=1e-300, stop="max")  # fmt: skip
    clip = ClippedILC(ModelBasedILC(model, r_weight=r), u_max=lim)
    cl = ilc.run(_limited(plant, lim), ref, clip, max_trials=5, tol=1e-300, stop="max")
    assert con.rms_error[-1] <= 0.5 * cl.rms_error[-1]
    for u in cl.u:
        assert np.all(np.abs(u) <= lim + 1e-12)


def test_bad_arguments() -> None:
    _, _, model, _ = _setup()
    with pytest.raises(InputError, match="du_max: expected numbers >= 0"):
        ConstrainedModelBasedILC(model, du_max=-1.0)
    with pytest.raises(InputError, match="u_min, u_max: expected u_min"):
        ConstrainedModelBasedILC(model, u_min=2.0, u_max=1.0)
    with pytest.raises(InputError, match="margin: expected a finite number >= 0"):
        ConstrainedModelBasedILC(model, u_max=1.0, margin=-1.0)
    with pytest.raises(InputError, match="limit_on: 'total' takes no model lag"):
        ConstrainedModelBasedILC(model, u_max=1.0, delay=1)
    with pytest.raises(InputError, match=r"law: expected an ilc\.LearningLaw"):
        ClippedILC("p", u_max=1.0)  # type: ignore[arg-type]
