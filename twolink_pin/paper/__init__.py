"""The seed paper: its constants (``twolink_pin.paper.A`` is eq. 8's A, verbatim), its model
report, and its experiment piece by piece behind ``twolink-ilc paper``.

- :mod:`~twolink_pin.paper.constants`: the paper's numbers verbatim, re-exported here.
- :mod:`~twolink_pin.paper.model_report`: eq. 8 against the Pinocchio linearization of eq. 3.

- :mod:`~twolink_pin.paper.step_metrics`: settling time and friends under several definitions.
- :mod:`~twolink_pin.paper.open_loop`: the open-loop step response of eq. 8.
- :mod:`~twolink_pin.paper.pid`: the integral-only "PID" baseline.
- :mod:`~twolink_pin.paper.plants`: eq. 8 and the Pinocchio linearization as ILC plants.
- :mod:`~twolink_pin.paper.ilc_laws`: the D-type ILC of the pseudocode, and the laws that
  reach the paper's claim, on eq. 8 and on the Pinocchio linearization of the bundled URDF.
- :mod:`~twolink_pin.paper.dtype_gain`: the analysis behind the D-type's default gain.
- :mod:`~twolink_pin.paper.experiment`: all of it in one call, and its JSON view.
- :mod:`~twolink_pin.paper.report`: the side-by-side table and ``results.json``.
- :mod:`~twolink_pin.paper.figures`: the PNG figures (matplotlib, imported lazily).

Nothing heavy is imported here: each module imports python-control, matplotlib or Pinocchio
inside the functions that need them.
"""

from __future__ import annotations

from twolink_pin.paper.constants import (
    DT_S,
    HORIZON_S,
    L1,
    L2,
    M1,
    M2,
    N_SAMPLES,
    OPEN_LOOP_SETTLING_TIME_S,
    OPEN_LOOP_STEADY_STATE_ERROR,
    PID_GAINS,
    PID_SETTLING_TIME_S,
    TOL,
    A,
    B,
    C,
    D,
    G,
    params,
    state_space,
    time_grid,
)

__all__ = [
    "DT_S",
    "HORIZON_S",
    "L1",
    "L2",
    "M1",
    "M2",
    "N_SAMPLES",
    "OPEN_LOOP_SETTLING_TIME_S",
    "OPEN_LOOP_STEADY_STATE_ERROR",
    "PID_GAINS",
    "PID_SETTLING_TIME_S",
    "TOL",
    "A",
    "B",
    "C",
    "D",
    "G",
    "params",
    "state_space",
    "time_grid",
]
