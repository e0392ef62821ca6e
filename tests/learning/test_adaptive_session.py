"""A learning session with an adaptive model-based law: the identification reads the session's
measured trials, the estimates are kept per trial, and a session reopened after every trial
gives the inputs of one kept open."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from twolink_pin import ILCSetup, LawSpec, LearningSession, Noise
from twolink_pin.exceptions import InputError
from twolink_pin.session.stand_in import StandInRobot, simulate_next

#: the paper arm with 0.5 kg at its tip that the model does not know; short trials
SETUP = ILCSetup(
    horizon=4.0, dt=4e-3, trials=3, tol=1e-12, true_params={"payload@tip": 0.5},
    law=LawSpec(adapt=("payload@tip",)),
)  # fmt: skip


def _robot(session: LearningSession) -> StandInRobot:
    return StandInRobot.for_session(session, noise=Noise(position=1e-4), seed=3)


def test_reopened_after_every_trial_gives_the_same_inputs(tmp_path: Path) -> None:
    kept = LearningSession.create(tmp_path / "kept", SETUP)
    robot = _robot(kept)
    LearningSession.create(tmp_path / "reopened", SETUP).close()
    for _ in range(3):
        simulate_next(kept, robot)
        with LearningSession.open(tmp_path / "reopened") as session:
            simulate_next(session, robot)
    with LearningSession.open(tmp_path / "reopened", writable=False) as session:
        np.testing.assert_array_equal(session.history.inputs, kept.history.inputs)
        assert session.estimates == kept.estimates
        assert [e["trial"] for e in session.estimates] == [1, 2, 3]
        mass = [e["values"]["payload@tip.m"] for e in session.estimates]
        assert all(abs(m - 0.5) < 5e-3 for m in mass)
        assert session.history.rms_error[-1] < 1e-2 * session.history.rms_error[0]
    kept.close()


def test_after_a_rollback_the_law_forgets_the_dropped_trials(tmp_path: Path) -> None:
    session = LearningSession.create(tmp_path / "s", SETUP)
    robot = _robot(session)
    for _ in range(2):
        simulate_next(session, robot)
    first = session.history.inputs[1].copy()
    session.rollback(0)
    simulate_next(session, robot)  # trial 1 again, the same draws
    np.testing.assert_array_equal(session.history.inputs[1], first)
    assert [e["trial"] for e in session.estimates] == [1]
    law = session.plan.law
    assert law.adaptive is not None and len(law.adaptive.trials) == 1  # type: ignore[attr-defined]
    session.close()


def test_create_refuses_an_unknown_payload_frame_before_writing(tmp_path: Path) -> None:
    bad = dataclasses.replace(SETUP, law=LawSpec(adapt=("payload@nowhere",)))
    with pytest.raises(InputError, match=r"adapt: payload frame 'nowhere' not found; valid"):
        LearningSession.create(tmp_path / "s", bad)
    assert not (tmp_path / "s").exists()
