"""Plants whose lifted model overflows: a NonFiniteError naming it at setup, no NumPy warnings,
no LAPACK messages on stderr."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ilc
from ilc.exceptions import NonFiniteError


def exploding(N: int = 500) -> ilc.LinearPlant:
    """``dx/dt = 5 x`` sampled at 1 s: ``A_d = e^5``, Markov parameters overflow past ~140."""
    return ilc.LinearPlant(np.eye(1) * 5, np.eye(1), np.eye(1), dt=1, N=N)


R = np.ones((500, 1))
NAME = r"LinearPlant\(n=1, m=1, p=1, dt=1.0, N=500\)"

CASES: list[tuple[str, Callable[[], Any], str]] = [
    (
        "NormOptimal",
        lambda: ilc.run(exploding(), R, ilc.NormOptimal(), warn_initial=False, stop="max"),
        rf"^plant: expected a finite lifted model for NormOptimal.*got {NAME} whose Markov "
        r"parameter 143 overflows.*shorter horizon",
    ),
    (
        "NormOptimal model=",
        lambda: ilc.run(
            exploding(),
            R,
            ilc.NormOptimal(model=exploding(), r=1.0),
            warn_initial=False,
            stop="max",
        ),
        rf"^model: expected a finite lifted model for NormOptimal.*got {NAME}",
    ),
    (
        "ModelInverse",
        lambda: ilc.run(exploding(), R, ilc.ModelInverse(), warn_initial=False, stop="max"),
        rf"^plant: expected a finite lifted model for ModelInverse \(the SVD of G\).*{NAME}",
    ),
    (
        "Gradient",
        lambda: ilc.run(exploding(), R, ilc.Gradient(), warn_initial=False, stop="max"),
        rf"^plant: expected a finite lifted model for Gradient.*{NAME}",
    ),
    (
        "ModelFree",
        lambda: ilc.run(exploding(), R, ilc.ModelFree(), warn_initial=False, stop="max"),
        rf"^plant: expected finite responses to estimate beta.*{NAME}.*give beta",
    ),
    (
        "analyze",
        lambda: ilc.analyze(exploding(), ilc.PType(0.1), R),
        rf"^plant_or_model: expected a finite lifted model for analyze.*{NAME}",
    ),
    (
        "pick_gain",
        lambda: ilc.pick_gain(exploding(), "P"),
        rf"^model: expected a finite lifted model for pick_gain.*{NAME}",
    ),
    (
        "analyze, finite G but G^T G overflows",
        lambda: ilc.analyze(exploding(100), ilc.PType(0.1)),
        r"^plant_or_model: expected a lifted model whose G\^T G is finite.*entries up to 1\.",
    ),
    (
        "ModelInverse, finite G but G^T G overflows",
        lambda: ilc.run(
            exploding(100), np.ones((100, 1)), ilc.ModelInverse(), warn_initial=False, stop="max"
        ),
        r"^plant: expected a lifted model whose G\^T G is finite for ModelInverse",
    ),
]


@pytest.mark.parametrize(("name", "call", "match"), CASES, ids=[c[0] for c in CASES])
def test_overflowing_model_is_named_at_setup(
    name: str, call: Callable[[], Any], match: str, capfd: pytest.CaptureFixture[str]
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning escapes
        with pytest.raises(NonFiniteError, match=match):
            call()
    assert capfd.readouterr().err == ""  # no LAPACK message (e.g. DLASCL) on stderr


@pytest.mark.parametrize(
    "law",
    [
        lambda: ilc.PType(0.1),
        lambda: ilc.QFilter(ilc.PType(0.1), cutoff=0.1),
        lambda: ilc.ModelFree(beta=1e-3),
    ],
    ids=["PType", "QFilter", "ModelFree(beta)"],
)
def test_model_free_laws_on_an_exploding_plant_diverge_quietly(
    law: Callable[[], ilc.LearningLaw], capfd: pytest.CaptureFixture[str]
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = ilc.run(exploding(), R, law(), max_trials=5, warn_initial=False, stop="max")
    assert res.status == "diverged" and np.all(np.isfinite(res.y))
    assert capfd.readouterr().err == ""


def test_riccati_norm_optimal_needs_no_finite_lifted_model() -> None:
    """The Riccati sweep is a feedback law: it handles the exploding plant when r is given."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = ilc.run(
            exploding(),
            R,
            ilc.NormOptimal(r=1e-3, method="riccati"),
            warn_initial=False,
            stop="max",
        )
    assert res.converged


def test_lifted_norm_of_a_huge_model_does_not_overflow() -> None:
    """||G|| ~ 1e84 at N = 40: the power iteration's norms must not square past 1e308."""
    from ilc.model import lifted_norm

    plant = exploding(40)
    exact = float(np.linalg.norm(plant.lifted(), 2))
    assert lifted_norm(plant) == pytest.approx(exact, rel=1e-3)


@pytest.mark.parametrize("N", [40, 70, 75])
@pytest.mark.parametrize(
    "law",
    [
        lambda: ilc.NormOptimal(),
        lambda: ilc.NormOptimal(r=1.0, method="riccati"),
        lambda: ilc.ModelInverse(),
        lambda: ilc.Gradient(),
        lambda: ilc.ModelFree(),
    ],
    ids=["NormOptimal", "NormOptimal-riccati", "ModelInverse", "Gradient", "ModelFree"],
)
def test_growing_models_run_or_raise_the_named_error(
    N: int, law: Callable[[], ilc.LearningLaw], capfd: pytest.CaptureFixture[str]
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            res = ilc.run(
                exploding(N), np.ones((N, 1)), law(), max_trials=3, warn_initial=False, stop="max"
            )
        except NonFiniteError as exc:
            assert exc.argument == "plant"
        else:
            assert np.all(np.isfinite(res.y)) and res.status in ilc.runner.STATUSES
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize(
    "law",
    [
        lambda: ilc.PDType(1e300, 1e300),
        lambda: ilc.QFilter(ilc.PType(1e300), cutoff=1.0),
        lambda: ilc.Gradient(beta=1e300),
        lambda: ilc.NormOptimal(q=1e300, r=1e-300),
        lambda: ilc.ModelInverse(),
    ],
    ids=["PDType", "QFilter", "Gradient", "NormOptimal", "ModelInverse"],
)
def test_law_updates_called_directly_overflow_quietly(law: Callable[[], ilc.LearningLaw]) -> None:
    plant = ilc.LinearPlant([[0.5]], [[1.0]], [[1.0]], 0.1, 30, discrete=True)
    r = np.ones((30, 1))
    the_law = law()
    the_law.setup(plant, r)
    e = np.full((30, 1), 1e300)
    trial = ilc.Trial(0, np.zeros((30, 1)), r - e, e, r, plant, ilc.influence_mask(plant))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        u_next = the_law.update(np.full((30, 1), 1e308), e, trial)
    assert u_next.shape == (30, 1)


@pytest.mark.parametrize(
    "law",
    [
        lambda: ilc.QFilter(ilc.PType(1e300), cutoff=1.0),
        lambda: ilc.NormOptimal(q=1e300, r=1e-300, method="lifted"),
    ],
    ids=["QFilter", "NormOptimal"],
)
def test_overflowing_update_in_a_run_is_a_divergence(law: Callable[[], ilc.LearningLaw]) -> None:
    plant = ilc.LinearPlant([[0.5]], [[1.0]], [[1.0]], 0.1, 30, discrete=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = ilc.run(
            plant, np.full((30, 1), 1e300), law(), max_trials=5, warn_initial=False, stop="max"
        )
    assert res.status == "diverged", res.reason
