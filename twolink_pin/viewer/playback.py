"""Playback of arm trials in meshcat: one trial, or a whole ILC history, with a reference ghost.

A :class:`Replay` holds the trials (joint trajectories sampled at ``dt``), an optional
reference trajectory drawn as a translucent "ghost" arm, and the arm's scene (a payload added by
``arm.with_payload`` is part of it: a magenta sphere). It builds meshcat's commands: the scene
(:meth:`Replay.scene_commands`, the camera framing the box the arm and its ghost sweep) and, per
trial or for all trials in a row, a ``set_animation`` command (:meth:`Replay.animation`). These
go to a live viewer (:meth:`Replay.show`); a self-contained HTML file (:meth:`Replay.to_html`)
holds the same scene and key frames compactly (:mod:`twolink_pin.viewer.html`): each distinct
mesh once, decimated, as binary buffers shared by the arm and its ghost, and the key frames as
``float32`` buffers, the ghost's stored once for all trials of one length. Every trial is
selectable there, and "all trials" plays them one after the other.

Trajectories are resampled to ``fps`` frames per second of trial time (linear interpolation of
the joint angles), so an 8 s trial at 1 ms becomes 241 key frames at 30 fps. There is at most
one key frame per sample (``fps`` above ``1/dt`` is lowered to ``1/dt``), and at most
:data:`~twolink_pin.viewer.keyframes.MAX_KEYFRAMES` in a replay.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import as_index, as_matrix, as_scalar, as_vector
from twolink_pin.exceptions import InputError
from twolink_pin.model.arm_like import VisualArmLike
from twolink_pin.viewer.html import inline_iframe, page
from twolink_pin.viewer.keyframes import (
    FloatArray,
    check_frame_budget,
    check_trials,
    clip,
    encode_block,
    key_fps,
    pick,
    quaternions,
    resample,
)
from twolink_pin.viewer.meshes import DEFAULT_MAX_TRIANGLES
from twolink_pin.viewer.path_lines import COLORS, line_command
from twolink_pin.viewer.scene import ArmScene, Command
from twolink_pin.viewer.stage import _column_major, stage_commands

#: meshcat paths of the arm and of its reference ghost
ARM_PATH = "/meshcat/twolink/arm"
GHOST_PATH = "/meshcat/twolink/reference"

#: configurations at most that the camera framing looks at (evenly spread over the replay)
FRAMING_SAMPLES = 600

Tracks = dict[str, tuple[FloatArray, FloatArray]]


class CommandSink(Protocol):
    """What :meth:`Replay.show` sends to: a live viewer such as
    :class:`~twolink_pin.viewer.LiveViewer` (meshcat's commands, and deleting a subtree)."""

    def send(self, command: Command) -> None: ...  # pragma: no cover

    def delete(self, path: str = "/meshcat") -> None: ...  # pragma: no cover


class Replay:
    """Trials of an arm, ready to play in meshcat or to export as a self-contained HTML file.

    Args:
        arm: a ``twolink_pin.Arm`` (anything with ``.model`` and ``.visual_model``) or an
            :class:`ArmScene`.
        trials: one trajectory of shape (M, nq) [rad] (e.g. ``simulate(...).q``), or K of them
            as an array (K, M, nq) or a sequence of (M_k, nq) arrays.
        dt: sample time of the trajectories [s].
        reference: reference trajectory (M_r, nq) [rad] drawn as a ghost arm, sampled at
            ``dt``; None for no ghost.
        labels: one label per trial; ``"trial 1"``, ``"trial 2"``, ... by default.
        fps: key frames per second of trial time [1/s]; at most one per sample (a larger
            value is lowered to ``1/dt``, and :attr:`fps` holds the rate used).
        ghost_opacity: opacity of the ghost arm in (0, 1].
        max_triangles: triangle budget per mesh: denser meshes are decimated (see
            :mod:`twolink_pin.viewer.meshes`); None draws them whole. Ignored when ``arm`` is
            already an :class:`ArmScene`.
        paths: named point sequences ``(M, 3)`` [m] drawn as lines (e.g. a tool's reference
            path and its path in a trial; :mod:`twolink_pin.viewer.path_lines`), or None.

    Raises:
        InputError: trajectories of the wrong shape or non-finite, ``dt`` or ``fps`` <= 0 or
            non-finite, more than :data:`~twolink_pin.viewer.keyframes.MAX_KEYFRAMES` key
            frames in all, labels of the wrong count, ``max_triangles`` < 1.
    """

    def __init__(
        self,
        arm: VisualArmLike | ArmScene,
        trials: ArrayLike | Sequence[ArrayLike],
        dt: float,
        *,
        reference: ArrayLike | None = None,
        labels: Sequence[str] | None = None,
        fps: float = 30.0,
        ghost_opacity: float = 0.3,
        max_triangles: int | None = DEFAULT_MAX_TRIANGLES,
        paths: Mapping[str, ArrayLike] | None = None,
    ) -> None:
        self.scene = ArmScene.from_arm(arm, max_triangles=max_triangles)
        named = enumerate((paths or {}).items())
        self.path_commands = [line_command(name, points, COLORS[i % len(COLORS)])
                              for i, (name, points) in named]  # fmt: skip
        nq = self.scene.nq
        self.trials = check_trials(trials, nq)
        self.dt = as_scalar("dt", dt, low=0.0, strict=True)
        self.fps = key_fps(as_scalar("fps", fps, low=0.0, strict=True), self.dt)
        check_frame_budget(self.trials, self.dt, self.fps)
        self.ghost_opacity = as_scalar("ghost_opacity", ghost_opacity, low=0.0, strict=True)
        if self.ghost_opacity > 1.0:
            raise InputError(
                f"ghost_opacity: expected a value in (0, 1], got {ghost_opacity!r}", "ghost_opacity"
            )
        self.reference = (
            None if reference is None else as_matrix("reference", reference, (None, nq))
        )
        if labels is None:
            labels = [f"trial {k + 1}" for k in range(len(self.trials))]
        if len(labels) != len(self.trials):
            raise InputError(
                f"labels: expected {len(self.trials)} labels (one per trial), got {len(labels)}",
                "labels",
            )
        self.labels = [str(s) for s in labels]

    @classmethod
    def from_result(
        cls,
        arm: VisualArmLike | ArmScene,
        result: Any,
        dt: float,
        *,
        reference: ArrayLike | None = None,
        q0: ArrayLike | None = None,
        trials: Sequence[int] | None = None,
        **kwargs: Any,
    ) -> Replay:
        """The replay of an ILC run whose outputs are the joint angles.

        Args:
            arm: the arm (as in :class:`Replay`).
            result: an ``ilc.run`` result: its ``y`` of shape (K, N, nq) holds each trial's
                joint angles [rad]; its ``rms_error`` (when present) goes into the labels.
            dt: sample time of the outputs [s].
            reference: the reference (N, nq) [rad]; default ``result.reference`` if present.
            q0: initial configuration (nq,) prepended to every trial (outputs usually start
                one sample after it); None to play the outputs as they are.
            trials: indices of the trials to keep (e.g. ``[0, 1, -1]``: first, second, last);
                all by default. Labels keep the trials' numbers in the run.
            **kwargs: passed on to :class:`Replay` (``fps``, ``ghost_opacity``,
                ``max_triangles``).

        Raises:
            InputError: ``result.y``, ``reference`` (or ``result.reference``) or ``q0`` of the
                wrong shape or non-finite, or ``trials`` out of range.
        """
        y = np.asarray(result.y, dtype=float)
        scene = ArmScene.from_arm(
            arm, max_triangles=kwargs.pop("max_triangles", DEFAULT_MAX_TRIANGLES)
        )
        nq = scene.nq
        if y.ndim != 3 or y.shape[2] != nq:
            raise InputError(
                f"result.y: expected shape (K, N, {nq}) (joint angles per trial), got shape "
                f"{y.shape}",
                "result",
            )
        name = "reference"
        if reference is None:
            reference, name = getattr(result, "reference", None), "result.reference"
        if reference is not None:
            reference = as_matrix(name, reference, (None, nq))
        if q0 is not None:
            start = as_vector("q0", q0, nq)
            y = np.concatenate([np.broadcast_to(start, (y.shape[0], 1, nq)), y], axis=1)
            if reference is not None:
                reference = np.vstack([start[None, :], reference])
        rms = getattr(result, "rms_error", None)
        labels = kwargs.pop("labels", None)
        if labels is None:
            labels = [f"trial {k + 1}" for k in range(len(y))]
            if rms is not None and len(rms) == len(y):
                labels = [
                    f"{s} (RMS error {float(r):.3g} rad)" for s, r in zip(labels, rms, strict=True)
                ]
        if trials is not None:
            keep = [pick(k, len(y)) for k in trials]
            y, labels = y[keep], [labels[k] for k in keep]
        return cls(scene, y, dt, reference=reference, labels=labels, **kwargs)

    @property
    def n_trials(self) -> int:
        """Number of trials."""
        return len(self.trials)

    def durations(self) -> list[float]:
        """Duration of each trial [s]."""
        return [(len(q) - 1) * self.dt for q in self.trials]

    def framing_configurations(self) -> FloatArray:
        """The configurations the camera frames: every trial's key frames and the reference,
        at most :data:`FRAMING_SAMPLES` of them (evenly spread), shape (F, nq) [rad]."""
        rows = [resample(q, self.dt, self.fps)[1] for q in self.trials]
        if self.reference is not None:
            rows.append(self.reference)
        q = np.vstack(rows)
        if len(q) > FRAMING_SAMPLES:
            q = q[np.linspace(0, len(q) - 1, FRAMING_SAMPLES).round().astype(int)]
        return q

    def scene_commands(self, *, shared: bool = False) -> list[Command]:
        """Commands that build the scene: stage and camera, the arm, its ghost, first pose.

        Args:
            shared: meshes as references to :attr:`ArmScene.meshes` (for the HTML page, see
                :meth:`ArmScene.object_commands`) instead of their arrays.
        """
        q0 = self.trials[0][0]
        commands = stage_commands(self.scene, q0, configurations=self.framing_configurations())
        commands += self.scene.object_commands(ARM_PATH, shared=shared)
        commands += self.path_commands
        poses = [(ARM_PATH, q0)]
        if self.reference is not None:
            commands += self.scene.object_commands(
                GHOST_PATH, opacity=self.ghost_opacity, lighten=0.3, shared=shared
            )
            poses.append((GHOST_PATH, self.reference[0]))
        for prefix, q in poses:
            for node, matrix in zip(self.scene.nodes, self.scene.placements(q), strict=True):
                commands.append(
                    {
                        "type": "set_transform",
                        "path": f"{prefix}/{node.name}",
                        "matrix": _column_major(matrix),
                    }
                )
        return commands

    def _node_tracks(self, prefix: str, q: FloatArray) -> Tracks:
        placements = self.scene.trajectory(q)
        out: Tracks = {}
        for i, node in enumerate(self.scene.nodes):
            if node.moving:
                m = placements[:, i]
                out[f"{prefix}/{node.name}"] = (m[:, :3, 3].copy(), quaternions(m[:, :3, :3]))
        return out

    def _ghost_tracks(self, times: FloatArray) -> Tracks:
        if self.reference is None:
            return {}
        ref_t = np.arange(len(self.reference)) * self.dt
        ref = np.column_stack(
            [np.interp(times, ref_t, self.reference[:, j]) for j in range(self.scene.nq)]
        )
        return self._node_tracks(GHOST_PATH, ref)

    def tracks(self, trial: int) -> tuple[FloatArray, Tracks]:
        """Key frames of one trial.

        Args:
            trial: trial index, as in Python: 0 is "trial 1", -1 the last.

        Returns:
            ``(times, tracks)``: frame times [s], shape (F,), and per animated meshcat path the
            positions (F, 3) [m] and quaternions (F, 4) (x, y, z, w): the arm's moving
            geometries, then the ghost's.
        """
        k = self._index(trial)
        times, q = resample(self.trials[k], self.dt, self.fps)
        return times, {**self._node_tracks(ARM_PATH, q), **self._ghost_tracks(times)}

    def key_frame_blocks(self) -> tuple[list[dict[str, Any]], list[list[int]]]:
        """The key frames as compact blocks (:func:`~twolink_pin.viewer.keyframes.encode_block`):
        one per trial for the arm, one per trial length for the ghost (shared by every trial
        of that length).

        Returns:
            ``(blocks, trial_blocks)``: the blocks, and for each trial the indices of its blocks
            (the arm's, then the ghost's if there is one).
        """
        blocks: list[dict[str, Any]] = []
        ghosts: dict[int, int] = {}
        trial_blocks: list[list[int]] = []
        for q in self.trials:
            times, frames = resample(q, self.dt, self.fps)
            ids = [len(blocks)]
            blocks.append(encode_block(times, self._node_tracks(ARM_PATH, frames)))
            if self.reference is not None:
                if len(q) not in ghosts:  # the same times: the same ghost
                    ghosts[len(q)] = len(blocks)
                    blocks.append(encode_block(times, self._ghost_tracks(times)))
                ids.append(ghosts[len(q)])
            trial_blocks.append(ids)
        return blocks, trial_blocks

    def animation(self, trial: int | None = None, repetitions: int = 1) -> Command:
        """The ``set_animation`` command of one trial, or of all trials one after the other.

        Args:
            trial: trial index (0 is "trial 1", -1 the last); None plays every trial in a row.
            repetitions: how many times the animation plays (>= 1).
        """
        indices = range(self.n_trials) if trial is None else [self._index(trial)]
        merged: dict[str, list[list[FloatArray]]] = {}
        times: list[FloatArray] = []
        offset = 0.0
        for k in indices:
            t, tracks = self.tracks(k)
            times.append(t + offset)
            for path, (pos, quat) in tracks.items():
                merged.setdefault(path, [[], []])
                merged[path][0].append(pos)
                merged[path][1].append(quat)
            offset += t[-1] + 1.0 / self.fps
        all_times = np.concatenate(times)
        animations = [
            {"path": path, "clip": clip(all_times, np.vstack(p), np.vstack(r))}
            for path, (p, r) in merged.items()
        ]
        return {
            "type": "set_animation",
            "path": "",
            "animations": animations,
            "options": {"play": True, "repetitions": int(max(repetitions, 1))},
        }

    def commands(self, trial: int | None = None) -> list[Command]:
        """Every command: the scene, then the animation of ``trial`` (None: all in a row)."""
        return [*self.scene_commands(), self.animation(trial)]

    def html(self, *, trial: int | None = None, title: str = "twolink-ilc replay") -> str:
        """The self-contained HTML page of this replay (see :mod:`twolink_pin.viewer.html`).

        Args:
            trial: index of the trial shown first (0 is "trial 1", -1 the last); None for all
                trials in a row.
            title: the page title.
        """
        initial = -1 if trial is None else self._index(trial)
        blocks, trial_blocks = self.key_frame_blocks()
        return page(
            self.scene_commands(shared=True),
            [mesh.encoded() for mesh in self.scene.meshes],
            blocks,
            trial_blocks,
            self.labels,
            durations=self.durations(),
            fps=self.fps,
            initial=initial,
            title=title,
        )

    def to_html(
        self, path: str | Path, *, trial: int | None = None, title: str = "twolink-ilc replay"
    ) -> Path:
        """Write the replay to one HTML file that plays in a browser with no server.

        Args:
            path: output file.
            trial: index of the trial shown first (0 is "trial 1", -1 the last); None for all
                trials in a row.
            title: the page title.

        Returns:
            The path written.

        Raises:
            OSError: the file cannot be written (an existing file is then left as it was, and
                no temporary file is left behind).
        """
        from twolink_pin._io import atomic_write_text

        out = Path(path)
        text = self.html(trial=trial, title=title)
        out.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write_text(out, text)  # never a half-written page

    def inline(self, *, trial: int | None = None, height: int = 420) -> Any:
        """The replay for a notebook cell output (an ``IPython.display.HTML`` iframe).

        It needs no server: the page is embedded in the notebook (about 1 MB for the paper
        arm, 2-3 MB for a UR5 or a Panda).
        """
        return inline_iframe(self.html(trial=trial), height=height)

    def show(self, viewer: CommandSink, trial: int | None = None) -> None:
        """Send the scene and the animation of ``trial`` (None: all) to a live viewer."""
        viewer.delete("/meshcat/twolink")
        for command in self.commands(trial):
            viewer.send(command)

    def _index(self, trial: int) -> int:
        return as_index("trial", trial, self.n_trials)
