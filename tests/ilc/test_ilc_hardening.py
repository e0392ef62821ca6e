"""Hardening of the numerical API (issue 14): each class of bad call gets a typed, named error.

Every case runs with warnings as errors (no RuntimeWarning, ComplexWarning or LAPACK message
may leak) and asserts the message with ``match=`` and the error's ``.argument``.
"""

from __future__ import annotations

import ast
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ilc

ILC_DIR = Path(ilc.__file__).parent


@pytest.fixture(autouse=True)
def _warnings_are_errors(capfd: pytest.CaptureFixture[str]) -> Iterator[None]:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield
    assert capfd.readouterr().err == ""  # no LAPACK message (e.g. DLASCL) either


def siso(N: int = 20) -> ilc.LinearPlant:
    return ilc.LinearPlant([[0.5]], [[1.0]], [[1.0]], 0.1, N, discrete=True)


def integrator(N: int = 20) -> ilc.LinearPlant:
    """``y_{j+1} = y_j + u_j``: a pole at z = 1, on the unit circle."""
    return ilc.LinearPlant([[1.0]], [[1.0]], [[1.0]], 0.1, N, discrete=True)


R1 = np.ones((20, 1))


def raises(
    call: Callable[[], Any], exc: type[ilc.ILCValueError], match: str, argument: str
) -> None:
    with pytest.raises(exc, match=match) as info:
        call()
    assert info.value.argument == argument


# -- analyze ------------------------------------------------------------------------------------
def test_analyze_huge_gain_is_a_nonfinite_error_naming_the_law() -> None:
    """Was ``LinAlgError: SVD did not converge`` (the frequency response overflowed)."""
    from twolink_pin import paper

    a, b, c, _ = paper.state_space()
    plant = ilc.LinearPlant(a, b, c, paper.DT_S, paper.N_SAMPLES)
    step = np.ones((paper.N_SAMPLES, 2))
    for gain in (1e308, -1e308):
        raises(
            lambda gain=gain: ilc.analyze(plant, ilc.PType(gain), reference=step),
            ilc.NonFiniteError,
            r"^law: expected a finite (trial-to-trial map|frequency response of Q \(I - L P\)), "
            r"got NaN/inf .*PType\(gain=",
            "law",
        )


def test_analyze_n_frequencies_zero_is_named() -> None:
    """Was a raw ``ValueError: zero-size array to reduction operation``."""
    raises(
        lambda: ilc.analyze(siso(), ilc.PType(0.5), n_frequencies=0),
        ilc.ILCValueError,
        r"^n_frequencies: expected an integer in \[1, 1048576\], got 0",
        "n_frequencies",
    )


def test_analyze_of_an_integrator_has_an_infinite_frequency_norm() -> None:
    """Was ``LinAlgError: Singular matrix`` (z I - A_d singular at w = 0)."""
    an = ilc.analyze(integrator(), ilc.PType(0.5), R1)
    assert an.frequency_norm == np.inf and an.frequency_monotonic is False
    assert an.converges  # the finite-horizon analysis is unaffected
    resp = integrator().frequency_response(np.array([0.0, 1.0]))
    assert not np.isfinite(resp[0]).all() and np.isfinite(resp[1]).all()


def test_analyze_a_huge_reference_bounds_no_trials_instead_of_a_math_error() -> None:
    """Was ``ValueError: math domain error`` (the distance to the fixed point overflowed)."""
    an = ilc.analyze(siso(), ilc.PType(0.5), 1e300 * np.ones((20, 1)))
    assert an.trials_bound is None or an.trials_bound >= 1


def test_norm_optimal_on_a_long_integrator_has_a_finite_default_weight() -> None:
    """Was ``LinAlgError`` in the H-infinity bound (used for N > 1000) of the default r/beta."""
    for law in (ilc.NormOptimal(method="riccati"), ilc.Gradient()):
        law.setup(integrator(1200), np.zeros((1200, 1)))
    assert np.isfinite(law.beta) and law.beta > 0


# -- norm_optimal_step --------------------------------------------------------------------------
def nos(A: Any = 0.5, B: Any = 1.0, Q: Any = 1.0, R: Any = 1.0, e: Any = R1) -> np.ndarray:
    mat = np.atleast_2d
    return ilc.norm_optimal_step(mat(A), mat(B), [[1.0]], mat(Q), mat(R), e)


