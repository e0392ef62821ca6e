r"""Eq. 8 of the paper against Pinocchio's linearisation of eq. 3: the numbers of
``docs/paper-model.md``.

Run ``python -m twolink_pin.paper.model_report`` to print them as Markdown.

Findings (each is computed below, none is typed in):

- eq. 8's B is :math:`M^{-1}` at :math:`\theta_2 = 0` (any :math:`\theta_1`: M does not depend
  on it), truncated to two decimals;
- eq. 8's position block is :math:`-M^{-1}\,\mathrm{diag}(\partial G_1/\partial\theta_1,
  \partial G_2/\partial\theta_2)` at :math:`\theta = (-\pi/2, 0)` (hanging down) with
  :math:`g = 9.81`, truncated: the gravity coupling terms :math:`\partial G_1/\partial\theta_2 =
  \partial G_2/\partial\theta_1` are dropped, and g is not the 9.8 the paper states;
- eq. 8's velocity block is :math:`-M^{-1} D` for a damping matrix D that eq. 3 does not have:
  at :math:`\theta_2 = 0` the Coriolis term has zero derivative in :math:`\dot\theta`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from twolink_pin._validation import FloatArray
from twolink_pin.model import closed_form
from twolink_pin.model.arm import Arm
from twolink_pin.paper import constants as paper

ComplexArray = NDArray[np.complex128]

#: The operating point that matches eq. 8 best: hanging straight down [rad].
Q_BEST = np.array([-np.pi / 2, 0.0])


def _gravity_jacobian(q: FloatArray, g: float) -> FloatArray:
    """:math:`\\partial G/\\partial\\theta` [N m/rad] of the paper's arm, by central differences."""
    p = closed_form.Params(g=g)
    h = 1e-7
    cols = [
        (closed_form.gravity(q + h * e, p) - closed_form.gravity(q - h * e, p)) / (2 * h)
        for e in np.eye(2)
    ]
    return np.column_stack(cols)


def _trunc2(x: FloatArray) -> FloatArray:
    """Truncate to two decimals, as the paper prints (19.0476 -> 19.04)."""
    return np.trunc(np.round(x * 100, 6)) / 100


@dataclass(frozen=True)
class Comparison:
    """Eq. 8 against Pinocchio at :data:`Q_BEST`.

    Attributes:
        a_pin: Pinocchio's A at ``Q_BEST``, ``v = 0``, ``tau = G`` (g = 9.8), shape (4, 4).
        b_pin: Pinocchio's B there, shape (4, 2).
        best_theta1: the theta1 [rad] (theta2 = 0) minimising ``||A_pin - A_paper||_F``.
        g_fit: the g [m/s^2] that reproduces eq. 8's ``A[2, 0]`` under the diagonal model.
        position_model: ``-M^-1 diag(dG1/dth1, dG2/dth2)`` with g = 9.81, untruncated.
        position_full: ``-M^-1 dG/dth`` with g = 9.81 (what eq. 3 gives), shape (2, 2).
        damping_fit: the D [N m s/rad] with ``-M^-1 D`` = eq. 8's velocity block.
        damping_diag: least-squares diagonal D [N m s/rad] for the same block.
        diag_residual: largest |entry| [1/s] of the velocity block that it leaves unexplained.
        eig_paper: eigenvalues of eq. 8's A [1/s].
        eig_pin: eigenvalues of Pinocchio's A [1/s].
    """

    a_pin: FloatArray
    b_pin: FloatArray
    best_theta1: float
    g_fit: float
    position_model: FloatArray
    position_full: FloatArray
    damping_fit: FloatArray
    damping_diag: FloatArray
    diag_residual: float
    eig_paper: ComplexArray
    eig_pin: ComplexArray


def compare() -> Comparison:
    """Compute every number of the comparison."""
    arm = Arm.paper()
    a_pin, b_pin = arm.linearize(Q_BEST)
    grid = np.linspace(-np.pi, np.pi, 721)
    dist = [np.linalg.norm(arm.linearize(np.array([t, 0.0]))[0] - paper.A) for t in grid]
    mass = arm.mass_matrix(Q_BEST)
    minv = np.asarray(np.linalg.inv(mass), dtype=np.float64)
    jac: FloatArray = _gravity_jacobian(Q_BEST, 9.81)
    vel = paper.A[2:, 2:]
    diag = np.array([-(minv[:, j] @ vel[:, j]) / (minv[:, j] @ minv[:, j]) for j in range(2)])
    lever = (paper.M1 / 2 + paper.M2) * paper.L1 + paper.M2 * paper.L2 / 2  # dG1/dth1 / g
    return Comparison(
        a_pin=a_pin,
        b_pin=b_pin,
        best_theta1=float(grid[int(np.argmin(dist))]),
        g_fit=float(-paper.A[2, 0] / (minv[0, 0] * lever)),
        position_model=-minv @ np.diag(np.diag(jac)),
        position_full=-minv @ jac,
        damping_fit=-mass @ vel,
        damping_diag=diag,
        diag_residual=float(np.abs(vel + minv * diag).max()),
        eig_paper=np.linalg.eigvals(paper.A).astype(np.complex128),
        eig_pin=np.linalg.eigvals(a_pin).astype(np.complex128),
    )


def _fmt(x: FloatArray) -> str:
    return "[" + "; ".join(" ".join(f"{v:9.4f}" for v in row) for row in x) + "]"


