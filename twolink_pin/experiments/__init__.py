"""Experiments on an arm: one set-up from its parameters, and the studies made of many.

- :mod:`~twolink_pin.experiments.setup`: :class:`ILCSetup`, one experiment from its parameters.
- :mod:`~twolink_pin.experiments.law_spec`: :class:`LawSpec`, a learning law by name.
- :mod:`~twolink_pin.experiments.reference_file`: a reference from a waypoint or trajectory file.
- :mod:`~twolink_pin.experiments.memory_budget`: the memory a run needs, and the budget.
- :mod:`~twolink_pin.experiments.size_check`: runs and sweeps refused when they cannot fit.
- :mod:`~twolink_pin.experiments.sweeps`: :func:`sweep` over parameter samples, on any executor.
- :mod:`~twolink_pin.experiments.sweep_report`: the sweep's summary, table and plot.
- :mod:`~twolink_pin.experiments.sweep_journal`: the sweep's journal, what makes it resumable.
- :mod:`~twolink_pin.experiments.sweep_outputs`: the sweep's files, written as one consistent set.
- :mod:`~twolink_pin.experiments.sweep_pool`: the process pool whose workers die with the sweep.
- :mod:`~twolink_pin.experiments.dask_executor`: sweeps on a Dask cluster (optional extra).
- :mod:`~twolink_pin.experiments.robustness`: the robustness study (laws x effects x seeds).
- :mod:`~twolink_pin.experiments.robustness_report`: its outcomes, summary and files.
"""
