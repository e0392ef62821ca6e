"""The tool sensor reads the link side (not the motors), at its rate, late by its latency,
with seeded noise; the tool plant's output is its readings; bad settings are named."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin import ArmPlant, Effects, InputError, JointElasticity, PDFeedback, RolloutOptions
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.sim.references import quintic_reference
from twolink_pin.task.ik import tool_positions
from twolink_pin.task.sensor import ToolPlant, ToolSensor

DT = 1e-3


def _paper() -> tuple[object, np.ndarray]:
    model = ILCSetup().model_arm().model
    t = np.arange(201) * DT
    q = np.stack([-1.0 + 2.0 * t, 1.2 - t], axis=1)
    return model, q


def test_an_ideal_sensor_reads_the_forward_kinematics() -> None:
    model, q = _paper()
    got = ToolSensor("tip").read(model, q, DT)
    np.testing.assert_allclose(got, tool_positions(model, "tip", q), atol=1e-15)


def test_rate_and_latency_hold_and_delay_the_readings() -> None:
    model, q = _paper()
    exact = tool_positions(model, "tip", q)
    sensor = ToolSensor("tip", rate=250.0, latency=2e-3)
    got = sensor.read(model, q, DT)
    fresh = sensor.fresh(len(q), DT)
    assert list(np.nonzero(fresh)[0][:3]) == [2, 6, 10]
    for j in (2, 3, 4, 5, 6, 57, 200):
        shown = max(j - 2, 0)
        np.testing.assert_allclose(got[j], exact[shown - shown % 4], atol=1e-15)


def test_the_noise_has_its_deviation_and_is_seeded() -> None:
    model = ILCSetup().model_arm().model
    q = np.tile([-1.0, 1.2], (4000, 1))
    sensor = ToolSensor("tip", noise=1e-4)
    a = sensor.read(model, q, DT, np.random.default_rng(5))
    b = sensor.read(model, q, DT, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)
    dev = np.std(a - tool_positions(model, "tip", q[:1]), axis=0)
    np.testing.assert_allclose(dev, 1e-4, rtol=0.05)


def test_the_tool_plant_outputs_the_link_side_not_the_motors() -> None:
    arm = ILCSetup().model_arm()
    n = 400
    ref = quintic_reference([-1.0, 1.2], [-0.5, 0.8], N=n, dt=DT, duration=0.3)
    elastic = RolloutOptions(effects=Effects(elasticity=JointElasticity(500.0, 0.5, 0.01)))
    base = ArmPlant(arm, DT, n, feedback=PDFeedback([50, 20], [5, 2]), reference=ref,
                    options=elastic)  # fmt: skip
    plant = ToolPlant(base, ToolSensor("tip"))
    y = plant.simulate(np.zeros((n, 2)))
    result = plant.last_result
    np.testing.assert_allclose(y, tool_positions(arm.model, "tip", result.q[:n]), atol=1e-15)
    by_motor = tool_positions(arm.model, "tip", result.q_motor[:n])
    assert np.max(np.linalg.norm(y - by_motor, axis=1)) > 1e-3  # the gear's deflection shows
    assert plant.n_outputs == 3 and np.allclose(plant.initial_output(), y[0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"frame": ""}, r"^sensor.frame: expected a frame name"),
        ({"frame": "tip", "rate": -1.0}, r"^sensor.rate: expected a number > 0 \[Hz\] or None"),
        ({"frame": "tip", "latency": -1e-3}, r"^sensor.latency: expected a number >= 0"),
        ({"frame": "tip", "noise": float("nan")}, r"^sensor.noise: expected a number >= 0"),
    ],
)
def test_bad_settings_are_named(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(InputError, match=message):
        ToolSensor(**kwargs)  # type: ignore[arg-type]


def test_settings_that_do_not_fit_the_grid_are_named() -> None:
    model, q = _paper()
    with pytest.raises(InputError, match=r"sensor.rate: 300 Hz does not divide the ILC rate 1000"):
        ToolSensor("tip", rate=300.0).read(model, q, DT)
    with pytest.raises(InputError, match=r"sensor.latency: 0.0015 s is not a whole number"):
        ToolSensor("tip", latency=1.5e-3).read(model, q, DT)
    with pytest.raises(InputError, match=r"tool: no frame 'hand'"):
        ToolSensor("hand").read(model, q, DT)
