"""The plant protocol: what :func:`ilc.run` needs from a system that repeats a trial.

A plant maps an input trajectory ``u`` of shape ``(N, m)`` to an output trajectory ``y`` of
shape ``(N, p)`` over a fixed horizon of ``N`` samples ``t_j = j dt``, starting from the same
initial state every trial. Anything with these members plugs in (the nonlinear arm included):

- ``n_samples`` (N), ``n_inputs`` (m), ``n_outputs`` (p): ints; ``dt``: sample time [s];
- ``simulate(u) -> y``.

Optional members that :mod:`ilc` uses when present:

- ``initial_output() -> (p,)``: the output at ``t_0``, fixed by the initial state (the runner
  warns when the reference's first sample differs from it);
- ``relative_degree``: an int, or a tuple of one int per output: the first sample index at which
  the input can change that output (1 for a sampled plant without feedthrough: ``u(t_j)``, held
  over ``[t_j, t_{j+1})``, first shows in ``y(t_{j+1})``);
- ``lifted() -> (N p, N m)``: the lifted matrix, for model-based laws and :func:`ilc.analyze`.

Samples before the relative degree cannot be changed by any input: they are left out of the stop
rule and of the analysis (see :func:`influence_mask`).
"""

from __future__ import annotations

from typing import Any, Protocol, cast, runtime_checkable

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError


@runtime_checkable
class Plant(Protocol):
    """Protocol of a repeatable trial: horizon and sizes, and ``simulate(u) -> y``."""

    @property
    def n_samples(self) -> int:
        """Samples per trial N."""
        ...

    @property
    def n_inputs(self) -> int:
        """Input count m."""
        ...

    @property
    def n_outputs(self) -> int:
        """Output count p."""
        ...

    @property
    def dt(self) -> float:
        """Sample time [s]."""
        ...

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """Run one trial: input ``(N, m)`` -> output ``(N, p)``."""
        ...


class LiftedPlant(Plant, Protocol):
    """A :class:`Plant` that also gives its lifted matrix (a linear one, for the analysis)."""

    def lifted(self) -> np.ndarray:
        """Lifted matrix ``G`` ``(N p, N m)``."""
        ...


PLANT_MEMBERS = "n_samples, n_inputs, n_outputs, dt and simulate(u) -> y"


def as_plant(name: str, plant: Any) -> Plant:
    """``plant`` checked against the :class:`Plant` protocol: members present, sizes valid.

    Args:
        name: the argument's name (``"plant"``, ``"model"``, ...), for messages.
        plant: the object to check.

    Returns:
        ``plant``.

    Raises:
        ILCValueError: a member is missing, or a size is not an int >= 1, or ``dt`` not > 0.
    """
    missing = [m for m in ("n_samples", "n_inputs", "n_outputs", "dt") if not hasattr(plant, m)]
    if not callable(getattr(plant, "simulate", None)):
        missing.append("simulate()")
    if missing:
        raise ILCValueError(
            f"{name}: expected an ilc.Plant ({PLANT_MEMBERS}), got {type(plant).__name__} "
            f"without {', '.join(missing)}",
            name,
        )
    for size in ("n_samples", "n_inputs", "n_outputs"):
        v.as_int(f"{name}.{size}", getattr(plant, size), minimum=1)
    v.positive(f"{name}.dt", plant.dt)
    return cast(Plant, plant)


def _degrees(name: str, value: Any, p: int) -> tuple[int, ...]:
    """A relative degree: an int >= 0 for every output, or one per output."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (list, tuple, np.ndarray)):
        given = list(value.tolist() if isinstance(value, np.ndarray) else value)
        if len(given) != p or any(isinstance(r, (list, tuple, np.ndarray)) for r in given):
            raise ILCValueError(
                f"{name}: expected {p} integers >= 0, got {v.short(tuple(given))}",
                v.argument_of(name),
            )
        return tuple(v.as_int(f"{name}[{i}]", r, minimum=0) for i, r in enumerate(given))
    return (v.as_int(name, value, minimum=0),) * p


def plant_relative_degree(plant: Plant) -> tuple[int, ...]:
    """Per-output relative degree of a plant, in samples.

    Uses ``plant.relative_degree`` when the plant has it (an int for all outputs, or one per
    output); else 1, the value for any sampled-data plant without direct feedthrough.

    Args:
        plant: a :class:`Plant`.

    Returns:
        One int per output; ``n_samples`` for an output no input can change.

    Raises:
        ILCValueError: ``plant.relative_degree`` is not an int >= 0 or one per output.
    """
    p = int(plant.n_outputs)
    rd = getattr(plant, "relative_degree", None)
    if callable(rd):
        rd = rd()
    if rd is None:
        return (1,) * p
    return _degrees("plant.relative_degree", rd, p)


def influence_mask(plant: Plant, relative_degree: Any = None) -> np.ndarray:
    """Boolean ``(N, p)`` mask of the output samples the input can influence.

    Output ``i`` at sample ``j`` is influenceable iff ``j >= r_i``, its relative degree: with the
    initial state fixed, ``y_i(t_j)`` for ``j < r_i`` is the same every trial whatever the input,
    so a stop rule or an analysis that included it could be unreachable or meaningless.

    Args:
        plant: a :class:`Plant`.
        relative_degree: overrides the plant's (an int, or one per output).

    Returns:
        ``mask[j, i]`` True where the input can change ``y_i(t_j)``.

    Raises:
        ILCValueError: ``relative_degree`` is not an int >= 0 or one per output.
    """
    n, p = int(plant.n_samples), int(plant.n_outputs)
    if relative_degree is None:
        rd = plant_relative_degree(plant)
    else:
        rd = _degrees("relative_degree", relative_degree, p)
    j = np.arange(n)[:, None]
    return j >= np.asarray(rd)[None, :]


def initial_output(plant: Plant) -> np.ndarray | None:
    """``plant.initial_output()`` as a ``(p,)`` array, or None when the plant has no such method.

    Raises:
        ILCValueError: it is not a finite array of ``p`` values.
    """
    f = getattr(plant, "initial_output", None)
    if f is None:
        return None
    y0 = v.finite_array("plant.initial_output()", f()).reshape(-1)
    if y0.shape != (int(plant.n_outputs),):
        raise v.ShapeError(
            f"plant.initial_output(): expected shape ({plant.n_outputs},), got {y0.shape}", "plant"
        )
    return y0
