"""The compiled parts of the task-space law's model: frame positions and Jacobians equal
Pinocchio's (a chain, a tree with prismatic joints); the tool output as a per-sample ``C`` gives
the step of the former augmented-state model (compiled, NumPy and lifted back ends); the
one-pass elastic discretisation converges to the exact zero-order hold (``scipy.linalg.expm``)
at RK4's order (``tests/task/test_task_laws.py`` holds it equal to the dense series)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

from ilc import norm_optimal_step
from twolink_pin import Arm, JointElasticity
from twolink_pin.learning.ltv import feedback_matrix, linearize_along
from twolink_pin.learning.ltv_elastic import elastic_ltv, tool_output
from twolink_pin.learning.model_based import ltv_norm_optimal_step
from twolink_pin.model.example_robots import example_robot_urdf, robots_dir
from twolink_pin.task.ik import frame_along, frame_id, tool_positions

pytestmark = pytest.mark.skipif(robots_dir() is None, reason="example-robot-data not found")
ELASTIC = JointElasticity([2e4, 2e4, 1.5e4, 1e4, 1e4, 5e3], [10.0, 8.0, 6.0, 4.0, 2.0, 1.0],
                          [0.05, 0.05, 0.04, 0.03, 0.02, 0.02])  # fmt: skip


def _pinocchio(model: Any, fid: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    data = model.createData()
    points, jac = np.empty((len(q), 3)), np.empty((len(q), 3, model.nv))
    for t, qt in enumerate(q):
        pin.forwardKinematics(model, data, qt)
        points[t] = pin.updateFramePlacement(model, data, fid).translation
        jac[t] = pin.computeFrameJacobian(model, data, qt, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    return points, jac


@pytest.mark.parametrize(
    ("robot", "frame"),
    [("ur5_robot", "tool0"), ("panda", "panda_hand_tcp"), ("panda", "panda_leftfinger")],
)
def test_frame_positions_and_jacobians_are_pinocchios(robot: str, frame: str) -> None:
    text = example_robot_urdf(robot).read_text(encoding="utf-8")
    model = pin.buildModelFromXML(text)  # the Panda with its prismatic fingers: a tree
    rng = np.random.default_rng(11)
    q = rng.uniform(-2.0, 2.0, (40, model.nv))
    fid = frame_id(model, frame)
    compiled = frame_along(model, fid, q, jacobians=True)
    assert compiled is not None
    points, jac = _pinocchio(model, fid, q)
    assert np.max(np.abs(compiled[0] - points)) < 1e-12
    assert np.max(np.abs(compiled[1] - jac)) < 1e-12 * max(1.0, float(np.max(np.abs(jac))))
    assert np.max(np.abs(tool_positions(model, frame, q) - points)) < 1e-12


def _trajectory(arm: Arm, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(5)
    t = np.arange(n)[:, None] * 1e-3
    nv = arm.model.nv
    q = 0.3 * np.sin(3.0 * t + rng.uniform(0, 3, nv)) + rng.uniform(-1, 1, nv)
    v = 0.9 * np.cos(3.0 * t + rng.uniform(0, 3, nv))
    return q, v, rng.uniform(-20.0, 20.0, (n, nv))


@pytest.mark.parametrize("masked", [False, True])
def test_the_per_sample_tool_output_gives_the_augmented_models_step(masked: bool) -> None:
    """``C_t = [J_t 0]`` on the elastic state (the compiled step, the NumPy recursion, the
    lifted closed form) against the same output carried as three extra states one step ahead
    with a constant ``C = [0 I]`` (the way the law took it before): the same step."""
    arm = Arm.from_urdf(example_robot_urdf("ur5_robot")).with_damping(np.full(6, 0.3))
    q, v, tau = _trajectory(arm, 80)
    k_fb = feedback_matrix(np.full(6, 400.0), np.full(6, 40.0), 6)
    ltv = elastic_ltv(arm, q, v, tau, 1e-3, ELASTIC, feedback=k_fb, substeps=2)
    jac = _pinocchio(arm.model, frame_id(arm.model, "tool0"), q)[1]
    task = tool_output(ltv, jac)
    assert task.C.shape == (80, 3, 24) and task.A.shape == (80, 24, 24)
    rng = np.random.default_rng(2)
    e = rng.normal(0.0, 1e-3, (80, 3))
    mask = rng.random((80, 3)) > 0.3 if masked else None
    n, nx = 80, 24
    nxt = np.minimum(np.arange(n) + 1, n - 1)
    a = np.zeros((n, nx + 3, nx + 3))
    a[:, :nx, :nx] = ltv.A
    a[:, nx:, :nx] = jac[nxt] @ ltv.A[:, :6]
    b = np.concatenate([ltv.B, jac[nxt] @ ltv.B[:, :6]], axis=1)
    c = np.hstack([np.zeros((3, nx)), np.eye(3)])
    reference = norm_optimal_step(a, b, c, np.eye(3), 1e-6 * np.eye(6), e, mask=mask)
    scale = np.max(np.abs(reference))
    for method in ("auto", "riccati", "lifted"):
        du = ltv_norm_optimal_step(task, e, 1.0, 1e-6, mask=mask, method=method)  # type: ignore[arg-type]
        assert np.max(np.abs(du - reference)) < 1e-8 * scale, method
    response = task.response(reference)
    states = np.zeros(nx)
    for t in range(n):
        np.testing.assert_allclose(response[t], jac[t] @ states[:6], atol=1e-14)
        states = ltv.A[t] @ states + ltv.B[t] @ reference[t]


def _continuous(arm: Arm, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """The module's continuous matrices ``[[A, B], [0, 0]]`` per sample, built from scratch."""
    a_r, b_r = linearize_along(arm, q, v, tau, method="pinocchio")
    n, nv = q.shape
    k, de = np.asarray(ELASTIC.stiffness), np.asarray(ELASTIC.damping)
    binv = 1.0 / np.asarray(ELASTIC.motor_inertia)
    m = np.zeros((n, 5 * nv, 5 * nv))
    for t in range(n):
        minv = b_r[t, nv:]
        m[t, :nv, nv : 2 * nv] = np.eye(nv)
        m[t, nv : 2 * nv, :nv] = a_r[t, nv:, :nv] - minv @ np.diag(k)
        m[t, nv : 2 * nv, nv : 2 * nv] = a_r[t, nv:, nv:] - minv @ np.diag(de)
        m[t, nv : 2 * nv, 2 * nv : 3 * nv] = minv @ np.diag(k)
        m[t, nv : 2 * nv, 3 * nv : 4 * nv] = minv @ np.diag(de)
        m[t, 2 * nv : 3 * nv, 3 * nv : 4 * nv] = np.eye(nv)
        w = slice(3 * nv, 4 * nv)
        m[t, w, :nv] = np.diag(binv * k)
        m[t, w, nv : 2 * nv] = np.diag(binv * de)
        m[t, w, 2 * nv : 3 * nv] = -np.diag(binv * k)
        m[t, w, 3 * nv : 4 * nv] = -np.diag(binv * de)
        m[t, w, 4 * nv :] = np.diag(binv)
    return m


def test_the_rk4_map_converges_to_the_exact_hold_at_fourth_order() -> None:
    arm = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    q, v, tau = _trajectory(arm, 4)
    dt, nx = 1e-3, 24
    exact = np.array([expm(dt * m)[:nx] for m in _continuous(arm, q, v, tau)])
    errors = []
    for substeps in (2, 4, 8):
        ltv = elastic_ltv(arm, q, v, tau, dt, ELASTIC, substeps=substeps)
        approx = np.concatenate([ltv.A, ltv.B], axis=2)
        errors.append(np.max(np.abs(approx - exact)) / np.max(np.abs(exact)))
    assert errors[2] < 1e-6
    assert errors[0] / errors[1] > 10.0 and errors[1] / errors[2] > 10.0  # 16 at order 4
