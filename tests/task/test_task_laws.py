"""Task-space laws: the elastic LTV model and its tool output predict the arm, the
model-based-task law contracts the tool error where the joint-space law on the motor
encoders stalls, the inverse-Jacobian baseline reduces it, and bad input is named."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import ilc
from twolink_pin import ArmPlant, Effects, InputError, JointElasticity, PDFeedback, RolloutOptions
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.learning.feedback_design import design_pd
from twolink_pin.learning.ltv import feedback_matrix
from twolink_pin.learning.ltv_elastic import elastic_ltv, frame_jacobians, tool_output
from twolink_pin.learning.model_based import ModelBasedILC
from twolink_pin.sim.references import array_reference
from twolink_pin.task.ik import solve_path, tool_positions
from twolink_pin.task.laws import InverseJacobianILC, TaskSpaceILC
from twolink_pin.task.paths import circle
from twolink_pin.task.sensor import ToolPlant, ToolSensor

DT = 1e-3  # the sampled PD on the motors: kd dt / B < 2 (B the motor inertia)
ELASTIC = JointElasticity(2e4, 10.0, 0.05)
Q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])


def _ur5(n: int, radius: float = 0.02, speed: float = 0.25) -> dict[str, Any]:
    setup = ILCSetup(robot="ur5_robot", true_params={"payload@tool0": 1.0})
    true, model = setup.arms()
    p0 = tool_positions(model.model, "tool0", Q0[None])[0]
    path = circle(p0, radius, speed, n, DT)
    ref = array_reference(solve_path(model.model, "tool0", path, Q0), dt=DT)
    fb = PDFeedback(*design_pd(model, Q0, 10.0, 1.0))
    options = RolloutOptions(effects=Effects(elasticity=ELASTIC))
    plant = ArmPlant(true, DT, n, q0=Q0, feedback=fb, reference=ref, options=options)
    data = model.model.createData()
    u0 = np.array([pin.rnea(model.model, data, ref.q[j], ref.v[j], ref.a[j]) for j in range(n)])
    return {"true": true, "model": model, "path": path, "ref": ref, "plant": plant, "fb": fb,
            "u0": u0 + ref.v[:n] * model.damping}  # fmt: skip


def test_the_elastic_ltv_and_its_tool_output_predict_the_arm() -> None:
    n = 400
    x = _ur5(n, radius=0.005)
    plant, model = x["plant"], x["true"]  # the equations on the arm itself
    rng = np.random.default_rng(2)
    u = np.zeros((n, 6))
    plant.simulate(u)
    base = plant.last_result
    spring = base.tau  # at rest the spring carries what the motors apply
    kp, kd = x["fb"].gains(6)
    ltv = elastic_ltv(model, base.q[:n], base.v[:n], spring, DT, ELASTIC,
                      feedback=feedback_matrix(kp, kd, 6))  # fmt: skip
    du = 0.05 * np.cumsum(rng.normal(size=(n, 6)), axis=0) / np.sqrt(n)
    plant.simulate(u + du)
    moved = plant.last_result
    actual = moved.q_meas[:n] - base.q_meas[:n]
    predicted = ltv.response(du)
    assert np.linalg.norm(predicted - actual) < 0.02 * np.linalg.norm(actual)
    task = tool_output(ltv, frame_jacobians(model.model, "tool0", base.q[:n]))
    p_base = tool_positions(model.model, "tool0", base.q[:n])
    p_moved = tool_positions(model.model, "tool0", moved.q[:n])
    assert np.linalg.norm(task.response(du) - (p_moved - p_base)) < 0.02 * np.linalg.norm(
        p_moved - p_base
    )


@pytest.mark.parametrize("substeps", [1, 3])
def test_the_compiled_elastic_discretisation_is_the_dense_series(substeps: int) -> None:
    n = 200
    x = _ur5(400, radius=0.005)
    x["plant"].simulate(np.zeros((400, 6)))
    r = x["plant"].last_result
    k_fb = feedback_matrix(*x["fb"].gains(6), 6)
    args = (x["model"], r.q[:n], r.v[:n], r.tau[:n], DT, ELASTIC)
    fast = elastic_ltv(*args, feedback=k_fb, substeps=substeps, method="numba")
    dense = elastic_ltv(*args, feedback=k_fb, substeps=substeps, method="numpy")
    for name in ("A", "B"):
        a, b = getattr(fast, name), getattr(dense, name)
        assert np.max(np.abs(a - b)) < 1e-13 * np.max(np.abs(b))


@pytest.mark.slow
def test_the_task_law_contracts_where_the_joint_law_on_the_motors_stalls() -> None:
    n = 1100
    x = _ur5(n)
    ref = x["path"].position[:n]

    def tool_rms(plant: Any) -> float:
        p = tool_positions(x["true"].model, "tool0", plant.last_result.q[:n])
        return float(np.sqrt(np.mean(np.sum((p - ref) ** 2, axis=1))))

    task, joint = [], []
    tool_plant = ToolPlant(x["plant"], ToolSensor("tool0"))
    law = TaskSpaceILC(x["model"], "tool0", elasticity=ELASTIC)
    ilc.run(tool_plant, ref, law, x["u0"], max_trials=5, tol=1e-12, stop="rms",
            callback=lambda t, *_: task.append(tool_rms(x["plant"])))  # fmt: skip
    other = _ur5(n)["plant"]
    record = lambda t, *_: joint.append(tool_rms(other))  # noqa: E731
    ilc.run(other, other.output_reference, ModelBasedILC(x["model"]), x["u0"], max_trials=5,
            tol=1e-12, stop="rms", callback=record)  # fmt: skip
    assert all(b < 0.5 * a for a, b in itertools.pairwise(task))  # contracts
    assert task[-1] < 1e-4 and joint[-1] > 5 * task[-1]  # 0.1 mm; the encoders' law stalls
    assert joint[-1] > 0.9 * joint[-2]


def test_the_inverse_jacobian_baseline_reduces_the_tool_error() -> None:
    n = 1100
    x = _ur5(n)
    ref = x["path"].position[:n]
    plant = ToolPlant(x["plant"], ToolSensor("tool0"))
    result = ilc.run(plant, ref, InverseJacobianILC(x["model"], "tool0"), x["u0"], max_trials=3,
                     tol=1e-12, stop="rms")  # fmt: skip
    assert result.rms_error[-1] < 0.5 * result.rms_error[0]


def test_a_slow_late_sensor_is_learnt_from_only_where_it_reads() -> None:
    n = 1100
    x = _ur5(n)
    ref = x["path"].position[:n]
    plant = ToolPlant(x["plant"], ToolSensor("tool0", rate=250.0, latency=4e-3))
    law = TaskSpaceILC(x["model"], "tool0", elasticity=ELASTIC)
    result = ilc.run(plant, ref, law, x["u0"], max_trials=3, tol=1e-12, stop="rms")
    assert result.rms_error[-1] < 0.1 * result.rms_error[0]


def test_bad_task_laws_are_named() -> None:
    model = ILCSetup().model_arm()
    with pytest.raises(InputError, match=r"^tool: no frame 'tool0' on the arm"):
        TaskSpaceILC(model, "tool0")
    with pytest.raises(InputError, match=r"^step: expected a number in \(0, 1\]"):
        TaskSpaceILC(model, "tip", step=0.0)
    with pytest.raises(InputError, match=r"^elasticity: expected a JointElasticity or None"):
        TaskSpaceILC(model, "tip", elasticity=2e4)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"^gain: expected a number in \(0, 2\)"):
        InverseJacobianILC(model, "tip", gain=2.0)
    with pytest.raises(InputError, match=r"^cutoff: expected a number > 0 \[Hz\]"):
        InverseJacobianILC(model, "tip", cutoff=0.0)
    plant = ArmPlant(model, DT, 50, feedback=None)
    with pytest.raises(InputError, match=r"plant: the model-based-task law needs a tool plant"):
        TaskSpaceILC(model, "tip").setup(plant, np.zeros((50, 2)))
