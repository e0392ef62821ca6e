"""The compiled forward dynamics against ``pin.aba``, for every model it accepts, and fallbacks."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import twolink_pin
from twolink_pin import Arm, InputError
from twolink_pin.model.example_robots import example_robot_urdf
from twolink_pin.sim._kernels.packed_model import pack_model, unsupported_reason

EXAMPLES = ["double_pendulum_simple", "ur5_robot", "z1", "xarm7", "so101", "panda"]


def _models() -> list[tuple[str, pin.Model]]:
    models = [
        ("paper", Arm.paper().model),
        ("payload_damping", Arm.from_params(m1=1.3, m2=0.7, payload=0.2, damping=(0.1, 0.3)).model),
        ("long_links", Arm.from_params(l1=0.8, l2=0.1, g=3.7).model),
    ]
    for name in EXAMPLES:  # plain Pinocchio: panda keeps its prismatic fingers (a branching tree)
        models.append((name, pin.buildModelFromUrdf(str(example_robot_urdf(name)))))
    return models


MODELS = _models()


@pytest.mark.parametrize(("name", "model"), MODELS, ids=[m[0] for m in MODELS])
def test_kernel_equals_pinocchio_aba(name: str, model: pin.Model) -> None:
    from twolink_pin.sim._kernels import dynamics_numba as dyn

    rng = np.random.default_rng(7)
    model = pin.Model(model)
    model.armature[:] = rng.uniform(0.0, 0.05, model.nv)  # pin.aba uses the armature
    damping = rng.uniform(0.0, 0.5, model.nv)
    packed = pack_model(model, damping)
    assert packed is not None, unsupported_reason(model)
    work = dyn.make_work(packed.ints.shape[0], model.nv)
    data = model.createData()
    out = np.empty(model.nv)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, model.nv)
        v = rng.uniform(-4.0, 4.0, model.nv)
        tau = rng.uniform(-10.0, 10.0, model.nv)
        expected = pin.aba(model, data, q, v, tau - damping * v)
        dyn.forward_dynamics(packed.ints, packed.params, q, v, tau, work, out)
        scale = max(1.0, float(np.max(np.abs(expected))))
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12 * scale)


def test_panda_is_a_branching_tree_with_prismatic_joints() -> None:
    model = dict(MODELS)["panda"]
    packed = pack_model(model, np.zeros(model.nv))
    assert packed is not None
    parents = packed.ints[:, 0]
    assert len(set(parents)) < len(parents)  # two fingers share a parent
    assert set(packed.ints[:, 1]) == {0, 1}  # revolute and prismatic


def test_unsupported_models_fall_back_to_pinocchio() -> None:
    path = str(example_robot_urdf("double_pendulum_continuous"))
    continuous = pin.buildModelFromUrdf(path)  # JointModelRUBX: nq = 4, nv = 2
    free = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    for model in (continuous, free):
        assert unsupported_reason(model) is not None
        assert pack_model(model, np.zeros(model.nv)) is None
    n = 50
    result = twolink_pin.simulate(continuous, np.full((n, 2), 0.1), 1e-3)
    assert result.method == "pinocchio"
    assert result.q.shape == (n + 1, 4)
    cos_sin = result.q.reshape(n + 1, 2, 2)
    np.testing.assert_allclose(np.linalg.norm(cos_sin, axis=2), 1.0, atol=1e-12)
    assert np.all(result.v[-1] != 0.0)
    with pytest.raises(InputError, match=r"method: 'numba' cannot take this model \(nq"):
        twolink_pin.simulate(
            continuous, np.zeros((n, 2)), 1e-3, options=twolink_pin.RolloutOptions(method="numba")
        )


def test_importing_the_package_does_not_import_numba() -> None:
    code = (
        "import sys, twolink_pin, twolink_pin.sim.rollout, twolink_pin.sim.batch, "
        "twolink_pin.learning.arm_plant, twolink_pin.sim.references; "
        "assert 'numba' not in sys.modules, 'numba imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_pinocchio_path_tracks_on_the_lie_group() -> None:
    """PD feedback on a model with nq != nv (cos/sin joints): errors by ``pin.difference``."""
    from twolink_pin import PDFeedback, Reference

    model = pin.buildModelFromUrdf(str(example_robot_urdf("double_pendulum_continuous")))
    n, dt = 1000, 2e-3
    target = pin.integrate(model, pin.neutral(model), np.array([0.4, -0.3]))
    zeros = np.zeros((n + 1, 2))
    ref = Reference(q=np.tile(target, (n + 1, 1)), v=zeros, a=zeros, dt=dt)
    q0 = pin.neutral(model)
    closed = twolink_pin.simulate(model, np.zeros((n, 2)), dt, q0, None, PDFeedback(5.0, 0.1), ref)
    assert closed.method == "pinocchio"
    gap = [np.linalg.norm(pin.difference(model, qk, target)) for qk in closed.q]
    assert gap[-1] < 0.2 * gap[0]
