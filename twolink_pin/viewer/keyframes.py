"""Joint trajectories turned into meshcat key frames: checks, resampling, three.js clips.

A trial (joint angles sampled every ``dt``) is resampled at ``fps`` frames per second of
trial time by linear interpolation of the angles (at most one frame per sample: a larger
``fps`` is lowered to ``1/dt``, and a replay holds at most :data:`MAX_KEYFRAMES` frames);
each frame's geometry placements become a position track and a quaternion track of a
three.js ``AnimationClip`` (times in seconds, so the clip's ``fps`` is 1; quaternions are
interpolated by slerp in the browser). For the HTML page, :func:`encode_block` packs the tracks
of several nodes on one time grid into three ``float32`` buffers (base64), 28 bytes per node
and frame; the page turns them back into clips.
"""

from __future__ import annotations

import base64
from typing import Any

import numpy as np
from numpy.typing import NDArray

from twolink_pin._validation import as_matrix
from twolink_pin.exceptions import InputError

FloatArray = NDArray[np.float64]

#: most key frames a replay may hold, all trials together (about 40 bytes of HTML per moving
#: geometry each; a large replay is slow to build and to open in a browser)
MAX_KEYFRAMES = 200_000


def key_fps(fps: float, dt: float) -> float:
    r"""The key frame rate: ``fps``, but at most one frame per sample.

    Args:
        fps: frames per second asked for [1/s], finite and > 0.
        dt: sample time [s], > 0.

    Returns:
        :math:`\min(\mathrm{fps}, 1/\Delta t)` [1/s].
    """
    return min(fps, 1.0 / dt)


def frame_count(n_samples: int, dt: float, fps: float) -> int:
    """The number of key frames :func:`resample` makes of ``n_samples`` samples."""
    duration = (n_samples - 1) * dt
    frames = int(np.floor(duration * fps + 1e-9)) + 1
    return frames + (1 if (frames - 1) / fps < duration - 1e-9 else 0)


def check_frame_budget(trials: list[FloatArray], dt: float, fps: float) -> None:
    """Raise if the trials at ``fps`` need more than :data:`MAX_KEYFRAMES` key frames.

    Raises:
        InputError: naming ``fps``, the frame count and the bound.
    """
    total = sum(frame_count(len(q), dt, fps) for q in trials)
    if total > MAX_KEYFRAMES:
        raise InputError(
            f"fps: expected at most {MAX_KEYFRAMES} key frames in all, got {total} "
            f"({len(trials)} trials at {fps:g} frames/s); lower fps or keep fewer trials "
            "(Replay.from_result(..., trials=[0, -1]))",
            "fps",
        )


def check_trials(trials: Any, nq: int) -> list[FloatArray]:
    """The trials as a list of finite (M_k, nq) float arrays, M_k >= 2.

    Args:
        trials: one array (M, nq), an array (K, M, nq), or a sequence of (M_k, nq) arrays.
        nq: number of joint angles.

    Raises:
        InputError: a wrong shape, non-finite values, no trial, or a trial of one sample.
    """
    if isinstance(trials, np.ndarray) and trials.ndim == 2:
        trials = [trials]
    elif isinstance(trials, np.ndarray) and trials.ndim != 3:
        raise InputError(
            f"trials: expected shape (M, {nq}) or (K, M, {nq}), got shape {trials.shape}", "trials"
        )
    out = [as_matrix(f"trials[{k}]", q, (None, nq)) for k, q in enumerate(trials)]
    if not out:
        raise InputError("trials: expected at least one trial, got none", "trials")
    for k, q in enumerate(out):
        if len(q) < 2:
            raise InputError(f"trials[{k}]: expected at least 2 samples, got {len(q)}", "trials")
    return out


