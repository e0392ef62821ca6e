r"""Compiled derivatives of the forward dynamics (numba), what ``pin.computeABADerivatives``
gives, for the packed trees of 1-DoF joints of :mod:`twolink_pin.sim._kernels.packed_model`.

At a state :math:`(q, \dot q)` under applied torques :math:`\tau` (damping :math:`D` included:
the dynamics see :math:`\tau - D\dot q`) one call gives :math:`\ddot q` and, with
:math:`T_q = \partial \mathrm{RNEA}/\partial q`, :math:`T_v = \partial \mathrm{RNEA}/\partial
\dot q` at :math:`\ddot q`, the solution of

.. math::
    M(q)\,[X \;\; Y \;\; B] = -[\,T_q + S K_q \;\;\; T_v + D + S K_v \;\;\; -S\,],

by the Cholesky factor of :math:`M` (armature included), with ``S = diag(s)`` the columns kept
(an unsaturated torque) and :math:`K = [K_q\; K_v]` a feedback closed inside the dynamics (zero
for none): so :math:`X = \partial\ddot q/\partial q`, :math:`Y = \partial\ddot q/\partial\dot q -
M^{-1} D` and :math:`B = M^{-1}` when ``S = I``, ``K = 0``.

Algorithm. Everything is in the world frame, spatial vectors (linear, angular) as in Pinocchio,
for joint :math:`j` with world motion axis :math:`S_j` (1-DoF), body velocity :math:`v_j` and
acceleration :math:`a_j` (gravity included: the root moves with :math:`-g`). Turning joint
:math:`j` rotates its whole subtree about :math:`S_j`; the first-order changes of the subtree's
motions give, with :math:`\beta_j = v_j \times S_j` and :math:`c_j = a_j \times S_j +
v_j \times \beta_j`, and per subtree :math:`i` the composite inertia :math:`I^c_i`, its rate
:math:`\dot I^c_i = \sum_k (v_k \times^* I_k - I_k\, v_k \times)`, momentum :math:`H_i` and
force :math:`F_i`:

.. math::
    T_{q,ij} = S_i \cdot (I^c_i c_j + \dot I^c_i \beta_j + \beta_j \times^* H_i), \qquad
    T_{v,ij} = S_i \cdot (2 I^c_i \beta_j + \dot I^c_i S_j + S_j \times^* H_i)
    \quad (i \text{ in the subtree of } j),

and for :math:`i` an ancestor of :math:`j` the same with :math:`i \to j` inside the brackets
plus :math:`S_j \times^* F_j` in :math:`T_q`; :math:`M_{ij} = S_j \cdot I^c_i S_i`. These are the
analytical RNEA derivatives of Carpentier and Mansard (2018) that Pinocchio implements, written
for 1-DoF joints; the tests hold them to ``pin.computeABADerivatives``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ilc._cholesky_numba import cholesky, solve
from twolink_pin.sim._kernels.numba_flags import REPRODUCIBLE, REPRODUCIBLE_NO_ALLOC
from twolink_pin.sim._kernels.packed_model import JOINT_RECORD as _JR
from twolink_pin.sim._kernels.spatial_numba import (
    cross_force,
    cross_motion,
    dot,
    inertia_times,
    rate_times,
    row6,
    sum_up,
)


@njit(**REPRODUCIBLE)
def make_work(nj: int, nv: int) -> Any:  # pragma: no cover - compiled
    """Scratch arrays of :func:`derivatives` (allocated once per trial)."""
    return (
        np.empty((nj, 3, 3)),  # world rotations
        np.empty((nj, 3)),  # world joint origins
        np.empty((nj, 6)),  # motion axes S
        np.empty((nj, 6)),  # velocities v
        np.empty((nj, 6)),  # accelerations a (gravity included; qdd added in a second pass)
        np.empty((nj, 10)),  # body inertias: m, h (3), I_o (6: xx yy zz xy xz yz)
        np.empty((nj, 10)),  # composite inertias
        np.empty((nj, 9)),  # composite inertia rates: hdot (3), Idot (6)
        np.empty((nj, 12)),  # composite momenta H (6) and forces F (6)
        np.empty((nj, 36)),  # per joint: w = I S, u, y, z, beta, c (6 each)
        np.empty((nv, nv)),  # M, then its Cholesky factor
        np.empty((nv, 3 * nv + 1)),  # right-hand sides Tq | Tv | S | qdd, then solutions
        np.empty((2, 3, 3)),  # scratch: a local rotation, a product
        np.empty((nj, 12)),  # joint-acceleration parts of a and of the body forces
    )


@njit(**REPRODUCIBLE_NO_ALLOC)
def kinematics(ints: Any, params: Any, q: Any, v: Any, work: Any) -> None:  # pragma: no cover
    """World placements, axes, velocities, the velocity part of the accelerations, the body
    inertias, and the composites' starting values (each body's own)."""
    rot, pos, ax, vel, acc, body, comp, rate, hf, _, _, _, scratch, _ = work
    nj = ints.shape[0]
    tail = nj * _JR
    for k in range(nj):
        o = k * _JR
        par, kind, iv = ints[k, 0], ints[k, 1], ints[k, 2]
        a0, a1, a2 = params[o], params[o + 1], params[o + 2]
        qi, vi = q[iv], v[iv]
        lr = scratch[0]  # local rotation Rp exp([a] q), local translation t
        for r in range(3):
            for c in range(3):
                lr[r, c] = params[o + 3 + 3 * r + c]
        t0, t1, t2 = params[o + 12], params[o + 13], params[o + 14]
        if kind == 0:
            s, c_ = math.sin(qi), math.cos(qi)
            tt = 1.0 - c_
            e = (
                (c_ + tt * a0 * a0, tt * a0 * a1 - s * a2, tt * a0 * a2 + s * a1),
                (tt * a0 * a1 + s * a2, c_ + tt * a1 * a1, tt * a1 * a2 - s * a0),
                (tt * a0 * a2 - s * a1, tt * a1 * a2 + s * a0, c_ + tt * a2 * a2),
            )
            for r in range(3):
                p0, p1, p2 = lr[r, 0], lr[r, 1], lr[r, 2]
                for c in range(3):
                    lr[r, c] = p0 * e[0][c] + p1 * e[1][c] + p2 * e[2][c]
        else:
            t0 += (lr[0, 0] * a0 + lr[0, 1] * a1 + lr[0, 2] * a2) * qi
            t1 += (lr[1, 0] * a0 + lr[1, 1] * a1 + lr[1, 2] * a2) * qi
            t2 += (lr[2, 0] * a0 + lr[2, 1] * a1 + lr[2, 2] * a2) * qi
        if par < 0:
            for r in range(3):
                for c in range(3):
                    rot[k, r, c] = lr[r, c]
            pos[k, 0], pos[k, 1], pos[k, 2] = t0, t1, t2
            pv = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            pa = (-params[tail], -params[tail + 1], -params[tail + 2], 0.0, 0.0, 0.0)
        else:
            for r in range(3):
                g0, g1, g2 = rot[par, r, 0], rot[par, r, 1], rot[par, r, 2]
                for c in range(3):
                    rot[k, r, c] = g0 * lr[0, c] + g1 * lr[1, c] + g2 * lr[2, c]
                pos[k, r] = pos[par, r] + g0 * t0 + g1 * t1 + g2 * t2
            pv = row6(vel, par)
            pa = row6(acc, par)
        rk = rot[k]
        p0, p1, p2 = pos[k, 0], pos[k, 1], pos[k, 2]
        u0 = rk[0, 0] * a0 + rk[0, 1] * a1 + rk[0, 2] * a2  # world axis
        u1 = rk[1, 0] * a0 + rk[1, 1] * a1 + rk[1, 2] * a2
        u2 = rk[2, 0] * a0 + rk[2, 1] * a1 + rk[2, 2] * a2
        if kind == 0:  # about the axis through the origin p: S = (p x u, u)
            sk = (p1 * u2 - p2 * u1, p2 * u0 - p0 * u2, p0 * u1 - p1 * u0, u0, u1, u2)
        else:
            sk = (u0, u1, u2, 0.0, 0.0, 0.0)
        for r in range(6):
            ax[k, r] = sk[r]
            vel[k, r] = pv[r] + sk[r] * vi
        vk = row6(vel, k)
        bk = cross_motion(vk, sk)
        for r in range(6):
            acc[k, r] = pa[r] + bk[r] * vi
        # body inertia in the world: m, h = m p + R h_loc, I_o about the world origin
        m = params[o + 15]
        l0, l1, l2 = params[o + 16], params[o + 17], params[o + 18]
        g0 = rk[0, 0] * l0 + rk[0, 1] * l1 + rk[0, 2] * l2
        g1 = rk[1, 0] * l0 + rk[1, 1] * l1 + rk[1, 2] * l2
        g2 = rk[2, 0] * l0 + rk[2, 1] * l1 + rk[2, 2] * l2
        io = o + 19
        tmp = scratch[0]  # R I_loc
        for r in range(3):
            for c in range(3):
                tmp[r, c] = (
                    rk[r, 0] * params[io + c] + rk[r, 1] * params[io + 3 + c]
                    + rk[r, 2] * params[io + 6 + c]
                )  # fmt: skip
        jw = scratch[1]  # R I_loc R^T
        for r in range(3):
            for c in range(r, 3):
                jw[r, c] = tmp[r, 0] * rk[c, 0] + tmp[r, 1] * rk[c, 1] + tmp[r, 2] * rk[c, 2]
        diag = m * (p0 * p0 + p1 * p1 + p2 * p2) + 2.0 * (p0 * g0 + p1 * g1 + p2 * g2)
        b = body[k]
        b[0] = m
        b[1], b[2], b[3] = m * p0 + g0, m * p1 + g1, m * p2 + g2
        b[4] = jw[0, 0] + diag - m * p0 * p0 - 2.0 * p0 * g0
        b[5] = jw[1, 1] + diag - m * p1 * p1 - 2.0 * p1 * g1
        b[6] = jw[2, 2] + diag - m * p2 * p2 - 2.0 * p2 * g2
        b[7] = jw[0, 1] - m * p0 * p1 - (p0 * g1 + g0 * p1)
        b[8] = jw[0, 2] - m * p0 * p2 - (p0 * g2 + g0 * p2)
        b[9] = jw[1, 2] - m * p1 * p2 - (p1 * g2 + g1 * p2)
        for r in range(10):
            comp[k, r] = b[r]
        # momentum I v; rate Idot = (hdot, [w] I_o - I_o [w] - (v h^T + h v^T) + 2 (v.h) 1)
        hm = inertia_times(b, *vk)
        x0, x1, x2, w0, w1, w2 = vk
        h0, h1, h2 = b[1], b[2], b[3]
        rate[k, 0] = m * x0 + (w1 * h2 - w2 * h1)
        rate[k, 1] = m * x1 + (w2 * h0 - w0 * h2)
        rate[k, 2] = m * x2 + (w0 * h1 - w1 * h0)
        ixx, iyy, izz, ixy, ixz, iyz = b[4], b[5], b[6], b[7], b[8], b[9]
        # W = [w] I_o (rows: w x column), Idot = W + W^T - (x h^T + h x^T) + 2 (x.h) 1
        wxx = w1 * ixz - w2 * ixy
        wyy = w2 * ixy - w0 * iyz
        wzz = w0 * iyz - w1 * ixz
        wxy = w1 * iyz - w2 * iyy  # W[0, 1]
        wyx = w2 * ixx - w0 * ixz  # W[1, 0]
        wxz = w1 * izz - w2 * iyz  # W[0, 2]
        wzx = w0 * ixy - w1 * ixx  # W[2, 0]
        wyz = w2 * ixz - w0 * izz  # W[1, 2]
        wzy = w0 * iyy - w1 * ixy  # W[2, 1]
        xh = 2.0 * (x0 * h0 + x1 * h1 + x2 * h2)
        rate[k, 3] = 2.0 * wxx - 2.0 * x0 * h0 + xh
        rate[k, 4] = 2.0 * wyy - 2.0 * x1 * h1 + xh
        rate[k, 5] = 2.0 * wzz - 2.0 * x2 * h2 + xh
        rate[k, 6] = wxy + wyx - (x0 * h1 + h0 * x1)
        rate[k, 7] = wxz + wzx - (x0 * h2 + h0 * x2)
        rate[k, 8] = wyz + wzy - (x1 * h2 + h1 * x2)
        for r in range(6):
            hf[k, r] = hm[r]
        # body force I a + v x* (I v), without the joint accelerations (added later)
        fa = inertia_times(b, *row6(acc, k))
        fx = cross_force(vk, hm)
        for r in range(6):
            hf[k, 6 + r] = fa[r] + fx[r]


@njit(**REPRODUCIBLE_NO_ALLOC)
def derivatives(
    ints: Any, params: Any, q: Any, v: Any, tau: Any, damping: Any, keep: Any, kq: Any,
    kv: Any, work: Any,
) -> None:  # pragma: no cover - compiled  # fmt: skip
    """One state: ``work[11]`` (``(nv, 3 nv + 1)``) holds ``[X | Y | B | qdd]`` on return.

    Args:
        ints: the packed model's integer table.
        params: the packed model's float vector.
        q: joint positions ``(nv,)`` [rad].
        v: joint velocities ``(nv,)`` [rad/s].
        tau: applied torques ``(nv,)`` [N m], before damping.
        damping: viscous damping ``(nv,)`` [N m s/rad].
        keep: ``(nv,)`` 1.0 for a torque that acts, 0.0 for a saturated one.
        kq: feedback on positions closed inside the dynamics ``(nv, nv)`` (zeros for none).
        kv: feedback on velocities ``(nv, nv)``.
        work: :func:`make_work`'s arrays.
    """
    _, _, ax, vel, acc, body, comp, rate, hf, jv, mass, rhs, _, extra = work
    nj, nv = ints.shape[0], q.shape[0]
    tail = nj * _JR
    kinematics(ints, params, q, v, work)
    sum_up(ints, comp, 0, 10)
    sum_up(ints, rate, 0, 9)
    sum_up(ints, hf, 0, 12)
    for r in range(nv):
        for c in range(nv):
            mass[r, c] = 0.0
    for i in range(nj):  # M = S^T Ic S, bias forces S . F
        ii = ints[i, 2]
        si = row6(ax, i)
        w = inertia_times(comp[i], *si)
        for r in range(6):
            jv[i, r] = w[r]
        j = i
        while j >= 0:
            jj = ints[j, 2]
            mass[ii, jj] = mass[jj, ii] = dot(w, row6(ax, j))
            j = ints[j, 0]
        mass[ii, ii] += params[tail + 3 + ii]
        rhs[ii, 3 * nv] = tau[ii] - damping[ii] * v[ii] - dot(si, row6(hf, i, 6))
    cholesky(mass)
    solve(mass, rhs, 3 * nv, 3 * nv + 1)
    for k in range(nj):  # the joint accelerations' part of a and of the body forces
        par, qdd = ints[k, 0], rhs[ints[k, 2], 3 * nv]
        for r in range(6):
            extra[k, r] = ax[k, r] * qdd + (extra[par, r] if par >= 0 else 0.0)
            acc[k, r] += extra[k, r]
        df = inertia_times(body[k], *row6(extra, k))
        for r in range(6):
            extra[k, 6 + r] = df[r]
    sum_up(ints, extra, 6, 12)
    for k in range(nj):
        for r in range(6):
            hf[k, 6 + r] += extra[k, 6 + r]
    for j in range(nj):  # per joint: beta, c, u, y, z
        sj, vj, cj, rj = row6(ax, j), row6(vel, j), comp[j], rate[j]
        hj, fj = row6(hf, j), row6(hf, j, 6)
        beta = cross_motion(vj, sj)
        ab = cross_motion(row6(acc, j), sj)
        vb = cross_motion(vj, beta)
        cv = (ab[0] + vb[0], ab[1] + vb[1], ab[2] + vb[2], ab[3] + vb[3], ab[4] + vb[4],
              ab[5] + vb[5])  # fmt: skip
        rs = rate_times(rj, *sj)
        sh = cross_force(sj, hj)
        ic = inertia_times(cj, *cv)
        rb = rate_times(rj, *beta)
        bh = cross_force(beta, hj)
        sf = cross_force(sj, fj)
        ib = inertia_times(cj, *beta)
        for r in range(6):
            jv[j, 6 + r] = rs[r] - sh[r]
            jv[j, 12 + r] = sf[r] + ic[r] + rb[r] + bh[r]
            jv[j, 18 + r] = 2.0 * ib[r] + rs[r] + sh[r]
            jv[j, 24 + r] = beta[r]
            jv[j, 30 + r] = cv[r]
    for r in range(nv):
        for col in range(2 * nv):
            rhs[r, col] = 0.0
    for i in range(nj):  # Tq and Tv over the pairs (i, j), j = i or an ancestor of i
        ii = ints[i, 2]
        w, u, y, z = row6(jv, i), row6(jv, i, 6), row6(jv, i, 12), row6(jv, i, 18)
        j = i
        while j >= 0:
            jj = ints[j, 2]
            beta, cv = row6(jv, j, 24), row6(jv, j, 30)
            rhs[ii, jj] = dot(w, cv) + dot(u, beta)
            rhs[ii, nv + jj] = 2.0 * dot(w, beta) + dot(u, row6(ax, j))
            if j != i:
                sj = row6(ax, j)
                rhs[jj, ii] = dot(sj, y)
                rhs[jj, nv + ii] = dot(sj, z)
            j = ints[j, 0]
    for r in range(nv):  # [Tq + S Kq | Tv + D + S Kv | S]
        s = keep[r]
        for col in range(nv):
            rhs[r, col] += s * kq[r, col]
            rhs[r, nv + col] += s * kv[r, col]
            rhs[r, 2 * nv + col] = 0.0
        rhs[r, nv + r] += damping[r]
        rhs[r, 2 * nv + r] = s
    solve(mass, rhs, 0, 3 * nv)
    for r in range(nv):
        for col in range(2 * nv):
            rhs[r, col] = -rhs[r, col]


@njit(**REPRODUCIBLE, nogil=True)
def continuous_along(
    ints: Any, params: Any, q: Any, v: Any, tau: Any, damping: Any, a: Any, b: Any
) -> None:  # pragma: no cover - compiled
    """:func:`~twolink_pin.learning.ltv.linearize_along`: ``a (N, 2nv, 2nv)`` and ``b (N, 2nv,
    nv)``, preallocated with zeros, filled at each sample ``(q[t], v[t], tau[t])``."""
    nv = q.shape[1]
    work = make_work(ints.shape[0], nv)
    keep = np.ones(nv)
    zero = np.zeros((nv, nv))
    sol = work[11]
    for t in range(q.shape[0]):
        derivatives(ints, params, q[t], v[t], tau[t], damping, keep, zero, zero, work)
        for r in range(nv):
            a[t, r, nv + r] = 1.0
            for c in range(nv):
                a[t, nv + r, c] = sol[r, c]
                a[t, nv + r, nv + c] = sol[r, nv + c]
                b[t, nv + r, c] = sol[r, 2 * nv + c]
