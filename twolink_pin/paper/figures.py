"""PNG figures of the paper experiment (matplotlib's Agg canvas, imported lazily).

Figures are drawn on :class:`matplotlib.figure.Figure` objects with an Agg canvas, never through
``pyplot``, so writing them changes no global backend and opens no window. Each is rendered in
memory and written atomically (:func:`twolink_pin._io.atomic_write_bytes`), so a kill while
figures are written never leaves a 0-byte or truncated PNG.

- ``fig3a_link1.png`` / ``fig3b_link2.png``: the paper's Fig. 3 equivalents, each link's output
  over the trials against the reference, for the Arimoto D-type and the norm-optimal law;
- ``ilc_error_per_trial.png``: ``max |e|`` per trial for every law, log-log, eq. 8 and
  Pinocchio;
- ``pid_vs_ilc.png``: the integral loops' step responses beside the ILC's last trial;
- ``open_loop.png``: eq. 8's open-loop step responses with their final values.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from twolink_pin.paper import constants as paper

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.paper.experiment import PaperRun

#: file names written by :func:`write_figures`
FIGURES = (
    "fig3a_link1.png",
    "fig3b_link2.png",
    "ilc_error_per_trial.png",
    "pid_vs_ilc.png",
    "open_loop.png",
)


def _figure(
    ncols: int, width: float = 11.0, height: float = 4.2, nrows: int = 1
) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes[0] if nrows == 1 else axes


def _save(fig: Any, path: Path) -> None:
    """Render ``fig`` as PNG in memory, then write it atomically: never a truncated file."""
    import io

    from twolink_pin._io import atomic_write_bytes

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    atomic_write_bytes(path, buffer.getvalue())


def _shown_trials(n: int) -> list[int]:
    """Trial indices to draw: the first few, then roughly log-spaced, and the last."""
    picks = {0, 1, 2, 4, 9}
    k = 99
    while k < n:
        picks.add(k)
        k = k * 10 + 9
    picks.add(n - 1)
    return sorted(i for i in picks if i < n)


def _fig3(run: PaperRun, link: int, path: Path) -> None:
    t = paper.time_grid()
    fig, axes = _figure(2)
    for ax, key in zip(axes, ("dtype", "norm_optimal"), strict=True):
        law = run.ilc.get(key)
        if law is None:
            continue
        y = law.result.y
        shown = _shown_trials(y.shape[0])
        colors = _colors(len(shown))
        for c, k in zip(colors, shown, strict=True):
            ax.plot(t, y[k, :, link], color=c, lw=1.2, label=f"trial {k + 1}")
        ax.plot(t, law.result.reference[:, link], "k--", lw=1.0, label="reference")
        ax.set_title(f"{law.title}\n(gain {law.gain:g})" if key == "dtype" else law.title)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"theta{link + 1} [rad]")
        ax.set_ylim(-0.5, 2.0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Fig. 3{'ab'[link]} equivalent: link {link + 1} over the trials, eq. 8")
    _save(fig, path)


def _colors(n: int, name: str = "viridis") -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps[name]
    if name == "tab10":
        return [cmap(i % 10) for i in range(n)]
    return [cmap(x) for x in np.linspace(0.0, 0.9, max(n, 1))][:n]


def _errors(run: PaperRun, path: Path) -> None:
    fig, axes = _figure(1, 8.0, 5.0)
    ax = axes[0]
    colors = _colors(len(run.ilc), "tab10")
    for c, (key, law) in zip(colors, run.ilc.items(), strict=True):
        e = law.result.max_error
        ax.loglog(np.arange(1, e.size + 1), e, color=c, lw=1.4, label=f"eq. 8: {key}")
        pin_law = run.ilc_pinocchio.get(key)
        if pin_law is not None:
            ep = pin_law.result.max_error
            ax.loglog(np.arange(1, ep.size + 1), ep, color=c, lw=1.0, ls="--")
    ax.axhline(paper.TOL, color="r", lw=0.8, label=f"tol {paper.TOL:g}")
    ax.set_ylim(1e-4, 1e14)
    ax.set_xlabel("trial")
    ax.set_ylabel("max |e| [rad] (t >= 0.1 s)")
    ax.set_title("Error per trial (solid: eq. 8, dashed: Pinocchio linearization)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    _save(fig, path)


def _pid_vs_ilc(run: PaperRun, path: Path) -> None:
    t_ilc = paper.time_grid()
    fig, axes = _figure(2, 11.0, 7.0, nrows=2)
    for row, t_max in enumerate((150.0, paper.HORIZON_S)):
        for i in range(2):
            ax = axes[row][i]
            ax.plot(
                run.pid.t, run.pid.y["siso"][:, i], label=f"integral loop, ki={run.pid.gains[i]}"
            )
            for key in ("norm_optimal", "dtype"):
                law = run.ilc.get(key)
                if law is not None:
                    k = law.result.n_trials
                    ax.plot(t_ilc, law.result.y[-1, :, i], lw=1.2, label=f"ILC {key}, trial {k}")
            ax.axhline(1.0, color="k", ls="--", lw=0.8)
            ax.set_xlim(0, t_max)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"theta{i + 1} [rad]")
            ax.set_title(f"link {i + 1}: integral-only PID vs ILC, 0 .. {t_max:g} s")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="lower right")
    _save(fig, path)


def _open_loop(run: PaperRun, path: Path) -> None:
    ol = run.open_loop
    fig, axes = _figure(2)
    for i, ax in enumerate(axes):
        for ch, label, alpha in (
            ("both", "step on both torques", 0.5),
            ("diagonal", f"step on tau{i + 1}", 1.0),
        ):
            (line,) = ax.plot(ol.t, ol.y[ch][:, i], lw=0.8, alpha=alpha, label=label)
            ax.axhline(float(ol.y_final[ch][i]), color=line.get_color(), ls=":", lw=0.8)
        ts = ol.metrics["diagonal"][i].settling_time_s
        ax.axvline(ts, color="k", lw=1.0, ls="--", label=f"settled (2 %, tau{i + 1}) {ts:.1f} s")
        ax.axvline(
            paper.OPEN_LOOP_SETTLING_TIME_S[i],
            color="r",
            lw=1.0,
            label=f"paper {paper.OPEN_LOOP_SETTLING_TIME_S[i]:g} s",
        )
        ax.set_xlim(0, 80)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"theta{i + 1} [rad]")
        ax.set_title(f"eq. 8 open loop, link {i + 1}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    _save(fig, path)


def write_figures(run: PaperRun, out_dir: str | Path) -> list[Path]:
    """Write every figure of :data:`FIGURES` into ``out_dir``.

    Args:
        run: a finished :class:`~twolink_pin.paper.experiment.PaperRun`.
        out_dir: destination directory (created if missing).

    Returns:
        The paths written, in the order of :data:`FIGURES`.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / name for name in FIGURES]
    _fig3(run, 0, paths[0])
    _fig3(run, 1, paths[1])
    _errors(run, paths[2])
    _pid_vs_ilc(run, paths[3])
    _open_loop(run, paths[4])
    return paths
