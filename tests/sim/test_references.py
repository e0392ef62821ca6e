"""References: the paper's step, the quintic move, user arrays, and the start check."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from twolink_pin import (
    InputError,
    Reference,
    ReferenceWarning,
    array_reference,
    quintic_reference,
    step_reference,
)
from twolink_pin.sim.references import check_start

QA = np.array([-np.pi / 2, 0.0])
QB = np.array([0.3, 1.2])


def test_step_starts_at_q0_and_jumps_at_step_at() -> None:
    ref = step_reference([1.0, 0.5], q0=QA, N=80, dt=0.1, step_at=3)
    assert isinstance(ref, Reference)
    assert ref.q.shape == ref.v.shape == ref.a.shape == (81, 2) and ref.n_samples == 80
    np.testing.assert_array_equal(ref.q[:3], np.tile(QA, (3, 1)))
    np.testing.assert_array_equal(ref.q[3:], np.tile(QA + np.array([1.0, 0.5]), (78, 1)))
    assert not ref.v.any() and not ref.a.any()
    np.testing.assert_allclose(ref.t, np.arange(81) * 0.1)
    zero_start = step_reference([1.0, 1.0], N=10, dt=0.1)
    np.testing.assert_array_equal(zero_start.q[0], [0.0, 0.0])
    scalar = step_reference(0.7, q0=QA, N=10, dt=0.1)
    np.testing.assert_allclose(scalar.q[-1], QA + 0.7)


def test_quintic_is_at_rest_at_both_ends_and_reaches_the_goal() -> None:
    n, dt = 2000, 1e-3
    ref = quintic_reference(QA, QB, N=n, dt=dt)
    np.testing.assert_array_equal(ref.q[0], QA)
    np.testing.assert_allclose(ref.q[-1], QB, atol=1e-15)
    np.testing.assert_allclose(ref.v[[0, -1]], 0.0, atol=1e-15)
    np.testing.assert_allclose(ref.a[[0, -1]], 0.0, atol=1e-15)
    assert np.all(np.diff(ref.q[:, 0]) >= 0)  # monotone towards a larger goal
    # peak speed of minimum jerk: 15/8 of the mean speed, at mid-move
    np.testing.assert_allclose(np.max(np.abs(ref.v), axis=0), 1.875 * np.abs(QB - QA) / (n * dt))


def test_quintic_derivatives_match_finite_differences() -> None:
    n, dt = 1000, 1e-3
    ref = quintic_reference(QA, QB, N=n, dt=dt, t_start=0.2, duration=0.5)
    fd_v = np.gradient(ref.q, dt, axis=0)
    fd_a = np.gradient(ref.v, dt, axis=0)
    assert np.max(np.abs(fd_v - ref.v)) < 1e-3 * np.max(np.abs(ref.v))
    assert np.max(np.abs(fd_a[1:-1] - ref.a[1:-1])) < 2e-2 * np.max(np.abs(ref.a))
    t = ref.t
    np.testing.assert_array_equal(ref.q[t <= 0.2], np.tile(QA, ((t <= 0.2).sum(), 1)))
    np.testing.assert_allclose(ref.q[t >= 0.7], np.tile(QB, ((t >= 0.7).sum(), 1)), atol=1e-15)


def test_array_reference_differentiates_or_keeps_what_is_given() -> None:
    dt = 1e-3
    t = np.arange(1001) * dt
    q = np.stack([np.sin(2 * t), np.cos(3 * t)], axis=1)
    ref = array_reference(q, dt=dt)
    v_true = np.stack([2 * np.cos(2 * t), -3 * np.sin(3 * t)], axis=1)
    np.testing.assert_allclose(ref.v, v_true, atol=1e-5)
    given = array_reference(q, dt=dt, v=v_true, a=np.zeros_like(q))
    np.testing.assert_array_equal(given.v, v_true)
    assert not given.a.any()


def test_outputs_slice_the_ilc_samples() -> None:
    ref = quintic_reference(QA, QB, N=50, dt=0.01)
    np.testing.assert_array_equal(ref.outputs(0), ref.q[:50])
    np.testing.assert_array_equal(ref.outputs(1), ref.q[1:])
    with pytest.raises(InputError, match="offset: expected 0 or 1, got 2"):
        ref.outputs(2)


def test_check_start_warns_raises_or_passes() -> None:
    ref = quintic_reference(QA, QB, N=10, dt=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_start(ref, QA) == 0.0
    with pytest.warns(ReferenceWarning, match=r"reference: starts 0.5 rad away"):
        assert check_start(ref, QA + 0.5) == pytest.approx(0.5)
    with pytest.raises(InputError, match=r"reference: starts 0.5 rad away.*strict=True"):
        check_start(ref.q, QA + np.array([0.0, 0.5]), strict=True)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: step_reference([1.0, 1.0], N=0, dt=0.1), r"N: expected an integer >= 1, got 0"),
        (lambda: step_reference([1.0, 1.0], N=10, dt=-0.1), r"dt: expected a value > 0"),
        (lambda: step_reference(1.0, N=10, dt=0.1), r"amplitude: a scalar needs q0"),
        (lambda: step_reference([1.0, 1.0], q0=[0.0], N=10, dt=0.1), r"q0: expected shape \(2,\)"),
        (lambda: step_reference([1.0, 1.0], N=10, dt=0.1, step_at=11),
         r"step_at: expected a sample in \[0, 10\], got 11"),
        (lambda: step_reference([np.nan, 1.0], N=10, dt=0.1), r"amplitude: expected finite values"),
        (lambda: quintic_reference(QA, [0.0], N=10, dt=0.1), r"q_goal: expected shape \(2,\)"),
        (lambda: quintic_reference(QA, QB, N=10, dt=0.1, t_start=1.0),
         r"t_start: expected < the horizon 1 s"),
        (lambda: quintic_reference(QA, QB, N=10, dt=0.1, duration=0.0),
         r"duration: expected a value > 0"),
        (lambda: array_reference(np.zeros((2, 2)), dt=0.1), r"q: expected at least 3 samples"),
        (lambda: array_reference(np.zeros(5), dt=0.1), r"q: expected shape \(N, N\)"),
        (lambda: array_reference(np.zeros((5, 2)), dt=0.1, v=np.zeros((4, 2))),
         r"v: expected shape \(5, 2\)"),
    ],
)  # fmt: skip
def test_bad_arguments(call: object, match: str) -> None:
    with pytest.raises(InputError, match=match):
        call()  # type: ignore[operator]


def test_reference_lengths_match_the_plant_and_the_ilc_idiom_runs() -> None:
    import ilc
    from twolink_pin import Arm, ArmPlant, PDFeedback

    hang = np.array([-np.pi / 2, 0.0])
    ref = quintic_reference(hang, hang + 0.3, N=200, dt=2e-3)
    assert ref.q.shape == (201, 2) and ref.n_samples == 200
    plant = ArmPlant.from_reference(Arm.paper(), ref, feedback=PDFeedback([50.0, 20.0], [5, 2]))
    assert (plant.n_samples, plant.dt) == (200, 2e-3)
    np.testing.assert_array_equal(plant.output_reference, ref.outputs())
    result = ilc.run(plant, ref.outputs(), ilc.PType(1.0), max_trials=2, tol=1e-9, stop="max")
    assert result.n_trials == 2 and result.reference.shape == (200, 2)
    step = step_reference(N=200, dt=2e-3, amplitude=0.1, q0=hang)
    assert step.q.shape == ref.q.shape
    with pytest.raises(InputError, match="reference: expected a Reference, got ndarray"):
        ArmPlant.from_reference(Arm.paper(), ref.q)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"has N\+1 samples \(or use ArmPlant.from_reference\)"):
        ArmPlant(Arm.paper(), 2e-3, 201, reference=ref)
