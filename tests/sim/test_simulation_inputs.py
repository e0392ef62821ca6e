"""Bad arguments to ``simulate``: a specific exception whose message names the argument."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pytest

from twolink_pin import (
    Arm,
    ArmPlant,
    InputError,
    Noise,
    PDFeedback,
    ReferenceWarning,
    RolloutOptions,
    SimResult,
    TorqueLimit,
    quintic_reference,
    simulate,
    simulate_batch,
)
from twolink_pin.paper.plants import PINOCCHIO_Q

N, DT = 20, 1e-3
HANG = np.array(PINOCCHIO_Q)  # hanging down: the paper's operating point


@pytest.fixture(scope="module")
def ref() -> object:
    return quintic_reference(HANG, HANG + 0.2, N=N, dt=DT)


U0 = np.zeros((N, 2))
OPTION_FIELDS = ("torque_limit", "noise", "substeps", "max_speed", "method", "strict")


def _with_options(kwargs: dict) -> dict:
    """``kwargs`` with the rollout options among them moved into ``options=RolloutOptions(...)``.

    Call it inside ``pytest.raises``: building the record checks its fields.
    """
    fields = {k: kwargs[k] for k in OPTION_FIELDS if k in kwargs}
    if not fields:
        return kwargs
    if "torque_limit" in fields:
        fields["torque_limit"] = TorqueLimit(fields["torque_limit"])
    rest = {k: v for k, v in kwargs.items() if k not in fields}
    return {**rest, "options": RolloutOptions(**fields)}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"U": np.zeros((N, 3))}, r"U: expected shape \(N, 2\) with N >= 1, got shape \(20, 3\)"),
        ({"U": np.zeros(N)}, r"U: expected shape \(N, 2\).*got shape \(20,\)"),
        ({"U": np.zeros((0, 2))}, r"U: expected shape \(N, 2\) with N >= 1, got shape \(0, 2\)"),
        ({"U": np.full((N, 2), np.nan)}, r"U: expected finite values.*non-finite at index"),
        ({"U": [["a", "b"]] * N}, r"U: expected real numbers, got list"),
        ({"dt": 0.0}, r"dt: expected a value > 0, got 0"),
        ({"dt": float("nan")}, r"dt: expected a finite number"),
        ({"q0": [0.0, 0.0, 0.0]}, r"q0: expected shape \(2,\), got shape \(3,\)"),
        ({"v0": [np.inf, 0.0]}, r"v0: expected finite values"),
        ({"substeps": 0}, r"substeps: expected an integer >= 1, got 0"),
        ({"substeps": 1.5}, r"substeps: expected an integer >= 1, got 1.5"),
        ({"max_speed": -1.0}, r"max_speed: expected a value > 0"),
        ({"torque_limit": [1.0, -1.0]}, r"torque_limit: expected a scalar or \(2,\) of values > 0"),
        ({"torque_limit": [1.0, 1.0, 1.0]}, r"torque_limit: expected a scalar or \(2,\)"),
        ({"method": "euler"}, r"method: expected 'auto', 'numba' or 'pinocchio', got 'euler'"),
        ({"on_divergence": "ignore"}, r"on_divergence: expected 'raise' or 'flag', got 'ignore'"),
        ({"feedback": PDFeedback(1.0)}, r"reference: required with feedback"),
        ({"feedback": (1.0, 0.1)}, r"feedback: expected a PDFeedback, got tuple"),
        ({"noise": 0.1}, r"noise: expected a Noise, got float"),
    ],
)
def test_bad_arguments_name_themselves(arm: Arm, kwargs: dict, match: str) -> None:
    args = {"U": U0, "dt": DT, **kwargs}
    with pytest.raises(InputError, match=match):
        simulate(arm, **_with_options(args))


@pytest.mark.parametrize(
    ("feedback", "noise", "match"),
    [
        # the joint count is known only here; bad values fail at construction (below)
        (PDFeedback([1.0, 2.0, 3.0]), None, r"feedback.kp: expected a scalar or shape \(2,\)"),
        (None, Noise(position=[0.1, 0.1, 0.1]), r"noise.position: expected a scalar or shape"),
    ],
)
def test_bad_gains_and_deviations(
    arm: Arm, ref: object, feedback: Any, noise: Any, match: str
) -> None:
    with pytest.raises(InputError, match=match):
        simulate(arm, U0, DT, feedback=feedback, reference=ref, options=RolloutOptions(noise=noise))


def test_bad_feedback_mode() -> None:
    with pytest.raises(InputError, match=r"feedback.mode: expected 'sampled' or 'continuous'"):
        PDFeedback(1.0, 0.1, mode="analog")  # type: ignore[arg-type]


def test_not_an_arm() -> None:
    with pytest.raises(InputError, match=r"arm: expected an Arm or a pinocchio.Model, got str"):
        simulate("two_link.urdf", U0, DT)


@pytest.mark.parametrize(
    ("reference", "match"),
    [
        (
            np.zeros((N + 2, 2)),
            r"reference: expected shape \(21, 2\) or \(20, 2\), got shape \(22, 2\)",
        ),
        (np.zeros((N + 1, 3)), r"reference: expected shape .*got shape \(21, 3\)"),
        (np.zeros(N + 1), r"reference: expected shape .*got shape \(21,\)"),
        (np.full((N + 1, 2), np.nan), r"reference: expected finite values"),
        (np.zeros((4, N + 1, 2)), r"reference: expected shape \(21, 2\)"),
    ],
)
def test_bad_reference(arm: Arm, reference: np.ndarray, match: str) -> None:
    with pytest.raises(InputError, match=match):
        simulate(arm, U0, DT, feedback=PDFeedback(1.0), reference=reference)


def test_reference_away_from_the_initial_state_warns_or_raises(arm: Arm, ref: object) -> None:
    fb = PDFeedback(1.0, 0.1)
    strict = RolloutOptions(strict=True)
    with pytest.warns(ReferenceWarning, match=r"reference: starts 1.57 rad away from the initial"):
        simulate(arm, U0, DT, [0.0, 0.0], feedback=fb, reference=ref)
    with pytest.raises(InputError, match=r"reference: starts 1.57 rad away.*strict=True"):
        simulate(arm, U0, DT, [0.0, 0.0], feedback=fb, reference=ref, options=strict)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = simulate(arm, U0, DT, HANG, feedback=fb, reference=ref, options=strict)
    assert isinstance(res, SimResult)


def test_single_result_is_not_a_batch(arm: Arm) -> None:
    res = simulate(arm, U0, DT)
    with pytest.raises(InputError, match=r"b: this result is a single rollout"):
        res.trial(0)
    assert res.diverged_mask.shape == ()


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: PDFeedback(float("nan")), r"kp: expected finite values >= 0, got nan"),
        (lambda: PDFeedback(1.0, kd=[1.0, -2.0]), r"kd: expected finite values >= 0"),
        (lambda: PDFeedback(np.ones((2, 2))), r"kp: expected a scalar or shape \(nv,\)"),
        (lambda: Noise(-1), r"process: expected finite values >= 0, got -1"),
        (lambda: Noise(position=float("inf")), r"position: expected finite values >= 0"),
        (lambda: Noise(velocity="loud"), r"velocity: expected a number or one per joint"),
    ],
)
def test_bad_feedback_and_noise_fail_at_construction(make: Any, message: str) -> None:
    with pytest.raises(InputError, match=message):
        make()


def test_a_negative_seed_is_named() -> None:
    arm = Arm.paper()
    noisy = RolloutOptions(noise=Noise(0.1))
    with pytest.raises(InputError, match="seed: expected an integer >= 0"):
        simulate(arm, np.zeros((5, 2)), 1e-3, options=noisy, seed=-1)
    with pytest.raises(InputError, match="seed: expected an integer >= 0"):
        simulate_batch(arm, np.zeros((2, 5, 2)), 1e-3, options=noisy, seed=-1)
    with pytest.raises(InputError, match="seed: expected an integer >= 0"):
        ArmPlant(arm, 1e-3, 5, options=noisy, seed=-1)
