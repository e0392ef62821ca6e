"""The identified arm is built by the arm's public edits: its model, URDF text and visuals
agree, and its bodies are the estimates."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from ident_setups import PAYLOAD, ur5_trial, with_payload

from twolink_pin import Arm, example_robot_urdf
from twolink_pin.identification import identify
from twolink_pin.identification._arm_update import arm_with

PANDA_LOCKED = ["panda_finger_joint1", "panda_finger_joint2"]


def test_a_payload_estimate_becomes_a_payload_link_of_the_urdf() -> None:
    model = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    true = with_payload(model, "tool0", PAYLOAD)
    result = identify(model, ur5_trial(true, model, seed=3), "payload@tool0")
    arm = result.arm
    mass, _ = result.estimate("payload@tool0.m")
    changes = [c for c in arm.parameter_diff(model) if c.element == "payload"]
    assert len(changes) == 1 and abs(changes[0].value["mass"] - mass) < 1e-9
    assert 'name="payload"' in arm.urdf_text
    # the body of wrist_3 is the model's plus the estimate moved into the joint frame
    f = model.model.frames[model.frame_id("tool0")]
    block = f.placement.act(pin.Inertia.FromDynamicParameters(result.estimates))
    expected = model.dynamic_parameters()
    expected[-1] += block.toDynamicParameters()
    assert np.allclose(arm.dynamic_parameters(), expected, rtol=0, atol=1e-10)
    # the URDF text rebuilds the same model
    again = Arm.from_urdf(arm.urdf_text)
    assert np.allclose(again.dynamic_parameters(), arm.dynamic_parameters(), atol=1e-12)


def test_friction_and_armature_estimates_become_damping_and_armature() -> None:
    model = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    true = arm_with(model, model.dynamic_parameters(), np.full(6, 0.5), np.full(6, 0.05))
    result = identify(model, ur5_trial(true, model, seed=1, sigma=0.0), ["viscous", "armature"])
    assert np.allclose(result.arm.damping, result.estimates[:6])
    assert np.allclose(result.arm.armature, result.estimates[6:])
    assert 'damping="' in result.arm.urdf_text


def test_a_body_lighter_than_its_fixed_links_moves_onto_its_main_link() -> None:
    panda = Arm.from_urdf(example_robot_urdf("panda"), locked_joints=PANDA_LOCKED)
    pi = panda.dynamic_parameters()
    pi[6] = pin.Inertia(0.5, np.array([0.0, 0.0, 0.1]), np.eye(3) * 1e-3).toDynamicParameters()
    arm = arm_with(panda, pi)  # the hand alone carries 0.73 kg
    assert np.allclose(arm.dynamic_parameters(), pi, atol=1e-12)
    hand = [c for c in arm.parameter_diff(panda) if c.element == "panda_hand"]
    assert hand and hand[0].value == 0.0
