"""Seeded fuzz corpus over the public ilc API: every bad call ends in a result or an ILCError.

Each case takes one valid call (a small SISO, MIMO or continuous plant, a law, a reference) and
replaces one argument by a value drawn, with a fixed seed, from a pool of bad ones: NaN, inf,
huge and tiny magnitudes, negatives, zero, wrong shapes, wrong dtypes (complex, object,
strings, bools) and wrong types. A case passes when the call returns (a normal result, with
finite recorded trials for ``ilc.run``) or raises a subclass of :class:`ilc.ILCError`; it fails
on any other exception, on any warning other than an :class:`ilc.ILCWarning` (warnings are
errors here), and on anything printed to stderr (LAPACK messages).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

import ilc

SEED = 20240914
N = 20
CASES_PER_SITE = 8  # x ~40 sites: about 320 calls


def siso(**kw: Any) -> ilc.LinearPlant:
    args: dict[str, Any] = {"A": [[0.5]], "B": [[1.0]], "C": [[1.0]], "dt": 0.1, "N": N}
    args.update(kw)
    return ilc.LinearPlant(discrete=True, **args)


def mimo() -> ilc.LinearPlant:
    return ilc.LinearPlant(0.5 * np.eye(2), np.eye(2), np.eye(2), 0.1, N, discrete=True)


def continuous(**kw: Any) -> ilc.LinearPlant:
    args: dict[str, Any] = {
        "A": [[0.0, 1.0], [-4.0, -0.4]],
        "B": [[0.0], [1.0]],
        "C": [[1.0, 0.0]],
        "dt": 0.05,
        "N": N,
    }
    args.update(kw)
    return ilc.LinearPlant(**args)


R1 = np.ones((N, 1))
E1 = np.ones((N, 1))


class Ragged:
    """An object numpy cannot turn into a numeric array."""

    def __repr__(self) -> str:
        return "Ragged()"


def bad_scalar(rng: np.random.Generator) -> Any:
    """A bad (or extreme) scalar: non-finite, huge, tiny, <= 0, or of a wrong type."""
    magnitude = float(10.0 ** rng.uniform(200, 308)) * float(rng.choice([-1.0, 1.0]))
    tiny = float(10.0 ** rng.uniform(-323, -200))
    pool: list[Any] = [
        np.nan,
        np.inf,
        -np.inf,
        magnitude,
        tiny,
        -tiny,
        0,
        0.0,
        -1,
        -0.5,
        2.5,
        True,
        False,
        None,
        "x",
        "1.0",
        1 + 2j,
        np.complex128(0.5 + 0.5j),
        np.float64(np.nan),
        np.int64(-3),
        np.array([1.0, 2.0]),
        [1.0],
        10**400,
        -(10**400),
        Ragged(),
        {"a": 1},
    ]
    return pool[int(rng.integers(len(pool)))]


def bad_array(rng: np.random.Generator, shape: tuple[int, ...]) -> Any:
    """A bad array for an argument of ``shape``: values, shape, dtype or type wrong."""
    base = rng.standard_normal(shape)
    wrong = (shape[0] + int(rng.integers(1, 3)), *shape[1:]) if shape else (2,)
    kind = int(rng.integers(16))
    if kind == 0:
        out = base.copy()
        out.flat[int(rng.integers(max(out.size, 1)))] = np.nan
        return out
    if kind == 1:
        return np.full(shape, np.inf)
    if kind == 2:
        return base * float(10.0 ** rng.uniform(150, 306))
    if kind == 3:
        return base * float(10.0 ** rng.uniform(-323, -150))
    if kind == 4:
        return np.zeros(shape)
    if kind == 5:
        return -np.abs(base)
    if kind == 6:
        return rng.standard_normal(wrong)
    if kind == 7:
        return np.zeros((0, *shape[1:]))
    if kind == 8:
        return base[..., None]
    if kind == 9:
        return base + 1j * rng.standard_normal(shape)
    if kind == 10:
        return base.astype(object)
    if kind == 11:
        return np.full(shape, "a")
    if kind == 12:
        return base > 0
    if kind == 13:
        return [[1.0, 2.0], [3.0]]
    if kind == 14:
        return None
    return bad_scalar(rng)


@dataclass(frozen=True)
class Site:
    """One argument of one public call: ``call(value)`` runs it with that argument replaced."""

    name: str
    call: Callable[[Any], Any]
    shape: tuple[int, ...] | None = None  # None: a scalar argument, else the array's shape


def nos(**kw: Any) -> np.ndarray:
    """``ilc.norm_optimal_step`` on a SISO model, with some arguments replaced."""
    a: dict[str, Any] = {"A": [[0.5]], "B": [[1.0]], "C": [[1.0]], "Q": [[1.0]], "R": [[1.0]]}
    a.update(kw)
    return ilc.norm_optimal_step(a["A"], a["B"], a["C"], a["Q"], a["R"], a.get("e", E1))


def run_quiet(plant: Any, reference: Any, law: Any, **kw: Any) -> ilc.ILCResult:
    kw.setdefault("warn_initial", False)
    kw.setdefault("max_trials", 20)
    kw.setdefault("stop", "max")
    return ilc.run(plant, reference, law, **kw)


SITES: list[Site] = [
    # LinearPlant
    Site("LinearPlant A", lambda x: siso(A=x), (1, 1)),
    Site("LinearPlant A continuous", lambda x: continuous(A=x), (2, 2)),
    Site("LinearPlant B", lambda x: continuous(B=x), (2, 1)),
    Site("LinearPlant C", lambda x: continuous(C=x), (1, 2)),
    Site("LinearPlant D", lambda x: continuous(D=x), (1, 1)),
    Site("LinearPlant x0", lambda x: continuous(x0=x), (2,)),
    Site("LinearPlant dt", lambda x: continuous(dt=x)),
    Site("LinearPlant N", lambda x: continuous(N=x)),
    Site("LinearPlant discrete", lambda x: ilc.LinearPlant([[0.5]], [[1]], [[1]], 0.1, N, None, x)),
    Site("LinearPlant simulation", lambda x: continuous(simulation=x)),
    Site("LinearPlant.simulate u", lambda x: continuous().simulate(x), (N, 1)),
    Site("LinearPlant.markov_parameters", lambda x: continuous().markov_parameters(x)),
    Site("LinearPlant.frequency_response", lambda x: continuous().frequency_response(x), (8,)),
    Site("LinearPlant.with_samples", lambda x: continuous().with_samples(x)),
    # laws, run to their set-up and a few trials
    Site("PType gain", lambda x: run_quiet(siso(), R1, ilc.PType(x))),
    Site("PType gain matrix", lambda x: run_quiet(mimo(), np.ones((N, 2)), ilc.PType(x)), (2, 2)),
    Site("PType lead", lambda x: run_quiet(siso(), R1, ilc.PType(0.5, lead=x))),
    Site("DType gain", lambda x: run_quiet(continuous(), R1, ilc.DType(x))),
    Site("DType derivative", lambda x: ilc.DType(1.0, derivative=x)),
    Site("PDType kd", lambda x: run_quiet(siso(), R1, ilc.PDType(0.5, x))),
    Site(
        "PDType exclude",
        lambda x: run_quiet(siso(), R1, ilc.PDType(0.5, exclude_uninfluenceable=x)),
    ),
    Site("NormOptimal q", lambda x: run_quiet(mimo(), np.ones((N, 2)), ilc.NormOptimal(q=x)), (2,)),
    Site("NormOptimal r", lambda x: run_quiet(siso(), R1, ilc.NormOptimal(r=x))),
    Site("NormOptimal model", lambda x: run_quiet(siso(), R1, ilc.NormOptimal(model=x))),
    Site(
        "NormOptimal riccati r",
        lambda x: run_quiet(continuous(), R1, ilc.NormOptimal(r=x, method="riccati")),
    ),
    Site("NormOptimal lifted_max", lambda x: ilc.NormOptimal(lifted_max=x)),
    Site("Gradient beta", lambda x: run_quiet(siso(), R1, ilc.Gradient(beta=x))),
    Site("Gradient q", lambda x: run_quiet(siso(), R1, ilc.Gradient(q=x)), (1, 1)),
    Site("ModelInverse beta", lambda x: run_quiet(siso(), R1, ilc.ModelInverse(beta=x))),
    Site("ModelInverse rcond", lambda x: run_quiet(siso(), R1, ilc.ModelInverse(rcond=x))),
    Site("ModelFree beta", lambda x: run_quiet(siso(), R1, ilc.ModelFree(beta=x))),
    Site("ModelFree power_iterations", lambda x: ilc.ModelFree(power_iterations=x)),
    Site("QFilter law", lambda x: ilc.QFilter(x, cutoff=1.0)),
    Site("QFilter cutoff", lambda x: run_quiet(siso(), R1, ilc.QFilter(ilc.PType(0.5), x))),
    Site("QFilter order", lambda x: run_quiet(siso(), R1, ilc.QFilter(ilc.PType(0.5), 1.0, x))),
    # run
    Site("run plant", lambda x: run_quiet(x, R1, ilc.PType(0.5))),
    Site("run reference", lambda x: run_quiet(siso(), x, ilc.PType(0.5)), (N, 1)),
    Site("run law", lambda x: run_quiet(siso(), R1, x)),
    Site("run u0", lambda x: run_quiet(siso(), R1, ilc.PType(0.5), u0=x), (N, 1)),
    Site("run max_trials", lambda x: run_quiet(siso(), R1, ilc.PType(0.5), max_trials=x)),
    Site("run tol", lambda x: run_quiet(siso(), R1, ilc.PType(0.5), tol=x)),
    Site("run stop", lambda x: run_quiet(siso(), R1, ilc.PType(0.5), stop=x)),
    Site("run samples", lambda x: run_quiet(siso(), R1, ilc.PType(0.5), samples=x), (N, 1)),
    Site("run divergence", lambda x: run_quiet(siso(), R1, ilc.PType(0.5), divergence_factor=x)),
    Site("run bound", lambda x: run_quiet(siso(), R1, ilc.PType(0.5), divergence_bound=x)),
    Site("run callback", lambda x: run_quiet(siso(), R1, ilc.PType(0.5), callback=x)),
    Site("run warn_initial", lambda x: run_quiet(siso(), R1, ilc.PType(0.5), warn_initial=x)),
    Site("run catch", lambda x: run_quiet(siso(), R1, ilc.PType(0.5), catch=x)),
    Site("result trials_to", lambda x: run_quiet(siso(), R1, ilc.PType(0.5)).trials_to(x)),
    # analyze, pick_gain, norm_optimal_step, influence_mask
    Site("analyze plant", lambda x: ilc.analyze(x, ilc.PType(0.5))),
    Site("analyze law", lambda x: ilc.analyze(siso(), x)),
    Site("analyze gain", lambda x: ilc.analyze(continuous(), ilc.PType(x), R1)),
    Site("analyze reference", lambda x: ilc.analyze(siso(), ilc.PType(0.5), x), (N, 1)),
    Site("analyze u0", lambda x: ilc.analyze(siso(), ilc.PType(0.5), R1, u0=x), (N, 1)),
    Site("analyze tol", lambda x: ilc.analyze(siso(), ilc.PType(0.5), R1, tol=x)),
    Site("analyze max_trials", lambda x: ilc.analyze(siso(), ilc.PType(0.5), R1, max_trials=x)),
    Site("analyze n_frequencies", lambda x: ilc.analyze(siso(), ilc.PType(0.5), n_frequencies=x)),
    Site("analyze max_bytes", lambda x: ilc.analyze(siso(), ilc.PType(0.5), max_bytes=x)),
    Site("analyze samples", lambda x: ilc.analyze(siso(), ilc.PType(0.5), samples=x), (N, 1)),
    Site("pick_gain model", lambda x: ilc.pick_gain(x, "P")),
    Site("pick_gain kind", lambda x: ilc.pick_gain(siso(), x)),
    Site("pick_gain lead", lambda x: ilc.pick_gain(siso(), "P", lead=x)),
    Site("pick_gain taus", lambda x: ilc.pick_gain(continuous(), "PD", taus=x), (3,)),
    Site("pick_gain strict", lambda x: ilc.pick_gain(siso(), "D", strict=x)),
    Site("nos A", lambda x: nos(A=x), (1, 1)),
    Site("nos B", lambda x: nos(B=x), (1, 1)),
    Site("nos C", lambda x: nos(C=x), (1, 1)),
    Site("nos Q", lambda x: nos(Q=x), (1, 1)),
    Site("nos R", lambda x: nos(R=x), (1, 1)),
    Site("nos e", lambda x: nos(e=x), (N, 1)),
    Site("nos A per sample", lambda x: nos(A=x), (N, 1, 1)),
    Site("influence_mask", lambda x: ilc.influence_mask(mimo(), relative_degree=x), (2,)),
]


def corpus() -> list[tuple[Site, Any]]:
    """The seeded corpus: ``CASES_PER_SITE`` bad values for every site."""
    rng = np.random.default_rng(SEED)
    cases = []
    for site in SITES:
        for _ in range(CASES_PER_SITE):
            value = bad_scalar(rng) if site.shape is None else bad_array(rng, site.shape)
            cases.append((site, value))
    return cases


def outcome(site: Site, value: Any) -> str | None:
    """None when the call ends as it should; else what went wrong."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            warnings.simplefilter("ignore", ilc.ILCWarning)  # the package's own, on purpose
            result = site.call(value)
    except ilc.ILCError as exc:
        if isinstance(exc, ilc.ILCValueError) and not exc.argument:
            return f"{type(exc).__name__} without .argument: {exc}"
        return None
    except BaseException as exc:
        return f"{type(exc).__module__}.{type(exc).__name__}: {str(exc)[:200]}"
    if isinstance(result, ilc.ILCResult) and not (
        np.all(np.isfinite(result.u)) and np.all(np.isfinite(result.y))
    ):
        return "ILCResult with non-finite recorded trials"
    return None


