r"""The rigid-body unknowns and the residual in one least-squares problem.

Along the trials' references, what the feedforward needs beyond the model arm's inverse
dynamics is linear in both the unknown parameters :math:`\phi` (their torque regressor
:math:`A`, :mod:`~twolink_pin.identification.regressor`) and the residual weights :math:`w_i`
of each joint (the basis :math:`\Phi_i`, :mod:`~twolink_pin.transfer.basis`):

.. math::

    u - \tau_{model} = A (\phi - \phi_0) + \operatorname{blockdiag}(\Phi_i)\, w .

Solved together (ridge on unit-RMS columns, one weight chosen by leave-one-group-out as in
:mod:`~twolink_pin.transfer.ridge_cv`), a constant-sign friction and a payload's gravity are
told apart as well as the motions allow; fitting them in turn converges slowly where the two
are nearly collinear. The residual found here is what the identification is then given to
subtract (:class:`~twolink_pin.transfer.FeedforwardModel`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from twolink_pin._validation import FloatArray


def unknown_columns(arm: Any, layout: Any, q: FloatArray, v: FloatArray, a: FloatArray) -> Any:
    """The unknowns' torque columns ``(n, nv, n_parameters)`` at the points ``(q, v, a)``."""
    from twolink_pin.identification import regressor

    y_full = regressor.joint_regressors(arm.model, arm.data, q, v, a)
    return regressor.columns(y_full, v, a, layout)


def _gram(a: FloatArray, phi: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Normal matrix and right-hand side of ``[A | blockdiag(Phi_i)]`` (scaled) over rows."""
    nv, n_par = a.shape[1], a.shape[2]
    k = phi.shape[2]
    p = n_par + nv * k
    g = np.zeros((p, p))
    b = np.zeros(p)
    g[:n_par, :n_par] = np.einsum("nip,niq->pq", a, a)
    b[:n_par] = np.einsum("nip,ni->p", a, y)
    for i in range(nv):
        s = slice(n_par + i * k, n_par + (i + 1) * k)
        g[:n_par, s] = a[:, i, :].T @ phi[:, i, :]
        g[s, :n_par] = g[:n_par, s].T
        g[s, s] = phi[:, i, :].T @ phi[:, i, :]
        b[s] = phi[:, i, :].T @ y[:, i]
    return g, b


def joint_residual(
    a: FloatArray, phi: FloatArray, y: FloatArray, groups: np.ndarray, grid: FloatArray
) -> FloatArray:
    """The residual weights ``(nv, k)`` of the joint fit of ``y ≈ A dphi + Phi w``.

    Args:
        a: unknowns' columns ``(n, nv, n_par)``.
        phi: residual basis ``(n, nv, k)``.
        y: ``(n, nv)`` what the model arm misses [N m].
        groups: ``(n,)`` fold label of each point (at least two distinct).
        grid: candidate ridge weights.
    """
    n, nv, n_par = a.shape
    k = phi.shape[2]
    sa = np.sqrt(np.mean(a**2, axis=(0, 1)))
    sp = np.sqrt(np.mean(phi**2, axis=0))  # (nv, k)
    sa[sa == 0], sp[sp == 0] = 1.0, 1.0
    a_s, phi_s = a / sa, phi / sp
    labels = np.unique(groups)
    parts = {g: _gram(a_s[groups == g], phi_s[groups == g], y[groups == g]) for g in labels}
    g_all = sum(p[0] for p in parts.values())
    b_all = sum(p[1] for p in parts.values())
    eye = np.eye(n_par + nv * k)
    sse = np.zeros(len(grid))
    for g in labels:
        test = groups == g
        gt, bt = g_all - parts[g][0], b_all - parts[g][1]
        m = int(np.count_nonzero(~test)) * nv
        for j, lam in enumerate(grid):
            x = np.linalg.solve(gt + lam * m * eye, bt)
            pred = np.einsum("nip,p->ni", a_s[test], x[:n_par])
            pred += np.einsum("nik,ik->ni", phi_s[test], x[n_par:].reshape(nv, k))
            sse[j] += float(np.sum((y[test] - pred) ** 2))
    best = len(grid) - 1 - int(np.argmin(sse[::-1]))
    x = np.linalg.solve(g_all + float(grid[best]) * n * nv * eye, b_all)
    return np.asarray(x[n_par:].reshape(nv, k) / sp)
