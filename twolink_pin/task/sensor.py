r"""A tool-side measurement: :class:`ToolSensor` (a laser tracker or camera stand-in), and
:class:`ToolPlant`, the arm whose trial output is what the sensor reads.

The sensor measures the link side's tool position :math:`p(q)` (not the motors'): the
elastic gear's deflection, invisible to the encoders, shows in it. A reading at time
:math:`t_i = i / \text{rate}` is the position at :math:`t_i - \text{latency}` plus seeded
Gaussian noise of deviation ``noise`` per axis. On the ILC grid (``ToolPlant``) the sensor's
rate divides the ILC rate and its latency is a whole number of samples; samples between two
readings hold the last one, and :attr:`ToolSensor.fresh` marks the samples that carry a new
reading (what a law should count).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError
from twolink_pin.task.ik import frame_id, tool_positions


@dataclass(frozen=True)
class ToolSensor:
    """A position sensor on a frame of the link side.

    Attributes:
        frame: the frame measured (e.g. ``"tool0"``).
        rate: readings per second [Hz], > 0, or ``None``: one per ILC sample.
        latency: the age of a reading when it arrives [s], >= 0.
        noise: standard deviation per axis [m], >= 0.
    """

    frame: str
    rate: float | None = None
    latency: float = 0.0
    noise: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.frame, str) or not self.frame:
            raise InputError(f"sensor.frame: expected a frame name, got {self.frame!r}",
                             "sensor.frame")  # fmt: skip
        if self.rate is not None and not (math.isfinite(self.rate) and self.rate > 0):
            raise InputError(f"sensor.rate: expected a number > 0 [Hz] or None, got "
                             f"{self.rate!r}", "sensor.rate")  # fmt: skip
        for name in ("latency", "noise"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise InputError(f"sensor.{name}: expected a number >= 0, got {value!r}",
                                 f"sensor.{name}")  # fmt: skip

    def grid(self, dt: float) -> tuple[int, int]:
        """``(every, lag)``: a reading every ``every`` ILC samples, ``lag`` samples old.

        Raises:
            InputError: a rate that does not divide ``1 / dt``, or a latency not a whole
                number of samples.
        """
        every = 1
        if self.rate is not None:
            ratio = 1.0 / (self.rate * dt)
            every = round(ratio)
        if self.rate is not None and (every < 1 or abs(ratio - every) > 1e-9 * ratio):
            raise InputError(
                f"sensor.rate: {self.rate:g} Hz does not divide the ILC rate {1 / dt:g} Hz; "
                "expected the ILC rate over a whole number",
                "sensor.rate",
            )
        lag = round(self.latency / dt)
        if abs(lag * dt - self.latency) > 1e-9 * max(1.0, self.latency / dt):
            raise InputError(
                f"sensor.latency: {self.latency:g} s is not a whole number of samples of {dt:g} s",
                "sensor.latency",
            )
        return every, lag

    def fresh(self, n: int, dt: float) -> NDArray[np.bool_]:
        """``(n,)``: the ILC samples at which a new reading arrives."""
        every, lag = self.grid(dt)
        j = np.arange(n)
        return np.asarray((j >= lag) & ((j - lag) % every == 0))

    def taken(self, n: int, dt: float) -> NDArray[np.intp]:
        """``(n,)``: the sample whose position the reading held at each ILC sample shows
        (``lag`` samples back, down to the last reading's; 0 before the first arrives)."""
        every, lag = self.grid(dt)
        taken = np.maximum(np.arange(n) - lag, 0)
        return np.asarray(taken - taken % every, dtype=np.intp)

    def seen(self, positions: ArrayLike, dt: float) -> FloatArray:
        """What the sensor reads, without noise, of a tool on ``positions`` ``(n, 3)`` [m]
        (e.g. the path: the target of a task-space law, so that a late or slow sensor's
        readings match it when the tool is on the path)."""
        p = np.asarray(positions, dtype=float)
        return np.array(p[self.taken(p.shape[0], dt)])

    def read(
        self, model: Any, q: ArrayLike, dt: float, rng: np.random.Generator | None = None
    ) -> FloatArray:
        """The readings on the ILC grid ``(n, 3)`` [m] from link positions ``q`` ``(n, nq)``
        (held between readings; before the first one arrives, the first position)."""
        frame_id(model, self.frame)
        positions = tool_positions(model, self.frame, q)
        n = positions.shape[0]
        taken = self.taken(n, dt)
        out = positions[taken]
        if self.noise > 0:
            gen = rng if rng is not None else np.random.default_rng(0)
            draws = gen.normal(0.0, self.noise, (n, 3))
            out = out + draws[taken]
        return np.asarray(out)


#: the keys of a sensor's text (:func:`parse_sensor`) and their units
SENSOR_KEYS = {"rate": "Hz", "latency": "s", "noise": "m"}


def parse_sensor(text: str, frame: str, option: str = "sensor") -> ToolSensor:
    """The :class:`ToolSensor` on ``frame`` that ``text`` describes: ``"rate=HZ,latency=S,
    noise=M"``, any of the keys in any order (the CLI's ``--sensor``); ``""`` is the ideal
    sensor (one reading per ILC sample, no latency, no noise).

    Args:
        text: the description.
        frame: the frame measured.
        option: what to call the text in messages (``"sensor"``; the CLI's ``--sensor``).

    Raises:
        InputError: an item that is not ``key=number``, an unknown or repeated key, a rate
            that is not a finite number > 0 [Hz], a latency or noise that is not a finite
            number >= 0 (each naming the key and what was expected; ``argument`` is
            ``option``).
    """
    values: dict[str, float] = {}
    for item in (part.strip() for part in str(text).split(",")):
        if not item:
            continue
        key, sep, value = (part.strip() for part in item.partition("="))
        if not sep or key not in SENSOR_KEYS:
            raise InputError(
                f"{option}: expected items key=number with keys rate [Hz], latency [s], noise "
                f"[m], e.g. rate=250,latency=0.004,noise=1e-5; got {item!r}",
                option,
            )
        if key in values:
            raise InputError(f"{option}: {key} given twice in {text!r}", option)
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        positive = key == "rate"
        if not (math.isfinite(number) and (number > 0 if positive else number >= 0)):
            bound = "> 0" if positive else ">= 0"
            raise InputError(
                f"{option}: {key}: expected a finite number {bound} [{SENSOR_KEYS[key]}], "
                f"got {value!r}",
                option,
            )
        values[key] = number
    return ToolSensor(
        frame, values.get("rate"), values.get("latency", 0.0), values.get("noise", 0.0)
    )


class ToolPlant:
    """An :class:`~twolink_pin.ArmPlant` whose trial output is the tool sensor's readings
    ``(N, 3)`` [m] on the ILC grid (an :class:`ilc.Plant`).

    Args:
        arm_plant: the arm plant (its true arm, feedback, options; its ``last_result`` keeps
            the link and motor trajectories).
        sensor: the :class:`ToolSensor`.
        seed: seed of the sensor's noise (one stream over the trials).
    """

    def __init__(self, arm_plant: Any, sensor: ToolSensor, seed: int = 0) -> None:
        self.arm_plant, self.sensor = arm_plant, sensor
        self.n_samples, self.n_inputs, self.n_outputs = arm_plant.n_samples, arm_plant.n_inputs, 3
        self.dt, self.relative_degree, self.offset = arm_plant.dt, 1, 0
        self._rng = np.random.default_rng(seed)
        self._model = arm_plant.arm.model
        sensor.grid(self.dt)
        frame_id(self._model, sensor.frame)

    @property
    def last_result(self) -> Any:
        """The arm plant's last rollout (link-side ``q``, motor-side ``q_motor``)."""
        return self.arm_plant.last_result

    @property
    def feedback(self) -> Any:
        """The arm plant's PD loop."""
        return self.arm_plant.feedback

    @property
    def options(self) -> Any:
        """The arm plant's rollout options."""
        return self.arm_plant.options

    def initial_output(self) -> FloatArray:
        """The tool position at the start (no input reaches it)."""
        q0 = np.asarray(self.arm_plant.q0, dtype=float)[None]
        return tool_positions(self._model, self.sensor.frame, q0)[0]

    def simulate(self, u: np.ndarray) -> FloatArray:
        """One trial: the sensor's readings ``(N, 3)`` [m] (NaN where the rollout diverged)."""
        self.arm_plant.simulate(u)
        result = self.arm_plant.last_result
        q = result.q[: self.n_samples]
        y = self.sensor.read(self._model, q, self.dt, self._rng)
        if result.diverged_at is not None:
            y[int(result.diverged_at) :] = np.nan
        return y
