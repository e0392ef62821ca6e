"""The plants of the paper experiment, and a BLAS thread limit for their small matrices.

- :func:`eq8_plant`: the paper's eq. 8, sampled with a zero-order hold at 0.1 s over 81 samples;
- :func:`pinocchio_plant`: the same for Pinocchio's linearization of ``urdf/two_link.urdf`` at
  :data:`PINOCCHIO_Q`, the operating point ``docs/paper-model.md`` identifies (eq. 8's ``B``
  fixes ``theta2 = 0``; its position block fixes ``theta1 = -pi/2``, hanging).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from twolink_pin.paper import constants as paper

if TYPE_CHECKING:  # pragma: no cover
    import ilc

FloatArray = NDArray[np.float64]

#: joint angles of the Pinocchio operating point [rad]: link 1 hanging, link 2 straight.
#: Any ``theta2 = 0`` point gives eq. 8's ``B`` (it depends on ``theta2`` only).
PINOCCHIO_Q = (-math.pi / 2, 0.0)


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Limit BLAS/LAPACK to one thread inside the block (threadpoolctl, when installed).

    The experiment's matrices are 162 x 162: threading them only adds overhead, and on a
    loaded two-core machine OpenBLAS's spinning threads made an SVD 100 times slower.
    """
    try:
        from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]
    except ImportError:  # pragma: no cover - optional
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def lifted_plant(a: FloatArray, b: FloatArray, c: FloatArray) -> ilc.LinearPlant:
    r"""``(a, b, c)`` sampled at the paper's 0.1 s over 81 samples, simulated in lifted form.

    An :class:`ilc.LinearPlant` with ``simulation="lifted"``: ``simulate`` is the single product
    :math:`y = G u + y_\text{free}` with the lifted matrix ``G`` formed once (a 162 x 162
    matrix here), after the same input checks as the recursion: the same numbers to rounding,
    about ten times faster per trial, which matters for the D-type's thousands of trials.
    """
    import ilc

    return ilc.LinearPlant(a, b, c, dt=paper.DT_S, N=paper.N_SAMPLES, simulation="lifted")


def eq8_plant() -> ilc.LinearPlant:
    """Eq. 8 sampled at the paper's 0.1 s over its 81 samples (see :func:`lifted_plant`)."""
    return lifted_plant(paper.A, paper.B, paper.C)


def pinocchio_matrices(q: tuple[float, float] = PINOCCHIO_Q) -> tuple[FloatArray, FloatArray]:
    """``(A, B)`` of the bundled URDF linearized by Pinocchio at ``q``, at rest, held by gravity.

    Args:
        q: joint angles [rad].

    Returns:
        ``A`` ``(4, 4)`` and ``B`` ``(4, 2)`` for the state ``[theta, theta_dot]``.
    """
    from twolink_pin.model.arm import Arm

    return Arm.paper().linearize(np.asarray(q, dtype=float))


def pinocchio_plant(q: tuple[float, float] = PINOCCHIO_Q) -> ilc.LinearPlant:
    """The Pinocchio linearization at ``q``, sampled like eq. 8 (see :func:`lifted_plant`)."""
    a, b = pinocchio_matrices(q)
    return lifted_plant(a, b, paper.C)
