"""3D playback of arm trials in meshcat: live, or as one self-contained HTML file.

- :class:`Replay`: one trial or a whole ILC history (every trial selectable, or all in a row),
  with the reference as a translucent ghost arm and a camera that frames the arm.
- :meth:`Replay.to_html`: one HTML file that plays in a browser with no server and no
  network; :meth:`Replay.inline` shows it in a notebook cell.
- :class:`LiveViewer`: a meshcat server bound to 127.0.0.1 only, for live use; closes cleanly.
- :class:`ArmScene`: meshcat geometry of any Pinocchio visual model (meshes decimated, shared).
- :class:`Explorer`: an experiment whose payload, link mass, law and gains change and re-run
  (prediction, learning, plot, live view); :class:`ExplorerControls`: its ipywidgets.

The names load on first use, so meshcat is imported only when the viewer is used.

Example:
    >>> from twolink_pin import Arm, simulate                      # doctest: +SKIP
    >>> from twolink_pin.viewer import Replay
    >>> arm = Arm.paper()
    >>> Replay(arm, trajectory.q, dt=1e-3, reference=q_ref).to_html("replay.html")
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: public name -> module that defines it
_LAZY: dict[str, str] = {
    "ArmScene": "twolink_pin.viewer.scene",
    "Explorer": "twolink_pin.viewer.explore",
    "ExplorerControls": "twolink_pin.viewer.explore_widgets",
    "LiveViewer": "twolink_pin.viewer.live",
    "Replay": "twolink_pin.viewer.playback",
    "ViewerError": "twolink_pin.exceptions",
}

__all__ = ["ArmScene", "Explorer", "ExplorerControls", "LiveViewer", "Replay", "ViewerError"]

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.exceptions import ViewerError
    from twolink_pin.viewer.explore import Explorer
    from twolink_pin.viewer.explore_widgets import ExplorerControls
    from twolink_pin.viewer.live import LiveViewer
    from twolink_pin.viewer.playback import Replay
    from twolink_pin.viewer.scene import ArmScene


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'twolink_pin.viewer' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
