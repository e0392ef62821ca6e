"""Prismatic joints through every layer, held to the same tests as revolute ones.

Three small URDFs: a SCARA (two vertical revolute axes, a prismatic quill, a wrist), a linear
lift carrying a two-link arm in the vertical plane (the lift's axis tilted: Pinocchio's
``JointModelPrismaticUnaligned``), and a three-axis gantry with a wrist. On each: Pinocchio's
``M(q)``, bias forces and accelerations against MuJoCo compiling the same URDF, the compiled
kernel against ``pin.aba``, the compiled ABA derivatives against Pinocchio's, the analytic
linearisation against finite differences, and a model-based ILC run that contracts with an
unknown payload, also from the CLI. Bad prismatic joints are refused naming the joint.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import Arm, simulate
from twolink_pin.exceptions import InputError, ModelError
from twolink_pin.experiments.setup import ILCSetup, LawSpec
from twolink_pin.learning.ltv import linearize_along
from twolink_pin.model.joint_units import linear_joints
from twolink_pin.model.robots import check_in_limits
from twolink_pin.sim.options import RolloutOptions

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is in the test extra: pip install mujoco")

# (name, type, parent, child, origin xyz, origin rpy, axis, lower, upper)
Joint = tuple[str, str, str, str, str, str, str, float, float]
# (name, mass, com xyz, ixx ixy ixz iyy iyz izz)
Link = tuple[str, float, str, str]

INERTIA = "{} 0.0003 -0.0002 {} 0.0001 {}"

SCARA: tuple[list[Link], list[Joint]] = (
    [
        ("link1", 4.0, "0.2 0.01 0.05", INERTIA.format(0.01, 0.06, 0.06)),
        ("link2", 2.5, "0.15 -0.01 0.02", INERTIA.format(0.006, 0.03, 0.03)),
        ("quill", 0.8, "0 0.005 -0.1", INERTIA.format(0.004, 0.004, 0.0008)),
        ("hand", 0.4, "0.01 0 -0.02", INERTIA.format(0.0009, 0.001, 0.0008)),
    ],
    [
        ("shoulder", "revolute", "base", "link1", "0 0 0.4", "0 0 0", "0 0 1", -2.5, 2.5),
        ("elbow", "revolute", "link1", "link2", "0.4 0 0", "0 0 0", "0 0 1", -2.5, 2.5),
        ("quill", "prismatic", "link2", "quill", "0.3 0 0", "0 0 0", "0 0 -1", 0.0, 0.2),
        ("wrist", "revolute", "quill", "hand", "0 0 -0.2", "0 0 0", "0 0 1", -3.0, 3.0),
    ],
)

LIFT: tuple[list[Link], list[Joint]] = (
    [
        ("carriage", 6.0, "0.02 0 0.05", INERTIA.format(0.05, 0.04, 0.03)),
        ("link1", 2.0, "0.15 0 0", INERTIA.format(0.002, 0.02, 0.02)),
        ("link2", 1.2, "0.12 0.01 0", INERTIA.format(0.001, 0.01, 0.01)),
    ],
    [
        ("lift", "prismatic", "base", "carriage", "0 0 0.2", "0 0 0", "0.1 0 1", -0.3, 0.5),
        ("joint1", "revolute", "carriage", "link1", "0.1 0 0.1", "0.1 0 0.2", "0 1 0", -2.0, 2.0),
        ("joint2", "revolute", "link1", "link2", "0.3 0 0", "0 0 0", "0 1 0", -2.5, 2.5),
    ],
)

GANTRY: tuple[list[Link], list[Joint]] = (
    [
        ("bridge", 20.0, "0 0.5 0.1", INERTIA.format(2.0, 0.3, 2.1)),
        ("carriage", 5.0, "0.05 0 0", INERTIA.format(0.03, 0.04, 0.03)),
        ("ram", 3.0, "0 0 -0.3", INERTIA.format(0.1, 0.1, 0.004)),
        ("tool", 0.6, "0.02 0.01 -0.05", INERTIA.format(0.001, 0.0012, 0.0009)),
    ],
    [
        ("x", "prismatic", "base", "bridge", "0 0 1", "0 0 0", "1 0 0", 0.0, 2.0),
        ("y", "prismatic", "bridge", "carriage", "0 0 0.2", "0 0 0", "0 1 0", 0.0, 1.0),
        ("z", "prismatic", "carriage", "ram", "0.1 0 0", "0 0 0", "0 0 1", -0.5, 0.0),
        ("c", "revolute", "ram", "tool", "0 0 -0.6", "0 0 0", "0 0 1", -3.0, 3.0),
    ],
)

ARMS = {"scara": SCARA, "lift": LIFT, "gantry": GANTRY}


def urdf(name: str) -> str:
    """The URDF text of ``ARMS[name]``, with a massless ``tip`` frame on the last link."""
    links, joints = ARMS[name]
    out = [f'<robot name="{name}">', '  <link name="base"/>', '  <link name="tip"/>']
    for link, mass, com, inertia in links:
        six = dict(zip(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), inertia.split(), strict=True))
        attrs = " ".join(f'{k}="{v}"' for k, v in six.items())
        out.append(
            f'  <link name="{link}"><inertial><origin xyz="{com}" rpy="0 0 0"/>'
            f'<mass value="{mass}"/><inertia {attrs}/></inertial></link>'
        )
    for jname, jtype, parent, child, xyz, rpy, axis, lower, upper in joints:
        out.append(
            f'  <joint name="{jname}" type="{jtype}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
            f'<limit lower="{lower}" upper="{upper}" effort="500" velocity="2"/></joint>'
        )
    last = joints[-1][3]
    out.append(
        f'  <joint name="tip_joint" type="fixed"><parent link="{last}"/><child link="tip"/>'
        '<origin xyz="0 0 -0.05" rpy="0 0 0"/></joint>'
    )
    return "\n".join([*out, "</robot>"])


def _states(arm: Arm, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    return [
        (rng.uniform(lo, hi), rng.uniform(-2.0, 2.0, arm.nv), rng.uniform(-20, 20, arm.nv))
        for _ in range(n)
    ]


def _mujoco_model(text: str, g: float) -> object:
    root = ET.fromstring(text)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", inertiafromgeom="false", balanceinertia="false",
                  fusestatic="false", angle="radian")  # fmt: skip
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    model.opt.gravity[:] = (0.0, 0.0, -g)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)  # no limits
    return model


@pytest.mark.parametrize("name", sorted(ARMS))
def test_dynamics_equal_mujoco_compiling_the_same_urdf(name: str) -> None:
    arm = Arm.from_urdf(urdf(name), g=9.81)
    mj = _mujoco_model(urdf(name), 9.81)
    assert mj.nv == arm.nv
    ids = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, j) for j in arm.joint_names]
    slide = [int(mj.jnt_type[i]) == int(mujoco.mjtJoint.mjJNT_SLIDE) for i in ids]
    assert slide == list(linear_joints(arm.model))  # the same joints are prismatic
    qadr, vadr = [int(mj.jnt_qposadr[i]) for i in ids], [int(mj.jnt_dofadr[i]) for i in ids]
    data = mujoco.MjData(mj)
    worst = {"M": 0.0, "bias": 0.0, "ddq": 0.0}
    for q, v, tau in _states(arm, 6, seed=11):
        data.qpos[qadr], data.qvel[vadr], data.qfrc_applied[vadr] = q, v, tau
        mujoco.mj_forward(mj, data)
        full = np.zeros((mj.nv, mj.nv))
        if hasattr(data, "qM"):  # MuJoCo 3: mj_fullM(m, dst, qM)
            mujoco.mj_fullM(mj, full, data.qM)
        else:  # MuJoCo 4: mj_fullM(m, d, dst)
            mujoco.mj_fullM(mj, data, full)
        theirs = {"M": full[np.ix_(vadr, vadr)], "bias": data.qfrc_bias[vadr],
                  "ddq": data.qacc[vadr]}  # fmt: skip
        ours = {"M": arm.mass_matrix(q), "bias": arm.coriolis(q, v) + arm.gravity(q),
                "ddq": arm.forward_dynamics(q, v, tau)}  # fmt: skip
        for key, value in theirs.items():
            err = float(np.abs(ours[key] - value).max()) / float(np.abs(value).max())
            worst[key] = max(worst[key], err)
    assert max(worst.values()) < 1e-9, worst


@pytest.mark.parametrize("name", sorted(ARMS))
def test_compiled_kernel_and_derivatives_equal_pinocchio(name: str) -> None:
    from twolink_pin.sim._kernels import dynamics_numba as dyn
    from twolink_pin.sim._kernels.packed_model import pack_model

    rng = np.random.default_rng(5)
    arm = Arm.from_urdf(urdf(name)).with_damping(rng.uniform(0.0, 2.0, 4 if name != "lift" else 3))
    packed = pack_model(arm.model, arm.damping)
    assert packed is not None
    assert set(packed.ints[:, 1]) == {0, 1}  # revolute and prismatic, no fallback
    work, out, data = dyn.make_work(packed.ints.shape[0], arm.nv), np.empty(arm.nv), arm.data
    states = _states(arm, 10, seed=6)
    for q, v, tau in states:
        expected = pin.aba(arm.model, data, q, v, tau - arm.damping * v)
        dyn.forward_dynamics(packed.ints, packed.params, q, v, tau, work, out)
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-11 * np.abs(expected).max())
    q, v, tau = (np.array(x) for x in zip(*states, strict=True))
    a, b = linearize_along(arm, q, v, tau, method="numba")
    a_ref, b_ref = linearize_along(arm, q, v, tau, method="pinocchio")
    assert np.abs(a - a_ref).max() <= 1e-10 * np.abs(a_ref).max()
    assert np.abs(b - b_ref).max() <= 1e-10 * np.abs(b_ref).max()
    u = np.tile(arm.gravity(q[0]), (200, 1)) + rng.normal(0, 5, (200, arm.nv))
    fast = simulate(arm, u, 2e-3, q0=q[0])
    slow = simulate(arm, u, 2e-3, q0=q[0], options=RolloutOptions(method="pinocchio"))
    assert (fast.method, slow.method) == ("numba", "pinocchio")
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_linearize_matches_finite_differences(name: str) -> None:
    arm = Arm.from_urdf(urdf(name)).with_damping(np.linspace(0.5, 1.5, len(ARMS[name][1])))
    n, h = arm.nv, 1e-6

    def f(z: np.ndarray) -> np.ndarray:
        return np.concatenate([z[n : 2 * n], arm.forward_dynamics(z[:n], z[n : 2 * n], z[2 * n :])])

    for q, v, tau in _states(arm, 3, seed=8):
        a_mat, b_mat = arm.linearize(q, v, tau)
        z, step = np.concatenate([q, v, tau]), h * np.eye(3 * n)
        jac = np.stack([(f(z + dz) - f(z - dz)) / (2 * h) for dz in step], axis=1)
        scale = np.abs(jac).max()
        np.testing.assert_allclose(a_mat, jac[:, : 2 * n], rtol=1e-6, atol=1e-6 * scale)
        np.testing.assert_allclose(b_mat, jac[:, 2 * n :], rtol=1e-6, atol=1e-6 * scale)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_model_based_ilc_contracts_with_an_unknown_payload(name: str, tmp_path: Path) -> None:
    path = tmp_path / f"{name}.urdf"
    path.write_text(urdf(name), encoding="utf-8")
    setup = ILCSetup(law=LawSpec("model-based"), robot=str(path), true_params={"payload@tip": 1.0},
                     horizon=1.0, dt=2e-3, trials=5, tol=1e-12)  # fmt: skip
    res = setup.run()
    assert res.status != "diverged"
    assert np.all(np.diff(res.rms_error) < 0)
    assert res.rms_error[-1] < 5e-3 * res.rms_error[0]  # measured: 580x (scara) to 37000x


def _edited(name: str, joint: str, **limit: str | None) -> str:
    root = ET.fromstring(urdf(name))
    el = root.find(f"joint[@name='{joint}']/limit")
    assert el is not None
    for key, value in limit.items():
        if value is None:
            el.attrib.pop(key)
        else:
            el.set(key, value)
    return ET.tostring(root, encoding="unicode")


def _no_limit(name: str, joint: str) -> str:
    root = ET.fromstring(urdf(name))
    el = root.find(f"joint[@name='{joint}']")
    assert el is not None and el.find("limit") is not None
    el.remove(el.find("limit"))  # type: ignore[arg-type]
    return ET.tostring(root, encoding="unicode")


BAD = {
    "no-limit": (_no_limit("scara", "quill"), r"joint 'quill': a prismatic joint needs a <limit>"),
    "no-travel": (
        _edited("gantry", "y", lower=None, upper=None),
        r"joint 'y': a prismatic joint needs a travel: <limit lower=\.\.\. upper=\.\.\.> \[m\] "
        r"with lower < upper, got lower=0, upper=0",
    ),
    "negative-force": (
        _edited("gantry", "z", effort="-5"),
        r"joint 'z': limit effort=-5 is negative; expected a value >= 0 \[N\]",
    ),
    "negative-speed": (
        _edited("lift", "lift", velocity="-1"),
        r"joint 'lift': limit velocity=-1 is negative; expected a value >= 0 \[m/s\]",
    ),
    "planar": (
        urdf("gantry").replace('name="x" type="prismatic"', 'name="x" type="planar"'),
        r"joint 'x' has type 'planar'; only revolute, continuous, prismatic and fixed",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_prismatic_joints_are_refused_naming_the_joint(case: str) -> None:
    text, match = BAD[case]
    with pytest.raises(ModelError, match=match):
        Arm.from_urdf(text)


def test_positions_outside_a_travel_are_named_in_metres() -> None:
    arm = Arm.from_urdf(urdf("gantry"))
    with pytest.raises(InputError, match=r"q_goal: joint 'y' at 1\.2 m is outside its limits"):
        check_in_limits("q_goal", np.array([1.0, 1.2, -0.1, 0.0]), arm)
    with pytest.raises(InputError, match=r"q_goal: joint 'c' at 4 rad is outside its limits"):
        check_in_limits("q_goal", np.array([1.0, 0.2, -0.1, 4.0]), arm)


def test_the_cli_runs_a_gantry_and_names_metres(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from twolink_pin.cli import main

    path = tmp_path / "gantry.urdf"
    path.write_text(urdf("gantry"), encoding="utf-8")
    short = ["--robot", str(path), "--law", "model-based", "--horizon", "0.5", "--dt", "0.002"]
    assert main(["run", *short, "--trials", "3", "--true", "payload=1@tip",
                 "--out", str(tmp_path / "out")]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "rad or m (first/last x" in out  # three prismatic axes and a revolute wrist
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert results["joint_names"] == ["x", "y", "z", "c"]
    assert results["rms_error"][-1] < 1e-2 * results["rms_error"][0]
    assert main(["run", *short, "--q-goal", "1,1.5,-0.1,0", "--out", str(tmp_path / "bad")]) == 1
    assert "--q-goal: q_goal: joint 'y' at 1.5 m is outside its limits [0, 1]" in (
        capsys.readouterr().err
    )
    assert not (tmp_path / "bad").exists()
