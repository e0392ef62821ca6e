"""The payload of ``arm.with_payload`` in the replay, headless: drawn as a sphere in its own
colour on the arm (and lighter on the ghost), where the payload is, following the flange."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from twolink_pin import Arm
from twolink_pin.model.example_robots import example_robot_urdf
from twolink_pin.model.urdf_edits import PAYLOAD_RGBA, payload_radius
from twolink_pin.viewer import Replay
from twolink_pin.viewer.playback import ARM_PATH, GHOST_PATH


def _hex(rgb: tuple[float, ...]) -> int:
    r, g, b = (round(255 * c) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def test_the_payload_is_a_sphere_in_its_colour_on_the_flange() -> None:
    ur5 = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    arm = ur5.with_payload(1.5, "tool0", offset=(0.0, 0.0, 0.05))
    q = np.array([0.3, -1.2, 1.4, -0.6, -1.5, 0.0]) + np.linspace(0, 0.4, 21)[:, None]
    replay = Replay(arm, q, 0.05, reference=q[::-1])
    (node,) = [n for n in replay.scene.nodes if n.name.startswith("payload")]
    assert node.moving and np.allclose(node.rgba, PAYLOAD_RGBA, atol=1e-6)
    objects = {c["path"]: c["object"] for c in replay.scene_commands() if c["type"] == "set_object"}
    solid, ghost = objects[f"{ARM_PATH}/{node.name}"], objects[f"{GHOST_PATH}/{node.name}"]
    assert solid["geometries"][0]["type"] == "SphereGeometry"
    assert solid["geometries"][0]["radius"] == payload_radius(1.5)
    assert solid["materials"][0]["color"] == _hex(PAYLOAD_RGBA)
    assert ghost["materials"][0]["color"] != solid["materials"][0]["color"]  # lighter
    assert ghost["materials"][0]["transparent"]
    # no other node has the payload's colour
    others = [c for p, c in objects.items() if not p.endswith(node.name)]
    assert all(c["materials"][0]["color"] != _hex(PAYLOAD_RGBA) for c in others)
    # its key frames put it 5 cm out along the flange's z axis
    _, tracks = replay.tracks(0)
    pos, _ = tracks[f"{ARM_PATH}/{node.name}"]
    data = ur5.model.createData()
    tool = ur5.model.getFrameId("tool0")
    for k in (0, 10, 20):
        pin.framesForwardKinematics(ur5.model, data, q[k])
        flange = data.oMf[tool]
        expected = flange.translation + flange.rotation @ np.array([0.0, 0.0, 0.05])
        assert np.allclose(pos[k], expected, atol=1e-9)
