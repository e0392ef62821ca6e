"""The robustness study and the issue-12 Done-when runs on the paper arm."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import ilc
import twolink_pin as tp
from twolink_pin.exceptions import InputError
from twolink_pin.experiments.law_spec import LawSpec
from twolink_pin.experiments.robustness import (
    EffectLevels,
    check_effects,
    check_laws,
    robustness,
)
from twolink_pin.learning.model_based import ModelBasedILC, default_r_weight
from twolink_pin.sim.effects import ActuatorLag, Effects, Friction


def test_names_are_checked() -> None:
    with pytest.raises(InputError, match="effects: expected names from friction, lag"):
        check_effects(["wind"])
    with pytest.raises(InputError, match="laws: expected names from p, d, pd"):
        check_laws(["magic"])
    with pytest.raises(InputError, match="u_max: expected finite numbers > 0"):
        LawSpec("model-based-constrained", u_max=(-1.0,))
    with pytest.raises(InputError, match="average: expected an integer >= 1"):
        LawSpec("model-based-averaging", average=0)
    with pytest.raises(InputError, match="needs plant 'nonlinear'"):
        LawSpec("model-based-decreasing").check_plant("linear")


def test_small_study_runs_on_any_executor() -> None:
    setup = tp.ILCSetup(horizon=0.3, trials=3, tol=1e-4)
    with ThreadPoolExecutor(2) as pool:
        res = robustness(setup, laws=["model-based", "pd"], effects=["friction", "noise"],
                         executor=pool)  # fmt: skip
    assert res.cases == ["none", "friction", "noise", "all"]
    assert len(res.outcomes) == 8 and not [o for o in res.outcomes if o.status == "failed"]
    cell = res.cell("model-based", "none")
    assert cell["final_rms_worst"] < cell["first_rms"]
    assert "| model-based | friction |" in res.markdown()
    assert set(res.to_dict()["summary"]) == {"model-based", "pd"}


def test_levels_are_checked_and_progress_is_shown(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(InputError, match=r"q_sigma: expected an angle from 0 to pi \[rad\]") as e:
        EffectLevels(q_sigma=1e308)
    assert e.value.argument == "q_sigma"
    with pytest.raises(InputError, match=r"delay: expected an integer >= 0") as e:
        EffectLevels(delay=-1)
    assert e.value.argument == "delay"
    with pytest.raises(InputError, match=r"coulomb: expected a real number, got 'x'"):
        EffectLevels(coulomb="x")  # type: ignore[arg-type]
    setup = tp.ILCSetup(horizon=0.3, trials=2, tol=1e-4)
    with ThreadPoolExecutor(1) as pool:
        res = robustness(setup, laws=["pd"], effects=["friction"], executor=pool, progress=True)
    assert len(res.outcomes) == 3
    err = capsys.readouterr().err
    assert "robustness" in err and "3/3" in err  # the tqdm bar, as sweep's


@pytest.mark.slow
def test_done_when_friction_lag_delay_100x() -> None:
    setup = tp.ILCSetup(trials=10)
    plant, ref, model = setup.build()
    options = tp.RolloutOptions(
        effects=Effects(friction=Friction(coulomb=0.5), lag=ActuatorLag(5e-3), delay=1)
    )
    true = tp.ArmPlant(
        plant.arm, plant.dt, plant.n_samples, q0=plant.q0, feedback=plant.feedback,
        reference=plant.reference, options=options,
    )  # fmt: skip
    law = ModelBasedILC(model, r_weight=default_r_weight(model, plant.q0))
    res = ilc.run(true, ref, law, max_trials=10, tol=1e-300, stop="max")
    assert res.rms_error[0] / res.rms_error[-1] >= 100.0


@pytest.mark.slow
def test_done_when_decreasing_gain_under_noise() -> None:
    setup = tp.ILCSetup(horizon=1.0, trials=30, tol=1e-12)
    limit = np.full(2, 1e3)
    from twolink_pin.experiments.robustness import EffectLevels, run_case

    final = {}
    for name in ("model-based", "model-based-decreasing"):
        s = tp.ILCSetup(**{**setup.__dict__, "law": LawSpec(name, gamma_delay=3)})
        out = run_case(s, "noise", ["noise"], EffectLevels(noise=1e-4), 0, 1.0, 7, limit)
        final[name] = out.final_rms
    assert final["model-based-decreasing"] <= 0.5 * final["model-based"]
