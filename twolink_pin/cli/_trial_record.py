"""What ``twolink-ilc run`` keeps of each trial besides its error norms: the tool errors of a
task-space experiment (``tool_rms_mm``, ``tool_max_mm``) and, with ``--save-trials``, the
trajectories for ``trials.npz``.

``trials.npz`` holds ``t`` ``(N+1,)`` [s], ``q`` ``(K, N+1, nq)`` the link side [rad],
``q_motor`` ``(K, N+1, nv)`` the motor side (the link's on a rigid arm), ``joint_names``, and
with a tool path ``tool_reference`` ``(N+1, 3)`` [m] and ``tool`` ``(K, N+1, 3)`` [m], the
tool's position each trial; written atomically.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from twolink_pin._io import atomic_write_bytes
from twolink_pin.experiments.task_setup import ToolErrors


class TrialRecorder:
    """Called with the plant after every recorded trial (see the module docstring).

    Args:
        setup: the experiment (its ``tool`` and ``path``).
        true_arm: the true arm (its kinematics give the tool's position).
        keep: keep the trajectories for :meth:`save`.
    """

    def __init__(self, setup: Any, true_arm: Any, *, keep: bool) -> None:
        self.setup, self.model, self.keep = setup, true_arm.model, keep
        self.joint_names = list(true_arm.joint_names)
        self.tool = ToolErrors(setup, true_arm.model)
        self.q: list[np.ndarray] = []
        self.q_motor: list[np.ndarray] = []

    def __call__(self, plant: Any) -> str:
        """Record the plant's last trial; the text for its progress line (``""`` without a
        tool)."""
        result = getattr(plant, "last_result", None)
        if result is None:
            return ""
        if self.keep:
            self.q.append(np.array(result.q))
            motor = result.q if result.q_motor is None else result.q_motor
            self.q_motor.append(np.array(motor))
        errors = self.tool.record(plant)
        if errors is None:
            return ""
        return f"; tool rms {errors[0]:.4f} mm, max {errors[1]:.4f} mm"

    def summary(self, trials: int) -> dict[str, Any]:
        """``tool_rms_mm`` and ``tool_max_mm`` of the recorded trials (none without a tool)."""
        if self.setup.tool is None:
            return {}
        return {"tool_rms_mm": self.tool.rms[:trials], "tool_max_mm": self.tool.max[:trials]}

    def paths(self, trials: int) -> dict[str, np.ndarray]:
        """The reference tool path and the last kept trial's, ``(N+1, 3)`` [m] each, for the
        replay's lines."""
        from twolink_pin.experiments.task_setup import tool_path
        from twolink_pin.task.ik import tool_positions

        out = {"reference path": tool_path(self.setup).position}
        if self.q[:trials]:
            out[f"trial {trials}"] = tool_positions(self.model, self.setup.tool, self.q[trials - 1])
        return out

    def save(self, path: Path, trials: int) -> Path:
        """Write ``trials.npz`` (the module docstring) atomically; returns its path."""
        n = self.setup.n_samples
        arrays: dict[str, Any] = {
            "t": np.arange(n + 1) * self.setup.dt,
            "q": np.array(self.q[:trials]),
            "q_motor": np.array(self.q_motor[:trials]),
            "joint_names": np.array(self.joint_names),
        }
        if self.setup.tool is not None:
            from twolink_pin.experiments.task_setup import tool_path
            from twolink_pin.task.ik import tool_positions

            arrays["tool_reference"] = tool_path(self.setup).position
            arrays["tool"] = np.array([tool_positions(self.model, self.setup.tool, q)
                                       for q in self.q[:trials]])  # fmt: skip
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        return atomic_write_bytes(path, buffer.getvalue())
