"""One contract test per protocol, run against every implementation (issue 17; as crocoddyl's
abstract test cases do): each ``*_CASES`` list names the implementations, each test states a
property every one of them must have. A new plant, law or arm-like type joins by a line in its
list."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ilc
from twolink_pin import Arm, ArmPlant, PDFeedback
from twolink_pin.experiments.experiment import ShiftedPlant, linear_loop
from twolink_pin.model.arm_like import arm_parts

N, DT = 40, 0.002


def _lti() -> ilc.LinearPlant:
    a = np.array([[1.0, DT], [-0.2 * DT, 1.0 - 0.5 * DT]])
    return ilc.LinearPlant(a, np.array([[0.0], [DT]]), np.array([[1.0, 0.0]]), DT, N)


def _arm_plant() -> ArmPlant:
    ref = np.tile([-np.pi / 2, 0.0], (N + 1, 1))
    return ArmPlant(Arm.paper(), DT, N, feedback=PDFeedback([50, 20], [5, 2]), reference=ref)


def _shifted() -> ShiftedPlant:
    arm = Arm.paper()
    loop = linear_loop(arm, np.array([-np.pi / 2, 0.0]), np.zeros((2, 4)), DT, N)
    return ShiftedPlant(loop, np.zeros((N, 2)))


#: every ilc.Plant: (name, factory) — deterministic ones (same input, same output)
PLANT_CASES: list[tuple[str, Callable[[], Any]]] = [
    ("LinearPlant", _lti),
    ("NoisyPlant(sigma=0)", lambda: ilc.NoisyPlant(_lti(), 0.0, seed=1)),
    ("ArmPlant", _arm_plant),
    ("ShiftedPlant", _shifted),
]


@pytest.mark.parametrize(("name", "make"), PLANT_CASES, ids=[c[0] for c in PLANT_CASES])
def test_every_plant_keeps_the_plant_contract(name: str, make: Callable[[], Any]) -> None:
    plant = make()
    assert isinstance(plant, ilc.Plant), name
    n, m, p = int(plant.n_samples), int(plant.n_inputs), int(plant.n_outputs)
    assert n == N and m >= 1 and p >= 1 and float(plant.dt) == pytest.approx(DT)
    rng = np.random.default_rng(17)
    u = 1e-2 * rng.standard_normal((n, m))
    y = np.asarray(plant.simulate(u))
    assert y.shape == (n, p) and np.all(np.isfinite(y))
    np.testing.assert_allclose(plant.simulate(u), y, rtol=0, atol=1e-12)  # a trial repeats
    assert ilc.influence_mask(plant).shape == (n, p)


def _law_plant() -> ilc.LinearPlant:
    return _lti()


#: every ilc.LearningLaw on an LTI plant: (name, factory)
LAW_CASES: list[tuple[str, Callable[[], ilc.LearningLaw]]] = [
    ("PType", lambda: ilc.PType(0.5)),
    ("DType", lambda: ilc.DType(0.5)),
    ("PDType", lambda: ilc.PDType(kp=0.5, kd=0.1)),
    ("QFilter(PType)", lambda: ilc.QFilter(ilc.PType(0.5), cutoff=10.0)),
    ("NormOptimal", lambda: ilc.NormOptimal(r=1e-3)),
    ("Gradient", lambda: ilc.Gradient()),
    ("ModelInverse", lambda: ilc.ModelInverse(beta=0.5)),
    ("ModelFree", lambda: ilc.ModelFree()),
    ("DecreasingGain(PType)", lambda: ilc.DecreasingGain(ilc.PType(0.5), 1.0, 1.0)),
    ("TrialAveraging(PType)", lambda: ilc.TrialAveraging(ilc.PType(0.5), 2)),
    ("ConstrainedNormOptimal", lambda: ilc.ConstrainedNormOptimal(r=1e-3, u_max=10.0)),
]


@pytest.mark.parametrize(("name", "make"), LAW_CASES, ids=[c[0] for c in LAW_CASES])
def test_every_law_keeps_the_law_contract(name: str, make: Callable[[], ilc.LearningLaw]) -> None:
    law = make()
    plant = _law_plant()
    u = np.zeros((N, 1))
    with pytest.raises(ilc.NotSetUpError, match="setup"):
        law.update(u, np.zeros((N, 1)), None)  # type: ignore[arg-type]
    reference = np.sin(np.linspace(0.0, np.pi, N))[:, None] * 0.1
    result = ilc.run(plant, reference, law, max_trials=4, tol=1e-12, warn_initial=False, stop="max")
    assert result.u.shape == (result.n_trials, N, 1) and np.all(np.isfinite(result.u))
    assert result.rms_error[-1] < result.rms_error[0], name  # it learns on an easy plant


def test_the_model_based_laws_keep_the_law_contract_on_the_arm() -> None:
    from twolink_pin import ModelBasedILC
    from twolink_pin.learning.constrained import ConstrainedModelBasedILC

    for law in (ModelBasedILC(Arm.paper()), ConstrainedModelBasedILC(Arm.paper(), u_max=20.0)):
        plant = _arm_plant()
        target = np.tile([-np.pi / 2 + 0.05, 0.05], (N, 1))
        with pytest.raises(ilc.NotSetUpError, match="setup"):
            law.update(np.zeros((N, 2)), np.zeros((N, 2)), None)  # type: ignore[arg-type]
        result = ilc.run(
            plant, target, law, max_trials=3, tol=1e-12, warn_initial=False, stop="max"
        )
        assert np.all(np.isfinite(result.u)) and result.rms_error[-1] < result.rms_error[0]


class _Bare:
    """An arm-like object that is no Arm: a Pinocchio model and its damping."""

    def __init__(self, model: Any, damping: Any) -> None:
        self.model, self.damping = model, np.asarray(damping, dtype=float)


#: every arm-like object the dynamics take (model.arm_like.ArmLike): (name, factory)
ARM_CASES: list[tuple[str, Callable[[], Any]]] = [
    ("Arm", Arm.paper),
    ("pinocchio.Model", lambda: Arm.paper().model),
    ("an object with model and damping", lambda: _Bare(Arm.paper().model, [0.1, 0.2])),
]


@pytest.mark.parametrize(("name", "make"), ARM_CASES, ids=[c[0] for c in ARM_CASES])
def test_every_arm_like_gives_a_model_and_its_damping(name: str, make: Callable[[], Any]) -> None:
    model, damping = arm_parts(make())
    assert damping.shape == (model.nv,) and np.all(damping >= 0), name
    plant = ArmPlant(make(), DT, N, q0=[-np.pi / 2, 0.0])  # the dynamics take every one
    y = plant.simulate(np.zeros((N, model.nv)))
    np.testing.assert_allclose(y, np.tile([-np.pi / 2, 0.0], (N, 1)), atol=1e-9)  # at rest