def _eig(values: ComplexArray) -> str:
    values = values[np.argsort(-np.abs(values.imag))]
    return ", ".join(f"{v.real:.4f}{v.imag:+.4f}j" for v in values)


def _undamped(a_mat: FloatArray) -> ComplexArray:
    a_mat = a_mat.copy()
    a_mat[2:, 2:] = 0.0
    return np.linalg.eigvals(a_mat).astype(np.complex128)


def _g_interval(minv: FloatArray) -> tuple[float, float]:
    """The g [m/s^2] for which eq. 8's ``A[2, 0]``, truncated to two decimals, is -112.11."""
    lever = (paper.M1 / 2 + paper.M2) * paper.L1 + paper.M2 * paper.L2 / 2
    k = minv[0, 0] * lever  # A[2, 0] = -k g under the diagonal model
    return -paper.A[2, 0] / k, (-paper.A[2, 0] + 0.01) / k


def report() -> str:
    """The comparison as Markdown lines (the numbers quoted in ``docs/paper-model.md``)."""
    c = compare()
    arm = Arm.paper()
    pos_paper, vel_paper = paper.A[2:, :2], paper.A[2:, 2:]
    pos_pin = c.a_pin[2:, :2]
    mass = arm.mass_matrix(Q_BEST)
    b_half = arm.linearize(np.array([Q_BEST[0], 0.5]))[1][2:]
    g_lo, g_hi = _g_interval(np.asarray(np.linalg.inv(mass), dtype=np.float64))
    eig_up = np.linalg.eigvals(arm.linearize(np.array([np.pi / 2, 0.0]))[0])
    eig_flat = np.linalg.eigvals(arm.linearize(np.array([0.0, 0.0]))[0])
    rows = [
        f"- operating point: theta = {Q_BEST.tolist()} rad, v = 0, tau = G(theta), g = 9.8",
        f"- best theta1 on a grid (theta2 = 0, min ||A_pin - A_8||_F): {c.best_theta1:.4f} rad",
        f"- M at theta2 = 0: {_fmt(mass)} kg m^2",
        f"- B (eq. 8): {_fmt(paper.B[2:])}",
        f"- B (Pinocchio): {_fmt(c.b_pin[2:])}",
        f"- B max relative difference: {np.abs(c.b_pin[2:] / paper.B[2:] - 1).max():.2e}; "
        f"truncated to 2 decimals equal: {np.array_equal(_trunc2(c.b_pin[2:]), paper.B[2:])}",
        f"- B (Pinocchio) at theta2 = 0.5 rad: {_fmt(b_half)}; max relative difference from "
        f"eq. 8: {np.abs(b_half / paper.B[2:] - 1).max():.1%}",
        f"- dG/dth at the operating point, g = 9.8: {_fmt(_gravity_jacobian(Q_BEST, 9.8))} N m/rad",
        f"- position block (eq. 8): {_fmt(pos_paper)}",
        f"- position block (Pinocchio, g = 9.8): {_fmt(pos_pin)}",
        f"- position block difference (eq. 8 - Pinocchio): {_fmt(pos_paper - pos_pin)}",
        f"- -M^-1 diag(dG1/dth1, dG2/dth2), g = 9.81: {_fmt(c.position_model)}; truncated "
        f"equal to eq. 8: {np.array_equal(_trunc2(c.position_model), pos_paper)}",
        f"- -M^-1 dG/dth (eq. 3), g = 9.81: {_fmt(c.position_full)}",
        f"- dropped coupling part (eq. 3 - diagonal model), g = 9.81: "
        f"{_fmt(c.position_full - c.position_model)}",
        f"- g reproducing eq. 8's A[2,0]: {c.g_fit:.4f} m/s^2 (the paper states 9.8); "
        f"truncation to -112.11 allows g in [{g_lo:.4f}, {g_hi:.4f})",
        f"- velocity block (eq. 8): {_fmt(vel_paper)}; Pinocchio: {_fmt(c.a_pin[2:, 2:])}",
        f"- D with -M^-1 D = eq. 8's velocity block: {_fmt(c.damping_fit)} N m s/rad; "
        f"asymmetry {abs(c.damping_fit[0, 1] - c.damping_fit[1, 0]):.4f}; eigenvalues of its "
        f"symmetric part: {np.linalg.eigvalsh((c.damping_fit + c.damping_fit.T) / 2).round(4)}",
        f"- best diagonal D: {c.damping_diag.round(4)} N m s/rad, leaves up to "
        f"{c.diag_residual:.3f} 1/s of the velocity block unexplained",
        f"- eigenvalues of eq. 8's A: {_eig(c.eig_paper)}",
        f"- eigenvalues of Pinocchio's A: {_eig(c.eig_pin)}",
        f"- eigenvalues of eq. 8's A with its velocity block set to 0: {_eig(_undamped(paper.A))}",
        f"- eigenvalues of Pinocchio's A upright, theta = (pi/2, 0): "
        f"{_eig(eig_up.astype(np.complex128))}",
        f"- eigenvalues of Pinocchio's A horizontal, theta = (0, 0): "
        f"{_eig(eig_flat.astype(np.complex128))}",
        f"- max real part: eq. 8 {c.eig_paper.real.max():.4f}, Pinocchio "
        f"{c.eig_pin.real.max():.2e} [1/s]",
    ]
    return "\n".join(rows)


def main() -> int:
    """Print :func:`report`; exit status 0."""
    print(report())
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
