"""Checks of the law options of ``twolink-ilc run`` and ``sweep`` (``--lead``, ``--q-order``,
``--gain``, ``--kp``, ``--kd``) against the experiment, before anything runs.

Each raises :class:`~twolink_pin.exceptions.InputError` naming the flag in one line: a lead of
``N`` samples or more (the error it reads lies past the trial's end, so nothing is learned), a
Q-filter order the filter cannot be built with at ``--q-cutoff`` and ``--dt`` (checked on the
filter the law will use: it must pass a constant unchanged), or a learning gain that
overflows once scaled by the feedback gains.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from twolink_pin.cli._common import check_count
from twolink_pin.exceptions import InputError

__all__ = ["MAX_Q_ORDER", "check_law_options", "q_filter_error"]

#: largest ``--q-order`` tried at all (the Butterworth design in transfer-function form loses
#: its precision long before: order 5 at 2 Hz and 1 kHz already passes a constant at 0.25)
MAX_Q_ORDER = 20
#: the Q-filter must pass a constant to within this (its DC gain is 1 by design)
DC_TOLERANCE = 1e-3
#: laws that take a lead, a Q-filter and gains relative to the feedback
FILTERED_LAWS = ("p", "d", "pd")


def q_filter_error(order: int, cutoff: float, dt: float, n_samples: int) -> str | None:
    """Why the Q-filter of ``order`` at ``cutoff`` [Hz] and ``dt`` [s] over ``n_samples``
    cannot be used, or ``None`` if it can.

    The check runs :class:`ilc.QFilter` itself on a constant: what the law would do.
    """
    import ilc

    plant = ilc.LinearPlant([[0.0]], [[1.0]], [[1.0]], dt=dt, N=n_samples, discrete=True)
    q = ilc.QFilter(ilc.PType(1.0), cutoff=cutoff, order=order)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            q.setup(plant, np.zeros((n_samples, 1)))
            with np.errstate(all="ignore"):
                out = q.filter(np.ones((n_samples, 1)))
    except (ilc.ILCError, ValueError) as exc:
        return str(exc)
    worst = float(np.max(np.abs(out - 1.0))) if np.all(np.isfinite(out)) else np.inf
    if worst > DC_TOLERANCE:
        return f"it is numerically broken: it passes a constant 1 as {1 - worst:.3g} at worst"
    return None


def _check_q_order(order: int, cutoff: float, dt: float, n_samples: int) -> None:
    if order > MAX_Q_ORDER:
        why: str | None = f"orders above {MAX_Q_ORDER} are not tried"
    else:
        why = q_filter_error(order, cutoff, dt, n_samples)
    if why is None:
        return
    top = min(order - 1, MAX_Q_ORDER)
    usable = next(
        (k for k in range(top, 0, -1) if q_filter_error(k, cutoff, dt, n_samples) is None), None
    )
    hint = f"expected at most {usable} here" if usable else "no order works here"
    raise InputError(
        f"--q-order: an order-{order} Q-filter at --q-cutoff {cutoff:g} Hz and --dt {dt:g} s "
        f"over {n_samples} samples cannot be used ({why}); {hint}, or --q-cutoff 0 for none",
        "--q-order",
    )


def _check_gains(setup: Any, gains: Any, laws: Sequence[str]) -> None:
    spec = setup.law
    kp_fb, kd_fb = gains
    from twolink_pin.experiments.law_spec import DEFAULT_GAINS

    for name in laws:
        gain = DEFAULT_GAINS.get(name, 1.0) if spec.gain is None else spec.gain
        scaled = []
        if name in ("p", "pd") and spec.kp is None:
            scaled.append(("kp", kp_fb))
        if name in ("d", "pd") and spec.kd is None:
            scaled.append(("kd", kd_fb))
        for what, fb in scaled:
            with np.errstate(over="ignore", invalid="ignore"):
                learning = gain * np.asarray(fb, dtype=float)
            if not np.all(np.isfinite(learning)):
                top = float(np.max(np.abs(fb)))
                raise InputError(
                    f"--gain: {gain:g} times the feedback gains ({what} up to {top:g}) overflows "
                    f"for law {name!r}; expected a gain below {np.finfo(float).max / top:.3g}",
                    "--gain",
                )


def check_law_options(setup: Any, gains: Any, laws: Sequence[str]) -> None:
    """Check ``--lead``, ``--q-order`` and ``--gain`` of ``setup.law`` for the laws ``laws``.

    Args:
        setup: the :class:`~twolink_pin.experiments.setup.ILCSetup` (its ``law`` holds the
            options; its ``n_samples`` and ``dt`` the grid).
        gains: the PD feedback gains ``(kp, kd)`` (they scale ``--gain``).
        laws: the law names that will run.

    Raises:
        InputError: the first bad option, named by its flag.
    """
    spec = setup.law
    check_count("--q-order", spec.q_order)
    check_count("--lead", spec.lead, low=0)
    used = [name for name in laws if name in FILTERED_LAWS]
    if not used:
        return
    n = setup.n_samples
    if spec.lead >= n:
        raise InputError(
            f"--lead: expected fewer samples than a trial's N = {n} (--horizon {setup.horizon:g}"
            f" s / --dt {setup.dt:g} s), got {spec.lead}: the error it reads lies past the "
            "trial's end, so nothing would be learned",
            "--lead",
        )
    if spec.q_cutoff > 0:
        _check_q_order(spec.q_order, spec.q_cutoff, setup.dt, n)
    _check_gains(setup, gains, used)
