"""The self-contained HTML page that plays a replay in any browser, with no server.

:func:`page` builds it from meshcat commands alone (it knows nothing of arms or trials);
:meth:`twolink_pin.viewer.playback.Replay.to_html` writes a replay's page to a file.

The page embeds meshcat's bundled viewer (``meshcat/viewer/dist/main.min.js``, three.js and
msgpack inside, about 850 kB), the mesh table (each distinct mesh once: ``float32`` positions
and ``uint16``/``uint32`` indices, base64), the scene commands (JSON; a mesh's geometry is a
reference ``{"twolink_mesh": i}`` into the table, so the arm and its ghost share one copy), and
the key frames as blocks of ``float32`` buffers
(:func:`~twolink_pin.viewer.keyframes.encode_block`), each trial naming its blocks (the ghost's
block is shared by the trials of one length). The script rebuilds meshcat's commands from these.
A selector picks a trial or "all trials", which plays them one after the other, in a loop; a
label names the trial on screen ("trial 1" is the first). The address can choose the trial
shown first: ``replay.html#trial=2`` (the trial's number, counted from 1 as in the labels;
negative counts from the end, ``-1`` the last) or ``#trial=all``.
Nothing is fetched: the page works from ``file://`` and offline.
"""

from __future__ import annotations

import html as html_lib
import json
import re
from functools import lru_cache
from pathlib import Path
from typing import Any

from twolink_pin.exceptions import InputError


@lru_cache(maxsize=1)
def meshcat_js() -> str:
    """The source of meshcat's bundled browser viewer, ``main.min.js``."""
    import meshcat

    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


