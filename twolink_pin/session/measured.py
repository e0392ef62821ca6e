"""The :class:`MeasuredTrial` record: one trial as the robot logged it.

Sample times ``t`` [s], joint angles ``q`` [rad], and optionally joint velocities ``v``
[rad/s] and the total applied joint torques ``tau`` [N m], at any rate and from any start
time; optionally a tool sensor's readings ``tool`` [m] at its own times ``tool_t``. Files:
:mod:`twolink_pin.session.trial_io`; checks and the ILC grid:
:mod:`twolink_pin.session.resample`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin._validation import holds_text_or_bool, plain_array
from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.session._table import check_joints
from twolink_pin.session.tool_log import tool_arrays

FloatArray = NDArray[np.float64]

__all__ = ["MeasuredTrial"]


def _times(x: ArrayLike) -> FloatArray:
    """The time stamps as floats; text (``"0.1"``), booleans and complex numbers refused."""
    x = plain_array("t", x)
    if x is None or holds_text_or_bool(x) or np.iscomplexobj(x):
        raise TrialLogError(f"t: expected real numbers [s], got {str(x)[:40]}", "t", column="t")
    try:
        return np.array(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TrialLogError(f"t: expected real numbers [s], got {exc}", "t", column="t") from None


def _signal(name: str, x: ArrayLike | None, shape: tuple[int, int]) -> FloatArray | None:
    if x is None:
        return None
    x = plain_array(name, x)
    if holds_text_or_bool(x) or np.iscomplexobj(x):
        raise TrialLogError(
            f"{name}: expected real numbers, got text, booleans or complex numbers", name,
            column=name,
        )  # fmt: skip
    try:
        arr = np.array(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TrialLogError(
            f"{name}: expected real numbers, got {exc}", name, column=name
        ) from None
    if arr.shape != shape:
        raise TrialLogError(
            f"{name}: expected shape ({shape[0]}, {shape[1]}) (samples, joints), "
            f"got shape {arr.shape}",
            name,
            column=name,
        )
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class MeasuredTrial:
    """One trial as the robot logged it.

    The values are not checked here (a log with NaN is representable, so that the check can
    say where the NaN is): :func:`~twolink_pin.session.resample.validate_trial` does that.

    Attributes:
        t: sample times [s], shape ``(K,)``.
        q: joint angles [rad], shape ``(K, n)``, columns in ``joint_names`` order.
        joint_names: the ``n`` joint names (the URDF's).
        v: joint velocities [rad/s], shape ``(K, n)``, or ``None`` when not logged.
        tau: total applied joint torques [N m], shape ``(K, n)``, or ``None``.
        source: where the log came from (a file name), used in error messages.
        tool: a tool sensor's readings of the tool position [m], shape ``(M, 3)`` (x, y, z),
            or ``None`` (:mod:`~twolink_pin.session.tool_log`).
        tool_t: the readings' times [s], shape ``(M,)``, at the sensor's own rate; default
            ``t`` (one reading per sample).
        tool_frame: the frame the sensor reads (the CSV columns' ``x:<frame>``), or ``None``.
    """

    t: FloatArray
    q: FloatArray
    joint_names: tuple[str, ...]
    v: FloatArray | None = None
    tau: FloatArray | None = None
    source: str = ""
    tool: FloatArray | None = None
    tool_t: FloatArray | None = None
    tool_frame: str | None = None

    def __post_init__(self) -> None:
        names = self.joint_names
        if isinstance(names, str) or not all(isinstance(j, str) and j for j in names):
            raise InputError(
                f"joint_names: expected a sequence of non-empty strings, got {names!r}",
                "joint_names",
            )
        names = tuple(names)
        if len(set(names)) != len(names):
            raise InputError(
                f"joint_names: expected distinct names, got {list(names)}", "joint_names"
            )
        t = _times(self.t)
        if t.ndim != 1:
            raise TrialLogError(f"t: expected shape (K,), got shape {t.shape}", "t", column="t")
        t.flags.writeable = False
        shape = (t.shape[0], len(names))
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "t", t)
        if self.q is None:
            raise TrialLogError(
                "q: expected joint angles of shape (K, n), got None", "q", column="q"
            )
        object.__setattr__(self, "q", _signal("q", self.q, shape))
        object.__setattr__(self, "v", _signal("v", self.v, shape))
        object.__setattr__(self, "tau", _signal("tau", self.tau, shape))
        tool, tool_t = tool_arrays(t, self.tool, self.tool_t)
        object.__setattr__(self, "tool", tool)
        object.__setattr__(self, "tool_t", tool_t)
        frame = self.tool_frame
        if frame is not None and (not isinstance(frame, str) or not frame or tool is None):
            raise InputError(
                f"tool_frame: expected a frame name with tool readings, got {frame!r}",
                "tool_frame",
            )

    @property
    def n_samples(self) -> int:
        """Number of logged samples ``K``."""
        return int(self.t.shape[0])

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return len(self.joint_names)

    def reordered(self, joint_names: Sequence[str]) -> MeasuredTrial:
        """The same log with its columns in the order of ``joint_names``.

        Args:
            joint_names: the robot's joints.

        Returns:
            A new record (or ``self`` when the order already matches).

        Raises:
            TrialLogError: the log misses some of the joints or has others (each listed).
        """
        names = tuple(joint_names)
        check_joints(self.source or "trial", "q", self.joint_names, names, "trial")
        if names == self.joint_names:
            return self
        order = [self.joint_names.index(j) for j in names]

        def pick(a: FloatArray | None) -> FloatArray | None:
            return None if a is None else a[:, order]

        return MeasuredTrial(
            self.t, self.q[:, order], names, pick(self.v), pick(self.tau), self.source,
            self.tool, self.tool_t, self.tool_frame,
        )  # fmt: skip
