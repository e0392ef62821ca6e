"""Meshcat scene and playback, headless (no server, no browser): geometry, colours, poses,
animations, camera framing, and bad input."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from twolink_pin import Arm
from twolink_pin.exceptions import InputError, ModelError
from twolink_pin.model.urdf_template import LINK1_RGBA, LINK2_RGBA
from twolink_pin.viewer import ArmScene, Replay
from twolink_pin.viewer.keyframes import MAX_KEYFRAMES, frame_count, resample
from twolink_pin.viewer.playback import ARM_PATH, GHOST_PATH
from twolink_pin.viewer.stage import CAMERA_FOV_DEG, camera_offset, view_direction


def _rgb_hex(rgba: str) -> int:
    r, g, b = (round(255 * float(c)) for c in rgba.split()[:3])
    return (r << 16) | (g << 8) | b


@pytest.fixture(scope="module")
def scene(arm: Arm) -> ArmScene:
    return ArmScene.from_arm(arm)


def _trajectory(n: int = 401, dt: float = 0.01, scale: float = 1.0) -> np.ndarray:
    t = np.arange(n) * dt
    return np.column_stack([-np.pi / 2 + scale * np.sin(t), scale * 0.8 * np.sin(2 * t)])


def test_scene_has_the_urdf_links_with_their_colours(scene: ArmScene) -> None:
    assert [n.name for n in scene.nodes] == ["base_link_0", "link1_0", "link2_0"]
    assert [n.moving for n in scene.nodes] == [False, True, True]
    colours = {
        c["path"].rsplit("/", 1)[1]: c["object"]["materials"][0]["color"]
        for c in scene.object_commands(ARM_PATH)
    }
    assert colours["link1_0"] == _rgb_hex(LINK1_RGBA)
    assert colours["link2_0"] == _rgb_hex(LINK2_RGBA)


def test_ghost_is_translucent_and_lighter(scene: ArmScene) -> None:
    solid = scene.object_commands(ARM_PATH)
    ghost = scene.object_commands(GHOST_PATH, opacity=0.3, lighten=0.3)
    for s, g in zip(solid, ghost, strict=True):
        ms, mg_ = s["object"]["materials"][0], g["object"]["materials"][0]
        assert ms["opacity"] == 1.0 and not ms["transparent"]
        assert mg_["opacity"] == pytest.approx(0.3) and mg_["transparent"]
        for shift in (16, 8, 0):  # every channel moves towards white
            assert (mg_["color"] >> shift) & 255 >= (ms["color"] >> shift) & 255


def test_cylinders_are_turned_from_y_to_z(scene: ArmScene) -> None:
    link1 = scene.object_commands(ARM_PATH)[1]["object"]
    matrix = np.array(link1["object"]["matrix"]).reshape(4, 4)  # row order is irrelevant here
    axis = matrix[:3, :3] @ np.array([0.0, 1.0, 0.0])
    assert np.allclose(np.abs(axis), [0.0, 0.0, 1.0])
    geometry = link1["geometries"][0]
    assert geometry["type"] == "CylinderGeometry"
    assert geometry["height"] == pytest.approx(0.3)


def test_placements_follow_the_paper_angles(scene: ArmScene, arm: Arm) -> None:
    rng = np.random.default_rng(0)
    l1 = l2 = 0.3
    for q in rng.uniform(-np.pi, np.pi, size=(20, 2)):
        m = scene.placements(q)
        c1 = 0.5 * l1 * np.array([math.cos(q[0]), 0.0, math.sin(q[0])])
        elbow = 2 * c1
        c2 = elbow + 0.5 * l2 * np.array([math.cos(q[0] + q[1]), 0.0, math.sin(q[0] + q[1])])
        assert np.allclose(m[0][:3, 3], 0.0)
        assert np.allclose(m[1][:3, 3], c1, atol=1e-12)
        assert np.allclose(m[2][:3, 3], c2, atol=1e-12)
        # the cylinder (local z) lies along the link
        assert np.allclose(m[2][:3, 2] * np.sign(m[2][:3, 2] @ (c2 - elbow)), (c2 - elbow) / 0.15)


def test_one_trial_animation_hits_the_samples(scene: ArmScene) -> None:
    dt, q = 0.01, _trajectory()
    replay = Replay(scene, q, dt, fps=25.0)
    times, tracks = replay.tracks(0)
    assert times[0] == 0.0 and times[-1] == pytest.approx(4.0)
    assert np.all(np.diff(times) > 0)
    assert set(tracks) == {f"{ARM_PATH}/link1_0", f"{ARM_PATH}/link2_0"}  # the base is static
    pos, quat = tracks[f"{ARM_PATH}/link2_0"]
    assert pos.shape == (len(times), 3) and quat.shape == (len(times), 4)
    assert np.allclose(np.linalg.norm(quat, axis=1), 1.0)
    for frame, sample in ((0, 0), (-1, -1), (25, 100)):  # 1 s = frame 25 = sample 100
        assert np.allclose(pos[frame], scene.placements(q[sample])[2][:3, 3], atol=1e-12)


def test_all_trials_play_in_a_row_with_the_ghost(scene: ArmScene) -> None:
    trials = [_trajectory(n, scale=s) for n, s in ((201, 1.0), (301, 0.9), (401, 0.8))]
    replay = Replay(scene, trials, 0.01, reference=_trajectory(), fps=20.0)
    cmd = replay.animation(None)
    assert cmd["type"] == "set_animation"
    paths = {a["path"] for a in cmd["animations"]}
    assert paths == {f"{p}/{n}" for p in (ARM_PATH, GHOST_PATH) for n in ("link1_0", "link2_0")}
    times = np.array(cmd["animations"][0]["clip"]["tracks"][0]["times"])
    assert np.all(np.diff(times) > 0)
    frames = [len(replay.tracks(k)[0]) for k in range(3)]
    assert len(times) == sum(frames)
    assert times[-1] == pytest.approx(2.0 + 3.0 + 4.0 + 2 / 20.0, abs=1e-3)
    values = cmd["animations"][0]["clip"]["tracks"][1]["values"]
    assert len(values) == 4 * len(times)  # quaternions
    one = replay.animation(1)
    assert len(one["animations"][0]["clip"]["tracks"][0]["times"]) == frames[1]


def _camera(commands: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """The camera's world position and the point it looks at, from the stage commands."""
    props = {(c["path"], c.get("property")): c.get("value") for c in commands}
    matrices = {c["path"]: c["matrix"] for c in commands if c["type"] == "set_transform"}
    assert np.allclose(matrices["/Cameras/default"], np.eye(4).ravel())
    shift = np.array(matrices["/meshcat/twolink"]).reshape(4, 4).T[:3, 3]
    x, z, minus_y = props[("/Cameras/default/rotated/<object>", "position")]
    # the orbit controls look at the world origin; the scene is moved by -target
    return np.array([x, -minus_y, z]) - shift, -shift


