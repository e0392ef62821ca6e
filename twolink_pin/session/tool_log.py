"""A tool sensor's readings in a measured trial: the tool position ``x``, ``y``, ``z`` [m].

A laser tracker or a camera (:class:`~twolink_pin.task.sensor.ToolSensor` in the simulator)
reads the tool at its own rate, not the encoders'. In a log:

- CSV: columns ``x:<frame>``, ``y:<frame>``, ``z:<frame>`` (all three, one frame, e.g.
  ``x:tool0``) beside ``t`` and the joints' columns. A row whose three tool fields are blank
  has no reading (the sensor is slower than the encoders); a reading's time is its row's ``t``.
  A tool field that is ``nan`` or ``inf``, text, or blank while the row's other tool fields are
  not, is refused naming the column.
- ``.npz``: arrays ``tool`` ``(M, 3)``, ``tool_t`` ``(M,)`` (the readings' times [s]) and
  optionally ``tool_frame`` (a string).

Readings are checked (finite, time increasing) and put on the ILC grid like the joints
(:func:`~twolink_pin.session.resample.align_trial`: the same ``t0``, the same interpolation on
their own times, the same coverage rule with their own median period).
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from twolink_pin._io import atomic_write_text
from twolink_pin.exceptions import InputError, TrialLogError

#: a :class:`~twolink_pin.session.measured.MeasuredTrial` (which imports this module)
MeasuredTrial = Any

FloatArray = NDArray[np.float64]

#: the tool position's CSV column kinds (``x:<frame>``) [m]
TOOL_KINDS = ("x", "y", "z")
#: the frame name written when a trial does not give one
DEFAULT_FRAME = "tool"


def is_tool_column(name: str) -> bool:
    """Whether a CSV column is a tool reading (``x:<frame>``, ``y:...``, ``z:...``)."""
    return name.partition(":")[0] in TOOL_KINDS


def split_tool_columns(
    path: Path, header: Sequence[str], t: FloatArray, data: FloatArray
) -> tuple[FloatArray | None, FloatArray | None, str | None]:
    """``(tool (M, 3), tool_t (M,), frame)`` of a CSV log's ``x:<frame>``, ``y:<frame>``,
    ``z:<frame>`` columns (blank fields read as NaN by
    :func:`~twolink_pin.session._table.read_csv_table`), or ``(None, None, None)``.

    Raises:
        TrialLogError: a tool column without a frame, two frames, one or two of the columns
            only, or a row with some tool fields blank and others not (naming the column and
            the sample).
    """
    columns = [name for name in header if is_tool_column(name)]
    if not columns:
        return None, None, None
    frames = []
    for name in columns:
        frame = name.partition(":")[2]
        if not frame:
            raise TrialLogError(
                f"{path}: {name}: expected a tool column x:<frame>, y:<frame> or z:<frame> "
                "(e.g. x:tool0)",
                "path",
                column=name,
            )
        if frame not in frames:
            frames.append(frame)
    if len(frames) > 1:
        raise TrialLogError(
            f"{path}: x:{frames[1]}: tool columns of two frames ({', '.join(frames)}); expected "
            "one tool sensor's x, y, z",
            "path",
            column=f"x:{frames[1]}",
        )
    frame = frames[0]
    wanted = [f"{kind}:{frame}" for kind in TOOL_KINDS]
    missing = [c for c in wanted if c not in columns]
    if missing:
        raise TrialLogError(
            f"{path}: {missing[0]}: a tool sensor's log has columns {', '.join(wanted)} (the "
            f"tool position [m]); got {', '.join(columns)} without {', '.join(missing)}",
            "path",
            column=missing[0],
        )
    tool = data[:, [list(header).index(c) for c in wanted]]
    blank = np.isnan(tool)
    partial = blank.any(axis=1) & ~blank.all(axis=1)
    if partial.any():
        k = int(np.argmax(partial))
        column = wanted[int(np.argmax(blank[k]))]
        raise TrialLogError(
            f"{path}: {column}: blank at sample {k} where the row's other tool columns have a "
            "reading; expected x, y and z all given or all blank (no reading)",
            "path",
            column=column,
            sample=k,
        )
    rows = ~blank.all(axis=1)
    return np.array(tool[rows]), np.array(t[rows]), frame


def tool_arrays(
    t: FloatArray, tool: Any, tool_t: Any
) -> tuple[FloatArray | None, FloatArray | None]:
    """``(tool, tool_t)`` of a :class:`~twolink_pin.session.measured.MeasuredTrial` as read-only
    float arrays (``tool_t`` defaults to ``t`` for one reading per sample).

    Raises:
        TrialLogError: ``tool_t`` without ``tool``, text or a wrong shape (naming ``tool`` or
            ``tool_t``).
    """
    from twolink_pin._validation import holds_text_or_bool, plain_array

    if tool is None:
        if tool_t is not None:
            raise TrialLogError("tool_t: given without tool readings", "tool_t", column="tool_t")
        return None, None
    out = []
    for name, x in (("tool", tool), ("tool_t", t if tool_t is None else tool_t)):
        x = plain_array(name, x)
        if x is None or holds_text_or_bool(x) or np.iscomplexobj(x):
            raise TrialLogError(f"{name}: expected real numbers", name, column=name)
        try:
            arr = np.array(x, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TrialLogError(f"{name}: expected real numbers, got {exc}", name,
                                column=name) from None  # fmt: skip
        arr.flags.writeable = False
        out.append(arr)
    readings, times = out
    if times.ndim != 1 or readings.shape != (times.shape[0], 3):
        raise TrialLogError(
            f"tool: expected shape (M, 3) (readings, x y z) with tool_t (M,), got "
            f"{readings.shape} and {times.shape}",
            "tool",
            column="tool",
        )
    return readings, times


def validate_tool(trial: MeasuredTrial, where: str) -> None:
    """Refuse non-finite readings or times (naming ``x``, ``y``, ``z`` or ``tool_t`` and the
    reading) and reading times that do not increase."""
    if trial.tool is None or trial.tool_t is None:
        return
    for name, arr in (("tool_t", trial.tool_t[:, None]), ("tool", trial.tool)):
        bad = ~np.isfinite(arr)
        if bad.any():
            k, j = (int(i) for i in np.argwhere(bad)[0])
            frame = trial.tool_frame or DEFAULT_FRAME
            column = "tool_t" if name == "tool_t" else f"{TOOL_KINDS[j]}:{frame}"
            raise TrialLogError(
                f"{where}{column}: non-finite value {arr[k, j]} at tool reading {k}",
                "trial",
                column=column,
                sample=k,
            )
    steps = np.diff(trial.tool_t)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise TrialLogError(
            f"{where}tool_t: the tool readings' time does not increase at reading {k}",
            "trial",
            column="tool_t",
            sample=k,
        )


def align_tool(
    trial: MeasuredTrial, te: FloatArray, where: str, interpolate: Any
) -> FloatArray | None:
    """The tool readings on the grid times ``te`` [s] (log time), ``(N, 3)`` [m], or ``None``.

    Args:
        interpolate: ``(t, y, te) -> y(te)``, the joints' interpolation.

    Raises:
        TrialLogError: fewer than 4 readings, or readings that do not cover the grid (within
            half their median period).
    """
    if trial.tool is None or trial.tool_t is None:
        return None
    t = trial.tool_t
    column = f"x:{trial.tool_frame or DEFAULT_FRAME}"
    if t.shape[0] < 4:
        raise TrialLogError(
            f"{where}{column}: the tool sensor has {t.shape[0]} readings, at least 4 are needed",
            "trial",
            column=column,
        )
    slack = 0.5 * float(np.median(np.diff(t)))
    if t[0] > te[0] + slack or t[-1] < te[-1] - slack:
        raise TrialLogError(
            f"{where}{column}: the tool readings cover t={t[0]:.9g} to {t[-1]:.9g} s, the grid "
            f"needs {te[0]:.9g} to {te[-1]:.9g} s",
            "trial",
            column=column,
        )
    n = te.shape[0]
    if t.shape[0] >= n and bool(np.all(np.abs(t[:n] - te) <= 1e-6 * (te[1] - te[0] if n > 1
                                                                      else 1.0))):  # fmt: skip
        return np.array(trial.tool[:n], dtype=np.float64)
    return np.asarray(interpolate(t, trial.tool, te), dtype=np.float64)


def csv_with_tool(header: Sequence[str], data: FloatArray, trial: MeasuredTrial) -> str:
    """A CSV table's text with the tool columns: ``x``, ``y``, ``z`` on the rows whose ``t`` is
    a reading's time, blank on the others.

    Raises:
        InputError: a reading at a time that is not one of the log's ``t`` (write ``.npz``).
    """
    assert trial.tool is not None and trial.tool_t is not None
    rows = np.searchsorted(trial.t, trial.tool_t)
    ok = (rows < trial.n_samples) & (trial.t[np.minimum(rows, trial.n_samples - 1)]
                                     == trial.tool_t)  # fmt: skip
    if not ok.all():
        raise InputError(
            "format: a CSV log holds tool readings only at the joints' times t; this trial's "
            "tool sensor reads at other times: write it as .npz",
            "format",
        )
    tool = np.full((trial.n_samples, 3), np.nan)
    tool[rows] = trial.tool
    out = io.StringIO()
    frame = trial.tool_frame or DEFAULT_FRAME
    out.write(",".join([*header, *(f"{kind}:{frame}" for kind in TOOL_KINDS)]) + "\n")
    for row, reading in zip(np.asarray(data).tolist(), tool.tolist(), strict=True):
        fields = [repr(v) for v in row] + ["" if np.isnan(v) else repr(v) for v in reading]
        out.write(",".join(fields) + "\n")
    return out.getvalue()


def write_csv_text(path: Path, text: str) -> Path:
    """Write a CSV table's text atomically."""
    return atomic_write_text(path, text)


