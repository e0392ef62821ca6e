"""The paper's constants, verbatim.

Source: *Iterative Learning Control of a Two Link Robot Arm* (the seed paper of this project).
Everything here is what the paper prints, including where it disagrees with its own eq. 3;
``docs/paper-model.md`` and ``docs/reproduction.md`` measure those differences.

State ``x = [theta1, theta2, theta1_dot, theta2_dot]``, input ``u = [tau1, tau2]``,
output ``y = [theta1, theta2]``.
"""

from __future__ import annotations

from typing import Final

import numpy as np

#: Link masses [kg].
M1: Final = 1.0
M2: Final = 1.0
#: Link lengths [m].
L1: Final = 0.3
L2: Final = 0.3
#: Gravity [m/s^2].
G: Final = 9.8

#: Eq. 8, state matrix, as printed.
A: Final = np.array(
    [
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [-112.11, 70.07, -2.79, 1.54],
        [280.28, -224.22, 7.75, -4.64],
    ]
)
#: Eq. 8, input matrix, as printed.
B: Final = np.array(
    [
        [0.0, 0.0],
        [0.0, 0.0],
        [19.04, -47.61],
        [-47.61, 152.38],
    ]
)
#: Eq. 8, output matrix (joint angles).
C: Final = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
#: Eq. 8 has no feedthrough.
D: Final = np.zeros((2, 2))

#: ILC horizon [s] and sample time [s]: "T in the range (0, 8) with a 0.1 step size".
HORIZON_S: Final = 8.0
DT_S: Final = 0.1
#: Number of samples on t = 0, 0.1, ..., 8.0.
N_SAMPLES: Final = 81
#: Stop rule: "If max(error) < 0.05 then break".
TOL: Final = 0.05

#: Open-loop step response of eq. 8, as stated: settling time [s] and steady-state error [-].
OPEN_LOOP_SETTLING_TIME_S: Final = (35.1, 28.0)
OPEN_LOOP_STEADY_STATE_ERROR: Final = (0.83, 0.32)

#: Integral-only PID baseline: (kp, ki, kd) per link.
PID_GAINS: Final = ((0.0, 0.201, 0.0), (0.0, 0.0878, 0.0))
#: Its settling times [s] as stated, with zero steady-state error.
PID_SETTLING_TIME_S: Final = (114.6, 65.5)


def params() -> dict[str, float]:
    """The paper's arm parameters, as keyword arguments for ``Arm.from_params``.

    Returns:
        ``{"m1": 1.0, "m2": 1.0, "l1": 0.3, "l2": 0.3, "g": 9.8}``.
    """
    return {"m1": M1, "m2": M2, "l1": L1, "l2": L2, "g": G}


def state_space() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Copies of eq. 8's ``(A, B, C, D)``, continuous time.

    Returns:
        A ``(4, 4)``, B ``(4, 2)``, C ``(2, 4)``, D ``(2, 2)``.
    """
    return A.copy(), B.copy(), C.copy(), D.copy()


def time_grid() -> np.ndarray:
    """The paper's sample times ``t = 0, 0.1, ..., 8.0`` [s], shape ``(81,)``."""
    return np.round(np.arange(N_SAMPLES) * DT_S, 12)
