r"""The PD feedback of an experiment: designed per joint from the mass matrix, checked sampled.

:func:`design_pd` places each joint's loop as a decoupled mass-spring-damper with the joint's
own inertia :math:`M_{ii}(q_s)` at the start configuration :math:`q_s`:

.. math::
    K_{p,i} = M_{ii}(q_s)\,\omega_n^2, \qquad K_{d,i} = 2 \zeta \omega_n M_{ii}(q_s),

natural frequency :math:`\omega_n` [rad/s] and damping ratio :math:`\zeta`. The defaults
(:data:`DEFAULT_WN` 10 rad/s, :data:`DEFAULT_ZETA` 1) keep the *sampled* loop stable at
``dt = 1 ms`` on UR5, Panda and the paper's arm (the coupling of ``M`` makes some joints'
effective inertia much smaller than :math:`M_{ii}`: Panda's first joint has
:math:`M_{11} = 1.46` but :math:`1/(M^{-1})_{11} = 0.037` kg m^2 at mid-limits, so 20 rad/s
is already unstable there).

:func:`check_sampled_pd` is the check an experiment runs before its first trial: the PD torque is
held over each sample, so the loop is a discrete controller; with :math:`(\Phi, \Gamma)` the RK4
one-sample map of the arm linearised at rest at a configuration (what the simulation
integrates), it is locally stable iff

.. math::
    \rho(\Phi - \Gamma K) < 1, \qquad K = [\mathrm{diag}(K_p)\; \mathrm{diag}(K_d)].

When it is not, the joint that dominates the unstable mode (the largest velocity component of
its eigenvector) is named with the largest derivative gain that makes the loop stable, found by
bisection on a scale of that joint's :math:`K_d` (or of its :math:`K_p` and :math:`K_d` together
when :math:`K_d` alone cannot).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray, as_scalar
from twolink_pin.exceptions import InputError

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.model.arm import Arm

#: Default natural frequency of the designed PD loop [rad/s].
DEFAULT_WN = 10.0
#: Default damping ratio of the designed PD loop [-].
DEFAULT_ZETA = 1.0
#: Bisection steps of :func:`largest_stable_scale` (a relative precision of about 1e-6).
BISECTION_STEPS = 20


def design_pd(
    arm: Arm, q: ArrayLike, wn: float = DEFAULT_WN, zeta: float = DEFAULT_ZETA
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Per-joint PD gains from the diagonal of ``M(q)`` (see the module docstring).

    Args:
        arm: the arm the design uses (the model arm: what is known).
        q: configuration [rad], shape ``(nv,)``: the start of the reference.
        wn: natural frequency [rad/s], > 0.
        zeta: damping ratio [-], > 0.

    Returns:
        ``(kp, kd)``: [N m/rad] and [N m s/rad], one per joint.
    """
    wn_ = as_scalar("wn", wn, low=0.0, strict=True)
    zeta_ = as_scalar("zeta", zeta, low=0.0, strict=True)
    m = np.diag(arm.mass_matrix(q))
    kp = tuple(float(x) for x in m * wn_**2)
    kd = tuple(float(x) for x in 2.0 * zeta_ * wn_ * m)
    return kp, kd


def sampled_maps(arm: Arm, configs: FloatArray, dt: float) -> list[tuple[FloatArray, FloatArray]]:
    """RK4 one-sample maps ``(Phi, Gamma)`` of ``arm`` linearised at rest at each config."""
    from twolink_pin.learning.ltv import discretize_rk4

    maps = []
    for q in configs:
        a, b = arm.linearize(q, np.zeros(len(q)))
        ad, bd = discretize_rk4(a[None], b[None], dt)
        maps.append((ad[0], bd[0]))
    return maps


def _radius(maps: list[tuple[FloatArray, FloatArray]], kp: FloatArray, kd: FloatArray) -> float:
    k = np.hstack([np.diag(kp), np.diag(kd)])
    return max(float(np.max(np.abs(np.linalg.eigvals(ad - bd @ k)))) for ad, bd in maps)


def largest_stable_scale(
    maps: list[tuple[FloatArray, FloatArray]],
    kp: FloatArray,
    kd: FloatArray,
    joint: int,
    *,
    both: bool = False,
) -> float | None:
    """The largest ``s`` in ``[0, 1]`` with the loop stable when joint ``joint``'s ``kd`` (and,
    with ``both``, its ``kp``) is scaled by ``s``; ``None`` if even ``s = 0`` is unstable."""

    def stable(s: float) -> bool:
        kd_s, kp_s = kd.copy(), kp.copy()
        kd_s[joint] *= s
        if both:
            kp_s[joint] *= s
        return _radius(maps, kp_s, kd_s) < 1.0

    if not stable(0.0):
        return None
    low, high = 0.0, 1.0
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if stable(mid) else (low, mid)
    return low


def _fmt(values: FloatArray) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in values) + ")"


def check_sampled_pd(
    arm: Arm, configs: FloatArray, kp: ArrayLike, kd: ArrayLike, dt: float
) -> float:
    """Raise unless the sampled PD loop is stable on ``arm`` at every configuration.

    Args:
        arm: the arm the loop runs on (the true arm).
        configs: configurations [rad], shape ``(K, nv)``, e.g. samples of the reference.
        kp: proportional gains [N m/rad], shape ``(nv,)``.
        kd: derivative gains [N m s/rad], shape ``(nv,)``.
        dt: sample time [s].

    Returns:
        The largest spectral radius found (< 1).

    Raises:
        InputError: the loop is unstable; one line naming ``dt`` and ``kd``, the joint whose
            mode is unstable, the largest stable ``kd`` of that joint, and the CLI flags
            ``--fb-kd`` and ``--dt``.
    """
    kp_, kd_ = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
    maps = sampled_maps(arm, configs, dt)
    k = np.hstack([np.diag(kp_), np.diag(kd_)])
    worst, at, mode = 0.0, 0, np.zeros(2 * arm.nv, dtype=complex)
    for i, (ad, bd) in enumerate(maps):
        values, vectors = np.linalg.eig(ad - bd @ k)
        top = int(np.argmax(np.abs(values)))
        if abs(values[top]) > worst:
            worst, at, mode = float(abs(values[top])), i, vectors[:, top]
    if worst < 1.0:
        return worst
    n = arm.nv
    joint = int(np.argmax(np.abs(mode[n:])))  # the velocities: the fast components
    name = arm.joint_names[joint]
    scale = largest_stable_scale(maps, kp_, kd_, joint)
    if scale is not None:
        advice = (
            f"its largest stable kd is {scale * kd_[joint]:.4g} N m s/rad (now {kd_[joint]:.4g})"
        )
    else:
        scale = largest_stable_scale(maps, kp_, kd_, joint, both=True)
        advice = (
            f"lowering its kd alone does not help; its largest stable gains are kp "
            f"{scale * kp_[joint]:.4g}, kd {scale * kd_[joint]:.4g}"
            if scale is not None
            else "no gain of that joint alone makes the loop stable"
        )
    raise InputError(
        f"dt, kd: the sampled PD feedback (kp {_fmt(kp_)}, kd {_fmt(kd_)}) is unstable at "
        f"dt = {dt:g} s: its discrete closed loop linearised at q = "
        f"{np.round(configs[at], 3).tolist()} has spectral radius {worst:.3g} >= 1, a mode of "
        f"joint {name!r} (index {joint}): {advice}; lower the derivative gain or the sample time "
        "(--fb-kd, --dt)",
        "dt",
    )
