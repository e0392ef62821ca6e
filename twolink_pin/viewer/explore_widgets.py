"""ipywidgets controls for an :class:`~twolink_pin.viewer.explore.Explorer`: sliders for the
payload, a link's mass scale, the learning gain and the feedback's natural frequency, a menu for
the law, a status line, and the plot.

Each control's ``observe`` callback calls :meth:`Explorer.update` with its new value; a bad
value (e.g. a feedback too stiff for the sample time) is shown in the status line instead of
raising inside the widget machinery, and the previous result stays. The sliders update on
release (``continuous_update=False``): each change runs the trials. ipywidgets is imported
here only (the ``notebooks`` extra); the controls work headless, with no notebook frontend,
so setting ``controls.payload.value`` in a test runs the same callback a user's drag does.
"""

from __future__ import annotations

import html
from typing import Any

from ilc.exceptions import ILCError
from twolink_pin.exceptions import TwoLinkError
from twolink_pin.experiments.law_spec import LAWS
from twolink_pin.viewer.explore import Explorer, Outcome


class ExplorerControls:
    """The widgets of an :class:`Explorer`, wired to :meth:`Explorer.update`.

    Args:
        explorer: the explorer to drive (run once now if it has no outcome yet).
        payload_max: the payload slider's upper end [kg].
        laws: the laws offered (default every law the set-up knows).

    Attributes:
        controls: control name -> widget (``payload``, ``link_scale`` if the explorer has a
            link, ``law``, ``gain``, ``wn``).
        status: an HTML widget: the outcome's summary, or the last error.
        output: an Output widget that shows the plot.
        box: all of them in one layout (what a notebook cell displays).
    """

    def __init__(
        self, explorer: Explorer, *, payload_max: float = 3.0, laws: tuple[str, ...] = LAWS
    ) -> None:
        import ipywidgets as w

        self.explorer = explorer
        values = explorer.values
        common: dict[str, Any] = {"continuous_update": False, "style": {"description_width": "9em"}}
        controls: dict[str, Any] = {
            "payload": w.FloatSlider(
                value=values["payload"], min=0.0, max=payload_max, step=0.1,
                description=f"payload [kg] @ {explorer.frame}", **common,
            ),
        }  # fmt: skip
        if explorer.link is not None:
            controls["link_scale"] = w.FloatSlider(
                value=values["link_scale"], min=0.5, max=2.0, step=0.05,
                description=f"{explorer.link} mass x", **common,
            )  # fmt: skip
        controls["law"] = w.Dropdown(
            options=list(laws), value=values["law"], description="law",
            style=common["style"],
        )  # fmt: skip
        controls["gain"] = w.FloatLogSlider(
            value=values["gain"], base=10, min=-1.0, max=1.0, step=0.05,
            description="learning gain", **common,
        )  # fmt: skip
        controls["wn"] = w.FloatSlider(
            value=values["wn"], min=2.0, max=30.0, step=0.5,
            description="feedback wn [rad/s]", **common,
        )  # fmt: skip
        self.controls = controls
        self.status = w.HTML()
        self.output = w.Output()
        self.errors: list[str] = []
        for name, widget in controls.items():
            widget.observe(self._callback(name), names="value")
        explorer.listeners.append(self._refresh)
        self.box = w.VBox([*controls.values(), self.status, self.output])
        if explorer.outcome is None:
            self._run({})
        else:
            self._refresh(explorer.outcome)

    def _callback(self, name: str) -> Any:
        def changed(change: dict[str, Any]) -> None:
            self._run({name: change["new"]})

        return changed

    def _run(self, values: dict[str, Any]) -> None:
        try:
            self.explorer.update(**values)
        except (TwoLinkError, ILCError) as exc:  # shown, not raised into the widget machinery
            message = str(exc)
            self.errors.append(message)
            self.status.value = f"<span style='color: #b00'>{html.escape(message)}</span>"

    def _refresh(self, outcome: Outcome) -> None:
        self.status.value = html.escape(outcome.summary())
        try:
            from IPython import get_ipython
        except ImportError:  # pragma: no cover - IPython comes with ipywidgets
            return
        if get_ipython() is None:  # headless (a test): nothing to draw into
            return
        from IPython.display import clear_output, display

        with self.output:
            clear_output(wait=True)
            display(self.explorer.figure)

    def _ipython_display_(self) -> None:  # pragma: no cover - needs a notebook
        from IPython.display import display

        display(self.box)
