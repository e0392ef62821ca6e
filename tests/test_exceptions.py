"""twolink_pin's exceptions and warnings: all in ``twolink_pin.exceptions``, one warning base,
and an ``.argument`` on every error a representative set of robot-side calls raises."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import twolink_pin
from twolink_pin import exceptions
from twolink_pin.exceptions import (
    FrameNotFound,
    InputError,
    ModelError,
    ModelWarning,
    ReferenceWarning,
    SimulationError,
    TwoLinkError,
    TwoLinkWarning,
    ViewerError,
    VisualGeometryWarning,
)

ARM = twolink_pin.Arm.paper()
URDF = twolink_pin.bundled_urdf_path().read_text()


def test_every_exception_and_warning_lives_in_exceptions() -> None:
    from twolink_pin import viewer
    from twolink_pin.sim import references
    from twolink_pin.viewer import live

    assert viewer.ViewerError is live.ViewerError is twolink_pin.ViewerError is ViewerError
    assert references.ReferenceWarning is twolink_pin.ReferenceWarning is ReferenceWarning
    defined = [
        v for v in vars(exceptions).values() if isinstance(v, type) and issubclass(v, BaseException)
    ]
    assert all(c.__module__ == "twolink_pin.exceptions" for c in defined)
    assert all(getattr(twolink_pin, c.__name__) is c for c in defined)  # all exported


def test_every_warning_shares_the_base() -> None:
    warning_types = [
        v for v in vars(exceptions).values() if isinstance(v, type) and issubclass(v, Warning)
    ]
    assert {ModelWarning, ReferenceWarning, VisualGeometryWarning, TwoLinkWarning} <= set(
        warning_types
    )
    for cls in warning_types:
        assert issubclass(cls, TwoLinkWarning) and issubclass(cls, UserWarning)
        assert issubclass(cls, TwoLinkError)  # as an error (-W error) it is the package's


def test_every_error_has_an_argument_attribute() -> None:
    assert InputError("x: bad", "x").argument == "x"
    assert ModelError("joint 'j': bad", "j").argument == "j"
    assert ModelError("damping: bad", argument="damping").element is None
    assert FrameNotFound("tip", ["a"]).argument == "frame"
    assert SimulationError("diverged", 3).argument is None
    assert SimulationError("diverged", 3, argument="max_speed").argument == "max_speed"
    assert ViewerError("closed").argument is None


def test_a_visual_model_that_cannot_load_warns_with_its_type() -> None:
    text = URDF.replace('<box size="0.06 0.06 0.06"/>', '<box size="0.06 0.06"/>')
    arm = twolink_pin.Arm.from_urdf(text)
    with pytest.warns(VisualGeometryWarning, match=r"visual geometry not loaded: link "):
        assert arm.visual_model is None


def _reference_start_warning() -> None:
    ref = twolink_pin.step_reference([0.5, 0.5], N=5, dt=0.01)
    twolink_pin.simulate(ARM, np.zeros((5, 2)), 0.01, q0=[0.5, 0.5], reference=ref)


def test_a_reference_away_from_q0_warns_with_the_base() -> None:
    with pytest.warns(TwoLinkWarning, match="reference: starts"):
        _reference_start_warning()
    with warnings.catch_warnings():
        warnings.simplefilter("error", TwoLinkWarning)
        with pytest.raises(TwoLinkError):
            _reference_start_warning()


def _ilc_setup(**kwargs: Any) -> Any:
    from twolink_pin.experiments.setup import ILCSetup

    return ILCSetup(**kwargs)


def _law_spec(**kwargs: Any) -> Any:
    from twolink_pin.experiments.setup import LawSpec

    return LawSpec(**kwargs)


def _model_based(**kwargs: Any) -> Any:
    from twolink_pin.learning.model_based import ModelBasedILC

    return ModelBasedILC(ARM, **kwargs)


def _linearize(**kwargs: Any) -> Any:
    from twolink_pin.learning.ltv import linearize_trial

    z = np.zeros((3, 2))
    return linearize_trial(ARM, z, z, z, 0.01, **kwargs)


def _sample_arms(**kwargs: Any) -> Any:
    from twolink_pin.experiments.sweeps import sample_arms

    return sample_arms({"m1": (1.0, 1.1)}, **kwargs)


def _replay_html(trial: Any) -> Any:
    from twolink_pin.viewer import Replay

    return Replay(ARM, np.zeros((2, 4, 2)), 0.01).html(trial=trial)


def _paper_run(**kwargs: Any) -> Any:
    from twolink_pin.paper.experiment import run_paper

    return run_paper(**kwargs)


CASES: list[tuple[str, Callable[[], Any], type[Exception], str]] = [
    # the arm model
    ("m1 <= 0", lambda: twolink_pin.Arm.from_params(m1=0.0), ModelError, "m1"),
    ("damping count", lambda: twolink_pin.Arm.from_params(damping=(1.0,)), ModelError, "damping"),
    (
        "damping < 0",
        lambda: twolink_pin.Arm.from_urdf(URDF, damping=[-1, 0]),
        ModelError,
        "damping",
    ),
    ("g", lambda: twolink_pin.Arm.from_urdf(URDF, g=float("nan")), ModelError, "g"),
    ("empty source", lambda: twolink_pin.Arm.from_urdf(" "), ModelError, "source"),
    ("missing file", lambda: twolink_pin.Arm.from_urdf("/no/such.urdf"), ModelError, "source"),
    (
        "locked joint",
        lambda: twolink_pin.Arm.from_urdf(URDF, locked_joints=[3]),
        ModelError,
        "locked_joints",
    ),
    (
        "negative mass",
        lambda: twolink_pin.Arm.from_urdf(
            URDF.replace('<mass value="1"/>', '<mass value="-1"/>', 1)
        ),
        ModelError,
        "link1",
    ),
    ("bundled", lambda: twolink_pin.bundled_urdf_path("nope.urdf"), ModelError, "name"),
    ("frame", lambda: ARM.frame_id("nope"), FrameNotFound, "frame"),
    ("q shape", lambda: ARM.gravity([0.0, 0.0, 0.0]), InputError, "q"),
    ("v finite", lambda: ARM.forward_dynamics([0, 0], [np.nan, 0], [0, 0]), InputError, "v"),
    # simulation
    (
        "seed",
        lambda: twolink_pin.simulate(ARM, np.zeros((3, 2)), 0.01, seed=-1),
        InputError,
        "seed",
    ),
    ("dt", lambda: twolink_pin.simulate(ARM, np.zeros((3, 2)), -0.01), InputError, "dt"),
    # learning
    ("law", lambda: _law_spec(name="magic"), InputError, "law"),
    ("plant", lambda: _ilc_setup(plant="quantum"), InputError, "plant"),
    ("trials", lambda: _ilc_setup(trials=0), InputError, "trials"),
    ("method", lambda: _model_based(method="dense"), InputError, "method"),
    ("r_weight", lambda: _model_based(r_weight=0.0), InputError, "r_weight"),
    ("q_weight", lambda: _model_based(q_weight=[1.0, -1.0]), InputError, "q_weight"),
    ("substeps", lambda: _linearize(substeps=0), InputError, "substeps"),
    ("feedback_mode", lambda: _linearize(feedback_mode="held"), InputError, "feedback_mode"),
    ("samples", lambda: _sample_arms(samples=True), InputError, "samples"),
    (
        "sweep seed",
        lambda: _sample_arms(samples=2, seed=np.random.default_rng(0)),
        InputError,
        "seed",
    ),
    # paper, viewer
    ("dtype_max_trials", lambda: _paper_run(dtype_max_trials=0), InputError, "dtype_max_trials"),
    ("trial index", lambda: _replay_html(5), InputError, "trial"),
]


@pytest.mark.parametrize(("call", "error", "argument"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])  # fmt: skip
def test_robot_side_errors_carry_the_argument(
    call: Callable[[], Any], error: type[Exception], argument: str
) -> None:
    with pytest.raises(error) as info:
        call()
    assert isinstance(info.value, TwoLinkError)
    assert info.value.argument == argument
