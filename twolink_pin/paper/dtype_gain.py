"""Why the D-type's default learning factor is 0.1: :func:`gain_table` and
:func:`largest_gain_without_blowup`.

For the Arimoto D-type on eq. 8, every gain in (0, 0.385) has a spectral radius below 1 (so it
converges, eventually) and none has an error-map 2-norm below 1 (so none converges
monotonically); the trial count falls roughly as 1/L while the transient grows explosively
above L ~ 0.12. :data:`~twolink_pin.paper.ilc_laws.DEFAULT_GAIN` is the largest gain of
the grid without that blow-up.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from twolink_pin.paper import constants as paper
from twolink_pin.paper.ilc_laws import GAIN_GRID, reference_and_first_input
from twolink_pin.paper.plants import eq8_plant, single_threaded_blas

if TYPE_CHECKING:  # pragma: no cover
    import ilc


def gain_table(
    plant: ilc.LinearPlant | None = None,
    gains: tuple[float, ...] = GAIN_GRID,
    max_trials: int = 20000,
) -> list[dict[str, Any]]:
    """The Arimoto D-type's analysis and its run over a grid of learning factors.

    This is what :data:`DEFAULT_GAIN` rests on: the largest gain of the grid whose worst trial
    stays within 1.5 times the first trial's error (beyond it the strongly non-normal error map
    amplifies the error by orders of magnitude before it decays).

    Args:
        plant: a linear plant; eq. 8 if ``None``.
        gains: learning factors to try.
        max_trials: trial cap of each run.

    Returns:
        One row per gain: ``gain``, ``spectral_radius``, ``monotonic_norm``, ``trials``
        (None if not converged), ``peak_over_first`` (worst / first trial's max error).
    """

    with single_threaded_blas():
        return _gain_rows(eq8_plant() if plant is None else plant, gains, max_trials)


def _gain_rows(
    plant: ilc.LinearPlant, gains: tuple[float, ...], max_trials: int
) -> list[dict[str, Any]]:
    import ilc

    r, u0 = reference_and_first_input()
    rows = []
    for g in gains:
        law = ilc.DType(g, derivative="backward", lead=1)
        an = ilc.analyze(plant, law, tol=paper.TOL)
        res = ilc.run(
            plant,
            r,
            ilc.DType(g, derivative="backward", lead=1),
            u0=u0,
            max_trials=max_trials,
            tol=paper.TOL,
            warn_initial=False,
            divergence_factor=1e300,
            stop="max",
        )
        rows.append(
            {
                "gain": g,
                "spectral_radius": float(an.spectral_radius),
                "monotonic_norm": float(an.monotonic_norm),
                "trials": res.trials_to_converge,
                "peak_over_first": float(res.max_error.max() / res.max_error[0]),
            }
        )
    return rows


def largest_gain_without_blowup(rows: list[dict[str, Any]], max_peak_ratio: float = 1.5) -> float:
    """The largest gain of :func:`gain_table` that converges without a transient blow-up.

    Args:
        rows: output of :func:`gain_table`.
        max_peak_ratio: largest tolerated worst-trial / first-trial max error.

    Returns:
        The gain; ``nan`` if none qualifies.
    """
    ok = [
        r["gain"]
        for r in rows
        if r["spectral_radius"] < 1 and r["trials"] and r["peak_over_first"] <= max_peak_ratio
    ]
    return max(ok) if ok else float("nan")
