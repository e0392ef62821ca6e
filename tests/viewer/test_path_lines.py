"""Tool paths as lines in the replay: plain-JSON three.js lines holding the points, in the
scene and the HTML page; a bad path is named."""

from __future__ import annotations

import json

import numpy as np
import pytest

from twolink_pin import InputError
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.viewer.path_lines import PATHS_PATH, line_command
from twolink_pin.viewer.playback import Replay


def test_a_line_holds_its_points_in_plain_json() -> None:
    pts = np.random.default_rng(0).normal(size=(50, 3))
    cmd = line_command("reference path", pts, 0x2CA02C)
    assert cmd["path"] == f"{PATHS_PATH}/reference path"
    json.dumps(cmd)  # no numpy, no msgpack: it goes into the page as it is
    obj = cmd["object"]
    assert obj["object"]["type"] == "Line" and obj["materials"][0]["color"] == 0x2CA02C
    array = obj["geometries"][0]["data"]["attributes"]["position"]["array"]
    np.testing.assert_allclose(np.reshape(array, (-1, 3)), pts)


def test_a_long_path_is_thinned_keeping_its_ends() -> None:
    pts = np.cumsum(np.ones((9000, 3)), axis=0)
    array = line_command("p", pts, 0)["object"]["geometries"][0]["data"]["attributes"]
    kept = np.reshape(array["position"]["array"], (-1, 3))
    assert len(kept) <= 2000 and np.allclose(kept[[0, -1]], pts[[0, -1]])


def test_the_replay_draws_its_paths() -> None:
    arm = ILCSetup().model_arm()
    q = np.tile([-1.0, 1.2], (20, 1))
    paths = {"reference path": np.zeros((20, 3)), "trial 1": np.ones((20, 3))}
    replay = Replay(arm, q, 0.01, paths=paths)
    lines = [c for c in replay.scene_commands() if c["path"].startswith(PATHS_PATH)]
    assert [c["path"].rsplit("/", 1)[1] for c in lines] == ["reference path", "trial 1"]
    assert f"{PATHS_PATH}/trial 1" in replay.html()
    with pytest.raises(
        InputError, match=r"paths\['bad'\]: expected shape \(\*, 3\)|paths\['bad'\]"
    ):
        Replay(arm, q, 0.01, paths={"bad": np.zeros((20, 2))})
