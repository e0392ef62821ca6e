"""Identification of an arm's parameters from its own trials (payload, links, friction,
armature, or all base parameters), physically consistent, with standard errors and an
excitation check.

    >>> from twolink_pin.identification import identify, TrialData  # doctest: +SKIP
    >>> result = identify(model_arm, [sim_result], "payload@tool0")  # doctest: +SKIP
    >>> result.estimate("payload@tool0.m")                           # doctest: +SKIP

See ``docs/identification.md``.
"""

from __future__ import annotations

from twolink_pin.identification.base_parameters import BaseParameters
from twolink_pin.identification.excitation import Excitation
from twolink_pin.identification.identify import identify
from twolink_pin.identification.result import Identification
from twolink_pin.identification.trials import TrialData

__all__ = ["BaseParameters", "Excitation", "Identification", "TrialData", "identify"]
