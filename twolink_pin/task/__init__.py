"""Task space: tool paths as references, inverse kinematics along them, the tool sensor and
the task-space ILC laws.

- :mod:`~twolink_pin.task.paths`: :class:`ToolPath` (circle, line, polyline, CSV file).
- :mod:`~twolink_pin.task.ik`: :func:`solve_path`, damped least squares along a path.
"""
