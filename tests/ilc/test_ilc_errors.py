"""Bad input: specific ilc.exceptions (ValueError subclasses) naming argument, expected, given."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ilc
from ilc.exceptions import ILCValueError, NonFiniteError, ShapeError


def siso(N: int = 20) -> ilc.LinearPlant:
    return ilc.LinearPlant([[0.5]], [[1.0]], [[1.0]], 0.1, N, discrete=True)


def mimo(N: int = 20) -> ilc.LinearPlant:
    return ilc.LinearPlant(0.5 * np.eye(2), np.eye(2), np.eye(2), 0.1, N, discrete=True)


class NonlinearPlant:
    """A plant without lifted(): y = tanh(u)."""

    n_samples, n_inputs, n_outputs, dt = 20, 1, 1, 0.1

    def simulate(self, u: np.ndarray) -> np.ndarray:
        return np.tanh(u)


class BadDtPlant:
    n_samples, n_inputs, n_outputs, dt = 5, 1, 1, 0.0

    def simulate(self, u: np.ndarray) -> np.ndarray:
        return u


R1 = np.zeros((20, 1))
R2 = np.zeros((20, 2))

CASES: list[tuple[str, Callable[[], Any], type[Exception], str]] = [
    (
        "reference length",
        lambda: ilc.run(siso(), np.zeros((19, 1)), ilc.PType(1.0), stop="max"),
        ShapeError,
        r"reference: expected shape \(20, 1\) \(n_samples, width\), got \(19, 1\)",
    ),
    (
        "reference outputs",
        lambda: ilc.run(siso(), R2, ilc.PType(1.0), stop="max"),
        ShapeError,
        r"reference: expected shape \(20, 1\).*got \(20, 2\)",
    ),
    (
        "reference nan",
        lambda: ilc.run(siso(), np.full((20, 1), np.nan), ilc.PType(1.0), stop="max"),
        NonFiniteError,
        r"reference: expected finite values, got 20 NaN/inf of 20",
    ),
    (
        "u0 shape",
        lambda: ilc.run(mimo(), R2, ilc.PType(1.0), u0=np.zeros((20, 1)), stop="max"),
        ShapeError,
        r"u0: expected shape \(20, 2\).*got \(20, 1\)",
    ),
    (
        "u0 inf",
        lambda: ilc.run(siso(), R1, ilc.PType(1.0), u0=np.full(20, np.inf), stop="max"),
        NonFiniteError,
        r"u0: expected finite values",
    ),
    (
        "tol zero",
        lambda: ilc.run(siso(), R1, ilc.PType(1.0), tol=0.0, stop="max"),
        ILCValueError,
        r"tol: expected a finite number > 0, got 0.0",
    ),
    (
        "tol negative",
        lambda: ilc.run(siso(), R1, ilc.PType(1.0), tol=-1, stop="max"),
        ILCValueError,
        r"tol: expected a finite number > 0, got -1",
    ),
    (
        "max_trials",
        lambda: ilc.run(siso(), R1, ilc.PType(1.0), max_trials=0, stop="max"),
        ILCValueError,
        r"max_trials: expected an integer >= 1, got 0",
    ),
    (
        "max_trials float",
        lambda: ilc.run(siso(), R1, ilc.PType(1.0), max_trials=2.5, stop="max"),  # type: ignore[arg-type]
        ILCValueError,
        r"max_trials: expected an integer >= 1, got 2.5",
    ),
    (
        "stop",
        lambda: ilc.run(siso(), R1, ilc.PType(1.0), stop="mean"),
        ILCValueError,
        r"stop: expected one of \('max', 'rms'\), got 'mean'",
    ),
    (
        "samples",
        lambda: ilc.run(siso(), R1, ilc.PType(1.0), samples=np.ones((20, 2), bool), stop="max"),
        ShapeError,
        r"samples: expected 'influenceable', 'all' or a bool array of shape \(20, 1\)",
    ),
    (
        "samples none",
        lambda: ilc.run(siso(), R1, ilc.PType(1.0), samples=np.zeros((20, 1), bool), stop="max"),
        ILCValueError,
        r"samples: expected at least one sample",
    ),
    (
        "plant dt",
        lambda: ilc.run(BadDtPlant(), np.zeros(5), ilc.PType(1.0), stop="max"),
        ILCValueError,
        r"dt: expected a finite number > 0, got 0.0",
    ),
    (
        "LinearPlant dt",
        lambda: ilc.LinearPlant([[1.0]], [[1.0]], [[1.0]], -0.1, 10),
        ILCValueError,
        r"dt: expected a finite number > 0, got -0.1",
    ),
    (
        "LinearPlant N",
        lambda: ilc.LinearPlant([[1.0]], [[1.0]], [[1.0]], 0.1, 1),
        ILCValueError,
        r"N: expected an integer >= 2, got 1",
    ),
    (
        "LinearPlant B rows",
        lambda: ilc.LinearPlant(np.eye(2), [[1.0]], [[1.0, 0.0]], 0.1, 10),
        ShapeError,
        r"B: expected 2 rows \(states\), got shape \(1, 1\)",
    ),
    (
        "LinearPlant C cols",
        lambda: ilc.LinearPlant(np.eye(2), [[1.0], [0.0]], [[1.0]], 0.1, 10),
        ShapeError,
        r"C: expected 2 columns \(states\), got shape \(1, 1\)",
    ),
    (
        "LinearPlant A square",
        lambda: ilc.LinearPlant(np.ones((2, 3)), [[1.0]], [[1.0]], 0.1, 10),
        ShapeError,
        r"A: expected shape \(2, 2\), got \(2, 3\)",
    ),
    (
        "LinearPlant A nan",
        lambda: ilc.LinearPlant([[np.nan]], [[1.0]], [[1.0]], 0.1, 10),
        NonFiniteError,
        r"A: expected finite values, got 1 NaN/inf of 1",
    ),
    (
        "LinearPlant x0",
        lambda: ilc.LinearPlant(np.eye(2), np.eye(2), np.eye(2), 0.1, 5, x0=[1]),
        ShapeError,
        r"x0: expected shape \(2,\), got \(1,\)",
    ),
    (
        "simulate u",
        lambda: siso().simulate(np.zeros((3, 1))),
        ShapeError,
        r"u: expected shape \(20, 1\).*got \(3, 1\)",
    ),
    (
        "gain shape",
        lambda: ilc.run(mimo(), R2, ilc.PType(np.ones((3, 2))), stop="max"),
        ShapeError,
        r"gain: expected a scalar or shape \(2, 2\) \(n_inputs, n_outputs\), got \(3, 2\)",
    ),
    (
        "gain nan",
        lambda: ilc.PType(np.nan),
        NonFiniteError,
        r"^gain: expected finite values, got 1 NaN/inf of 1",
    ),
    (
        "dtype gain nan",
        lambda: ilc.DType([[1.0, np.inf]]),
        NonFiniteError,
        r"^gain: expected finite values",
    ),
    (
        "dtype gain shape",
        lambda: ilc.DType(np.ones(2)),
        ShapeError,
        r"^gain: expected a scalar or an \(n_inputs, n_outputs\) matrix, got shape \(2,\)",
    ),
    (
        "pd kd shape",
        lambda: ilc.run(mimo(), R2, ilc.PDType(1.0, np.ones((2, 3))), stop="max"),
        ShapeError,
        r"kd: expected a scalar or shape \(2, 2\).*got \(2, 3\)",
    ),
    (
        "derivative",
        lambda: ilc.DType(1.0, derivative="midpoint"),
        ILCValueError,
        r"derivative: expected one of \('backward', 'forward', 'central'\)",
    ),
    (
        "lead",
        lambda: ilc.PType(1.0, lead=-1),
        ILCValueError,
        r"lead: expected an integer >= 0, got -1",
    ),
    (
        "q shape",
        lambda: ilc.run(mimo(), R2, ilc.NormOptimal(q=np.eye(3)), stop="max"),
        ShapeError,
        r"q: expected a scalar, shape \(2,\) or \(2, 2\), got \(3, 3\)",
    ),
    (
        "r negative",
        lambda: ilc.run(siso(), R1, ilc.NormOptimal(r=-1.0), stop="max"),
        ILCValueError,
        r"r: expected a positive weight, got -1.0",
    ),
    (
        "method",
        lambda: ilc.NormOptimal(method="fast"),
        ILCValueError,
        r"method: expected one of \('auto', 'lifted', 'riccati'\), got 'fast'",
    ),
    (
        "model size",
        lambda: ilc.run(mimo(), R2, ilc.NormOptimal(model=siso()), stop="max"),
        ShapeError,
        r"model: expected \(n_inputs, n_outputs\) = \(2, 2\) as the plant, got \(1, 1\)",
    ),
    (
        "model dt",
        lambda: ilc.run(
            siso(),
            R1,
            ilc.Gradient(model=ilc.LinearPlant([[0.5]], [[1.0]], [[1.0]], 0.2, 20, discrete=True)),
            stop="max",
        ),
        ILCValueError,
        r"model: expected dt = 0.1 \[s\], got 0.2",
    ),
    (
        "beta",
        lambda: ilc.ModelInverse(beta=2.0),
        ILCValueError,
        r"beta: expected a value in \(0, 2\), got 2.0",
    ),
    (
        "cutoff",
        lambda: ilc.run(siso(), R1, ilc.QFilter(ilc.PType(1.0), cutoff=6.0), stop="max"),
        ILCValueError,
        r"cutoff: expected a frequency below the Nyquist 5 Hz, got 6",
    ),
    (
        "qfilter law",
        lambda: ilc.QFilter("P", cutoff=1.0),  # type: ignore[arg-type]
        ILCValueError,
        r"law: expected a LearningLaw, got str",
    ),
    (
        "pick kind",
        lambda: ilc.pick_gain(siso(), "I"),
        ILCValueError,
        r"kind: expected one of \('P', 'D', 'PD'\), got 'I'",
    ),
    (
        "DType inf gain",
        lambda: ilc.DType(np.inf),
        NonFiniteError,
        r"^gain: expected finite values, got 1 NaN/inf of 1",
    ),
    (
        "DType gain shape",
        lambda: ilc.run(mimo(), R2, ilc.DType(np.ones((3, 2))), stop="max"),
        ShapeError,
        r"^gain: expected a scalar or shape \(2, 2\)",
    ),
    (
        "PDType nan kp",
        lambda: ilc.PDType(kp=np.nan, kd=1.0),
        NonFiniteError,
        r"^kp: expected finite values",
    ),
    (
        "PDType inf kd",
        lambda: ilc.PDType(kp=1.0, kd=[np.inf]),
        NonFiniteError,
        r"^kd: expected finite values",
    ),
    (
        "NormOptimal r < 0 at construction",
        lambda: ilc.NormOptimal(r=-1),
        ILCValueError,
        r"^r: expected a positive weight, got -1.0",
    ),
    (
        "NormOptimal q not positive-definite at construction",
        lambda: ilc.NormOptimal(q=[[1.0, 2.0], [2.0, 1.0]]),
        ILCValueError,
        r"^q: expected a symmetric positive-definite matrix",
    ),
    (
        "NormOptimal q diagonal entry <= 0 at construction",
        lambda: ilc.NormOptimal(q=[1.0, 0.0]),
        ILCValueError,
        r"^q: expected positive diagonal entries, got \[1.0, 0.0\]",
    ),
    (
        "NormOptimal model not linear at construction",
        lambda: ilc.NormOptimal(model="eq8"),
        ilc.ModelRequiredError,
        r"^model: expected a LinearPlant \(Ad, Bd, C, D\) or None, got str",
    ),
    (
        "Gradient q not square at construction",
        lambda: ilc.Gradient(q=np.ones((2, 3))),
        ShapeError,
        r"^q: expected a scalar, a vector or a square matrix, got shape \(2, 3\)",
    ),
    (
        "ModelFree q = 0 at construction",
        lambda: ilc.ModelFree(q=0.0),
        ILCValueError,
        r"^q: expected a positive weight, got 0.0",
    ),
    (
        "ModelInverse model not linear at construction",
        lambda: ilc.ModelInverse(model=NonlinearPlant()),
        ilc.ModelRequiredError,
        r"^model: expected a LinearPlant .* got NonlinearPlant",
    ),
    (
        "PDType 3-D gain at construction",
        lambda: ilc.PDType(kp=np.ones((1, 1, 1))),
        ShapeError,
        r"^kp: expected a scalar or an \(n_inputs, n_outputs\) matrix, got shape \(1, 1, 1\)",
    ),
    (
        "pick_gain without a model",
        lambda: ilc.pick_gain(NonlinearPlant(), "P"),
        ilc.ModelRequiredError,
        r"model: expected a linear plant with lifted\(\) and markov_parameters\(\).*"
        r"got NonlinearPlant without lifted\(\) and markov_parameters\(\)",
    ),
    (
        "relative degree",
        lambda: ilc.influence_mask(mimo(), relative_degree=[1]),
        ILCValueError,
        r"relative_degree: expected 2 integers >= 0, got \(1,\)",
    ),
]


@pytest.mark.parametrize(("name", "call", "exc", "match"), CASES, ids=[c[0] for c in CASES])
def test_bad_input(name: str, call: Callable[[], Any], exc: type[Exception], match: str) -> None:
    with pytest.raises(exc, match=match) as info:
        call()
    assert isinstance(info.value, ValueError) and isinstance(info.value, ilc.ILCError)


def test_error_carries_the_argument_name() -> None:
    with pytest.raises(ShapeError) as info:
        ilc.run(siso(), np.zeros((3, 1)), ilc.PType(1.0), stop="max")
    assert info.value.argument == "reference"
