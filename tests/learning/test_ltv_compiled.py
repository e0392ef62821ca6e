"""The compiled LTV linearisation held to Pinocchio: the derivatives of the forward dynamics
against ``pin.computeABADerivatives`` (chains, a tree with prismatic joints, damping and
armature), the closed-loop discrete model against the NumPy path, the Riccati step (loops and
BLAS) against :func:`ilc.riccati.norm_optimal_step`."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest

from ilc import norm_optimal_step
from twolink_pin import Arm
from twolink_pin.exceptions import InputError
from twolink_pin.learning.ltv import feedback_matrix, linearize_along, linearize_trial
from twolink_pin.learning.model_based import ltv_norm_optimal_step
from twolink_pin.model.example_robots import example_robot_urdf, robots_dir

FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
needs_robots = pytest.mark.skipif(robots_dir() is None, reason="example-robot-data not installed")


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def _states(nv: int, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-2, 2, (n, nv)), rng.uniform(-2, 2, (n, nv)), rng.uniform(-5, 5, (n, nv))


def _models() -> dict[str, object]:
    models: dict[str, object] = {"paper": Arm.from_params(damping=(0.2, 0.05))}
    if robots_dir() is not None:
        rng = np.random.default_rng(3)
        ur5 = Arm.from_urdf(example_robot_urdf("ur5_robot"))
        models["ur5"] = ur5.with_damping(rng.uniform(0, 0.5, 6)).with_armature(
            rng.uniform(0, 0.1, 6)
        )
        models["panda"] = Arm.from_urdf(example_robot_urdf("panda"), locked_joints=FINGERS)
        tree = pin.buildModelFromXML(example_robot_urdf("panda").read_text(encoding="utf-8"))
        tree.damping[:] = rng.uniform(0, 0.5, tree.nv)  # a bare model: its damping field is D
        tree.armature[:] = rng.uniform(0, 0.05, tree.nv)
        models["panda fingers (a tree, prismatic)"] = tree
    return models


MODELS = _models()


@pytest.mark.parametrize("name", sorted(MODELS))
def test_compiled_jacobians_equal_compute_aba_derivatives(name: str) -> None:
    arm = MODELS[name]
    model = arm if isinstance(arm, pin.Model) else arm.model  # type: ignore[attr-defined]
    q, v, tau = _states(model.nv, 40, seed=1)
    a, b = linearize_along(arm, q, v, tau, method="numba")
    a_ref, b_ref = linearize_along(arm, q, v, tau, method="pinocchio")
    assert _relative(a, a_ref) < 1e-12
    assert _relative(b, b_ref) < 1e-12
    assert np.all(a[:, : model.nv, : model.nv] == 0) and np.all(b[:, : model.nv] == 0)


@needs_robots
def test_compiled_closed_loop_model_equals_the_numpy_path() -> None:
    arm = MODELS["ur5"]
    q, v, tau = _states(6, 30, seed=2)
    rng = np.random.default_rng(4)
    k = feedback_matrix(rng.uniform(5, 50, 6), rng.uniform(0.5, 5, 6), 6)
    dense = k + 0.1 * rng.normal(size=k.shape)  # any feedback matrix, not only PD
    saturated = rng.random((30, 6)) < 0.2
    for mode, substeps, sat, fb in itertools.product(
        ("sampled", "continuous"), (1, 3), (None, saturated), (None, k, dense)
    ):
        kw = {"feedback": fb, "feedback_mode": mode, "saturated": sat, "substeps": substeps}
        ours = linearize_trial(arm, q, v, tau, 1e-3, method="numba", **kw)  # type: ignore[arg-type]
        ref = linearize_trial(arm, q, v, tau, 1e-3, method="pinocchio", **kw)  # type: ignore[arg-type]
        assert _relative(ours.A, ref.A) < 1e-12, (mode, substeps)
        assert _relative(ours.B, ref.B) < 1e-12, (mode, substeps)


@pytest.mark.parametrize("name", ["paper", "ur5"] if "ur5" in MODELS else ["paper"])
def test_riccati_step_equals_ilc_riccati_in_loops_and_by_blas(name: str) -> None:
    # the paper arm (nx = 4) takes the loops, the UR5 (nx = 12) the BLAS products
    arm = MODELS[name]
    nv = arm.model.nv  # type: ignore[attr-defined]
    q, v, tau = _states(nv, 50, seed=5)
    k = feedback_matrix(20.0, 2.0, nv)
    ltv = linearize_trial(arm, q, v, tau, 1e-3, feedback=k)
    rng = np.random.default_rng(6)
    e = rng.normal(size=(50, nv))
    mask = np.ones((50, nv), dtype=bool)
    mask[0], mask[7, 1] = False, False
    du = ltv_norm_optimal_step(ltv, e, 1.0, 1e-6, mask=mask)
    ct = mask[:, :, None] * ltv.C[None]
    ref = norm_optimal_step(ltv.A, ltv.B, ct, np.eye(nv), 1e-6 * np.eye(nv), e * mask)
    assert _relative(du, ref) < 1e-10


def test_method_is_checked() -> None:
    q, v, tau = _states(2, 3, seed=0)
    expected = "method: expected 'auto', 'numba' or 'pinocchio', got 'fast'"
    with pytest.raises(InputError, match=expected) as info:
        linearize_along(Arm.paper(), q, v, tau, method="fast")  # type: ignore[arg-type]
    assert info.value.argument == "method"
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")
    model.appendBodyToJoint(joint, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
    with pytest.raises(InputError, match="method: 'numba' cannot take this model"):
        linearize_trial(model, np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1)), 1e-3,
                        method="numba")  # fmt: skip