def test_norm_optimal_step_refuses_a_singular_r() -> None:
    """Was ``LinAlgError: Singular matrix``."""
    raises(
        lambda: nos(R=0.0),
        ilc.ILCValueError,
        r"^R: expected a symmetric positive-definite matrix, got smallest eigenvalue 0",
        "R",
    )
    raises(
        lambda: nos(Q=-1.0),
        ilc.ILCValueError,
        r"^Q: expected a symmetric positive semi-definite matrix",
        "Q",
    )


def test_norm_optimal_step_names_r_when_s_is_singular() -> None:
    """R positive definite but lost against B^T P B (two inputs, one state): was LinAlgError."""
    raises(
        lambda: ilc.norm_optimal_step(
            [[0.5]], [[1e30, 1e30]], [[1.0]], [[1.0]], np.eye(2), np.ones((10, 1))
        ),
        ilc.ILCValueError,
        r"^R: expected an input weight that keeps S_j = R \+ B_j\^T P_\(j\+1\) B_j invertible",
        "R",
    )


def test_norm_optimal_step_on_a_huge_model_is_a_nonfinite_error() -> None:
    """Was an all-NaN output and an overflow RuntimeWarning."""
    raises(
        lambda: nos(A=1e200),
        ilc.NonFiniteError,
        r"^A: expected a model whose Riccati sweep stays finite, got NaN/inf gains .*"
        r"up to 1e\+200",
        "A",
    )
    raises(lambda: nos(e=np.ones((0, 1))), ilc.ShapeError, r"^e: expected at least one", "e")


# -- LinearPlant --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("a", "dt", "argument", "match"),
    [
        (1e5, 1.0, "A", r"^A: expected a finite zero-order-hold discretisation e\^\(A dt\)"),
        (1.0, 1e100, "dt", r"^dt: expected a finite zero-order-hold discretisation"),
        (1e5, 1e-300, "dt", r"^dt: expected a sample time in \[1e-150, 1e\+150\] s .*1e-300"),
        (1.0, 1e300, "dt", r"^dt: expected a sample time in \[1e-150, 1e\+150\] s .*1e\+300"),
    ],
)
def test_linear_plant_refuses_a_discretisation_out_of_range(
    a: float, dt: float, argument: str, match: str
) -> None:
    """Was accepted with A_d = inf and 24 scipy warnings (then "no sample in the stop rule")."""
    raises(
        lambda: ilc.LinearPlant([[a]], [[1]], [[1]], dt=dt, N=50),
        ilc.NonFiniteError,
        match,
        argument,
    )


def test_markov_parameters_of_an_impossible_count_is_named() -> None:
    """Was ``ValueError: Maximum allowed dimension exceeded``."""
    raises(
        lambda: siso().markov_parameters(10**400),
        ilc.ILCValueError,
        r"^count: expected a count whose \(1000.*, 1, 1\) array fits in memory",
        "count",
    )


# -- run ----------------------------------------------------------------------------------------
def test_a_diverging_run_leaks_no_warning() -> None:
    """Was "overflow encountered in matmul" from the relative degree (outside the quiet block)."""
    plant = ilc.LinearPlant(1e200 * np.eye(2), np.eye(2), np.eye(2), 0.1, 20, discrete=True)
    res = ilc.run(plant, np.ones((20, 2)), ilc.PType(0.5), warn_initial=False, stop="max")
    assert res.status == "diverged" and np.all(np.isfinite(res.y))


class CountingPlant:
    """A valid plant that counts its trials."""

    n_samples, n_inputs, n_outputs, dt = 20, 1, 1, 0.1

    def __init__(self) -> None:
        self.trials = 0

    def simulate(self, u: np.ndarray) -> np.ndarray:
        self.trials += 1
        return 0.5 * u