def test_corpus_is_large_and_seeded() -> None:
    cases = corpus()
    assert len(cases) >= 200
    assert [repr(v) for _, v in cases[:50]] == [repr(v) for _, v in corpus()[:50]]


def test_every_bad_call_ends_in_a_result_or_an_ilc_error(
    capfd: pytest.CaptureFixture[str],
) -> None:
    failures = []
    for site, value in corpus():
        problem = outcome(site, value)
        if problem is not None:
            failures.append(f"{site.name} <- {value!r:.80}: {problem}")
    assert not failures, f"{len(failures)} bad outcomes:\n" + "\n".join(failures)
    assert capfd.readouterr().err == ""  # no LAPACK message on stderr


LAWS: list[Callable[[], ilc.LearningLaw]] = [
    lambda: ilc.PType(0.5),
    lambda: ilc.DType(0.1),
    lambda: ilc.PDType(0.5, 0.01),
    lambda: ilc.NormOptimal(),
    lambda: ilc.NormOptimal(r=1e-3, method="riccati"),
    lambda: ilc.Gradient(),
    lambda: ilc.ModelInverse(),
    lambda: ilc.ModelFree(),
    lambda: ilc.QFilter(ilc.PType(0.5), cutoff=1.0),
]
PLANTS = 60


def extreme_plant_calls(seed: int) -> list[tuple[str, Callable[[], Any]]]:
    """Valid but extreme calls: a random LTI plant with entries up to 10^(+-k), k in {5, 30, 150},
    a random law and reference, through the constructor, run, analyze, pick_gain and
    norm_optimal_step."""
    rng = np.random.default_rng(seed)
    k = float(rng.choice([5.0, 30.0, 150.0]))
    n, m, p = (int(x) for x in rng.integers(1, [4, 3, 3]))

    def mat(rows: int, cols: int) -> np.ndarray:
        return rng.standard_normal((rows, cols)) * float(10.0 ** rng.uniform(-k, k))

    spec: dict[str, Any] = {
        "A": mat(n, n),
        "B": mat(n, m),
        "C": mat(p, n),
        "dt": float(10.0 ** rng.uniform(-4, 1)),
        "N": int(rng.integers(5, 40)),
        "discrete": bool(rng.integers(2)),
    }
    law = LAWS[int(rng.integers(len(LAWS)))]
    kind = ("P", "D", "PD")[int(rng.integers(3))]
    ref = rng.standard_normal((spec["N"], p)) * float(10.0 ** rng.uniform(-k, k))

    def plant() -> ilc.LinearPlant:
        return ilc.LinearPlant(**spec)

    def step() -> np.ndarray:
        pl = plant()
        return ilc.norm_optimal_step(pl.Ad, pl.Bd, pl.C, np.eye(p), np.eye(m), ref)

    return [
        ("LinearPlant", plant),
        ("run", lambda: ilc.run(plant(), ref, law(), max_trials=5, warn_initial=False, stop="max")),
        ("analyze", lambda: ilc.analyze(plant(), law(), ref, max_trials=20)),
        ("pick_gain", lambda: ilc.pick_gain(plant(), kind)),
        ("norm_optimal_step", step),
    ]


def test_extreme_valid_plants_end_in_a_result_or_an_ilc_error(
    capfd: pytest.CaptureFixture[str],
) -> None:
    failures = []
    for seed in range(SEED, SEED + PLANTS):
        for name, call in extreme_plant_calls(seed):
            problem = outcome(Site(name, lambda _, call=call: call()), None)
            if problem is not None:
                failures.append(f"seed {seed} {name}: {problem}")
    assert not failures, f"{len(failures)} bad outcomes:\n" + "\n".join(failures)
    assert capfd.readouterr().err == ""
