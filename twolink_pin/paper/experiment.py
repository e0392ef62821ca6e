"""The whole paper experiment in one call: :func:`run_paper`, and its JSON view :func:`to_results`.

Order: the open-loop step of eq. 8, the integral-only "PID" loops, the ILC laws of
:mod:`~twolink_pin.paper.ilc_laws` on eq. 8, then the same laws on the Pinocchio
linearization of ``urdf/two_link.urdf`` at :data:`~twolink_pin.paper.plants.PINOCCHIO_Q`.
Nothing is cached between calls.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from twolink_pin.paper import constants as paper
from twolink_pin.paper import ilc_laws as paper_ilc
from twolink_pin.paper import plants
from twolink_pin.paper.ilc_laws import LawRun, Progress
from twolink_pin.paper.open_loop import (
    OpenLoopResult,
    open_loop,
    paper_bands,
    settling_hypotheses,
)
from twolink_pin.paper.pid import PidResult, integral_control
from twolink_pin.paper.plants import single_threaded_blas

#: what the paper claims for its D-type ILC (Section 3 and 4)
PAPER_ILC_CLAIM = "tracks, 'very fast'"


@dataclass
class PaperRun:
    """Everything :func:`run_paper` computed.

    Attributes:
        open_loop: eq. 8's open-loop step responses.
        hypotheses: settling times under every definition tried (see
            :func:`~twolink_pin.paper.open_loop.settling_hypotheses`).
        pid: the integral-only loops.
        ilc: law key -> run on eq. 8.
        ilc_pinocchio: law key -> run on the Pinocchio linearization (empty if skipped).
        pinocchio_ab: ``(A, B)`` of that linearization (None if skipped).
        gain: the D-type learning factor used.
        seconds: stage name -> wall time [s].
    """

    open_loop: OpenLoopResult
    hypotheses: list[dict[str, Any]]
    pid: PidResult
    ilc: dict[str, LawRun]
    ilc_pinocchio: dict[str, LawRun]
    pinocchio_ab: tuple[np.ndarray, np.ndarray] | None
    gain: float
    seconds: dict[str, float] = field(default_factory=dict)


def run_paper(
    gain: float = paper_ilc.DEFAULT_GAIN,
    dtype_max_trials: int = paper_ilc.DTYPE_MAX_TRIALS,
    pinocchio: bool = True,
    progress: Progress | None = None,
) -> PaperRun:
    """Run the paper's experiment.

    Args:
        gain: the D-type learning factor ``L`` (> 0).
        dtype_max_trials: trial cap of the Arimoto D-type run (>= 1).
        pinocchio: also run the laws on the Pinocchio linearization.
        progress: per-trial callback ``progress(label, trial, max_error)``.

    Returns:
        The :class:`PaperRun`.

    Raises:
        InputError: a gain that is not a positive finite number, or a trial cap below 1.
    """
    from twolink_pin._validation import as_int, as_scalar

    gain = as_scalar("gain", gain, low=0.0, strict=True)
    dtype_max_trials = as_int("dtype_max_trials", dtype_max_trials, minimum=1)
    with single_threaded_blas():
        return _run(gain, dtype_max_trials, pinocchio, progress)


def _run(
    gain: float, dtype_max_trials: int, pinocchio: bool, progress: Progress | None
) -> PaperRun:
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    ol = open_loop()
    hyp = settling_hypotheses(ol)
    seconds["open_loop"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    pid = integral_control()
    seconds["pid"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    runs = paper_ilc.run_laws(plants.eq8_plant(), gain, dtype_max_trials, progress)
    seconds["ilc_eq8"] = time.perf_counter() - t0
    runs_pin: dict[str, LawRun] = {}
    ab = None
    if pinocchio:
        t0 = time.perf_counter()
        ab = plants.pinocchio_matrices()
        runs_pin = paper_ilc.run_laws(
            plants.pinocchio_plant(), gain, dtype_max_trials, progress, "pinocchio "
        )
        seconds["ilc_pinocchio"] = time.perf_counter() - t0
    return PaperRun(ol, hyp, pid, runs, runs_pin, ab, gain, seconds)


def _closest(hyp: list[dict[str, Any]], link: str, target: float) -> str:
    best = min(hyp, key=lambda h: abs(float(h[f"{link}_s"]) - target))
    value = float(best[f"{link}_s"])
    other = "link2" if link == "link1" else "link1"
    return (
        f"closest {value:.2f} s ({best['channel']}, {100 * float(best['band']):g} % of "
        f"{best['relative_to']}; {other} then {float(best[f'{other}_s']):.2f} s)"
    )


def to_results(run: PaperRun) -> dict[str, Any]:
    """The nested, JSON-ready view of a :class:`PaperRun` (the content of ``results.json``).

    Keys include ``open_loop.link1.settling_time_s``, ``open_loop.link1.steady_state_error``,
    ``pid.link1.settling_time_s`` (the same for ``link2``) and, for every law,
    ``ilc.<law>.trials``, ``ilc.<law>.converged`` and ``ilc.<law>.max_error`` (one value per
    trial, the first trial being the step input); ``pid.<link>.output_at_horizon_rad`` is the
    integral loop's output at the end of one ILC trial (t = 8 s).
    """
    ol = run.open_loop
    open_loop: dict[str, Any] = {
        "definition": "unit step on torque i read on link i; settling: python-control "
        "step_info, 2 % of the final value; steady-state error |1 - y_ss|",
        "poles": [[float(p.real), float(p.imag)] for p in ol.poles],
        "dc_gain": ol.dc_gain,
        "both_torques": {},
        "settling_hypotheses": run.hypotheses,
        "closest_note": {},
    }
    for i, link in enumerate(("link1", "link2")):
        m = ol.metrics["diagonal"][i]
        open_loop[link] = {
            **m.as_dict(),
            "paper_settling_time_s": paper.OPEN_LOOP_SETTLING_TIME_S[i],
            "paper_steady_state_error": paper.OPEN_LOOP_STEADY_STATE_ERROR[i],
        }
        open_loop["both_torques"][link] = ol.metrics["both"][i].as_dict()
        open_loop["closest_note"][link] = _closest(
            run.hypotheses, link, paper.OPEN_LOOP_SETTLING_TIME_S[i]
        )
    open_loop["paper_band"] = paper_bands(ol)
    pid: dict[str, Any] = {
        "definition": "u_i = ki_i * integral(r_i - y_i); SISO: each link's own channel; "
        "settling: python-control step_info, 2 % of the final value",
        "gains_ki": list(run.pid.gains),
        "stable": run.pid.stable,
        "mimo": {},
    }
    at_horizon = int(np.argmin(np.abs(run.pid.t - paper.HORIZON_S)))
    for i, link in enumerate(("link1", "link2")):
        m = run.pid.metrics[("siso", 0.02)][i]
        pid[link] = {
            **m.as_dict(),
            "paper_settling_time_s": paper.PID_SETTLING_TIME_S[i],
            "settling_time_5pct_s": run.pid.metrics[("siso", 0.05)][i].settling_time_s,
            "mimo_settling_time_s": run.pid.metrics[("mimo", 0.02)][i].settling_time_s,
            "output_at_horizon_rad": float(run.pid.y["siso"][at_horizon, i]),
        }
        pid["mimo"][link] = run.pid.metrics[("mimo", 0.02)][i].as_dict()
        pid["mimo"][link]["settling_time_5pct_s"] = run.pid.metrics[("mimo", 0.05)][
            i
        ].settling_time_s
    ilc_eq8 = {k: r.summary() for k, r in run.ilc.items()}
    for key in ("dtype_literal", "dtype"):
        if key in ilc_eq8:
            ilc_eq8[key]["paper_claim"] = PAPER_ILC_CLAIM
    out: dict[str, Any] = {
        "paper": "Iterative Learning Control of a Two Link Robot Arm (seed paper)",
        "setup": {
            "dt_s": paper.DT_S,
            "n_samples": paper.N_SAMPLES,
            "horizon_s": paper.HORIZON_S,
            "tol": paper.TOL,
            "reference": "unit step on both links",
            "first_input": "unit step on both torques",
            "stop_rule": "max |e| < tol over the samples the input can influence (t >= 0.1 s)",
            "dtype_gain": run.gain,
        },
        "open_loop": open_loop,
        "pid": pid,
        "ilc": ilc_eq8,
        "seconds": run.seconds,
    }
    if run.pinocchio_ab is not None:
        a, b = run.pinocchio_ab
        out["pinocchio_model"] = {
            "q_rad": list(plants.PINOCCHIO_Q),
            "A": a,
            "B": b,
            "max_abs_B_minus_eq8": float(np.abs(b - paper.B).max()),
            "max_abs_A_minus_eq8": float(np.abs(a - paper.A).max()),
            "poles": [[float(p.real), float(p.imag)] for p in np.linalg.eigvals(a)],
        }
        out["ilc_pinocchio"] = {k: r.summary() for k, r in run.ilc_pinocchio.items()}
    return out