WRONG_TYPES: list[tuple[str, Callable[[], Any], str, str]] = [
    (
        "run plant None",
        lambda: ilc.run(None, R1, ilc.PType(0.5), stop="max"),  # type: ignore[arg-type]
        "plant",
        r"^plant: expected an ilc.Plant \(n_samples, n_inputs, n_outputs, dt and simulate\(u\) "
        r"-> y\), got NoneType without n_samples, n_inputs, n_outputs, dt, simulate\(\)",
    ),
    (
        "run law str",
        lambda: ilc.run(siso(), R1, "x", stop="max"),  # type: ignore[arg-type]
        "law",
        r"^law: expected a LearningLaw, got str \(a learning law such as ilc.PType\(0.5\)",
    ),
    (
        "analyze law str",
        lambda: ilc.analyze(siso(), "x"),  # type: ignore[arg-type]
        "law",
        r"^law: expected a LearningLaw, got str",
    ),
    (
        "analyze plant None",
        lambda: ilc.analyze(None, ilc.PType(0.5)),  # type: ignore[arg-type]
        "plant_or_model",
        r"^plant_or_model: expected an ilc.Plant",
    ),
    (
        "pick_gain model str",
        lambda: ilc.pick_gain("eq8", "P"),  # type: ignore[arg-type]
        "model",
        r"^model: expected an ilc.Plant .*got str",
    ),
    (
        "plant dt NaN",
        lambda: ilc.run(
            type("P", (CountingPlant,), {"dt": float("nan")})(), R1, ilc.PType(0.5), stop="max"
        ),
        "plant",
        r"^plant.dt: expected a finite number > 0, got nan",
    ),
    (
        "plant n_samples float",
        lambda: ilc.run(
            type("P", (CountingPlant,), {"n_samples": 20.5})(), R1, ilc.PType(0.5), stop="max"
        ),
        "plant",
        r"^plant.n_samples: expected an integer >= 1, got 20.5",
    ),
    (
        "catch str",
        lambda: ilc.run(siso(), R1, ilc.PType(0.5), catch="x", stop="max"),  # type: ignore[arg-type]
        "catch",
        r"^catch: expected a tuple of exception classes",
    ),
    (
        "stop array",
        lambda: ilc.run(siso(), R1, ilc.PType(0.5), stop=np.array([1, 2])),  # type: ignore[arg-type]
        "stop",
        r"^stop: expected one of \('max', 'rms'\), got array",
    ),
    (
        "warn_initial array",
        lambda: ilc.run(siso(), R1, ilc.PType(0.5), warn_initial=np.array([1, 2]), stop="max"),  # type: ignore[arg-type]
        "warn_initial",
        r"^warn_initial: expected True or False",
    ),
    (
        "samples ragged",
        lambda: ilc.run(siso(), R1, ilc.PType(0.5), samples=[[1.0, 2.0], [3.0]], stop="max"),
        "samples",
        r"^samples: expected 'influenceable', 'all' or a bool array of shape \(20, 1\)",
    ),
    (
        "relative_degree ragged",
        lambda: ilc.influence_mask(siso(), relative_degree=[[1.0, 2.0], [3.0]]),
        "relative_degree",
        r"^relative_degree: expected 1 integers >= 0",
    ),
    (
        "exclude_uninfluenceable array",
        lambda: ilc.PType(0.5, exclude_uninfluenceable=np.array([1, 2])),  # type: ignore[arg-type]
        "exclude_uninfluenceable",
        r"^exclude_uninfluenceable: expected True or False",
    ),
    (
        "rcond str",
        lambda: ilc.ModelInverse(rcond="x"),  # type: ignore[arg-type]
        "rcond",
        r"^rcond: expected a real number, got 'x'",
    ),
    (
        "tol bool",
        lambda: ilc.run(siso(), R1, ilc.PType(0.5), tol=True, stop="max"),
        "tol",
        r"^tol: expected a positive number, got True",
    ),
    (
        "lead float",
        lambda: ilc.PType(0.5, lead=1.0),  # type: ignore[arg-type]
        "lead",
        r"^lead: expected an integer >= 0, got 1.0",
    ),
    (
        "trials_to str",
        lambda: ilc.run(siso(), R1, ilc.PType(0.5), warn_initial=False, stop="max").trials_to("x"),  # type: ignore[arg-type]
        "tol",
        r"^tol: expected a positive number, got 'x'",
    ),
    (
        "pick_gain taus str",
        lambda: ilc.pick_gain(siso(), "PD", taus="abc"),
        "taus",
        r"^taus: expected a real numeric array, got str of dtype <U3",
    ),
    (
        "QFilter order overflows",
        lambda: ilc.run(
            siso(1600),
            np.ones(1600),
            ilc.QFilter(ilc.PType(0.5), 1.0, 500),
            warn_initial=False,
            stop="max",
        ),
        "order",
        r"^order: expected an order whose Butterworth coefficients are finite, got 500",
    ),
    (
        "pick_gain too large",
        lambda: ilc.pick_gain(siso(20000), "P"),
        "model",
        r"^model: pick_gain needs about [\d.]+ GiB for the lifted error maps of N = 20000",
    ),
    (
        "plant output complex",
        lambda: ilc.run(
            type("P", (CountingPlant,), {"simulate": lambda self, u: u * (1 + 1j)})(),
            R1,
            ilc.PType(0.5),
            stop="max",
        ),
        "plant",
        r"^plant.simulate\(u\): expected a real numeric array, got complex values",
    ),
    (
        "plant initial output shape",
        lambda: ilc.run(
            type("P", (CountingPlant,), {"initial_output": lambda self: np.zeros(3)})(),
            R1,
            ilc.PType(0.5),
            stop="max",
        ),
        "plant",
        r"^plant.initial_output\(\): expected shape \(1,\), got \(3,\)",
    ),
    (
        "Gradient on a model whose norm underflows",
        lambda: ilc.run(
            ilc.LinearPlant([[0.5]], [[1e-200]], [[1.0]], 0.1, 20, discrete=True),
            R1,
            ilc.Gradient(),
            warn_initial=False,
            stop="max",
        ),
        "plant",
        r"^plant: expected a lifted model with \|\|G\|\|_2\^2 in the floating-point range",
    ),
]