def _in_view(points: np.ndarray, eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Normalised view coordinates (|u|, |r| <= 1 inside the 4:3 view) of world points."""
    from twolink_pin.viewer.stage import CAMERA_ASPECT

    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = points - eye
    depth = d @ forward
    assert np.all(depth > 0)
    tan_v = math.tan(math.radians(CAMERA_FOV_DEG / 2))
    return np.column_stack(
        [np.abs(d @ up) / (depth * tan_v), np.abs(d @ right) / (depth * tan_v * CAMERA_ASPECT)]
    )


def _swept_corners(scene: ArmScene, q: np.ndarray) -> np.ndarray:
    """Every geometry's box corners along ``q``, computed one placement at a time."""
    from twolink_pin.viewer.scene import local_corners

    out = []
    for placements in scene.trajectory(q):
        for node, m in zip(scene.nodes, placements, strict=True):
            box = local_corners(scene.visual_model.geometryObjects[node.index])
            out.append(box @ m[:3, :3].T + m[:3, 3])
    return np.vstack(out)


def test_scene_commands_frame_the_arm(scene: ArmScene) -> None:
    q = _trajectory()
    commands = Replay(scene, q, 0.01).scene_commands()
    props = {(c["path"], c.get("property")): c.get("value") for c in commands}
    assert props[("/Axes", "visible")] is False and props[("/Grid", "visible")] is False
    position = np.array(props[("/Cameras/default/rotated/<object>", "position")])
    # rotated frame (x, z, -y): the camera is on the -y side, looking along +y
    assert position[0] == pytest.approx(0.0, abs=1e-12)
    assert position[2] > 0
    eye, target = _camera(commands)
    view = _in_view(_swept_corners(scene, q), eye, target)
    assert view.max() <= 1.0  # every box the arm sweeps is in the view ...
    assert view.max() > 0.75  # ... and fills it


@pytest.mark.parametrize("name", ["ur5_robot", "panda"])
def test_camera_frames_the_swept_box_of_any_arm(name: str) -> None:
    from twolink_pin.model.example_robots import example_robot_urdf

    locked = ["panda_finger_joint1", "panda_finger_joint2"] if name == "panda" else None
    arm = Arm.from_urdf(example_robot_urdf(name), locked_joints=locked)
    rng = np.random.default_rng(3)
    q0 = rng.uniform(-1.0, 1.0, arm.nq)
    t = np.linspace(0.0, 2.0, 101)[:, None]
    trials = [q0 + 0.5 * np.sin(t * (1 + k)) for k in range(2)]
    replay = Replay(arm, trials, 0.02, reference=trials[0], fps=25.0)
    eye, target = _camera(replay.scene_commands())
    swept = np.vstack([_swept_corners(replay.scene, q) for q in [*trials, trials[0]]])
    low, high = swept.min(axis=0), swept.max(axis=0)
    assert np.all(target > low) and np.all(target < high)  # looks into the swept box
    view = _in_view(swept, eye, target)
    assert view.max() <= 1.0 and view.max() > 0.75


def test_view_direction_of_planar_and_spatial_arms(scene: ArmScene) -> None:
    from twolink_pin.model.example_robots import example_robot_urdf

    assert np.allclose(view_direction(scene), [0.0, -1.0, 0.0])
    pendulum = ArmScene.from_urdf(example_robot_urdf("double_pendulum_simple"))
    assert np.allclose(np.abs(view_direction(pendulum)), [1.0, 0.0, 0.0])
    target, offset = camera_offset(pendulum)
    assert np.allclose(target, [0.025, 0.0, 0.0])
    assert np.linalg.norm(offset) > 0.3  # link lengths 0.1 + 0.2


@pytest.mark.parametrize("name", ["paper", "double_pendulum", "ur5_robot"])
def test_bounding_sphere_holds_the_arm_anywhere(name: str) -> None:
    from twolink_pin.model.example_robots import example_robot_urdf
    from twolink_pin.viewer.scene import _corners

    if name == "paper":
        scene = ArmScene.from_arm(Arm.paper())
    else:
        scene = ArmScene.from_urdf(example_robot_urdf(name))
    centre, radius = scene.bounding_sphere()
    rng = np.random.default_rng(1)
    farthest = 0.0
    for q in rng.uniform(-np.pi, np.pi, size=(30, scene.nq)):
        for node, placement in zip(scene.nodes, scene.placements(q), strict=True):
            local = _corners(scene.visual_model.geometryObjects[node.index])
            # corners are in the joint frame; placements are of the geometry: undo its offset
            joint = placement @ np.linalg.inv(
                scene.visual_model.geometryObjects[node.index].placement.homogeneous
            )
            world = local @ joint[:3, :3].T + joint[:3, 3]
            farthest = max(farthest, float(np.linalg.norm(world - centre, axis=1).max()))
    assert farthest <= radius + 1e-9
    assert farthest > 0.5 * radius  # and not absurdly loose


def test_meshes_are_embedded() -> None:
    from twolink_pin.model.example_robots import example_robot_urdf

    pendulum = ArmScene.from_urdf(example_robot_urdf("double_pendulum"))
    commands = pendulum.object_commands(ARM_PATH)
    geometry = commands[1]["object"]["geometries"][0]
    assert geometry["type"] == "BufferGeometry"  # the triangles Pinocchio loaded, as arrays
    mesh = pendulum.meshes[1]
    position = geometry["data"]["attributes"]["position"]
    assert position["type"] == "Float32Array" and len(position["array"].data) == 12 * len(
        mesh.vertices
    )
    assert len(geometry["data"]["index"]["array"].data) == 4 * 3 * mesh.n_triangles
    shared = pendulum.object_commands(ARM_PATH, shared=True)[1]["object"]["geometries"][0]
    assert shared == {"uuid": geometry["uuid"], "type": "BufferGeometry", "twolink_mesh": 1}


def test_from_result_labels_with_the_rms_error(scene: ArmScene) -> None:
    y = np.stack([_trajectory(50, scale=s)[1:] for s in (1.0, 0.5)])
    result = SimpleNamespace(y=y, rms_error=np.array([0.25, 0.0125]))
    replay = Replay.from_result(scene, result, 0.01, q0=_trajectory(1)[0])
    assert replay.n_trials == 2
    assert replay.trials[0].shape == (50, 2)
    assert replay.labels[1] == "trial 2 (RMS error 0.0125 rad)"
    last = Replay.from_result(scene, result, 0.01, trials=[-1])
    assert last.labels == ["trial 2 (RMS error 0.0125 rad)"]
    assert np.array_equal(last.trials[0], y[1])
    with pytest.raises(InputError, match=r"trials: expected indices in \[-2, 1\], got 5"):
        Replay.from_result(scene, result, 0.01, trials=[5])
    with pytest.raises(InputError, match=r"result.y: expected shape \(K, N, 2\) .*got shape \(3,"):
        Replay.from_result(scene, SimpleNamespace(y=np.zeros((3, 10, 1))), 0.01)


def test_from_result_checks_q0_and_reference(scene: ArmScene) -> None:
    result = SimpleNamespace(y=np.zeros((2, 10, 2)))
    with pytest.raises(InputError, match=r"q0: expected shape \(2,\), got shape \(3,\)"):
        Replay.from_result(scene, result, 0.01, q0=np.zeros(3))
    with pytest.raises(InputError, match=r"q0: expected finite values of shape \(2,\)"):
        Replay.from_result(scene, result, 0.01, q0=[np.nan, 0.0])
    with pytest.raises(
        InputError, match=r"reference: expected shape \(N, 2\), got shape \(10, 3\)"
    ):
        Replay.from_result(scene, result, 0.01, reference=np.zeros((10, 3)), q0=np.zeros(2))
    bad = SimpleNamespace(y=np.zeros((2, 10, 2)), reference=np.zeros(10))
    with pytest.raises(InputError, match=r"result.reference: expected shape \(N, 2\), got shape"):
        Replay.from_result(scene, bad, 0.01)
    good = Replay.from_result(scene, result, 0.01, reference=np.ones((10, 2)), q0=[0.5, 0.0])
    assert good.reference is not None and good.reference.shape == (11, 2)
    assert np.array_equal(good.reference[0], [0.5, 0.0])
    assert np.array_equal(good.trials[1][0], [0.5, 0.0])


def test_bad_input(scene: ArmScene) -> None:
    q = _trajectory()
    with pytest.raises(InputError, match=r"trials\[0\]: expected shape \(N, 2\), got shape"):
        Replay(scene, np.zeros((10, 3)), 0.01)
    with pytest.raises(InputError, match=r"trials\[0\]: expected finite values"):
        Replay(scene, np.full((10, 2), np.nan), 0.01)
    with pytest.raises(InputError, match=r"trials\[0\]: expected at least 2 samples, got 1"):
        Replay(scene, np.zeros((1, 2)), 0.01)
    with pytest.raises(InputError, match=r"trials: expected shape \(M, 2\) or \(K, M, 2\)"):
        Replay(scene, np.zeros(10), 0.01)
    with pytest.raises(InputError, match=r"trials: expected at least one trial, got none"):
        Replay(scene, [], 0.01)
    with pytest.raises(InputError, match=r"dt: expected a value > 0, got -0.1"):
        Replay(scene, q, -0.1)
    with pytest.raises(InputError, match=r"ghost_opacity: expected a value in \(0, 1\], got 2"):
        Replay(scene, q, 0.01, ghost_opacity=2)
    with pytest.raises(InputError, match=r"fps: expected a value > 0, got 0"):
        Replay(scene, q, 0.01, fps=0)
    with pytest.raises(InputError, match=r"reference: expected shape \(N, 2\), got shape"):
        Replay(scene, q, 0.01, reference=np.zeros(5))
    with pytest.raises(InputError, match=r"labels: expected 1 labels \(one per trial\), got 2"):
        Replay(scene, q, 0.01, labels=["a", "b"])
    replay = Replay(scene, [q, q], 0.01)
    with pytest.raises(InputError, match=r"trial: expected an index in \[-2, 1\], got 2"):
        replay.animation(2)
    with pytest.raises(InputError, match=r"trial: expected an integer index, got 'x'"):
        replay.animation("x")  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"arm: expected an Arm \(with \.model and \.visual_model"):
        Replay(object(), q, 0.01)
    with pytest.raises(InputError, match=r"q: expected shape \(2,\), got shape \(3,\)"):
        scene.placements([0.0, 0.0, 0.0])


