"""The exploration controls, headless: an Explorer on a UR5 re-runs the prediction and the
learning when a value changes, updates its plot and the live viewer; the ipywidgets callbacks
do the same when a widget's value is set, and show bad values instead of raising."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from twolink_pin.exceptions import InputError
from twolink_pin.model.urdf_edits import payload_radius
from twolink_pin.viewer.explore import DEFAULTS, Explorer


class FakeViewer:
    """Records the commands a live viewer would get."""

    def __init__(self) -> None:
        self.commands: list[dict[str, Any]] = []

    def send(self, command: dict[str, Any]) -> None:
        self.commands.append(command)

    def delete(self, path: str = "/meshcat") -> None:
        self.commands.append({"type": "delete", "path": path})


def _explorer(viewer: FakeViewer | None = None) -> Explorer:
    return Explorer("ur5_robot", link="forearm_link", horizon=0.5, dt=0.01, trials=3, viewer=viewer)


def _payload_radius_sent(viewer: FakeViewer) -> float:
    spheres = [
        c["object"]["geometries"][0]["radius"]
        for c in viewer.commands
        if c["type"] == "set_object" and c["path"].endswith("/arm/payload_0")
    ]
    return float(spheres[-1])


def test_setup_follows_the_values_without_running() -> None:
    explorer = _explorer()
    setup = explorer.setup(payload=1.5, link_scale=1.2, law="pd", gain=2.0, wn=8.0)
    assert setup.robot == "ur5_robot" and setup.wn == 8.0
    assert dict(setup.true_params) == {"payload@tool0": 1.5, "forearm_link.scale": 1.2}
    assert setup.law.name == "pd" and setup.law.gain == 2.0
    assert dict(explorer.setup(payload=0.0).true_params) == {}  # nothing to add
    assert explorer.outcome is None and explorer.values == DEFAULTS  # nothing ran or changed
    with pytest.raises(InputError, match=r"values: unknown control 'mass'; expected payload"):
        explorer.setup(mass=1.0)
    with pytest.raises(InputError, match=r"law: expected 'p', .* or 'model-based', got 'fast'"):
        explorer.setup(law="fast")
    with pytest.raises(InputError, match=r"gain: expected a finite number > 0, got -1"):
        explorer.setup(gain=-1)
    with pytest.raises(InputError, match=r"values: unknown control 'kp'"):
        Explorer("ur5_robot", kp=3.0)


@pytest.mark.slow
def test_update_reruns_prediction_learning_plot_and_viewer() -> None:
    viewer = FakeViewer()
    explorer = _explorer(viewer)
    first = explorer.update()
    assert first.result.n_trials == 3 and first.prediction.n_trials == 3
    assert first.result.rms_error[-1] < 0.1 * first.result.rms_error[0]  # model-based learns
    assert first.analysis is not None and first.analysis.spectral_radius < 1.0
    before = explorer.line_data()
    assert np.array_equal(before["measured"][1], first.result.rms_error)
    assert np.array_equal(before["predicted"][1], first.prediction.rms_error)
    assert _payload_radius_sent(viewer) == pytest.approx(payload_radius(1.0))
    assert any(c["type"] == "set_animation" for c in viewer.commands)

    heavier = explorer.update(payload=2.5)
    assert explorer.values["payload"] == 2.5 and heavier.values["payload"] == 2.5
    after = explorer.line_data()
    assert not np.allclose(after["measured"][1], before["measured"][1])
    assert _payload_radius_sent(viewer) == pytest.approx(payload_radius(2.5))
    # the heavier payload is further from the model: learning is slower, and so predicted
    ratio = lambda r: r.rms_error[-1] / r.rms_error[0]  # noqa: E731
    assert ratio(heavier.result) > ratio(first.result)
    assert ratio(heavier.prediction) > ratio(first.prediction)
    assert "model-based" in explorer.figure.axes[0].get_title()

    pd = explorer.update(law="pd")
    assert pd.setup.law.name == "pd" and "pd" in explorer.figure.axes[0].get_title()
    assert ratio(pd.result) > ratio(heavier.result)  # model-free learns slower

    with pytest.raises(InputError, match=r"is unstable at dt = 0.01 s"):
        explorer.update(wn=40.0)  # a feedback too stiff for the sample time
    assert explorer.values["wn"] == DEFAULTS["wn"] and explorer.outcome is pd  # kept


@pytest.mark.slow
def test_widget_callbacks_drive_the_explorer() -> None:
    from twolink_pin.viewer.explore_widgets import ExplorerControls

    viewer = FakeViewer()
    explorer = _explorer(viewer)
    controls = ExplorerControls(explorer)
    assert set(controls.controls) == {"payload", "link_scale", "law", "gain", "wn"}
    assert explorer.outcome is not None  # the controls ran the first update
    assert "model-based: RMS" in controls.status.value
    first = explorer.outcome
    sent = len(viewer.commands)

    controls.controls["link_scale"].value = 1.5  # as a user's drag, released
    assert explorer.values["link_scale"] == 1.5 and explorer.outcome is not first
    assert dict(explorer.outcome.setup.true_params)["forearm_link.scale"] == 1.5
    assert len(viewer.commands) > sent
    controls.controls["law"].value = "pd"
    assert explorer.outcome.setup.law.name == "pd" and "pd: RMS" in controls.status.value

    kept = explorer.outcome
    controls.controls["wn"].value = 30.0  # unstable at 10 ms: shown, not raised
    assert explorer.outcome is kept
    assert "unstable" in controls.status.value and "unstable" in controls.errors[-1]


def test_explorer_loads_neither_ipywidgets_nor_meshcat() -> None:
    code = (
        "import sys; from twolink_pin.viewer.explore import Explorer; "
        "Explorer('ur5_robot').setup(payload=2.0); "
        "assert 'ipywidgets' not in sys.modules and 'meshcat' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
