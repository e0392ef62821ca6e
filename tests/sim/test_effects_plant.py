"""Effects through :class:`ArmPlant`: a fresh seeded variation per trial; the model-based law
(whose model stays the rigid body) runs on an arm with effects."""

from __future__ import annotations

import numpy as np

import ilc
from twolink_pin import (
    ActuatorLag,
    Arm,
    ArmPlant,
    Effects,
    Friction,
    InitialStateVariation,
    LoadDisturbance,
    ModelBasedILC,
    PDFeedback,
    Quantization,
    RolloutOptions,
    TorqueLimit,
    TorqueRateLimit,
    quintic_reference,
)

DT, N = 2e-3, 300
HANG = np.array([-np.pi / 2, 0.0])
FB = PDFeedback([50.0, 20.0], [5.0, 2.0])
RANDOM = Effects(initial_state=InitialStateVariation(1e-3, 1e-2), load=LoadDisturbance(sigma=0.02))


def _plant(effects: Effects, seed: int | None = 0, dt: float = DT, **kwargs: object) -> ArmPlant:
    ref = quintic_reference(HANG, HANG + np.array([0.6, 0.4]), N=N, dt=dt)
    options = RolloutOptions(effects=effects, **kwargs)  # type: ignore[arg-type]
    return ArmPlant.from_reference(Arm.paper(), ref, feedback=FB, options=options, seed=seed)


def _trials(plant: ArmPlant, k: int) -> list[np.ndarray]:
    out = []
    for _ in range(k):
        plant.simulate(np.zeros((N, 2)))
        assert plant.last_result is not None
        out.append(plant.last_result.q.copy())
    return out


def test_each_trial_draws_a_new_variation_from_the_plants_seeded_stream() -> None:
    plant = _plant(RANDOM, seed=3)
    np.testing.assert_array_equal(plant.q0, HANG)  # the nominal start, not a draw
    first = _trials(plant, 3)
    assert all(np.max(np.abs(first[i] - first[0])) > 1e-5 for i in (1, 2))
    starts = [q[0] for q in first]
    assert all(np.any(s != HANG) for s in starts)
    again = _trials(_plant(RANDOM, seed=3), 3)  # the same seed: the same sequence of trials
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    other = _trials(_plant(RANDOM, seed=4), 1)
    assert np.max(np.abs(other[0] - first[0])) > 1e-5


def test_without_random_parts_every_trial_is_the_same() -> None:
    plant = _plant(Effects(friction=Friction(0.3), lag=ActuatorLag(5e-3), delay=1))
    first = _trials(plant, 2)
    np.testing.assert_array_equal(first[0], first[1])


def test_the_model_based_law_runs_on_an_arm_with_every_effect() -> None:
    effects = Effects(
        friction=Friction(0.5), lag=ActuatorLag(5e-3), delay=1, quantization=Quantization(2**16),
        torque_rate=TorqueRateLimit(500.0), initial_state=InitialStateVariation(1e-5),
        load=LoadDisturbance([0.05, 0.0], sigma=1e-3),
    )  # fmt: skip
    plant = _plant(effects, dt=1e-3, torque_limit=TorqueLimit([20.0, 8.0]))
    law = ModelBasedILC(Arm.paper(), r_weight=1e-8)  # the rigid-body model: effects unknown
    result = ilc.run(plant, plant.output_reference, law, max_trials=4, tol=1e-12, stop="rms")
    assert result.status == "max_trials"
    assert result.rms_error[-1] < 0.1 * result.rms_error[0]
    assert law.last_model is not None and law.last_model.nx == 4  # still the arm's (q, v)
