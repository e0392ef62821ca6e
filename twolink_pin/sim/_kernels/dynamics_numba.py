"""Compiled forward dynamics (numba) of trees of 1-DoF joints, the fast path of the simulator.

Imported lazily by :mod:`twolink_pin.sim.rollout` and :mod:`twolink_pin.sim.batch`: importing
:mod:`twolink_pin` never imports numba. Kernels are compiled on first use and cached on disk
(``cache=True``), so the compile cost (a few seconds) is paid once per machine and source version.

Forward dynamics. For the packed tree of 1-DoF joints (see :mod:`.packed_model`) the kernel
computes the joint-space inertia by the composite-rigid-body algorithm and the bias forces
(Coriolis, centrifugal, gravity) by the recursive Newton-Euler algorithm, both in local joint
frames with Pinocchio's conventions (spatial vectors linear part first), then solves

.. math::
    (M(q) + \\operatorname{diag}(a))\\,\\ddot q = \\tau - D\\,\\dot q - b(q, \\dot q)

by Cholesky (the shared :mod:`ilc._cholesky_numba`, compiled with FMA contraction only: the
factor does not take this kernel's fast math), with armature :math:`a` and viscous damping
:math:`D`. This is what ``pin.aba`` of the same model returns (``pin.aba`` uses the armature,
not the damping), to rounding; the tests hold it to 1e-12.

Rollout. ``N`` samples of length ``dt``, each split into ``substeps`` RK4 steps. The commanded
torque is held over the sample (zero-order hold) in ``sampled`` feedback mode; in
``continuous`` mode the PD law is evaluated on the state at every RK4 stage (the reference and
feedforward still held over the sample).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ilc._cholesky_numba import cholesky, solve_vector
from twolink_pin.sim._kernels.numba_flags import FAST_NO_ALLOC
from twolink_pin.sim._kernels.packed_model import JOINT_RECORD as _JR


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz", "reassoc"})
def make_work(nj: int, nv: int) -> Any:
    """Scratch arrays for :func:`forward_dynamics` (allocated once per rollout)."""
    return (
        np.empty((nj, 3, 3)),  # local rotations of liMi
        np.empty((nj, 3)),  # local translations of liMi
        np.empty((nj, 6)),  # spatial velocities
        np.empty((nj, 6)),  # bias accelerations
        np.empty((nj, 6)),  # bias forces
        np.empty(nj),  # composite masses
        np.empty((nj, 3)),  # composite first moments
        np.empty((nj, 3, 3)),  # composite rotational inertias about the joint origins
        np.empty((nv, nv)),  # joint-space inertia, then its Cholesky factor
        np.empty(nv),  # right-hand side
    )


@njit(**FAST_NO_ALLOC)
def forward_dynamics(ints: Any, params: Any, q: Any, v: Any, tau: Any, work: Any, qdd: Any) -> None:
    """Joint accelerations ``qdd`` (written in place) at state ``(q, v)`` under torques ``tau``."""
    rot, trans, vel, acc, frc, mc, hc, ic, mass_matrix, rhs = work
    nj = ints.shape[0]
    nv = q.shape[0]
    tail = nj * _JR
    for k in range(nj):  # forward pass: kinematics, velocities, bias accelerations and forces
        o = k * _JR
        par, kind, iv = ints[k, 0], ints[k, 1], ints[k, 2]
        a0, a1, a2 = params[o], params[o + 1], params[o + 2]
        qi, vi = q[iv], v[iv]
        for r in range(3):
            trans[k, r] = params[o + 12 + r]
        if kind == 0:  # revolute: liMi.R = Rp exp([a] q)
            s, c = math.sin(qi), math.cos(qi)
            t = 1.0 - c
            j00, j01, j02 = c + t * a0 * a0, t * a0 * a1 - s * a2, t * a0 * a2 + s * a1
            j10, j11, j12 = t * a0 * a1 + s * a2, c + t * a1 * a1, t * a1 * a2 - s * a0
            j20, j21, j22 = t * a0 * a2 - s * a1, t * a1 * a2 + s * a0, c + t * a2 * a2
            if ints[k, 3] == 1:  # identity placement rotation: liMi.R = exp([a] q)
                rot[k, 0, 0], rot[k, 0, 1], rot[k, 0, 2] = j00, j01, j02
                rot[k, 1, 0], rot[k, 1, 1], rot[k, 1, 2] = j10, j11, j12
                rot[k, 2, 0], rot[k, 2, 1], rot[k, 2, 2] = j20, j21, j22
            else:
                for r in range(3):
                    p0, p1, p2 = params[o + 3 + 3 * r], params[o + 4 + 3 * r], params[o + 5 + 3 * r]
                    rot[k, r, 0] = p0 * j00 + p1 * j10 + p2 * j20
                    rot[k, r, 1] = p0 * j01 + p1 * j11 + p2 * j21
                    rot[k, r, 2] = p0 * j02 + p1 * j12 + p2 * j22
        else:  # prismatic: liMi.p = pp + Rp a q
            for r in range(3):
                rot[k, r, 0] = params[o + 3 + 3 * r]
                rot[k, r, 1] = params[o + 4 + 3 * r]
                rot[k, r, 2] = params[o + 5 + 3 * r]
                trans[k, r] += (rot[k, r, 0] * a0 + rot[k, r, 1] * a1 + rot[k, r, 2] * a2) * qi
        if par < 0:
            pl0 = pl1 = pl2 = pw0 = pw1 = pw2 = 0.0
            al0, al1, al2 = -params[tail], -params[tail + 1], -params[tail + 2]
            aw0 = aw1 = aw2 = 0.0
        else:
            pl0, pl1, pl2 = vel[par, 0], vel[par, 1], vel[par, 2]
            pw0, pw1, pw2 = vel[par, 3], vel[par, 4], vel[par, 5]
            al0, al1, al2 = acc[par, 0], acc[par, 1], acc[par, 2]
            aw0, aw1, aw2 = acc[par, 3], acc[par, 4], acc[par, 5]
        t0, t1, t2 = trans[k, 0], trans[k, 1], trans[k, 2]
        # parent motion in the child frame: w' = R^T w, l' = R^T (l - p x w)
        x0 = pl0 - (t1 * pw2 - t2 * pw1)
        x1 = pl1 - (t2 * pw0 - t0 * pw2)
        x2 = pl2 - (t0 * pw1 - t1 * pw0)
        y0 = al0 - (t1 * aw2 - t2 * aw1)
        y1 = al1 - (t2 * aw0 - t0 * aw2)
        y2 = al2 - (t0 * aw1 - t1 * aw0)
        rk = rot[k]
        for r in range(3):
            vel[k, r] = rk[0, r] * x0 + rk[1, r] * x1 + rk[2, r] * x2
            vel[k, 3 + r] = rk[0, r] * pw0 + rk[1, r] * pw1 + rk[2, r] * pw2
            acc[k, r] = rk[0, r] * y0 + rk[1, r] * y1 + rk[2, r] * y2
            acc[k, 3 + r] = rk[0, r] * aw0 + rk[1, r] * aw1 + rk[2, r] * aw2
        m0, m1, m2 = a0 * vi, a1 * vi, a2 * vi  # S qd (angular if revolute, linear if prismatic)
        l0, l1, l2 = vel[k, 0], vel[k, 1], vel[k, 2]
        w0, w1, w2 = vel[k, 3], vel[k, 4], vel[k, 5]
        if kind == 0:  # v = v' + (0, m); a += v x (0, m) = (l x m, w x m)
            vel[k, 3] = w0 = w0 + m0
            vel[k, 4] = w1 = w1 + m1
            vel[k, 5] = w2 = w2 + m2
            acc[k, 0] += l1 * m2 - l2 * m1
            acc[k, 1] += l2 * m0 - l0 * m2
            acc[k, 2] += l0 * m1 - l1 * m0
            acc[k, 3] += w1 * m2 - w2 * m1
            acc[k, 4] += w2 * m0 - w0 * m2
            acc[k, 5] += w0 * m1 - w1 * m0
        else:  # v = v' + (m, 0); a += v x (m, 0) = (w x m, 0)
            vel[k, 0] = l0 = l0 + m0
            vel[k, 1] = l1 = l1 + m1
            vel[k, 2] = l2 = l2 + m2
            acc[k, 0] += w1 * m2 - w2 * m1
            acc[k, 1] += w2 * m0 - w0 * m2
            acc[k, 2] += w0 * m1 - w1 * m0
        # f = I a + v x* (I v), with I x = (m xl - h x xw, h x xl + Io xw)
        mass = params[o + 15]
        h0, h1, h2 = params[o + 16], params[o + 17], params[o + 18]
        io = o + 19
        b0, b1, b2 = acc[k, 0], acc[k, 1], acc[k, 2]
        c0, c1, c2 = acc[k, 3], acc[k, 4], acc[k, 5]
        hl0 = mass * l0 - (h1 * w2 - h2 * w1)
        hl1 = mass * l1 - (h2 * w0 - h0 * w2)
        hl2 = mass * l2 - (h0 * w1 - h1 * w0)
        ha0 = h1 * l2 - h2 * l1 + params[io] * w0 + params[io + 1] * w1 + params[io + 2] * w2
        ha1 = h2 * l0 - h0 * l2 + params[io + 3] * w0 + params[io + 4] * w1 + params[io + 5] * w2
        ha2 = h0 * l1 - h1 * l0 + params[io + 6] * w0 + params[io + 7] * w1 + params[io + 8] * w2
        frc[k, 0] = mass * b0 - (h1 * c2 - h2 * c1) + (w1 * hl2 - w2 * hl1)
        frc[k, 1] = mass * b1 - (h2 * c0 - h0 * c2) + (w2 * hl0 - w0 * hl2)
        frc[k, 2] = mass * b2 - (h0 * c1 - h1 * c0) + (w0 * hl1 - w1 * hl0)
        frc[k, 3] = (
            h1 * b2 - h2 * b1 + params[io] * c0 + params[io + 1] * c1 + params[io + 2] * c2
            + (w1 * ha2 - w2 * ha1) + (l1 * hl2 - l2 * hl1)
        )  # fmt: skip
        frc[k, 4] = (
            h2 * b0 - h0 * b2 + params[io + 3] * c0 + params[io + 4] * c1 + params[io + 5] * c2
            + (w2 * ha0 - w0 * ha2) + (l2 * hl0 - l0 * hl2)
        )  # fmt: skip
        frc[k, 5] = (
            h0 * b1 - h1 * b0 + params[io + 6] * c0 + params[io + 7] * c1 + params[io + 8] * c2
            + (w0 * ha1 - w1 * ha0) + (l0 * hl1 - l1 * hl0)
        )  # fmt: skip
        mc[k] = mass
        hc[k, 0], hc[k, 1], hc[k, 2] = h0, h1, h2
        for r in range(3):
            for cc in range(3):
                ic[k, r, cc] = params[io + 3 * r + cc]
    for r in range(nv):
        for cc in range(nv):
            mass_matrix[r, cc] = 0.0
    _backward_pass(ints, params, tau, v, work)
    cholesky(mass_matrix)
    for r in range(nv):
        qdd[r] = rhs[r]
    solve_vector(mass_matrix, qdd)


@njit(**FAST_NO_ALLOC)
def _backward_pass(ints: Any, params: Any, tau: Any, v: Any, work: Any) -> None:
    """Bias torques into ``rhs`` and the composite-rigid-body inertia into the mass matrix."""
    rot, trans, _vel, _acc, frc, mc, hc, ic, mass_matrix, rhs = work
    nj = ints.shape[0]
    nv = v.shape[0]
    tail = nj * _JR
    for k in range(nj - 1, -1, -1):
        o = k * _JR
        par, kind, iv = ints[k, 0], ints[k, 1], ints[k, 2]
        a0, a1, a2 = params[o], params[o + 1], params[o + 2]
        sh = 0 if kind == 1 else 3
        rhs[iv] = (
            tau[iv]
            - params[tail + 3 + nv + iv] * v[iv]
            - (a0 * frc[k, sh] + a1 * frc[k, sh + 1] + a2 * frc[k, sh + 2])
        )
        # F = Yc S: revolute S = (0, a): (-h x a, Io a); prismatic S = (a, 0): (m a, h x a)
        h0, h1, h2 = hc[k, 0], hc[k, 1], hc[k, 2]
        if kind == 0:
            fl0, fl1, fl2 = -(h1 * a2 - h2 * a1), -(h2 * a0 - h0 * a2), -(h0 * a1 - h1 * a0)
            fa0 = ic[k, 0, 0] * a0 + ic[k, 0, 1] * a1 + ic[k, 0, 2] * a2
            fa1 = ic[k, 1, 0] * a0 + ic[k, 1, 1] * a1 + ic[k, 1, 2] * a2
            fa2 = ic[k, 2, 0] * a0 + ic[k, 2, 1] * a1 + ic[k, 2, 2] * a2
            mass_matrix[iv, iv] = a0 * fa0 + a1 * fa1 + a2 * fa2 + params[tail + 3 + iv]
        else:
            fl0, fl1, fl2 = mc[k] * a0, mc[k] * a1, mc[k] * a2
            fa0, fa1, fa2 = h1 * a2 - h2 * a1, h2 * a0 - h0 * a2, h0 * a1 - h1 * a0
            mass_matrix[iv, iv] = a0 * fl0 + a1 * fl1 + a2 * fl2 + params[tail + 3 + iv]
        j = k
        while ints[j, 0] >= 0:  # carry F up the chain of ancestors: f' = (R fl, R fa + p x R fl)
            rj = rot[j]
            p0, p1, p2 = trans[j, 0], trans[j, 1], trans[j, 2]
            g0 = rj[0, 0] * fl0 + rj[0, 1] * fl1 + rj[0, 2] * fl2
            g1 = rj[1, 0] * fl0 + rj[1, 1] * fl1 + rj[1, 2] * fl2
            g2 = rj[2, 0] * fl0 + rj[2, 1] * fl1 + rj[2, 2] * fl2
            e0 = rj[0, 0] * fa0 + rj[0, 1] * fa1 + rj[0, 2] * fa2 + p1 * g2 - p2 * g1
            e1 = rj[1, 0] * fa0 + rj[1, 1] * fa1 + rj[1, 2] * fa2 + p2 * g0 - p0 * g2
            e2 = rj[2, 0] * fa0 + rj[2, 1] * fa1 + rj[2, 2] * fa2 + p0 * g1 - p1 * g0
            fl0, fl1, fl2, fa0, fa1, fa2 = g0, g1, g2, e0, e1, e2
            j = ints[j, 0]
            oj = j * _JR
            b0, b1, b2 = params[oj], params[oj + 1], params[oj + 2]
            if ints[j, 1] == 0:
                entry = b0 * fa0 + b1 * fa1 + b2 * fa2
            else:
                entry = b0 * fl0 + b1 * fl1 + b2 * fl2
            jv = ints[j, 2]
            mass_matrix[iv, jv] = entry
            mass_matrix[jv, iv] = entry
        if par < 0:
            continue
        rk = rot[k]
        p0, p1, p2 = trans[k, 0], trans[k, 1], trans[k, 2]
        # bias force to the parent
        g0 = rk[0, 0] * frc[k, 0] + rk[0, 1] * frc[k, 1] + rk[0, 2] * frc[k, 2]
        g1 = rk[1, 0] * frc[k, 0] + rk[1, 1] * frc[k, 1] + rk[1, 2] * frc[k, 2]
        g2 = rk[2, 0] * frc[k, 0] + rk[2, 1] * frc[k, 1] + rk[2, 2] * frc[k, 2]
        frc[par, 0] += g0
        frc[par, 1] += g1
        frc[par, 2] += g2
        for r in range(3):
            frc[par, 3 + r] += rk[r, 0] * frc[k, 3] + rk[r, 1] * frc[k, 4] + rk[r, 2] * frc[k, 5]
        frc[par, 3] += p1 * g2 - p2 * g1
        frc[par, 4] += p2 * g0 - p0 * g2
        frc[par, 5] += p0 * g1 - p1 * g0
        # composite inertia to the parent: m, h' = R h + m p,
        # Io' = R Io R^T - (Rh p^T + p Rh^T - 2 (p.Rh) 1) - m (p p^T - |p|^2 1)
        m = mc[k]
        rh0 = rk[0, 0] * h0 + rk[0, 1] * h1 + rk[0, 2] * h2
        rh1 = rk[1, 0] * h0 + rk[1, 1] * h1 + rk[1, 2] * h2
        rh2 = rk[2, 0] * h0 + rk[2, 1] * h1 + rk[2, 2] * h2
        mc[par] += m
        hc[par, 0] += rh0 + m * p0
        hc[par, 1] += rh1 + m * p1
        hc[par, 2] += rh2 + m * p2
        pdot = p0 * rh0 + p1 * rh1 + p2 * rh2
        pp = p0 * p0 + p1 * p1 + p2 * p2
        pv = (p0, p1, p2)
        hv = (rh0, rh1, rh2)
        for r in range(3):
            t0 = ic[k, 0, 0] * rk[r, 0] + ic[k, 0, 1] * rk[r, 1] + ic[k, 0, 2] * rk[r, 2]
            t1 = ic[k, 1, 0] * rk[r, 0] + ic[k, 1, 1] * rk[r, 1] + ic[k, 1, 2] * rk[r, 2]
            t2 = ic[k, 2, 0] * rk[r, 0] + ic[k, 2, 1] * rk[r, 1] + ic[k, 2, 2] * rk[r, 2]
            for cc in range(3):  # (R Io R^T)[cc, r] = R[cc, :] . (Io R[r, :])
                val = rk[cc, 0] * t0 + rk[cc, 1] * t1 + rk[cc, 2] * t2
                val -= hv[cc] * pv[r] + pv[cc] * hv[r] + m * pv[cc] * pv[r]
                if cc == r:
                    val += 2.0 * pdot + m * pp
                ic[par, cc, r] += val
