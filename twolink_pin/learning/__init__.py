"""Learning on the arm: the arm as an :class:`ilc.Plant`, its LTV model, the model-based law,
the experiment set-up and sweeps.

- :mod:`~twolink_pin.learning.arm_plant`: :class:`ArmPlant`, the nonlinear arm as an ILC plant.
- :mod:`~twolink_pin.learning.ltv`: the LTV linearization of a trial (:class:`LTVModel`).
- :mod:`~twolink_pin.learning.model_based`: :class:`ModelBasedILC` on a model arm.
- :mod:`~twolink_pin.learning.setup`: :class:`ILCSetup`, one experiment from its parameters.
- :mod:`~twolink_pin.learning.law_spec`: :class:`LawSpec`, a learning law by name.
- :mod:`~twolink_pin.learning.robot_spec`: naming and loading a robot (paper arm, example-robot-data
  name, URDF path; locked joints) and its default move.
- :mod:`~twolink_pin.learning.edit_spec`: parameter edits of an arm as ``{key: number}`` data.
- :mod:`~twolink_pin.learning.feedback_design`: the PD loop designed from ``M(q)`` and its
  sampled-loop check.
- :mod:`~twolink_pin.learning.reference_file`: a reference from a waypoint or trajectory file.
- :mod:`~twolink_pin.learning.sweeps`: :func:`sweep` over parameter samples, on any executor.
- :mod:`~twolink_pin.learning.sweep_report`: the sweep's summary, table and plot.
- :mod:`~twolink_pin.learning.sweep_journal`: the sweep's journal, what makes it resumable.
- :mod:`~twolink_pin.learning.sweep_outputs`: the sweep's files, written as one consistent set.
- :mod:`~twolink_pin.learning.sweep_pool`: the process pool whose workers die with the sweep.
- :mod:`~twolink_pin.learning.memory_budget`: the memory a run needs, and the budget.
- :mod:`~twolink_pin.learning.size_check`: runs and sweeps refused when they cannot fit.
"""