@pytest.mark.parametrize(
    ("name", "call", "argument", "match"), WRONG_TYPES, ids=[c[0] for c in WRONG_TYPES]
)
def test_wrong_types_and_values_are_named_up_front(
    name: str, call: Callable[[], Any], argument: str, match: str
) -> None:
    """Were AttributeError, TypeError, ValueError ("truth value of an array is ambiguous"), a
    ZeroDivisionError, or silent acceptance."""
    raises(call, ilc.ILCValueError, match, argument)


def test_a_callback_that_is_not_callable_fails_before_the_first_trial() -> None:
    """Was ``TypeError: 'int' object is not callable`` after trial 1."""
    plant = CountingPlant()
    raises(
        lambda: ilc.run(plant, R1, ilc.PType(0.5), callback=5, stop="max"),  # type: ignore[arg-type]
        ilc.ILCValueError,
        r"^callback: expected a callable callback\(trial, max_error, rms_error\) or None, got int",
        "callback",
    )
    assert plant.trials == 0


# -- complex input ------------------------------------------------------------------------------
Z = 0.5 + 0.5j
COMPLEX: list[tuple[str, Callable[[], Any], str]] = [
    ("LinearPlant A", lambda: ilc.LinearPlant(np.array([[Z]]), [[1]], [[1]], 0.1, 20), "A"),
    ("LinearPlant x0", lambda: ilc.LinearPlant([[0.5]], [[1]], [[1]], 0.1, 20, x0=[Z]), "x0"),
    ("reference", lambda: ilc.run(siso(), R1 * Z, ilc.PType(0.5), stop="max"), "reference"),
    ("u0", lambda: ilc.run(siso(), R1, ilc.PType(0.5), u0=R1 * Z, stop="max"), "u0"),
    ("simulate u", lambda: siso().simulate(R1 * Z), "u"),
    ("frequency_response w", lambda: siso().frequency_response(np.array([Z])), "w"),
    ("gain", lambda: ilc.PType(np.complex128(Z)), "gain"),
    ("weight", lambda: ilc.NormOptimal(q=[[Z]]), "q"),
    ("norm_optimal_step e", lambda: nos(e=R1 * Z), "e"),
    ("norm_optimal_step A", lambda: nos(A=Z), "A"),
    ("taus", lambda: ilc.pick_gain(siso(), "PD", taus=[Z]), "taus"),
    ("analyze reference", lambda: ilc.analyze(siso(), ilc.PType(0.5), R1 * Z), "reference"),
]


@pytest.mark.parametrize(("name", "call", "argument"), COMPLEX, ids=[c[0] for c in COMPLEX])
def test_complex_arrays_are_refused_not_cast(
    name: str, call: Callable[[], Any], argument: str
) -> None:
    """Was accepted with the imaginary part dropped (and a ComplexWarning)."""
    raises(call, ilc.ILCValueError, r"expected a real numeric array, got complex values", argument)


def test_complex_scalars_are_refused() -> None:
    raises(
        lambda: ilc.run(siso(), R1, ilc.PType(0.5), tol=np.complex128(0.1), stop="max"),
        ilc.ILCValueError,
        r"^tol: expected a positive number, got np.complex128",
        "tol",
    )


