r"""The task-space parts of an experiment (:class:`~twolink_pin.ILCSetup` with ``tool`` and
``path``): the joint reference from the tool path, the tool plant of the task-space laws, the
task-space laws themselves and the per-trial tool errors.

The path (``--path``: :func:`~twolink_pin.task.paths.parse_path`) starts at the tool's
position at the set-up's start configuration (``q_start``, else the robot's default start);
the joint reference is the damped least-squares IK of the *model* arm along it
(:func:`~twolink_pin.task.ik.solve_path`). A task-space law (:data:`TASK_LAWS`) learns on
:class:`~twolink_pin.task.sensor.ToolPlant` (an ideal sensor at the ILC rate on ``tool``),
its reference the path; any other law learns on the joint reference as before, and the tool
errors of every trial are reported either way (from the link side's trajectory).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError

if TYPE_CHECKING:  # pragma: no cover
    import ilc
    from twolink_pin.model.arm import Arm
    from twolink_pin.sim.effects import JointElasticity
    from twolink_pin.sim.references import Reference
    from twolink_pin.task.paths import ToolPath
    from twolink_pin.task.sensor import ToolSensor

#: laws whose output is the tool position (they need ``tool`` and ``path``)
TASK_LAWS = ("model-based-task", "inverse-jacobian")
#: the task-space model-based law's input-change weight, its error in metres [1/(N m)^2]
TASK_R_WEIGHT = 1e-9


def check_task_fields(setup: Any) -> None:
    """``tool`` and ``path`` given together (and strings), the task laws only with them, and
    no other reference beside a path.

    Raises:
        InputError: naming ``tool``, ``path`` or ``law``.
    """
    tool, path = setup.tool, setup.path
    for name, value in (("tool", tool), ("path", path)):
        if value is not None and (not isinstance(value, str) or not value):
            raise InputError(f"{name}: expected a name or None, got {value!r}", name)
    if (tool is None) != (path is None):
        missing = "path" if path is None else "tool"
        raise InputError(f"{missing}: a tool path needs both tool (the frame) and path",
                         missing)  # fmt: skip
    if setup.law.name in TASK_LAWS and path is None:
        raise InputError(
            f"law: {setup.law.name!r} learns the tool's path; give tool and path "
            "(--tool FRAME --path circle:radius=R,speed=V)",
            "law",
        )
    if setup.law.task_model == "elastic":
        task_elasticity(setup, "elastic")
    sensor = getattr(setup, "sensor", "")
    if not isinstance(sensor, str):
        raise InputError(f"sensor: expected text rate=HZ,latency=S,noise=M, got {sensor!r}",
                         "sensor")  # fmt: skip
    if sensor and tool is None:
        raise InputError(
            f"sensor: a tool sensor measures the tool frame; give tool and path with it, got "
            f"sensor {sensor!r} without a tool",
            "sensor",
        )
    if tool is not None:
        try:
            tool_sensor(setup).grid(setup.dt)  # a rate or latency off the ILC grid
        except InputError as exc:
            if exc.argument == "sensor":
                raise
            raise InputError(f"sensor: {str(exc).removeprefix('sensor.')}", "sensor") from None
    if path is not None and (setup.reference_file is not None or setup.q_goal is not None
                             or setup.plant == "linear"):  # fmt: skip
        raise InputError(
            "path: the tool path is the reference; give it without a reference file, q_goal "
            "or the linear plant",
            "path",
        )


def start_configuration(setup: Any, model: Arm) -> FloatArray:
    """Where the path starts in joint space: ``q_start``, else the robot's default start."""
    from twolink_pin.model.robots import check_in_limits, default_move, per_joint

    if setup.q_start is not None:
        start = per_joint("q_start", setup.q_start, model, setup.robot)
    else:
        start = default_move(model)[0]
    check_in_limits("q_start", start, model)
    return np.asarray(start, dtype=float)


#: solved paths by what they depend on (a set-up is not hashable: its edits are dicts)
_SOLVED: dict[tuple[Any, ...], tuple[ToolPath, FloatArray]] = {}


def _solved(setup: Any) -> tuple[ToolPath, FloatArray]:
    key = (setup.robot, setup.locked_joints, tuple(sorted(setup.model_params.items())),
           setup.q_start, setup.tool, setup.path, setup.n_samples, setup.dt)  # fmt: skip
    if key not in _SOLVED:
        if len(_SOLVED) >= 8:
            _SOLVED.pop(next(iter(_SOLVED)))
        _SOLVED[key] = _solve(setup)
    return _SOLVED[key]


def _solve(setup: Any) -> tuple[ToolPath, FloatArray]:
    from twolink_pin.task.ik import solve_path, tool_positions
    from twolink_pin.task.paths import parse_path

    model = setup.model_arm()
    start = start_configuration(setup, model)
    p0 = tool_positions(model.model, setup.tool, start[None])[0]
    path = parse_path(setup.path, p0, setup.n_samples, setup.dt)
    return path, solve_path(model.model, setup.tool, path, start)


