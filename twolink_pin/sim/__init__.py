"""Rolling the nonlinear arm.

- :mod:`~twolink_pin.sim.records`: the rollout's data records (:class:`PDFeedback`,
  :class:`Noise`, :class:`SimResult`) and their checks.
- :mod:`~twolink_pin.sim.options`: :class:`RolloutOptions` (torque limit, noise, sub-steps,
  speed guard, path, strictness) and :class:`TorqueLimit`, shared by every entry point.
- :mod:`~twolink_pin.sim.effects`: :class:`Effects` of the true arm (friction, actuator lag,
  delay, encoder quantization, torque-rate limit, initial-state and load variation), a part of
  the options; :mod:`~twolink_pin.sim.effect_inputs` turns them into kernel inputs.
- :mod:`~twolink_pin.sim.rollout`: :func:`simulate`, one rollout.
- :mod:`~twolink_pin.sim.batch`: :func:`simulate_batch`, B rollouts in lock-step.
- :mod:`~twolink_pin.sim.prepare`: arguments to kernel-ready arrays, and the kernel call.
- :mod:`~twolink_pin.sim.references`: joint references (step, quintic, arrays).
- :mod:`~twolink_pin.sim._kernels`: the compiled (numba) and the pure-Pinocchio RK4 kernels, and
  their packed inputs (:mod:`~twolink_pin.sim._kernels.inputs`).
"""
