"""``RolloutOptions``: one checked, frozen record for all entry points; the packed kernel inputs."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from twolink_pin import (
    Arm,
    ArmPlant,
    InputError,
    Noise,
    PDFeedback,
    RolloutOptions,
    TorqueLimit,
    quintic_reference,
    simulate,
    simulate_batch,
)
from twolink_pin.sim._kernels.inputs import JOINT_FIELDS, KD, KP, TAU_HI, TAU_LO, KernelOutputs

N, DT = 60, 2e-3
HANG = np.array([-np.pi / 2, 0.0])


@pytest.mark.parametrize(
    ("make", "argument", "match"),
    [
        (lambda: RolloutOptions(substeps=0), "substeps", r"substeps: expected an integer >= 1"),
        (lambda: RolloutOptions(substeps=True), "substeps", r"substeps: expected an integer"),
        (lambda: RolloutOptions(max_speed=0.0), "max_speed", r"max_speed: expected a value > 0"),
        (lambda: RolloutOptions(max_speed="fast"), "max_speed", r"max_speed: expected a real"),
        (lambda: RolloutOptions(method="rk45"), "method", r"method: expected 'auto', 'numba'"),
        (lambda: RolloutOptions(noise=0.1), "noise", r"noise: expected a Noise, got float"),
        (lambda: RolloutOptions(torque_limit=2.0), "torque_limit", r"expected a TorqueLimit"),
        (lambda: TorqueLimit(-1.0), "torque_limit", r"torque_limit: expected a scalar or \(nv,\)"),
        (lambda: TorqueLimit([[1.0]]), "torque_limit", r"of values > 0, got \[\[1.0\]\]"),
        (lambda: TorqueLimit("high"), "torque_limit", r"torque_limit: expected a scalar"),
    ],
)
def test_bad_fields_fail_at_construction_and_carry_their_name(
    make: Any, argument: str, match: str
) -> None:
    with pytest.raises(InputError, match=match) as info:
        make()
    assert info.value.argument == argument


def test_the_record_is_frozen_normalised_and_shared_by_value() -> None:
    options = RolloutOptions(substeps=np.int64(2), max_speed=50)
    assert type(options.substeps) is int and type(options.max_speed) is float
    assert options == RolloutOptions(substeps=2, max_speed=50.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.substeps = 3  # type: ignore[misc]
    assert RolloutOptions(max_speed=np.inf).max_speed == np.inf
    lo, hi = TorqueLimit([2.0, np.inf]).bounds(2)
    np.testing.assert_array_equal(hi, [2.0, np.inf])
    np.testing.assert_array_equal(lo, -hi)


def test_every_entry_point_refuses_what_is_not_an_options_record() -> None:
    arm = Arm.paper()
    calls = [
        lambda: simulate(arm, np.zeros((N, 2)), DT, options={"substeps": 2}),  # type: ignore[arg-type]
        lambda: simulate_batch(arm, np.zeros((2, N, 2)), DT, options={"substeps": 2}),  # type: ignore[arg-type]
        lambda: ArmPlant(arm, DT, N, options={"substeps": 2}),  # type: ignore[arg-type]
    ]
    for call in calls:
        with pytest.raises(InputError, match=r"options: expected a RolloutOptions, got dict"):
            call()


def test_one_record_drives_all_three_entry_points_alike() -> None:
    arm = Arm.from_params(m1=1.2, payload=0.1)
    ref = quintic_reference(HANG, HANG + np.array([0.4, -0.3]), N=N, dt=DT)
    fb = PDFeedback([20.0, 8.0], [1.0, 0.4])
    options = RolloutOptions(torque_limit=TorqueLimit([1.5, 0.5]), substeps=2)
    u = np.random.default_rng(3).normal(0.0, 0.5, (N, 2))
    single = simulate(arm, u, DT, HANG, None, fb, ref, options=options)
    batch = simulate_batch(arm, u[None], DT, HANG, None, fb, ref, options=options)
    plant = ArmPlant(arm, DT, N, HANG, None, fb, ref, options=options)
    plant.simulate(u)
    assert plant.options is options and plant.last_result is not None
    np.testing.assert_array_equal(batch.trial(0).q, single.q)
    np.testing.assert_array_equal(plant.last_result.q, single.q)
    assert np.max(np.abs(single.tau[:, 1])) == pytest.approx(0.5)  # the limit binds


def test_both_kernels_take_the_same_packed_inputs() -> None:
    """One prepared problem, with per-trial joint parameters, through either kernel."""
    from twolink_pin.sim._kernels import rk4_numba, rk4_pinocchio
    from twolink_pin.sim.prepare import prepare

    arm = Arm.from_params(m1=1.3, damping=(0.05, 0.02))
    ref = quintic_reference(HANG, HANG + np.array([0.5, 0.2]), N=N, dt=DT)
    u = np.tile(np.random.default_rng(4).normal(0.0, 0.5, (N, 2)), (3, 1, 1))
    options = RolloutOptions(noise=Noise(0.05, 1e-3, 1e-2), torque_limit=TorqueLimit(2.0))
    problem = prepare(
        [arm], u, DT, HANG, None, PDFeedback(8.0, 0.4), ref, options, seeds=[1, 1, 1],
        batched=True,
    )  # fmt: skip
    joints = problem.inputs.joints
    assert joints.shape == (3, 2, JOINT_FIELDS)
    np.testing.assert_array_equal(joints[..., KP], 8.0)
    np.testing.assert_array_equal(joints[..., KD], 0.4)
    np.testing.assert_array_equal(joints[..., TAU_HI], -joints[..., TAU_LO])
    joints[1, :, KP] = 20.0  # a per-trial parameter: only trial 1 changes
    assert problem.packed is not None

    def outputs() -> KernelOutputs:
        return KernelOutputs(
            q=np.empty((3, N + 1, 2)), v=np.empty((3, N + 1, 2)), tau=np.empty((3, N, 2)),
            status=np.full(3, -2, dtype=np.int64),
        )  # fmt: skip

    fast, slow = outputs(), outputs()
    params = np.stack([problem.packed[0].params] * 3)
    rk4_numba.rollout_trials(problem.packed[0].ints, params, problem.inputs, problem.settings, fast)
    rk4_pinocchio.rollout_trials(
        problem.models, problem.dampings, problem.inputs, problem.settings, slow
    )
    np.testing.assert_array_equal(fast.status, [-1, -1, -1])
    np.testing.assert_array_equal(slow.status, fast.status)
    for got, want in zip(fast[:3], slow[:3], strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(fast.q[2], fast.q[0])  # same input, noise and parameters
    assert np.max(np.abs(fast.q[1] - fast.q[0])) > 1e-4  # trial 1 ran with its own gains