def test_a_model_without_visual_geometry_is_refused() -> None:
    import pinocchio as pin

    model = pin.buildSampleModelManipulator()
    with pytest.raises(ModelError, match=r"visual_model: expected at least one visual geometry"):
        ArmScene(model, pin.GeometryModel())
    arm = SimpleNamespace(model=model, visual_model=None, visual_model_error="mesh x.stl missing")
    with pytest.raises(ModelError, match=r"arm: has no visual geometry to show \(mesh x.stl"):
        ArmScene.from_arm(arm)


def test_key_frames_are_at_most_one_per_sample(scene: ArmScene, tmp_path: Path) -> None:
    # fps = 1e9 on a 10-sample trial once asked for 9e8 key frames (out of memory)
    replay = Replay(scene, np.zeros((10, 2)), 0.1, fps=1e9)
    assert replay.fps == pytest.approx(10.0)
    times, _ = replay.tracks(0)
    assert len(times) == 10 and np.allclose(times, np.arange(10) * 0.1)
    out = Replay(scene, np.zeros((10, 2)), 0.1, fps=1e9).to_html(tmp_path / "v.html")
    assert out.stat().st_size < 5_000_000
    assert Replay(scene, _trajectory(), 0.01, fps=30.0).fps == 30.0  # below 1/dt: as given