def tool_reference(setup: Any, target: FloatArray) -> FloatArray | None:
    """Where the tool should be on the grid ``(N, 3)`` [m]: the set-up's tool path (a set-up
    with ``tool`` has a ``path``), or ``None`` for a set-up without a tool frame (the readings
    are stored, no tool error is computed). ``target`` is the joint reference ``(N, nq)``."""
    if getattr(setup, "tool", None) is None:
        return None
    from twolink_pin.experiments.task_setup import tool_path

    return np.array(tool_path(setup).position[: target.shape[0]])


def tool_errors_mm(reference: FloatArray, tool: FloatArray) -> tuple[float, float]:
    """``(rms, max)`` [mm] of the readings' distance to the reference, both ``(N, 3)`` [m]."""
    dist = np.linalg.norm(np.asarray(tool) - np.asarray(reference), axis=1) * 1e3
    return float(np.sqrt(np.mean(dist**2))), float(np.max(dist))


def tool_meta(
    setup: Any, target: FloatArray, tool: FloatArray, frame: str | None
) -> dict[str, Any]:
    """A trial's manifest entries for its aligned tool readings ``(N, 3)`` [m] of ``frame``:
    ``tool_from_log``, ``tool_frame``, and ``tool_rms_mm``, ``tool_max_mm`` when the set-up
    has a tool path.

    Raises:
        TrialLogError: the readings are of another frame than the set-up's tool.
    """
    meta: dict[str, Any] = {"tool_from_log": True}
    if frame is not None:
        meta["tool_frame"] = frame
    tool_frame = getattr(setup, "tool", None)
    if frame is not None and tool_frame is not None and frame != tool_frame:
        raise TrialLogError(
            f"x:{frame}: the log's tool sensor reads frame {frame!r}, the session's tool path "
            f"is of {tool_frame!r}; expected columns x:{tool_frame}, y:{tool_frame}, "
            f"z:{tool_frame}",
            "trial",
            column=f"x:{frame}",
        )
    reference = tool_reference(setup, target)
    if reference is not None:
        meta["tool_rms_mm"], meta["tool_max_mm"] = tool_errors_mm(reference, tool)
    return meta
