"""twolink_pin.session.resample: bad logs are refused, imperfect ones land on the ILC grid."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.session.resample import align_trial, smooth_derivative, validate_trial
from twolink_pin.session.trial_io import MeasuredTrial

NAMES = ("j1", "j2", "j3")
DT, N = 0.002, 1000
_RNG = np.random.default_rng(11)
_A = _RNG.uniform(0.2, 0.8, (3, 3))
_W = _RNG.uniform(1.0, 5.0, (3, 3))
_P = _RNG.uniform(0.0, 2 * np.pi, (3, 3))


def q_of(t: np.ndarray) -> np.ndarray:
    """A smooth 3-joint trajectory [rad], a sum of sines."""
    return sum(_A[i] * np.sin(_W[i] * t[:, None] + _P[i]) for i in range(3))  # type: ignore[return-value]


def v_of(t: np.ndarray) -> np.ndarray:
    return sum(_A[i] * _W[i] * np.cos(_W[i] * t[:, None] + _P[i]) for i in range(3))  # type: ignore[return-value]


def tau_of(t: np.ndarray) -> np.ndarray:
    return 3.0 * q_of(t) + 0.5


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def _messy_log(with_v: bool, seed: int = 5) -> MeasuredTrial:
    """The clean trajectory logged at 2x the rate, 1 % timestamp jitter, a 3-sample dropout,
    a clock offset of 12.5 s, and the joint columns in another order."""
    rng = np.random.default_rng(seed)
    h = DT / 2
    K = 2 * N + 4
    t = np.arange(K) * h + rng.normal(0.0, 0.01 * h, K)
    t[0] = 0.0
    keep = np.ones(K, dtype=bool)
    keep[733:736] = False  # 3 samples dropped
    t = t[keep]
    order = [2, 0, 1]
    names = tuple(NAMES[i] for i in order)
    v = v_of(t)[:, order] if with_v else None
    return MeasuredTrial(t + 12.5, q_of(t)[:, order], names, v, tau_of(t)[:, order], "messy.csv")


@pytest.mark.parametrize("with_v", [True, False])
@pytest.mark.parametrize("method", ["cubic", "pchip"])
def test_messy_log_aligns_to_the_clean_grid_within_1e_3(with_v: bool, method: str) -> None:
    grid = np.arange(N) * DT
    aligned = align_trial(_messy_log(with_v), DT, N, NAMES, method=method)  # type: ignore[arg-type]
    assert aligned.joint_names == NAMES and aligned.resampled
    assert aligned.t0 == 12.5 and aligned.v_from_log == with_v
    assert np.array_equal(aligned.t, grid)
    assert _rel(aligned.q, q_of(grid)) < 1e-3
    assert _rel(aligned.v, v_of(grid)) < 1e-3
    assert aligned.tau is not None and _rel(aligned.tau, tau_of(grid)) < 1e-3


def test_on_grid_log_is_taken_bit_for_bit_and_longer_logs_are_cut() -> None:
    t = np.arange(N + 7) * DT
    trial = MeasuredTrial(t, q_of(t), NAMES, v_of(t), None)
    aligned = align_trial(trial, DT, N, NAMES)
    assert not aligned.resampled and aligned.tau is None
    assert np.array_equal(aligned.q, q_of(t)[:N]) and np.array_equal(aligned.v, v_of(t)[:N])


def test_t0_starts_the_grid_inside_a_log_with_a_pre_roll() -> None:
    t = np.arange(-50, N + 1) * DT - 1.0  # starts 0.1 s before t0 = -1
    trial = MeasuredTrial(t, q_of(t + 1.0), NAMES, None, None)
    aligned = align_trial(trial, DT, N, NAMES, t0=-1.0)
    assert aligned.t0 == -1.0
    assert _rel(aligned.q, q_of(aligned.t)) < 1e-9
    assert _rel(aligned.v, v_of(aligned.t)) < 1e-4  # a smoothed derivative
    with pytest.raises(
        TrialLogError, match=r"t: the log starts at t=-1.1 s, after the grid's start t0=-2 s"
    ) as info:
        align_trial(trial, DT, N, NAMES, t0=-2.0)
    assert (info.value.column, info.value.sample) == ("t", 0)


def test_smooth_derivative_is_exact_on_cubics_with_uneven_times() -> None:
    rng = np.random.default_rng(2)
    t = np.sort(rng.uniform(0.0, 1.0, 60))
    y = np.column_stack([1 - 2 * t + 3 * t**3, t**2])
    te = np.linspace(0.0, 1.0, 17)
    dy = smooth_derivative(t, y, te, points=9)
    assert np.allclose(dy, np.column_stack([-2 + 9 * te**2, 2 * te]), atol=1e-9)


def _bad(kind: str) -> MeasuredTrial:
    t = np.arange(N + 10) * DT
    q, v = q_of(t), v_of(t)
    if kind == "nan":
        q[17, 1] = np.nan
    elif kind == "inf_tau":
        v[3, 2] = np.inf
    elif kind == "time":
        t[40] = t[39]
    elif kind == "gap":
        t = np.concatenate([t[:200], t[207:]])
        q, v = q[np.r_[0:200, 207 : len(q)]], v[np.r_[0:200, 207 : len(v)]]
    elif kind == "degrees":  # in degrees, wrapped to [-180, 180)
        q = (np.degrees(q) * 2 + 180.0) % 360.0 - 180.0
    elif kind == "wrapped":
        q[300:, 0] += 2 * np.pi
    elif kind == "short":
        t, q, v = t[:600], q[:600], v[:600]
    return MeasuredTrial(t, q, NAMES, v, None, "log.csv")


@pytest.mark.parametrize(
    ("kind", "match", "column", "sample"),
    [
        ("nan", r"log\.csv: q:j2: non-finite value nan at sample 17", "q:j2", 17),
        ("inf_tau", r"v:j3: non-finite value inf at sample 3", "v:j3", 3),
        ("time", r"t: time does not increase at sample 40 \(t=0\.078 s after t=0\.078 s", "t", 40),
        (
            "gap",
            r"t: a gap of 0\.016 s between samples 199 and 200 \(t=0\.398 to 0\.414 s\), "
            r"more than max_gap=5 sample periods",
            "t",
            200,
        ),
        (
            "degrees",
            r"q:j\d: jumps by -?3\d\d\.\d* rad between samples \d+ and \d+ "
            r".*more than pi: are the angles in degrees",
            None,
            None,
        ),
        ("wrapped", r"q:j1: jumps by 6\.28\d* rad between samples 299 and 300", "q:j1", 300),
        (
            "short",
            r"t: the log is too short for the grid: it covers 1\.198 s from t0=0 s "
            r"\(samples 0\.\.599\), the grid needs 1\.998 s \(N=1000 samples at dt=0\.002 s\)",
            "t",
            599,
        ),
    ],
)
def test_each_bad_log_gets_its_own_message(
    kind: str, match: str, column: str | None, sample: int | None
) -> None:
    with pytest.raises(TrialLogError, match=match) as info:
        align_trial(_bad(kind), DT, N, NAMES)
    assert info.value.argument == "trial"
    if column is not None:
        assert (info.value.column, info.value.sample) == (column, sample)


def test_missing_and_extra_joints_are_listed() -> None:
    t = np.arange(N) * DT
    two = MeasuredTrial(t, q_of(t)[:, :2], NAMES[:2])
    with pytest.raises(
        TrialLogError, match=r"missing joints j3; the robot's joints are j1, j2, j3"
    ) as info:
        align_trial(two, DT, N, NAMES)
    assert info.value.column == "q:j3"
    four = MeasuredTrial(t, np.column_stack([q_of(t), t, t]), (*NAMES, "gripper", "x"))
    with pytest.raises(TrialLogError, match=r"extra joints gripper, x \(not joints of the robot\)"):
        align_trial(four, DT, N, NAMES)


def test_gap_limit_is_adjustable_and_arguments_are_checked() -> None:
    trial = _bad("gap")
    assert validate_trial(trial, max_gap=10.0) is trial
    with pytest.raises(InputError, match=r"N: expected a positive integer, got 0"):
        align_trial(trial, DT, 0)
    with pytest.raises(InputError, match=r"dt: expected a value > 0, got -1"):
        align_trial(trial, -1.0, N)
    with pytest.raises(InputError, match=r"method: expected 'cubic', 'pchip' or 'linear'"):
        align_trial(trial, DT, N, method="spline")  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"trial: expected a MeasuredTrial, got dict"):
        validate_trial({})  # type: ignore[arg-type]
    tiny = MeasuredTrial(np.arange(3) * DT, np.zeros((3, 3)), NAMES)
    with pytest.raises(
        TrialLogError, match=r"t: the log is too short: it has 3 samples, at least 4"
    ):
        align_trial(tiny, DT, 2)


def test_angles_outside_the_limits_are_refused() -> None:
    t = np.arange(N) * DT
    degrees = MeasuredTrial(t, np.degrees(q_of(t)), NAMES)  # smooth: no jump gives it away
    limits = (-np.full(3, np.pi), np.full(3, np.pi))
    assert validate_trial(degrees) is degrees
    with pytest.raises(
        TrialLogError,
        match=r"q:j\d: -?\d+\.?\d* rad at sample \d+ is outside the joint's limits "
        r"\[-3\.14159, 3\.14159\] rad: are the angles in degrees",
    ) as info:
        align_trial(degrees, DT, N, NAMES, q_limits=limits)
    assert info.value.sample is not None
    radians = MeasuredTrial(t, q_of(t), NAMES)
    assert align_trial(radians, DT, N, NAMES, q_limits=limits).q.shape == (N, 3)
