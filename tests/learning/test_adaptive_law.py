"""The adaptive model-based law: ModelBasedILC(model_arm, adapt=...) re-identifies the model arm
after every trial and learns faster than the fixed model, its estimate approaching the truth."""

from __future__ import annotations

import numpy as np
import pytest

import ilc
from twolink_pin import Noise, RolloutOptions
from twolink_pin.exceptions import FrameNotFound, InputError
from twolink_pin.experiments.law_spec import LawSpec
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.learning.adaptive import AdaptiveModel, estimate_curve
from twolink_pin.learning.arm_plant import ArmPlant
from twolink_pin.learning.model_based import ModelBasedILC, default_r_weight

#: the paper arm carrying 0.5 kg at its tip that the model does not know; short trials
SETUP = ILCSetup(true_params={"payload@tip": 0.5}, horizon=4.0, dt=4e-3, trials=3, tol=1e-12)
TRUE_MASS = 0.5


def _first_below(curve: np.ndarray, level: float) -> int:
    hits = np.flatnonzero(np.asarray(curve) < level)
    return int(hits[0]) + 1 if hits.size else len(curve) + 1


def test_the_adaptive_law_converges_at_least_as_fast_and_finds_the_payload() -> None:
    fixed = SETUP.run()
    adaptive_setup = ILCSetup(**{**vars(SETUP), "law": LawSpec(adapt=("payload@tip",))})
    adaptive = adaptive_setup.run()
    for level in (1e-3, 1e-4, 1e-5):
        assert _first_below(adaptive.rms_error, level) <= _first_below(fixed.rms_error, level)
    assert np.all(adaptive.rms_error[1:] <= fixed.rms_error[1:])
    estimates = adaptive.extra["law"].estimates
    assert [e["trial"] for e in estimates] == [1, 2]  # none after the last trial
    mass = estimate_curve(estimates, "payload@tip.m")
    assert np.all(np.abs(mass - TRUE_MASS) < 1e-4 * TRUE_MASS)
    assert fixed.extra["law"].estimates == []


def _noisy_run(adapt: str | None, trials: int) -> tuple[ModelBasedILC, list[float]]:
    true, model = SETUP.arms()
    ref = SETUP.make_reference(model)
    plant = ArmPlant(
        true, SETUP.dt, SETUP.n_samples, q0=ref.q[0], feedback=SETUP.build()[0].feedback,
        reference=ref, options=RolloutOptions(noise=Noise(position=1e-4)), seed=7,
    )  # fmt: skip
    law = ModelBasedILC(model, r_weight=default_r_weight(model, ref.q[0]), adapt=adapt)
    true_rms: list[float] = []

    def callback(trial: ilc.Trial, max_error: float, rms_error: float) -> None:
        assert plant.last_result is not None
        e = (plant.output_reference - plant.last_result.q[: SETUP.n_samples])[trial.mask]
        true_rms.append(float(np.sqrt(np.mean(e**2))))

    ilc.run(plant, plant.output_reference, law, None, max_trials=trials, tol=1e-12,
            callback=callback, stop="max")  # fmt: skip
    return law, true_rms


def test_with_noise_the_estimate_tightens_and_the_true_error_beats_the_fixed_law() -> None:
    law, adaptive = _noisy_run("payload@tip", 3)
    _, fixed = _noisy_run(None, 3)
    mass = estimate_curve(law.estimates, "payload@tip.m")
    se = np.array([e["standard_errors"]["payload@tip.m"] for e in law.estimates])
    assert np.all(np.abs(mass - TRUE_MASS) < 4 * se) and se[-1] < se[0]
    assert adaptive[-1] < fixed[-1]  # the true error: noise does not feed into the input


def test_measured_error_option_takes_the_plain_step_on_the_identified_arm() -> None:
    law = ModelBasedILC(SETUP.model_arm(), adapt="payload@tip", adapt_options={"error": "measured"})
    assert law.adaptive is not None and not law.adaptive.predicts
    plant, ref, _ = SETUP.build()
    result = ilc.run(plant, ref, law, None, max_trials=3, tol=1e-12, stop="max")
    assert result.rms_error[-1] < 1e-2 * result.rms_error[0]
    assert law.adaptive.arm is not law.model_arm  # learnt with the identified arm
    assert len(law.adaptive.arm.parameter_diff(law.model_arm)) >= 1


def test_bad_adapt_arguments_are_named() -> None:
    model = SETUP.model_arm()
    with pytest.raises(FrameNotFound, match=r"valid frames: .*tip"):
        ModelBasedILC(model, adapt="payload@nowhere")
    with pytest.raises(InputError, match="parameters: unknown 'wheels'"):
        ModelBasedILC(model, adapt="wheels")
    with pytest.raises(InputError, match="adapt: expected identification parameters"):
        ModelBasedILC(model, adapt=[])
    with pytest.raises(InputError, match="adapt_options: unknown bogus"):
        ModelBasedILC(model, adapt="payload@tip", adapt_options={"bogus": 1})
    with pytest.raises(InputError, match="iterations: expected an integer >= 1"):
        AdaptiveModel(model, "payload@tip", {"iterations": 0})
    with pytest.raises(InputError, match="adapt: only the model-based law adapts"):
        LawSpec(name="pd", adapt=("payload@tip",))


def test_a_horizon_too_short_to_identify_from_is_refused_at_setup() -> None:
    short = ILCSetup(horizon=1.0, dt=4e-3, law=LawSpec(adapt=("payload@tip",)))
    with pytest.raises(InputError, match=r"adapt: a trial of 250 samples .* too short"):
        short.law.check_adapt(short, short.model_arm())
    with pytest.raises(InputError, match="too short"):
        short.run()


def test_to_dict_keeps_adapt_and_leaves_a_fixed_law_as_before() -> None:
    assert "adapt" not in SETUP.to_dict()["law"]
    spec = LawSpec(adapt="payload@tip")  # type: ignore[arg-type]
    assert spec.adapt == ("payload@tip",)
    assert ILCSetup(law=spec).to_dict()["law"]["adapt"] == ("payload@tip",)
