"""twolink-ilc's robot side: arms on Pinocchio, their simulation, and ILC experiments on them.

Public names load on first use (``twolink_pin.Arm`` imports the arm module then), so that
``import twolink_pin`` stays cheap and optional heavy libraries (matplotlib, python-control,
meshcat, numba) load only when a feature needs them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: public name -> module that defines it
_LAZY: dict[str, str] = {
    # arm model
    "Arm": "twolink_pin.model.arm",
    "bundled_urdf_path": "twolink_pin.model.resources",
    "example_robot_urdf": "twolink_pin.model.example_robots",
    # exceptions
    "TwoLinkError": "twolink_pin.exceptions",
    "ModelError": "twolink_pin.exceptions",
    "InputError": "twolink_pin.exceptions",
    "FrameNotFound": "twolink_pin.exceptions",
    "SimulationError": "twolink_pin.exceptions",
    "ExecutorLost": "twolink_pin.exceptions",
    "ViewerError": "twolink_pin.exceptions",
    "TwoLinkWarning": "twolink_pin.exceptions",
    "ModelWarning": "twolink_pin.exceptions",
    "VisualGeometryWarning": "twolink_pin.exceptions",
    "UncommittedTrialWarning": "twolink_pin.exceptions",
    "TrialLogError": "twolink_pin.exceptions",
    "IdentificationWarning": "twolink_pin.exceptions",
    "SessionStoreError": "twolink_pin.exceptions",
    "SessionLockedError": "twolink_pin.exceptions",
    "RobotError": "twolink_pin.exceptions",
    "TrialAborted": "twolink_pin.exceptions",
    "ReferenceWarning": "twolink_pin.exceptions",
    # simulation (numba loads on the first rollout)
    "simulate": "twolink_pin.sim.rollout",
    "SimResult": "twolink_pin.sim.rollout",
    "PDFeedback": "twolink_pin.sim.rollout",
    "Noise": "twolink_pin.sim.rollout",
    "RolloutOptions": "twolink_pin.sim.options",
    "TorqueLimit": "twolink_pin.sim.options",
    "ActuatorLag": "twolink_pin.sim.effects",
    "Effects": "twolink_pin.sim.effects",
    "Friction": "twolink_pin.sim.effects",
    "InitialStateVariation": "twolink_pin.sim.effects",
    "JointElasticity": "twolink_pin.sim.effects",
    "LoadDisturbance": "twolink_pin.sim.effects",
    "Quantization": "twolink_pin.sim.effects",
    "TorqueRateLimit": "twolink_pin.sim.effects",
    "simulate_batch": "twolink_pin.sim.batch",
    "ArmPlant": "twolink_pin.learning.arm_plant",
    "Reference": "twolink_pin.sim.references",
    "step_reference": "twolink_pin.sim.references",
    "quintic_reference": "twolink_pin.sim.references",
    "array_reference": "twolink_pin.sim.references",
    # meshcat playback (imports meshcat on first use)
    "Replay": "twolink_pin.viewer.playback",
    "LiveViewer": "twolink_pin.viewer.live",
    # nonlinear ILC: LTV linearisation, model-based law, experiments, sweeps
    "LTVModel": "twolink_pin.learning.ltv",
    "linearize_trial": "twolink_pin.learning.ltv",
    "ModelBasedILC": "twolink_pin.learning.model_based",
    "ltv_norm_optimal_step": "twolink_pin.learning.model_based",
    "ILCSetup": "twolink_pin.experiments.setup",
    "Experiment": "twolink_pin.experiments.experiment",
    "LawSpec": "twolink_pin.experiments.setup",
    "SweepResult": "twolink_pin.experiments.sweeps",
    "sweep": "twolink_pin.experiments.sweeps",
    # identification from trials
    "identify": "twolink_pin.identification.identify",
    "Identification": "twolink_pin.identification.result",
    "TrialData": "twolink_pin.identification.trials",
    # learning on the real robot, one recorded trial at a time
    "LearningSession": "twolink_pin.session.learning_session",
}

#: submodules reachable as attributes (``twolink_pin.paper.A``): name -> module
_SUBMODULES: dict[str, str] = {
    "paper": "twolink_pin.paper",
    "closed_form": "twolink_pin.model.closed_form",
    "urdf_template": "twolink_pin.model.urdf_template",
    "exceptions": "twolink_pin.exceptions",
}

#: written out (not computed) so that linters and IDEs see the public names;
#: tests/test_imports.py checks that it matches _LAZY and _SUBMODULES
__all__ = [
    "ActuatorLag",
    "Arm",
    "ArmPlant",
    "Effects",
    "ExecutorLost",
    "Experiment",
    "FrameNotFound",
    "Friction",
    "ILCSetup",
    "Identification",
    "IdentificationWarning",
    "InitialStateVariation",
    "InputError",
    "JointElasticity",
    "LTVModel",
    "LawSpec",
    "LearningSession",
    "LiveViewer",
    "LoadDisturbance",
    "ModelBasedILC",
    "ModelError",
    "ModelWarning",
    "Noise",
    "PDFeedback",
    "Quantization",
    "Reference",
    "ReferenceWarning",
    "Replay",
    "RobotError",
    "RolloutOptions",
    "SessionLockedError",
    "SessionStoreError",
    "SimResult",
    "SimulationError",
    "SweepResult",
    "TorqueLimit",
    "TorqueRateLimit",
    "TrialAborted",
    "TrialData",
    "TrialLogError",
    "TwoLinkError",
    "TwoLinkWarning",
    "UncommittedTrialWarning",
    "ViewerError",
    "VisualGeometryWarning",
    "__version__",
    "array_reference",
    "bundled_urdf_path",
    "closed_form",
    "example_robot_urdf",
    "exceptions",
    "identify",
    "linearize_trial",
    "ltv_norm_optimal_step",
    "paper",
    "quintic_reference",
    "simulate",
    "simulate_batch",
    "step_reference",
    "sweep",
    "urdf_template",
]

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin import exceptions, paper
    from twolink_pin.exceptions import (
        ExecutorLost,
        FrameNotFound,
        IdentificationWarning,
        InputError,
        ModelError,
        ModelWarning,
        ReferenceWarning,
        RobotError,
        SessionLockedError,
        SessionStoreError,
        SimulationError,
        TrialAborted,
        TrialLogError,
        TwoLinkError,
        TwoLinkWarning,
        UncommittedTrialWarning,
        ViewerError,
        VisualGeometryWarning,
    )
    from twolink_pin.experiments.experiment import Experiment
    from twolink_pin.experiments.setup import ILCSetup, LawSpec
    from twolink_pin.experiments.sweeps import SweepResult, sweep
    from twolink_pin.identification.identify import identify
    from twolink_pin.identification.result import Identification
    from twolink_pin.identification.trials import TrialData
    from twolink_pin.learning.arm_plant import ArmPlant
    from twolink_pin.learning.ltv import LTVModel, linearize_trial
    from twolink_pin.learning.model_based import ModelBasedILC, ltv_norm_optimal_step
    from twolink_pin.model import closed_form, urdf_template
    from twolink_pin.model.arm import Arm
    from twolink_pin.model.example_robots import example_robot_urdf
    from twolink_pin.model.resources import bundled_urdf_path
    from twolink_pin.session.learning_session import LearningSession
    from twolink_pin.sim.batch import simulate_batch
    from twolink_pin.sim.effects import (
        ActuatorLag,
        Effects,
        Friction,
        InitialStateVariation,
        JointElasticity,
        LoadDisturbance,
        Quantization,
        TorqueRateLimit,
    )
    from twolink_pin.sim.options import RolloutOptions, TorqueLimit
    from twolink_pin.sim.references import (
        Reference,
        array_reference,
        quintic_reference,
        step_reference,
    )
    from twolink_pin.sim.rollout import Noise, PDFeedback, SimResult, simulate
    from twolink_pin.viewer.live import LiveViewer
    from twolink_pin.viewer.playback import Replay


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(_SUBMODULES[name])
    else:
        raise AttributeError(f"module 'twolink_pin' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