def resample(q: FloatArray, dt: float, fps: float) -> tuple[FloatArray, FloatArray]:
    """A trajectory at ``fps`` frames per second, its last sample always a frame.

    Args:
        q: joint angles, shape (M, nq) [rad], sampled at ``t_j = j dt``.
        dt: sample time [s].
        fps: frames per second of trial time [1/s].

    Returns:
        ``(times, q_frames)``: frame times, shape (F,) [s], and the interpolated angles,
        shape (F, nq) [rad].
    """
    duration = (len(q) - 1) * dt
    times = np.arange(int(np.floor(duration * fps + 1e-9)) + 1) / fps
    if times[-1] < duration - 1e-9:
        times = np.append(times, duration)
    t = np.arange(len(q)) * dt
    return times, np.column_stack([np.interp(times, t, q[:, j]) for j in range(q.shape[1])])


def quaternions(rotations: FloatArray) -> FloatArray:
    """Unit quaternions of rotation matrices, in three.js's order.

    Args:
        rotations: rotation matrices, shape (F, 3, 3).

    Returns:
        Quaternions ``(x, y, z, w)``, shape (F, 4).
    """
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_matrix(rotations).as_quat(), dtype=float)


def pick(k: Any, n: int) -> int:
    """A trial index in ``[0, n)`` from ``k`` in ``[-n, n)`` (negative counts from the end).

    Raises:
        InputError: ``k`` is not an integer in range (named ``trials``).
    """
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not -n <= k < n:
        raise InputError(f"trials: expected indices in [{-n}, {n - 1}], got {k!r}", "trials")
    return int(k) % n


def clip(times: FloatArray, positions: FloatArray, quats: FloatArray) -> dict[str, Any]:
    """The three.js animation clip of one node (JSON-ready; ~10 um and 1e-6 rounding).

    Args:
        times: key frame times, shape (F,) [s], increasing.
        positions: node positions, shape (F, 3) [m].
        quats: node orientations ``(x, y, z, w)``, shape (F, 4).

    Returns:
        ``{"fps": 1, "name", "tracks"}`` with a ``.position`` and a ``.quaternion`` track.
    """
    t = np.round(times, 4).tolist()
    return {
        "fps": 1,
        "name": "default",
        "tracks": [
            {
                "name": ".position",
                "type": "vector3",
                "times": t,
                "values": np.round(positions, 5).ravel().tolist(),
            },
            {
                "name": ".quaternion",
                "type": "quaternion",
                "times": t,
                "values": np.round(quats, 6).ravel().tolist(),
            },
        ],
    }


def _b64(x: FloatArray) -> str:
    return base64.b64encode(np.ascontiguousarray(x, dtype="<f4").tobytes()).decode("ascii")


def encode_block(
    times: FloatArray, tracks: dict[str, tuple[FloatArray, FloatArray]]
) -> dict[str, Any]:
    """The key frames of several nodes on one time grid, as ``float32`` buffers (base64).

    Args:
        times: key frame times, shape (F,) [s].
        tracks: per meshcat path, positions (F, 3) [m] and quaternions (F, 4) (x, y, z, w).

    Returns:
        ``{"paths", "times", "position", "quaternion"}``: the paths in order, and the buffers
        (little-endian ``float32``) of the times (F,), the positions (n_paths, F, 3) and the
        quaternions (n_paths, F, 4), each path's frames contiguous.
    """
    paths = list(tracks)
    n = len(times)
    pos = np.stack([tracks[p][0] for p in paths]) if paths else np.zeros((0, n, 3))
    quat = np.stack([tracks[p][1] for p in paths]) if paths else np.zeros((0, n, 4))
    return {"paths": paths, "times": _b64(times), "position": _b64(pos), "quaternion": _b64(quat)}


def decode_block(
    block: dict[str, Any],
) -> tuple[FloatArray, dict[str, tuple[FloatArray, FloatArray]]]:
    """The inverse of :func:`encode_block` (in ``float64``): ``(times, tracks)``."""

    def read(key: str) -> FloatArray:
        return np.frombuffer(base64.b64decode(block[key]), dtype="<f4").astype(float)

    times = read("times")
    n, k = len(times), len(block["paths"])
    pos, quat = read("position").reshape(k, n, 3), read("quaternion").reshape(k, n, 4)
    return times, {p: (pos[i], quat[i]) for i, p in enumerate(block["paths"])}