# -- the toolkit ----------------------------------------------------------------------------------
def test_the_validation_toolkit() -> None:
    from ilc import _validate as v

    assert v.as_int("k", np.int64(3), minimum=1) == 3 and type(v.as_int("k", 3)) is int
    for bad in (True, 3.0, "3", None, np.array([3])):
        raises(
            lambda bad=bad: v.as_int("k", bad, minimum=1), ilc.ILCValueError, r"^k: expected", "k"
        )
    raises(lambda: v.as_int("k", 5, minimum=1, maximum=4), ilc.ILCValueError, r"in \[1, 4\]", "k")
    assert v.as_seed("seed", None) is None and v.as_seed("seed", 7) == 7
    raises(
        lambda: v.as_seed("seed", -1), ilc.ILCValueError, r"^seed: expected an integer >= 0", "seed"
    )
    assert v.as_choice("stop", "rms", ("max", "rms")) == "rms"
    assert v.as_flag("f", np.bool_(True)) is True and v.as_flag("f", 0) is False
    raises(lambda: v.as_flag("f", "yes"), ilc.ILCValueError, r"^f: expected True or False", "f")
    np.testing.assert_array_equal(v.as_weight("q", [1.0, 2.0], 2), np.diag([1.0, 2.0]))
    assert v.as_weight("Q", 0.0, 1, definite=False)[0, 0] == 0.0
    raises(
        lambda: v.as_weight("r", 0.0, 1), ilc.ILCValueError, r"^r: expected a positive weight", "r"
    )
    big = 1e308 * np.eye(2)  # no overflow in the symmetry and eigenvalue checks
    np.testing.assert_array_equal(v.as_weight("q", big, 2), big)
    assert v.as_real("x", np.float64(2.5)) == 2.5
    raises(lambda: v.as_real("x", 10**400), ilc.ILCValueError, r"^x: expected a finite real", "x")
    raises(lambda: v.positive("plant.dt", 0.0), ilc.ILCValueError, r"^plant.dt: expected", "plant")


# -- the package's own rule: every value error names its argument --------------------------------
def test_every_value_error_raised_by_ilc_names_its_argument() -> None:
    """Each ``ILCValueError``/``ShapeError``/``NonFiniteError``/``ModelRequiredError`` built in
    the ilc sources passes the argument's name (a second argument, or ``argument=``)."""
    names = {"ILCValueError", "ShapeError", "NonFiniteError", "ModelRequiredError"}
    missing = []
    for path in sorted(ILC_DIR.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Call):
                continue
            func = node.func
            called = func.id if isinstance(func, ast.Name) else getattr(func, "attr", None)
            if called in names and len(node.args) < 2 and not node.keywords:
                missing.append(f"{path.name}:{node.lineno} {called}")
    assert not missing, missing


# -- issue 19: wrappers and solvers that were taken on trust ----------------------------------

ILC_CALLS = [
    (lambda: ilc.NoisyPlant(None, 0.1), "plant", r"^plant: expected an ilc\.Plant"),
    (lambda: ilc.NoisyPlant(siso(), 0.1, seed=-1), "seed", r"^seed: expected an integer >= 0"),
    (lambda: ilc.NoisyPlant(siso(), 0.1, seed="x"), "seed", r"^seed: expected an integer"),
    (lambda: ilc.ConstrainedNormOptimal(solver="clarabel"), "solver",
     r"^solver: expected a QP solver object \(e\.g\. ilc\.ClarabelSolver\(\)"),
    (lambda: ilc.ConstrainedNormOptimal(du_max=0), "du_max",
     r"^du_max: expected values > 0, got \[0\.0\]"),
]  # fmt: skip


@pytest.mark.parametrize(("call", "argument", "message"), ILC_CALLS)
def test_wrappers_and_solvers_are_checked(call: Any, argument: str, message: str) -> None:
    with pytest.raises(ilc.ILCError, match=message) as info:
        call()
    assert info.value.argument == argument


def test_a_q_filter_cutoff_that_underflows_is_named() -> None:
    law = ilc.QFilter(ilc.PType(0.5), 5e-324)
    with pytest.raises(ilc.ILCError, match=r"^cutoff: expected a frequency the filter can be "
                       r"designed for, got 4\.94066e-324 Hz") as info:  # fmt: skip
        law.setup(siso(), np.zeros((20, 1)))
    assert info.value.argument == "cutoff"