def tool_path(setup: Any) -> ToolPath:
    """The set-up's :class:`~twolink_pin.task.paths.ToolPath` (``N + 1`` samples)."""
    return _solved(setup)[0]


def task_reference(setup: Any) -> Reference:
    """The joint reference: the model arm's IK along the tool path (velocities and
    accelerations by finite differences).

    Raises:
        PathError: a point out of reach, a singularity or a joint limit, naming the sample.
    """
    from twolink_pin.sim.references import array_reference

    return array_reference(_solved(setup)[1], dt=setup.dt)


def tool_sensor(setup: Any) -> ToolSensor:
    """The set-up's :class:`~twolink_pin.task.sensor.ToolSensor` on its ``tool`` frame (its
    ``sensor`` text: :func:`~twolink_pin.task.sensor.parse_sensor`)."""
    from twolink_pin.task.sensor import parse_sensor

    return parse_sensor(getattr(setup, "sensor", ""), setup.tool)


def tool_plant(setup: Any, arm_plant: Any) -> tuple[ilc.Plant, FloatArray]:
    """``(plant, reference)`` of a task-space law: the tool plant (the set-up's sensor,
    :func:`tool_sensor`) and the path ``(N, 3)`` as that sensor reads it (held between
    readings, ``latency`` late: :meth:`~twolink_pin.task.sensor.ToolSensor.seen`), so the law
    puts the tool, not its late readings, on the path."""
    from twolink_pin.task.sensor import ToolPlant

    sensor = tool_sensor(setup)
    plant = ToolPlant(arm_plant, sensor)
    return plant, sensor.seen(tool_path(setup).position[: setup.n_samples], setup.dt)


def task_elasticity(setup: Any, task_model: str = "auto") -> JointElasticity | None:
    """The elastic joints ``model-based-task`` learns with: those of the set-up's effects
    (``task_model`` ``"auto"``: ``None`` without them; ``"elastic"``: required) or none
    (``"rigid"``).

    Raises:
        InputError: ``task_model="elastic"`` with no elastic joints in the effects.
    """
    from twolink_pin.sim.effects_spec import parse_effects

    if task_model == "rigid":
        return None
    effects = parse_effects(setup.effects, "effects")
    elasticity = None if effects is None else effects.elasticity
    if task_model == "elastic" and elasticity is None:
        raise InputError(
            f"task_model: 'elastic' learns with the elastic joints of the effects, but the "
            f"effects {setup.effects!r} hold none (add elasticity=N_M_RAD, or use 'auto' or "
            "'rigid')",
            "task_model",
        )
    return elasticity


def build_task_law(
    setup: Any, model_arm: Arm, name: str, r_weight: float | None, task_model: str = "auto"
) -> Any:
    """The task-space law ``name`` on ``model_arm``; ``model-based-task`` learns with the
    model :func:`task_elasticity` gives for ``task_model``."""
    from twolink_pin.task.laws import InverseJacobianILC, TaskSpaceILC

    if name == "inverse-jacobian":
        return InverseJacobianILC(model_arm, setup.tool)
    elasticity = task_elasticity(setup, task_model)
    r = TASK_R_WEIGHT if r_weight is None else r_weight
    return TaskSpaceILC(model_arm, setup.tool, elasticity=elasticity, r_weight=r)


def tool_errors(setup: Any, model: Any, q_link: FloatArray) -> tuple[float, float]:
    """``(rms, max)`` [mm] of the tool's distance to the path over a trial's samples, from the
    link side's positions ``q_link`` ``(N + 1, nq)`` on ``model`` (the true arm's
    ``pinocchio.Model``)."""
    from twolink_pin.task.ik import tool_positions

    n = setup.n_samples
    p = tool_positions(model, setup.tool, q_link[:n])
    dist = np.linalg.norm(p - tool_path(setup).position[:n], axis=1) * 1e3
    return float(np.sqrt(np.mean(dist**2))), float(np.max(dist))


class ToolErrors:
    """The tool errors of every trial of an experiment on a tool path: a callback of
    :meth:`Experiment.run <twolink_pin.experiments.experiment.Experiment.run>` (it reads the
    plant's ``last_result``, the link side).

    Args:
        setup: the set-up (its ``tool`` and ``path``).
        model: the true arm's ``pinocchio.Model``.

    Attributes:
        rms: the tool's RMS distance to the path per trial [mm] (:func:`tool_errors`).
        max: its largest distance per trial [mm].
    """

    def __init__(self, setup: Any, model: Any) -> None:
        self.setup, self.model = setup, model
        self.rms: list[float] = []
        self.max: list[float] = []

    def record(self, plant: Any) -> tuple[float, float] | None:
        """Record the plant's last trial; ``(rms, max)`` [mm], or ``None`` (no tool path, or
        a plant that keeps no trajectory)."""
        result = getattr(plant, "last_result", None)
        if self.setup.tool is None or result is None:
            return None
        rms, worst = tool_errors(self.setup, self.model, result.q)
        self.rms.append(rms)
        self.max.append(worst)
        return rms, worst

    def __call__(self, trial: Any, *_: Any) -> None:
        """The run's callback ``(trial, max_error, rms_error)``."""
        self.record(trial.plant)
