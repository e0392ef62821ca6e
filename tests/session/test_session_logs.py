"""LearningSession.record on real-world logs: each bad log is refused with its own message and
the session is untouched; a log at 2x the rate, with 1 % timestamp jitter, a 3-sample dropout
and a clock offset gives the clean log's next input within 1e-3."""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from twolink_pin import ILCSetup, LearningSession, TrialLogError
from twolink_pin.session.feedforward_io import Feedforward
from twolink_pin.session.measured import MeasuredTrial
from twolink_pin.session.stand_in import StandInRobot
from twolink_pin.session.trial_io import write_trial

SETUP = ILCSetup(horizon=0.5, dt=2e-3, true_params={"m1": 1.3, "payload": 0.2})
N, DT, JOINTS = 250, 2e-3, ("joint1", "joint2")


def _snapshot(directory: Path) -> dict[str, str]:
    return {
        str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.rglob("*"))
        if p.is_file() and p.name != ".lock"
    }


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> MeasuredTrial:
    """Trial 1 as the stand-in logs it: t, q, v, tau on the grid."""
    directory = tmp_path_factory.mktemp("clean") / "s"
    with LearningSession.create(directory, SETUP) as session:
        return StandInRobot.for_session(session).run(session.next_input(), 1)


def _edit(trial: MeasuredTrial, **changes: object) -> MeasuredTrial:
    fields = {"t": trial.t, "q": trial.q, "joint_names": trial.joint_names, "v": trial.v}
    fields["tau"] = trial.tau
    fields.update(changes)
    return MeasuredTrial(**fields)  # type: ignore[arg-type]


def _nan(trial: MeasuredTrial) -> MeasuredTrial:
    q = trial.q.copy()
    q[17, 1] = np.nan
    return _edit(trial, q=q)


def _repeated_time(trial: MeasuredTrial) -> MeasuredTrial:
    t = trial.t.copy()
    t[40] = t[39]
    return _edit(trial, t=t)


def _wrapped(trial: MeasuredTrial) -> MeasuredTrial:
    q = trial.q.copy()
    q[100:, 0] += 2 * np.pi
    return _edit(trial, q=q)


def _degrees(trial: MeasuredTrial) -> MeasuredTrial:
    return _edit(trial, q=np.degrees(trial.q), v=np.degrees(trial.v))


def _gap(trial: MeasuredTrial) -> MeasuredTrial:
    keep = np.r_[0:120, 130 : trial.n_samples]
    assert trial.v is not None and trial.tau is not None
    return _edit(trial, t=trial.t[keep], q=trial.q[keep], v=trial.v[keep], tau=trial.tau[keep])


def _short(trial: MeasuredTrial) -> MeasuredTrial:
    assert trial.v is not None and trial.tau is not None
    k = 150
    return _edit(trial, t=trial.t[:k], q=trial.q[:k], v=trial.v[:k], tau=trial.tau[:k])


def _missing(trial: MeasuredTrial) -> MeasuredTrial:
    assert trial.v is not None and trial.tau is not None
    return MeasuredTrial(trial.t, trial.q[:, :1], ("joint1",), trial.v[:, :1], trial.tau[:, :1])


def _extra(trial: MeasuredTrial) -> MeasuredTrial:
    q = np.column_stack([trial.q, np.zeros(trial.n_samples)])
    return MeasuredTrial(trial.t, q, (*JOINTS, "gripper"))


BAD: dict[str, tuple[Callable[[MeasuredTrial], MeasuredTrial], str]] = {
    "nan": (_nan, r"q:joint2: non-finite value nan at sample 17"),
    "time": (_repeated_time, r"t: time does not increase at sample 40 \(t=0\.078 s after"),
    "wrapped": (_wrapped, r"q:joint1: jumps by 6\.29\d* rad between samples 99 and 100"),
    "degrees": (_degrees, r"q:joint1: -90 rad at sample 0 is outside the joint's limits"),
    "gap": (_gap, r"t: a gap of 0\.022 s between samples 119 and 120 .*samples were lost"),
    "short": (_short, r"t: the log is too short for the grid: it covers 0\.298 s"),
    "missing": (_missing, r"missing joints joint2; the robot's joints are joint1, joint2"),
    "extra": (_extra, r"extra joints gripper \(not joints of the robot\)"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_each_bad_log_gets_its_own_message_and_the_session_is_untouched(
    tmp_path: Path, clean: MeasuredTrial, case: str
) -> None:
    make, message = BAD[case]
    directory = tmp_path / "s"
    with LearningSession.create(directory, SETUP) as session:
        before = _snapshot(directory)
        log = write_trial(tmp_path / f"{case}.csv", make(clean))
        with pytest.raises(TrialLogError, match=message) as info:
            session.record(log)
        assert str(log) in str(info.value)  # the file is named
        assert info.value.column is not None
        assert session.n_trials == 0 and _snapshot(directory) == before
        assert session.record(write_trial(tmp_path / "ok.csv", clean)).index == 1


def _truth(session: LearningSession, sub: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trial 1 simulated at dt / sub (the PD loop at that rate too): t, q, v."""
    ff = session.next_input()
    ref = SETUP.make_reference()
    fine_t = np.arange(N * sub) * (DT / sub)
    from twolink_pin.sim.references import quintic_reference

    fine_ref = quintic_reference(
        ref.q[0], ref.q[-1], N=N * sub, dt=DT / sub, duration=SETUP.horizon
    )
    fine = Feedforward(
        fine_t, np.repeat(ff.tau_ff, sub, axis=0), fine_ref.q[:-1], fine_ref.v[:-1], JOINTS
    )
    log = StandInRobot.for_session(session).run(fine, 1)
    assert log.v is not None
    return log.t, log.q, log.v


def test_2x_rate_jitter_dropout_and_offset_give_the_clean_next_input(tmp_path: Path) -> None:
    rng = np.random.default_rng(11)
    sub = 16
    clean_session = LearningSession.create(tmp_path / "clean", SETUP)
    t, q, v = _truth(clean_session, sub)
    on_grid = MeasuredTrial(t[::sub], q[::sub], JOINTS, v[::sub])  # no tau: rebuilt
    clean = clean_session.record(on_grid)
    assert not clean.resampled and not clean.tau_from_log

    period = DT / 2
    t_log = np.arange(2 * N + 4) * period
    t_log += rng.uniform(-0.01, 0.01, t_log.size) * period  # 1 % timestamp jitter
    t_log[0] = 0.0
    keep = np.ones(t_log.size, dtype=bool)
    keep[200:203] = False  # a 3-sample dropout
    t_log = t_log[keep]
    t_log = t_log[t_log <= t[-1]]
    q_log, v_log = CubicSpline(t, q)(t_log), CubicSpline(t, v)(t_log)
    perm = [1, 0]  # the columns in another order, the clock 12.5 s ahead
    messy = MeasuredTrial(t_log + 12.5, q_log[:, perm], JOINTS[::-1], v_log[:, perm])
    path = write_trial(tmp_path / "messy.csv", messy)
    with LearningSession.create(tmp_path / "messy", SETUP) as session:
        outcome = session.record(path)
    assert outcome.resampled and outcome.v_from_log
    u_clean, u_messy = clean.next_input.tau_ff, outcome.next_input.tau_ff
    relative = np.abs(u_messy - u_clean).max() / np.abs(u_clean).max()
    print(f"2x rate, jitter, dropout: next input within {relative:.2e} relative")
    assert relative < 1e-3, relative
    assert outcome.rms_error == pytest.approx(clean.rms_error, rel=1e-3)
    clean_session.close()