def _script_safe(text: str) -> str:
    """Text that cannot close the ``<script>`` element it is embedded in."""
    return re.sub(r"</(script)", r"<\\/\1", text, flags=re.IGNORECASE)


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; font-family: sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#replay-panel {{ position: absolute; left: 8px; top: 8px; padding: 6px 8px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; font-size: 14px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="replay-panel">
<select id="replay-trial" aria-label="trial"></select>
<span id="replay-label"></span>
</div>
<script>{meshcat_js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var MESHES = {meshes};
var SCENE = {scene};
var REPLAY = {replay};
function bytes(s) {{
  var bin = atob(s), out = new Uint8Array(bin.length);
  for (var i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}}
function floats(s) {{ return new Float32Array(bytes(s).buffer); }}
var geometries = MESHES.map(function (m) {{
  var raw = bytes(m.index).buffer;
  var index = m.index_type == "Uint16Array" ? new Uint16Array(raw) : new Uint32Array(raw);
  return {{position: floats(m.position), index: index, type: m.index_type}};
}});
SCENE.forEach(function (cmd) {{
  if (cmd.type == "set_object") cmd.object.geometries.forEach(function (g, i) {{
    if (g.twolink_mesh === undefined) return;
    var m = geometries[g.twolink_mesh];
    cmd.object.geometries[i] = {{uuid: g.uuid, type: "BufferGeometry", data: {{
      attributes: {{position: {{itemSize: 3, type: "Float32Array", array: m.position,
                                normalized: false}}}},
      index: {{itemSize: 1, type: m.type, array: m.index, normalized: false}}}}}};
  }});
  viewer.handle_command(cmd);
}});
function animations(block) {{
  var times = Array.from(floats(block.times)), n = times.length;
  var pos = floats(block.position), quat = floats(block.quaternion);
  return block.paths.map(function (path, i) {{
    return {{path: path, clip: {{fps: 1, name: "default", tracks: [
      {{name: ".position", type: "vector3", times: times.slice(),
        values: Array.from(pos.subarray(3 * n * i, 3 * n * (i + 1)))}},
      {{name: ".quaternion", type: "quaternion", times: times.slice(),
        values: Array.from(quat.subarray(4 * n * i, 4 * n * (i + 1)))}}]}}}};
  }});
}}
var BLOCKS = REPLAY.blocks.map(animations);
var TRIALS = REPLAY.trials.map(function (ids) {{
  var list = [];
  ids.forEach(function (b) {{ list = list.concat(BLOCKS[b]); }});
  return {{type: "set_animation", path: "", animations: list,
           options: {{play: true, repetitions: 1}}}};
}});
var offsets = [], total = 0;
REPLAY.durations.forEach(function (d) {{ offsets.push(total); total += d + 1.0 / REPLAY.fps; }});
function allTrials() {{
  var first = TRIALS[0], cmd = JSON.parse(JSON.stringify(first));
  cmd.animations.forEach(function (anim, a) {{
    anim.clip.tracks.forEach(function (track, j) {{
      track.times = []; track.values = [];
      TRIALS.forEach(function (trial, k) {{
        var src = trial.animations[a].clip.tracks[j];
        src.times.forEach(function (t) {{ track.times.push(t + offsets[k]); }});
        Array.prototype.push.apply(track.values, src.values);
      }});
    }});
  }});
  return cmd;
}}
var current = REPLAY.initial;
function play(k) {{
  current = k;
  var cmd = k < 0 ? allTrials() : JSON.parse(JSON.stringify(TRIALS[k]));
  cmd.options.repetitions = Infinity;  // a replay loops until another trial is picked
  if (TRIALS[0].animations.length) viewer.handle_command(cmd);
}}
var select = document.getElementById("replay-trial");
if (REPLAY.trials.length > 1) {{
  var opt = document.createElement("option"); opt.value = -1; opt.text = "all trials";
  select.add(opt);
}}
REPLAY.labels.forEach(function (label, k) {{
  var opt = document.createElement("option"); opt.value = k; opt.text = label; select.add(opt);
}});
// replay.html#trial=2 opens trial 2 (numbered from 1, as the labels); -1 is the last
var wanted = /[#&]trial=(all|-?[0-9]+)/.exec(location.hash);
if (wanted) {{
  var n = wanted[1] == "all" ? 0 : parseInt(wanted[1]), k = -2;
  if (wanted[1] == "all") k = -1;
  else if (n > 0) k = n - 1;
  else if (n < 0) k = n + REPLAY.trials.length;
  if ((k == -1 && REPLAY.trials.length > 1) || (k >= 0 && k < REPLAY.trials.length)) {{
    REPLAY.initial = k;
  }}
}}
select.value = String(REPLAY.initial);
select.onchange = function () {{ play(parseInt(select.value)); }};
var label = document.getElementById("replay-label");
function showTime() {{
  var acts = viewer.animator.actions, t = acts.length ? acts[0].time : 0, k = current;
  if (k < 0) {{ k = 0; while (k + 1 < offsets.length && offsets[k + 1] <= t) k++;
    t -= offsets[k]; }}
  label.textContent = REPLAY.labels[k] + ", t = " + t.toFixed(2) + " s";
  requestAnimationFrame(showTime);
}}
play(REPLAY.initial);
showTime();
</script>
</body>
</html>
"""


def page(
    scene_commands: list[dict[str, Any]],
    meshes: list[dict[str, str]],
    blocks: list[dict[str, Any]],
    trial_blocks: list[list[int]],
    labels: list[str],
    *,
    durations: list[float],
    fps: float,
    initial: int = -1,
    title: str = "twolink-ilc replay",
) -> str:
    """The HTML text of a replay page.

    Args:
        scene_commands: meshcat commands run once when the page loads, JSON-ready; a geometry
            ``{"uuid", "type": "BufferGeometry", "twolink_mesh": i}`` is mesh ``i``.
        meshes: the mesh table, each as :meth:`TriangleMesh.encoded
            <twolink_pin.viewer.meshes.TriangleMesh.encoded>` gives it.
        blocks: key frame blocks (:func:`~twolink_pin.viewer.keyframes.encode_block`).
        trial_blocks: for each trial, the indices of its blocks (played together).
        labels: one label per trial.
        durations: each trial's duration [s] (where "all trials" starts the next one).
        fps: key frames per second [1/s] (the gap between trials in "all trials").
        initial: the trial played first; -1 for all trials in a row.
        title: the page title.

    Raises:
        InputError: labels, durations and trials of different counts, a block index out of
            range, or ``initial`` out of range.
    """
    n = len(trial_blocks)
    if len(labels) != n or not labels:
        raise InputError(
            f"labels: expected {n} labels (one per trial), got {len(labels)}", "labels"
        )
    if len(durations) != n:
        raise InputError(
            f"durations: expected {n} durations (one per trial), got {len(durations)}",
            "durations",
        )
    if any(not 0 <= b < len(blocks) for ids in trial_blocks for b in ids):
        raise InputError(
            f"trial_blocks: expected block indices in [0, {len(blocks)}), got {trial_blocks}",
            "trial_blocks",
        )
    if not -1 <= initial < n:
        raise InputError(f"initial: expected -1 or an index < {n}, got {initial}", "initial")
    if n == 1:
        initial = 0
    replay = {
        "blocks": blocks,
        "trials": trial_blocks,
        "durations": [float(d) for d in durations],
        "labels": labels,
        "fps": fps,
        "initial": initial,
    }
    return _PAGE.format(
        title=html_lib.escape(title),
        meshcat_js=_script_safe(meshcat_js()),
        meshes=_json(meshes),
        scene=_json(scene_commands),
        replay=_json(replay),
    )


def _json(value: Any) -> str:
    return _script_safe(json.dumps(value, separators=(",", ":")))


def inline_iframe(page_html: str, height: int = 420) -> Any:
    """An ``IPython.display.HTML`` that shows a page in an iframe (``srcdoc``), for notebooks."""
    from IPython.display import HTML

    doc = page_html.replace("&", "&amp;").replace('"', "&quot;")
    return HTML(
        f'<div><iframe srcdoc="{doc}" style="width: 100%; height: {int(height)}px; border: none"'
        ' sandbox="allow-scripts"></iframe></div>'
    )
