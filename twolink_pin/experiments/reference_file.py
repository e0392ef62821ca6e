r"""A reference from a file of waypoints or a logged trajectory, put on the ILC grid.

The file has the columns of a measured trial (:mod:`twolink_pin.session.trial_io`): a CSV with
a header ``t``, ``q:<joint>`` for every joint of the arm (any order; ``v:``/``tau:`` columns are
ignored), or an ``.npz`` with ``t``, ``q`` and ``joint_names``. Two rows are enough (a
point-to-point move); a dense log works the same way::

    t,q:joint1,q:joint2
    0.0,-1.5708,0.0
    3.0,-0.5,1.0
    6.0,0.0,1.5708

Times are taken relative to the first row. The positions are interpolated onto the grid
:math:`t_j = j\,\Delta t`, :math:`j = 0 \dots N`, by a cubic spline through every row, clamped
to zero velocity at both ends (:class:`scipy.interpolate.CubicSpline`, ``bc_type="clamped"``),
so the arm starts at rest at the first row; velocities and accelerations are the spline's
derivatives. After the last row the reference holds it (at rest); rows after the horizon are
cut off.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from twolink_pin.exceptions import InputError, TrialLogError

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.sim.references import Reference


def read_reference(
    path: str | os.PathLike[str], joint_names: Sequence[str], n_samples: int, dt: float
) -> Reference:
    """The reference of a waypoint or trajectory file on the grid of ``n_samples`` inputs.

    Args:
        path: a ``.csv`` or ``.npz`` file (see the module docstring).
        joint_names: the arm's joints, the order of the reference's columns.
        n_samples: input samples ``N`` (the reference has ``N + 1``).
        dt: sample time [s].

    Returns:
        A :class:`~twolink_pin.sim.references.Reference` of ``N + 1`` samples.

    Raises:
        InputError: the file cannot be read, misses joints or has others, holds fewer than two
            rows, non-finite values, or times that do not increase (the message names the
            file and the row).
    """
    from scipy.interpolate import CubicSpline

    from twolink_pin.session.trial_io import read_trial
    from twolink_pin.sim.references import Reference

    where = f"reference_file: {os.fspath(path)}"
    try:
        trial = read_trial(path, joint_names)
    except TrialLogError as exc:
        raise InputError(f"reference_file: {exc}", "reference_file") from None
    t, q = np.asarray(trial.t, dtype=float), np.asarray(trial.q, dtype=float)
    if t.shape[0] < 2:
        raise InputError(f"{where}: expected at least 2 rows, got {t.shape[0]}", "reference_file")
    bad = np.nonzero(~np.isfinite(np.column_stack([t, q])).all(axis=1))[0]
    if bad.size:
        raise InputError(f"{where}: row {int(bad[0])} is not finite", "reference_file")
    steps = np.nonzero(np.diff(t) <= 0)[0]
    if steps.size:
        k = int(steps[0]) + 1
        raise InputError(
            f"{where}: t must increase, but row {k} has t = {t[k]:g} after {t[k - 1]:g}",
            "reference_file",
        )
    t = t - t[0]
    spline = CubicSpline(t, q, axis=0, bc_type="clamped")
    grid = np.arange(n_samples + 1) * dt
    inside = np.minimum(grid, t[-1])
    held = (grid > t[-1])[:, None]
    pos = spline(inside)
    vel = np.where(held, 0.0, spline(inside, 1))
    acc = np.where(held, 0.0, spline(inside, 2))
    return Reference(q=pos, v=vel, a=acc, dt=float(dt))
