"""MuJoCo compiling an arm's own URDF text, with a PD loop, the benchmark peer of n-DOF rollouts.

Benchmark-only (needs ``mujoco``). MuJoCo parses ``arm.urdf_text`` with its own URDF parser, as
``tests/model/test_mujoco_dynamics.py`` does to hold the dynamics equal: inertias as written
(``inertiafromgeom="false" balanceinertia="false"``), no visuals, collisions, joint limits or
contacts; the arm's joint damping and armature are set on MuJoCo's joints, gravity ``-g`` along
``z``. Joints the arm locked (Panda's fingers) become fixed joints at 0.

The PD loop runs inside MuJoCo as one ``general`` actuator per joint,

.. math::
    \\tau = c - K_p q - K_d \\dot q, \\qquad c_k = u_k + K_p r_k + K_d \\dot r_k,

so that ``mujoco.rollout`` rolls the closed loop with open-loop controls ``c``. MuJoCo's RK4
evaluates the actuator at every stage with the control held over the step: the same as
``PDFeedback(mode="continuous")``, whose rollout it reproduces to rounding.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

import numpy as np


def mujoco_urdf_text(arm: Any) -> str:
    """``arm.urdf_text`` for MuJoCo: kinematics and inertials only, locked joints fixed."""
    root = ET.fromstring(arm.urdf_text)
    for tag in ("material", "gazebo", "transmission"):
        for el in root.findall(tag):
            root.remove(el)
    for parent, tags in (("link", ("visual", "collision")), ("joint", ("dynamics", "limit"))):
        for el in root.findall(parent):
            for tag in tags:
                for child in el.findall(tag):
                    el.remove(child)
    movable = set(arm.joint_names)
    for joint in root.findall("joint"):
        kind = joint.get("type")
        if kind in ("revolute", "continuous", "prismatic") and joint.get("name") not in movable:
            joint.set("type", "fixed")  # locked at 0 (Panda's fingers: their lower limit)
        elif kind == "revolute":
            joint.set("type", "continuous")
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(
        extension, "compiler", inertiafromgeom="false", balanceinertia="false",
        discardvisual="true", fusestatic="false", angle="radian",
    )  # fmt: skip
    return ET.tostring(root, encoding="unicode")


def compile_model(arm: Any, dt: float, kp: np.ndarray, kd: np.ndarray) -> Any:
    """MuJoCo's model of ``arm`` (RK4 at ``dt`` [s]) with the PD actuators, one per joint."""
    import mujoco

    spec = mujoco.MjSpec.from_string(mujoco_urdf_text(arm))
    spec.option.timestep = dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = [0.0, 0.0, -float(arm.gravity_constant)]
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT) | int(
        mujoco.mjtDisableBit.mjDSBL_CONTACT
    )
    for i, name in enumerate(arm.joint_names):
        act = spec.add_actuator()
        act.name = f"pd_{name}"
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0] = 1.0
        act.biasprm[:3] = [0.0, -float(kp[i]), -float(kd[i])]
    model = spec.compile()
    assert model.nu == arm.nv and model.nv == arm.nv, (model.nu, model.nv, arm.nv)
    for i, name in enumerate(arm.joint_names):  # MuJoCo's own joint damping and armature
        dof = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]
        model.dof_damping[dof] = float(arm.damping[i])
        model.dof_armature[dof] = float(arm.model.armature[i])
    return model


class MuJoCoArm:
    """``mujoco.rollout`` of an arm under PD feedback on a reference.

    Args:
        arm: a :class:`twolink_pin.Arm`.
        dt: time step [s] (one RK4 step per sample).
        kp: proportional gains ``(nv,)`` [N m/rad].
        kd: derivative gains ``(nv,)`` [N m s/rad].
        q0: initial positions ``(nv,)`` [rad] (at rest).
    """

    def __init__(self, arm: Any, dt: float, kp: np.ndarray, kd: np.ndarray, q0: np.ndarray) -> None:
        import mujoco
        from mujoco import rollout

        self.mujoco, self.rollout = mujoco, rollout
        self.model = compile_model(arm, dt, kp, kd)
        self.kp, self.kd = np.asarray(kp, float), np.asarray(kd, float)
        self.datas = [mujoco.MjData(self.model) for _ in range(2)]
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in arm.joint_names]
        self.qadr = [int(self.model.jnt_qposadr[i]) for i in ids]
        data = self.datas[0]
        data.qpos[self.qadr] = q0
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state0 = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, data, self.state0, spec)
        self.pool = rollout.Rollout(nthread=2)

    def controls(self, u: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray) -> np.ndarray:
        """The actuator controls ``u + kp r + kd rdot``, shape of ``u`` (``(..., N, nv)``)."""
        n = u.shape[-2]
        return np.ascontiguousarray(u + self.kp * q_ref[:n] + self.kd * v_ref[:n])

    def run(self, ctrl: np.ndarray, threads: int = 1) -> np.ndarray:
        """States ``(B, N, nstate)`` for controls ``(B, N, nv)``."""
        if threads == 1:
            state, _ = self.rollout.rollout(self.model, self.datas[0], self.state0[None], ctrl)
        else:
            state, _ = self.pool.rollout(self.model, self.datas[:threads], self.state0[None], ctrl)
        return state

    def positions(self, state: np.ndarray) -> np.ndarray:
        """The arm's joint positions ``(B, N, nv)`` in ``state`` (after each step)."""
        return state[..., 1 + np.asarray(self.qadr)]  # FULLPHYSICS: time, then qpos
