"""Bad input: every case a typed error naming the argument, checked by its message."""

from __future__ import annotations

import numpy as np
import pytest
from ident_setups import exact_trial, two_link_trial

from twolink_pin import Arm, RolloutOptions, simulate_batch
from twolink_pin.exceptions import FrameNotFound, InputError
from twolink_pin.identification import TrialData, identify

ARM = Arm.paper()
GOOD = exact_trial(ARM, 0, N=200)


def _raises(match: str, argument: str | None, *args: object, **kwargs: object) -> None:
    with pytest.raises(InputError, match=match) as info:
        identify(*args, **kwargs)  # type: ignore[arg-type]
    if argument is not None:
        assert info.value.argument == argument


def test_the_model_arm_must_be_an_arm() -> None:
    _raises(r"model_arm: expected a twolink_pin\.Arm, got dict", "model_arm", {}, GOOD)


@pytest.mark.parametrize("trials", [[], {}, "trial", [np.zeros((10, 2))]])
def test_trials_must_be_trials(trials: object) -> None:
    _raises(r"trials(\[0\])?: expected a TrialData", "trials", ARM, trials)


def test_a_trial_of_another_arm_is_refused() -> None:
    other = TrialData(q=np.zeros((101, 3)), tau=np.zeros((100, 3)), dt=0.01)
    _raises(r"trials\[0\]: expected 2 joints \(the model arm's\), got 3", "trials", ARM, other)


@pytest.mark.parametrize(
    ("kwargs", "match", "argument"),
    [
        ({"tau": np.zeros((50, 2))}, r"tau: expected 100 \(held\) or 101 \(sampled\) rows", "tau"),
        ({"tau": np.zeros((100, 3))}, r"tau: expected shape \(N, 2\), got shape \(100, 3\)", "tau"),
        ({"q": np.zeros(101)}, r"q: expected shape \(N, N\), got shape \(101,\)", "q"),
        ({"dt": 0.0}, r"dt: expected a value > 0, got 0", "dt"),
        ({"dt": "fast"}, r"dt: expected a real number", "dt"),
        ({"v": np.zeros((100, 2))}, r"v: expected shape \(101, 2\)", "v"),
        ({"a": np.zeros((101, 2))}, r"a: accelerations are taken with sampled torque only", "a"),
    ],
)
def test_trial_data_checks_shapes_and_values(kwargs: dict, match: str, argument: str) -> None:
    fields = {"q": np.zeros((101, 2)), "tau": np.zeros((100, 2)), "dt": 0.01, **kwargs}
    with pytest.raises(InputError, match=match) as info:
        TrialData(**fields)
    assert info.value.argument == argument


@pytest.mark.parametrize("name", ["q", "tau", "v"])
def test_nan_in_a_signal_is_named(name: str) -> None:
    fields = {"q": np.zeros((101, 2)), "tau": np.zeros((100, 2)), "v": np.zeros((101, 2))}
    fields[name][7, 1] = np.nan
    with pytest.raises(InputError, match=rf"{name}: expected finite values.*index \(7, 1\)"):
        TrialData(dt=0.01, **fields)


@pytest.mark.parametrize(
    ("parameters", "match"),
    [
        ("mass", r"parameters: unknown 'mass'; expected one of payload@<frame>, links, "),
        ("links:link9", r"parameters: unknown link 'link9'; moving links: link1, link2, tip"),
        ("links:", r"parameters: 'links:' names no link"),
        ("payload@base_link", r"frame 'base_link' is fixed to the base"),
        ([], r"parameters: expected a string or a non-empty sequence of strings"),
        (3, r"parameters: expected a string or a non-empty sequence of strings"),
    ],
)
def test_unknown_words_links_and_frames_are_refused(parameters: object, match: str) -> None:
    _raises(match, "parameters", ARM, GOOD, parameters)


def test_an_unknown_payload_frame_lists_the_valid_ones() -> None:
    with pytest.raises(FrameNotFound, match=r"frame 'gripper' not found; valid frames: .*tip"):
        identify(ARM, GOOD, "payload@gripper")


def test_too_few_samples_for_the_unknowns() -> None:
    short = exact_trial(ARM, 0, N=3)
    _raises(r"trials: too few samples: 4 equations .* for 6 base parameters", "trials", ARM,
            short, "links", cutoff=None)  # fmt: skip


def test_a_trial_too_short_for_its_filter() -> None:
    _raises(r"trials: a trial of 201 samples is too short to filter at 3 Hz", "trials", ARM,
            exact_trial(ARM, 0, N=200, dt=1e-3))  # fmt: skip


@pytest.mark.parametrize(
    ("kwargs", "match", "argument"),
    [
        ({"cutoff": 80.0}, r"cutoff: expected a frequency in \(0, 50\) Hz", "cutoff"),
        ({"cutoff": "fast"}, r"cutoff: expected a frequency \[Hz\], 'auto' or None", "cutoff"),
        ({"cutoff": -1.0}, r"cutoff: expected a value > 0", "cutoff"),
        ({"decimation": 0}, r"decimation: expected an integer >= 1 or 'auto', got 0", "decimation"),
        ({"decimation": 2.5}, r"decimation: expected an integer", "decimation"),
        ({"prior_weight": -1.0}, r"prior_weight: expected a value >= 0", "prior_weight"),
        ({"prior_weight": np.nan}, r"prior_weight: expected a finite number", "prior_weight"),
        ({"threshold": 1.5}, r"threshold: expected a value in \(0, 1\)", "threshold"),
        ({"threshold": 0.0}, r"threshold: expected a value > 0", "threshold"),
        ({"formulation": "power"}, r"formulation: expected 'torque' or 'energy'", "formulation"),
    ],
)
def test_options_are_checked(kwargs: dict, match: str, argument: str) -> None:
    _raises(match, argument, ARM, GOOD, "links", **kwargs)


def test_batch_and_diverged_results_are_refused() -> None:
    batch = simulate_batch([ARM, ARM], np.zeros((2, 50, 2)), 1e-3)
    _raises(r"trials: a batch SimResult; pass result\.trial\(b\) per trial", "trials", ARM, batch)
    blown = simulate_batch(
        [ARM], np.full((1, 50, 2), 1e6), 1e-3, options=RolloutOptions(max_speed=1.0)
    ).trial(0)
    assert blown.diverged
    _raises(r"trials: the rollout diverged at sample \d+", "trials", ARM, blown)


def test_result_lookups_name_what_exists() -> None:
    result = identify(ARM, two_link_trial(ARM, N=4000), "payload@tip")
    assert result.estimate("payload@tip.m")[0] == pytest.approx(0.0, abs=1e-4)  # none there
    with pytest.raises(InputError, match=r"name: unknown 'tip.m'; unknowns: payload@tip\.m, ") as e:
        result.estimate("tip.m")
    assert e.value.argument == "name"
    with pytest.raises(InputError, match=r"phi: expected shape \(10,\), got shape \(3,\)"):
        result.base_values(np.zeros(3))