@pytest.mark.parametrize("fps", [0.3, 1.0, 7.0, 25.0, 30.0, 99.0, 100.0])
@pytest.mark.parametrize("n", [2, 3, 101, 401])
def test_frame_count_is_the_resampled_length(n: int, fps: float) -> None:
    q = np.zeros((n, 2))
    times, _ = resample(q, 0.01, fps)
    assert len(times) == frame_count(n, 0.01, fps)
    assert len(times) <= n + 1


def test_fps_and_frame_budget_are_checked(scene: ArmScene) -> None:
    q = _trajectory()
    for bad in (np.inf, np.nan):
        with pytest.raises(InputError, match=r"fps: expected a finite number, got"):
            Replay(scene, q, 0.01, fps=bad)
    with pytest.raises(InputError, match=r"fps: expected a value > 0, got -1"):
        Replay(scene, q, 0.01, fps=-1.0).to_html("unused.html")
    many = np.zeros((2, MAX_KEYFRAMES // 2 + 1, 2))  # one key frame per sample at fps = 1/dt
    with pytest.raises(
        InputError,
        match=rf"fps: expected at most {MAX_KEYFRAMES} key frames in all, got {MAX_KEYFRAMES + 2}"
        r" \(2 trials at 1000 frames/s\); lower fps or keep fewer trials",
    ):
        Replay(scene, many, 1e-3, fps=1e4)
    assert Replay(scene, many, 1e-3, fps=30.0).n_trials == 2  # the same trials at 30 fps fit
