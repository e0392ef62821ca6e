"""simulate(...) on hostile numeric input (issue 14, robot side): a typed InputError naming the
argument, never numpy's "truth value of an array is ambiguous", a silently dropped imaginary
part or a leaked overflow warning.

The fixes are in ``twolink_pin/sim/options.py`` (``max_speed`` checked as a real scalar before
the ``inf`` test), ``prepare.py`` (complex torques refused before the float cast) and
``records.py`` (noise deviations bounded by ``NOISE_MAX``).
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


def test_an_array_max_speed_is_an_input_error() -> None:
    with pytest.raises(InputError, match=r"^max_speed: expected a real number, got array"):
        RolloutOptions(max_speed=np.array([1.0, 2.0]))  # type: ignore[arg-type]


def test_complex_torques_are_refused_not_truncated() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=r"^U: expected real numbers.*complex"):
            simulate(ARM, U + 1j, DT)


def test_huge_process_noise_leaks_no_overflow_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises((InputError, SimulationError), match=r"process"):
            options = RolloutOptions(noise=Noise(process=1e308))
            simulate(ARM, U, DT, options=options, seed=1, on_divergence="flag")
