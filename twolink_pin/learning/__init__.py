"""Learning on the arm: the arm as an :class:`ilc.Plant`, its LTV model and the laws on it.

- :mod:`~twolink_pin.learning.arm_plant`: :class:`ArmPlant`, the nonlinear arm as an ILC plant.
- :mod:`~twolink_pin.learning.ltv`: the LTV linearization of a trial (:class:`LTVModel`).
- :mod:`~twolink_pin.learning.ltv_actuator`: the actuator lag and delay in the LTV model.
- :mod:`~twolink_pin.learning.model_based`: :class:`ModelBasedILC` on a model arm.
- :mod:`~twolink_pin.learning.constrained`: the model-based law under input limits.
- :mod:`~twolink_pin.learning.adaptive`, :mod:`~twolink_pin.learning.adaptive_step`: the model
  arm re-identified from the trials, and the update it predicts.
- :mod:`~twolink_pin.learning.feedback_design`: the PD loop designed from ``M(q)`` and its
  sampled-loop check.

The experiment around a law (set-up, law names, reference files, sweeps, robustness) lives in
:mod:`twolink_pin.experiments`; naming, loading and editing robots in :mod:`twolink_pin.model`.
"""
