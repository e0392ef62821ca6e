"""simulate(...) on hostile numeric input (issue 14, robot side): a typed InputError naming the
argument, never numpy's "truth value of an array is ambiguous", a silently dropped imaginary
part or a leaked overflow warning.

The fixes belong to ``twolink_pin/sim/options.py``, ``prepare.py`` and ``records.py`` (another
helper's room when these tests were written): the cases still open are marked ``xfail(strict=
True)`` with the fix in the reason, so that they fail loudly, to be unmarked, once fixed.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from twolink_pin import Arm, Noise, RolloutOptions, simulate
from twolink_pin._validation import as_matrix, as_vector
from twolink_pin.exceptions import InputError, SimulationError

ARM = Arm.paper()
U = np.zeros((20, 2))
DT = 1e-3


def test_the_shared_helpers_refuse_complex_values() -> None:
    with pytest.raises(InputError, match=r"^U: expected real numbers of shape \(N, 2\), got "
                       r"dtype complex128"):  # fmt: skip
        as_matrix("U", U + 1j, (None, 2))
    with pytest.raises(InputError, match=r"^q0: expected real numbers of shape \(2,\), got "
                       r"dtype complex128"):  # fmt: skip
        as_vector("q0", np.array([1j, 0.0]), 2)


def test_complex_initial_state_is_an_input_error() -> None:
    with pytest.raises(InputError, match=r"^q0: expected real numbers"):
        simulate(ARM, U, DT, q0=[1j, 0.0])


@pytest.mark.xfail(
    strict=True,
    raises=ValueError,  # numpy's "truth value of an array ... is ambiguous"
    reason="sim/options.py: RolloutOptions compares `max_speed != np.inf` on an array; check "
    "that it is a real scalar first (as_scalar's type check), then allow inf",
)
def test_an_array_max_speed_is_an_input_error() -> None:
    with pytest.raises(InputError, match=r"^max_speed: expected a real number, got array"):
        RolloutOptions(max_speed=np.array([1.0, 2.0]))  # type: ignore[arg-type]


@pytest.mark.xfail(
    strict=True,
    reason="sim/prepare.py: _float_array casts with np.asarray(x, dtype=float), dropping "
    "imaginary parts with a ComplexWarning; refuse dtype kinds other than 'iuf' as "
    "twolink_pin._validation does (as_matrix('U', U, (None, nv)))",
    raises=np.exceptions.ComplexWarning,
)
def test_complex_torques_are_refused_not_truncated() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=r"^U: expected real numbers.*complex"):
            simulate(ARM, U + 1j, DT)


@pytest.mark.xfail(
    strict=True,
    reason="sim/records.py: Noise.draw multiplies standard normals by 1e308 (overflow "
    "warning); bound the deviations in _check_gain_values or draw under np.errstate and "
    "raise InputError naming noise.process",
    raises=RuntimeWarning,
)
def test_huge_process_noise_leaks_no_overflow_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises((InputError, SimulationError), match=r"process"):
            options = RolloutOptions(noise=Noise(process=1e308))
            simulate(ARM, U, DT, options=options, seed=1, on_divergence="flag")
