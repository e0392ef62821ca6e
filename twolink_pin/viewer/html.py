"""The self-contained HTML page that plays a replay in any browser, with no server.

:func:`page` builds it from meshcat commands alone (it knows nothing of arms or trials);
:meth:`twolink_pin.viewer.playback.Replay.to_html` writes a replay's page to a file.

The page embeds meshcat's bundled viewer (``meshcat/viewer/dist/main.min.js``, three.js and
msgpack inside, about 850 kB), the scene commands (msgpack, base64: meshes are binary), and
one animation per trial (JSON). A selector picks a trial or "all trials", which plays them one
after the other, in a loop; a label names the trial on screen ("trial 1" is the first). The
address can choose the trial shown first: ``replay.html#trial=2`` (the trial's number, counted
from 1 as in the labels; negative counts from the end, ``-1`` the last) or ``#trial=all``.
Nothing is fetched: the page works from ``file://`` and offline.
"""

from __future__ import annotations

import base64
import html as html_lib
import json
import re
from functools import lru_cache
from pathlib import Path
from typing import Any

import umsgpack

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
var SCENE = {scene};
var REPLAY = {replay};
function bytes(s) {{
  var bin = atob(s), out = new Uint8Array(bin.length);
  for (var i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}}
SCENE.forEach(function (s) {{ viewer.handle_command_bytearray(bytes(s)); }});
var offsets = [], total = 0;
REPLAY.trials.forEach(function (cmd) {{
  offsets.push(total);
  var t = cmd.animations[0].clip.tracks[0].times;
  total += t[t.length - 1] + 1.0 / REPLAY.fps;
}});
function allTrials() {{
  var first = REPLAY.trials[0], cmd = JSON.parse(JSON.stringify(first));
  cmd.animations.forEach(function (anim, a) {{
    anim.clip.tracks.forEach(function (track, j) {{
      track.times = []; track.values = [];
      REPLAY.trials.forEach(function (trial, k) {{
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
  var cmd = k < 0 ? allTrials() : JSON.parse(JSON.stringify(REPLAY.trials[k]));
  cmd.options.repetitions = Infinity;  // a replay loops until another trial is picked
  if (REPLAY.trials[0].animations.length) viewer.handle_command(cmd);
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
    trial_animations: list[dict[str, Any]],
    labels: list[str],
    *,
    fps: float,
    initial: int = -1,
    title: str = "twolink-ilc replay",
) -> str:
    """The HTML text of a replay page.

    Args:
        scene_commands: meshcat commands run once when the page loads.
        trial_animations: one ``set_animation`` command per trial (times in seconds).
        labels: one label per trial.
        fps: key frames per second [1/s] (the gap between trials in "all trials").
        initial: the trial played first; -1 for all trials in a row.
        title: the page title.

    Raises:
        InputError: labels and animations of different counts, or ``initial`` out of range.
    """
    if len(labels) != len(trial_animations) or not labels:
        raise InputError(
            f"labels: expected {len(trial_animations)} labels (one per animation), got "
            f"{len(labels)}",
            "labels",
        )
    if not -1 <= initial < len(labels):
        raise InputError(
            f"initial: expected -1 or an index < {len(labels)}, got {initial}", "initial"
        )
    if len(labels) == 1:
        initial = 0
    scene = [base64.b64encode(umsgpack.packb(c)).decode("ascii") for c in scene_commands]
    replay = {"trials": trial_animations, "labels": labels, "fps": fps, "initial": initial}
    return _PAGE.format(
        title=html_lib.escape(title),
        meshcat_js=_script_safe(meshcat_js()),
        scene=json.dumps(scene),
        replay=_script_safe(json.dumps(replay, separators=(",", ":"))),
    )


def inline_iframe(page_html: str, height: int = 420) -> Any:
    """An ``IPython.display.HTML`` that shows a page in an iframe (``srcdoc``), for notebooks."""
    from IPython.display import HTML

    doc = page_html.replace("&", "&amp;").replace('"', "&quot;")
    return HTML(
        f'<div><iframe srcdoc="{doc}" style="width: 100%; height: {int(height)}px; border: none"'
        ' sandbox="allow-scripts"></iframe></div>'
    )
