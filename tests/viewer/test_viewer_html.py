"""The self-contained HTML replay, headless: one file, nothing fetched, every trial embedded."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from twolink_pin import Arm
from twolink_pin.exceptions import InputError
from twolink_pin.viewer import Replay
from twolink_pin.viewer.html import meshcat_js, page
from twolink_pin.viewer.keyframes import decode_block, encode_block


def _trials(k: int = 3, n: int = 201, dt: float = 0.02) -> list[np.ndarray]:
    t = np.arange(n) * dt
    return [
        np.column_stack([-np.pi / 2 + (1 - 0.2 * j) * np.sin(t), 0.5 * np.sin(2 * t)])
        for j in range(k)
    ]


def _payload(text: str) -> tuple[list[dict], dict]:
    scene = json.loads(re.search(r"var SCENE = (\[.*?\]);\n", text).group(1))  # type: ignore[union-attr]
    replay = json.loads(re.search(r"var REPLAY = (\{.*?\});\n", text).group(1))  # type: ignore[union-attr]
    return scene, replay


def _meshes(text: str) -> list[dict]:
    return json.loads(re.search(r"var MESHES = (\[.*?\]);\n", text).group(1))  # type: ignore[union-attr]


def test_html_is_one_self_contained_file(arm: Arm, tmp_path: Path) -> None:
    trials = _trials()
    out = Replay(arm, trials, 0.02, reference=trials[0]).to_html(tmp_path / "sub" / "replay.html")
    text = out.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    assert [p.name for p in out.parent.iterdir()] == ["replay.html"]  # no partial file left
    # nothing is loaded from elsewhere: no src/href attributes, no URL but XML namespaces
    markup = re.sub(r"<script>.*?</script>", "", text, flags=re.DOTALL)
    assert "<script" not in markup
    assert not re.search(r"\s(src|href)\s*=", markup)
    urls = set(re.findall(r"(?:https?|wss?)://[^\s\"'<>)]+", text))
    # (meshcat's websocket default is only used by viewer.connect(), which the page never calls)
    assert urls <= {"http://www.w3.org/1999/xhtml", "ws://${location.host}`"}
    assert "connect(" not in text[text.rindex("<script>") :]
    assert meshcat_js()[:2000] in text  # the bundled viewer is inlined
    # exactly the page's three scripts; the embedded code cannot close them early
    assert len(re.findall(r"<script>", text)) == 2
    assert len(re.findall(r"</script>", text, flags=re.IGNORECASE)) == 2


def test_html_embeds_every_trial_and_the_scene(arm: Arm) -> None:
    trials = _trials(k=4)
    replay = Replay(arm, trials, 0.02, reference=trials[0], labels=[f"k={j}" for j in range(4)])
    text = replay.html(trial=2)
    scene, payload = _payload(text)
    assert payload["labels"] == ["k=0", "k=1", "k=2", "k=3"]
    assert payload["initial"] == 2
    assert payload["durations"] == pytest.approx(replay.durations())
    # one block of arm key frames per trial, and one ghost block that all four share
    assert payload["trials"] == [[0, 1], [2, 1], [3, 1], [4, 1]]
    for k, ids in enumerate(payload["trials"]):
        times, tracks = replay.tracks(k)
        decoded: dict = {}
        for b in ids:
            t, block = decode_block(payload["blocks"][b])
            assert np.allclose(t, times, atol=1e-5)
            decoded.update(block)
        assert list(decoded) == list(tracks)
        for path, (pos, quat) in tracks.items():
            assert np.allclose(decoded[path][0], pos, atol=1e-6)  # float32: ~0.1 um
            assert np.allclose(decoded[path][1], quat, atol=1e-6)
    kinds = [c["type"] for c in scene]
    assert kinds.count("set_object") == 6  # arm and ghost: base + 2 links each
    paths = {c["path"] for c in scene if c["type"] == "set_object"}
    assert "/meshcat/twolink/reference/link2_0" in paths
    assert _meshes(text) == []  # the paper arm is drawn with cylinders


def test_html_embeds_each_mesh_once() -> None:
    from twolink_pin.model.example_robots import example_robot_urdf

    pendulum = Arm.from_urdf(example_robot_urdf("double_pendulum"))
    q = np.column_stack([np.linspace(0.0, 1.0, 50), np.zeros(50)])
    replay = Replay(pendulum, [q, q[::-1]], 0.02, reference=q)
    text = replay.html()
    scene, _ = _payload(text)
    meshes = _meshes(text)
    assert len(meshes) == len(replay.scene.meshes) == 3  # base and two links
    refs: dict[str, int] = {}
    for cmd in scene:
        if cmd["type"] == "set_object":
            (geometry,) = cmd["object"]["geometries"]
            refs[cmd["path"]] = geometry["twolink_mesh"]  # a reference, not the triangles
    arm = {p.rsplit("/", 1)[1]: i for p, i in refs.items() if "/arm/" in p}
    ghost = {p.rsplit("/", 1)[1]: i for p, i in refs.items() if "/reference/" in p}
    assert arm == ghost and sorted(arm.values()) == [0, 1, 2]  # the ghost reuses the arm's
    for encoded, mesh in zip(meshes, replay.scene.meshes, strict=True):
        vertices = np.frombuffer(base64.b64decode(encoded["position"]), dtype="<f4")
        assert np.array_equal(vertices.reshape(-1, 3), mesh.vertices)
        faces = np.frombuffer(base64.b64decode(encoded["index"]), dtype="<u2")
        assert encoded["index_type"] == "Uint16Array"
        assert np.array_equal(faces.reshape(-1, 3), mesh.faces)


def test_html_single_trial_starts_with_it(arm: Arm) -> None:
    _, payload = _payload(Replay(arm, _trials(k=1)[0], 0.02).html())
    assert payload["initial"] == 0 and payload["labels"] == ["trial 1"]


def test_page_bad_input() -> None:
    blocks = [encode_block(np.zeros(2), {})]
    with pytest.raises(InputError, match=r"labels: expected 2 labels \(one per trial\), got 1"):
        page([], [], blocks, [[0], [0]], ["a"], durations=[1.0, 1.0], fps=30.0)
    with pytest.raises(InputError, match=r"durations: expected 2 durations \(one per trial\)"):
        page([], [], blocks, [[0], [0]], ["a", "b"], durations=[1.0], fps=30.0)
    with pytest.raises(InputError, match=r"trial_blocks: expected block indices in \[0, 1\)"):
        page([], [], blocks, [[0], [1]], ["a", "b"], durations=[1.0, 1.0], fps=30.0)
    with pytest.raises(InputError, match=r"initial: expected -1 or an index < 2, got 5"):
        page([], [], blocks, [[0], [0]], ["a", "b"], durations=[1.0, 1.0], fps=30.0, initial=5)


def test_inline_iframe_escapes_the_page(arm: Arm) -> None:
    html = Replay(arm, _trials(k=1)[0], 0.02).inline(height=300)._repr_html_()
    start = html.index('<iframe srcdoc="') + len('<iframe srcdoc="')
    assert html[start:].startswith("<!DOCTYPE html>")
    assert "height: 300px" in html
    assert '"' not in html[start : html.index('" style=')]


def test_importing_twolink_pin_does_not_import_meshcat() -> None:
    code = (
        "import sys, twolink_pin, twolink_pin.viewer; "
        "assert 'meshcat' not in sys.modules, 'meshcat imported'; "
        "twolink_pin.Replay; assert 'meshcat' in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_failed_write_leaves_no_partial_file(arm: Arm, tmp_path: Path) -> None:
    target = tmp_path / "replay.html"
    target.mkdir()  # a directory where the file should go: the write must fail cleanly
    with pytest.raises(IsADirectoryError, match=r"path: expected a file, got the directory"):
        Replay(arm, _trials(k=1)[0], 0.02).to_html(target)
    assert [p.name for p in tmp_path.iterdir()] == ["replay.html"]  # no temporary file left
    assert target.is_dir() and not any(target.iterdir())


def test_two_replays_written_at_once_do_not_share_a_temporary_file(
    arm: Arm, tmp_path: Path
) -> None:
    from concurrent.futures import ThreadPoolExecutor

    replays = [Replay(arm, q, 0.02, labels=[f"only {k}"]) for k, q in enumerate(_trials(k=2))]
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(lambda r: r.to_html(tmp_path / "replay.html"), replays))
    _, payload = _payload((tmp_path / "replay.html").read_text(encoding="utf-8"))
    assert payload["labels"] in (["only 0"], ["only 1"])  # one whole page, not a mix
    assert [p.name for p in tmp_path.iterdir()] == ["replay.html"]
