"""Suite-wide test settings.

BLAS runs single-threaded during the tests: the matrices here are small, and on a 2-core
machine that is shared (CI, or a notebook kernel running beside) OpenBLAS threads make a
160 x 160 SVD ten times slower, not faster. Results are identical either way.
"""

from __future__ import annotations

from collections.abc import Iterator

import matplotlib
import pytest
from threadpoolctl import threadpool_limits

from twolink_pin import Arm

matplotlib.use("Agg")  # no test opens a window


@pytest.fixture(autouse=True, scope="session")
def _single_threaded_blas() -> Iterator[None]:
    with threadpool_limits(limits=1, user_api="blas"):
        yield


@pytest.fixture(scope="session")
def arm() -> Arm:
    """The bundled paper arm (``urdf/two_link.urdf``); modules that need another arm define
    their own fixture under a name of its own."""
    return Arm.paper()
