"""Checking the arguments of :func:`~twolink_pin.simulate` / :func:`~twolink_pin.simulate_batch`
into kernel-ready arrays (:class:`Problem`, always with a leading trial axis B), and running it
on the compiled or the Pinocchio path (:func:`run`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray, as_scalar, check_finite
from twolink_pin.exceptions import InputError
from twolink_pin.model.arm_like import arm_parts
from twolink_pin.sim._kernels.packed_model import PackedModel, pack_model, unsupported_reason
from twolink_pin.sim.records import Noise, PDFeedback, SimResult

#: a reference may start this far [rad] from q0 before it warns (or raises with ``strict``)
START_ATOL = 1e-9


@dataclass(frozen=True)
class Problem:
    """B trials ready for a kernel: per-trial arrays with a leading axis B."""

    models: list[Any]  # one pin.Model per arm (1 or B)
    dampings: list[FloatArray]
    packed: list[PackedModel] | None  # None: the Pinocchio path
    u: FloatArray  # (B, N, nv)
    dt: float
    substeps: int
    mode: int  # 0 none, 1 sampled, 2 continuous
    kp: FloatArray  # (nv,)
    kd: FloatArray
    qref: FloatArray  # (B, N, nq)
    vref: FloatArray  # (B, N, nv)
    lo: FloatArray  # (nv,)
    hi: FloatArray
    w: FloatArray  # (B, N, nv)
    noise_q: FloatArray  # (B, N+1, nv)
    noise_v: FloatArray
    q0: FloatArray  # (B, nq)
    v0: FloatArray  # (B, nv)
    max_speed: float


def _kernel_array(x: Any) -> FloatArray:
    """A C-contiguous, aligned, *writable* float64 copy or view: one numba signature for all."""
    return np.require(x, dtype=np.float64, requirements=("C", "A", "W"))


def _float_array(name: str, x: Any) -> FloatArray:
    """``x`` as a float array, or an :class:`InputError` naming ``name``."""
    if isinstance(x, np.ndarray) and x.dtype == np.float64:
        return x
    try:
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"{name}: expected real numbers, got {type(x).__name__} ({exc})", name
        ) from None


def _per_trial(name: str, x: Any, shape: tuple[int, ...], b: int, batched: bool) -> FloatArray:
    """``x`` of ``shape`` (shared) or, in a batch, ``(B, *shape)``, as a ``(B, *shape)`` array."""
    arr = _float_array(name, x)
    if arr.shape == shape:
        arr = np.broadcast_to(arr, (b, *shape))
    elif not (batched and arr.shape == (b, *shape)):
        want = f"{shape}" + (f" or {(b, *shape)}" if batched else "")
        raise InputError(f"{name}: expected shape {want}, got shape {arr.shape}", name)
    check_finite(name, arr)
    return _kernel_array(arr)


def _reference(
    reference: Any, n: int, nq: int, nv: int, dt: float, b: int, batched: bool
) -> tuple[FloatArray, FloatArray]:
    """Reference positions ``(B, N, nq)`` and velocities ``(B, N, nv)`` on ``t_0..t_{N-1}``."""
    q = _float_array("reference", getattr(reference, "q", reference))
    vel = getattr(reference, "v", None)
    lead = q.shape[:-2] if q.ndim >= 2 else ()
    rows = q.shape[-2] if q.ndim >= 2 else -1
    if q.ndim < 2 or q.shape[-1] != nq or rows not in (n, n + 1) or lead not in ((), (b,)):
        want = f"({n + 1}, {nq}) or ({n}, {nq})" + (f", optionally with leading {b}" * batched)
        raise InputError(f"reference: expected shape {want}, got shape {q.shape}", "reference")
    if lead and not batched:
        raise InputError(f"reference: expected shape ({n + 1}, {nq}), got {q.shape}", "reference")
    check_finite("reference", q)
    if vel is None:
        if nq != nv:
            raise InputError("reference: give velocities (a Reference) when nq != nv", "reference")
        if rows < 3:
            raise InputError(
                f"reference: need >= 3 samples for velocities, got {rows}", "reference"
            )
        vel = np.gradient(q, dt, axis=-2, edge_order=2)
    vel = _float_array("reference.v", vel)
    if vel.shape[:-1] != q.shape[:-1] or vel.shape[-1] != nv:
        raise InputError(
            f"reference.v: expected shape {(*q.shape[:-1], nv)}, got {vel.shape}", "reference"
        )
    check_finite("reference.v", vel)
    q_b = _kernel_array(np.broadcast_to(q[..., :n, :], (b, n, nq)))
    v_b = _kernel_array(np.broadcast_to(vel[..., :n, :], (b, n, nv)))
    return q_b, v_b


def _check_start(qref: FloatArray, q0: FloatArray, strict: bool) -> None:
    """Warn (raise with ``strict``) if a trial's reference starts away from its ``q0``."""
    from twolink_pin.sim.references import check_start

    worst = int(np.argmax(np.max(np.abs(qref[:, 0] - q0), axis=1)))
    check_start(qref[worst], q0[worst], strict=strict, atol=START_ATOL, stacklevel=5)


def _check_structure(models: Sequence[Any]) -> None:
    first = models[0]
    for i, m in enumerate(models[1:], start=1):
        same = m.nq == first.nq and m.nv == first.nv and list(m.parents) == list(first.parents)
        same = same and all(
            m.joints[j].shortname() == first.joints[j].shortname() for j in range(m.njoints)
        )
        if not same:
            raise InputError(
                f"arms[{i}]: expected the structure of arms[0] (nq={first.nq}, nv={first.nv}, "
                f"parents {list(first.parents)}), got nq={m.nq}, nv={m.nv}, "
                f"parents {list(m.parents)}",
                "arms",
            )


def prepare(
    arms: Sequence[Any], U: ArrayLike, dt: float, q0: ArrayLike | None, v0: ArrayLike | None,
    feedback: PDFeedback | None, reference: Any, *, torque_limit: ArrayLike | None,
    noise: Noise | None, seeds: Sequence[Any], substeps: int, max_speed: float, method: str,
    strict: bool, batched: bool,
) -> Problem:  # fmt: skip
    """Check every argument (errors name it) and build the :class:`Problem`."""
    parts = [arm_parts(a, "arm" if len(arms) == 1 else f"arms[{i}]") for i, a in enumerate(arms)]
    models = [p[0] for p in parts]
    _check_structure(models)
    nq, nv = int(models[0].nq), int(models[0].nv)
    u = _float_array("U", U)
    want = (f"(B, N, {nv})", 3) if batched else (f"(N, {nv})", 2)
    if u.ndim != want[1] or u.shape[-1] != nv or u.shape[-2] < 1:
        raise InputError(f"U: expected shape {want[0]} with N >= 1, got shape {u.shape}", "U")
    if batched and u.shape[0] < 1:
        raise InputError(f"U: expected at least one trial (B >= 1), got shape {u.shape}", "U")
    check_finite("U", u)
    u = _kernel_array(u.reshape(-1, *u.shape[-2:]))
    b, n = u.shape[0], u.shape[1]
    if len(arms) not in (1, b):
        raise InputError(f"arms: expected 1 or B = {b} arms (one per trial), got {len(arms)}", "U")
    dt_ = as_scalar("dt", dt, low=0.0, strict=True)
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise InputError(f"substeps: expected an integer >= 1, got {substeps!r}", "substeps")
    speed = (
        np.inf if max_speed == np.inf else as_scalar("max_speed", max_speed, low=0.0, strict=True)
    )
    if method not in ("auto", "numba", "pinocchio"):
        raise InputError(f"method: expected 'auto', 'numba' or 'pinocchio', got {method!r}")
    if feedback is not None and not isinstance(feedback, PDFeedback):
        raise InputError(f"feedback: expected a PDFeedback, got {type(feedback).__name__}")
    if feedback is not None and reference is None:
        raise InputError("reference: required with feedback (what should the PD loop track?)")
    if reference is not None:
        qref, vref = _reference(reference, n, nq, nv, dt_, b, batched)
    else:
        qref, vref = np.zeros((b, n, nq)), np.zeros((b, n, nv))
        qref[:] = pin.neutral(models[0])
    if q0 is None:
        q0_ = (
            qref[:, 0].copy() if reference is not None else np.tile(pin.neutral(models[0]), (b, 1))
        )
    else:
        q0_ = _per_trial("q0", q0, (nq,), b, batched)
        if reference is not None and nq == nv:
            _check_start(qref, q0_, strict)
    v0_ = np.zeros((b, nv)) if v0 is None else _per_trial("v0", v0, (nv,), b, batched)
    kp, kd = feedback.gains(nv) if feedback is not None else (np.zeros(nv), np.zeros(nv))
    mode = 0 if feedback is None else (1 if feedback.mode == "sampled" else 2)
    if torque_limit is None:
        hi = np.full(nv, np.inf)
    else:
        hi = _float_array("torque_limit", torque_limit)
        hi = np.full(nv, float(hi)) if hi.ndim == 0 else hi
        if hi.shape != (nv,) or not np.all(hi > 0):
            raise InputError(
                f"torque_limit: expected a scalar or ({nv},) of values > 0, got {torque_limit!r}",
                "torque_limit",
            )
    w, noise_q, noise_v = np.zeros((b, n, nv)), np.zeros((b, n + 1, nv)), np.zeros((b, n + 1, nv))
    if noise is not None:
        if not isinstance(noise, Noise):
            raise InputError(f"noise: expected a Noise, got {type(noise).__name__}", "noise")
        for i in range(b):
            seed = seeds[i]
            rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
            w[i], noise_q[i], noise_v[i] = noise.draw(rng, n, nv)
    packed = _pack(models, [p[1] for p in parts], method)
    return Problem(
        models, [p[1] for p in parts], packed, u, dt_, int(substeps), mode, kp, kd, qref, vref,
        -hi, hi, w, noise_q, noise_v, q0_, v0_, speed,
    )  # fmt: skip


def _pack(models: list[Any], dampings: list[FloatArray], method: str) -> list[PackedModel] | None:
    if method == "pinocchio":
        return None
    reason = unsupported_reason(models[0])
    if reason is not None:
        if method == "numba":
            raise InputError(f"method: 'numba' cannot take this model ({reason})", "method")
        return None
    packed = [pack_model(m, d) for m, d in zip(models, dampings, strict=True)]
    return [p for p in packed if p is not None]


def _run_compiled(
    p: Problem, threads: int, q: FloatArray, v: FloatArray, tau: FloatArray, status: Any
) -> None:
    """The compiled kernel over all trials: chunks of trials in ``threads`` Python threads."""
    from twolink_pin.sim._kernels import rk4_numba as kernel

    assert p.packed is not None
    ints = p.packed[0].ints
    b, _, nv = p.u.shape
    params = _kernel_array(
        np.broadcast_to(np.stack([pk.params for pk in p.packed]), (b, p.packed[0].params.size))
    )
    kp, kd, lo, hi = (_kernel_array(np.broadcast_to(x, (b, nv))) for x in (p.kp, p.kd, p.lo, p.hi))
    per_trial = (params, p.u, p.q0, p.v0, kp, kd, p.qref, p.vref, lo, hi, p.w, p.noise_q, p.noise_v)
    outputs = (q, v, tau, status)

    def chunk(lo_b: int, hi_b: int) -> None:
        a = [x[lo_b:hi_b] for x in per_trial]
        o = [x[lo_b:hi_b] for x in outputs]
        kernel.rollout_serial(
            ints, a[0], a[1], p.dt, p.substeps, a[2], a[3], p.mode, a[4], a[5], a[6],
            a[7], a[8], a[9], a[10], a[11], a[12], p.max_speed, o[0], o[1], o[2], o[3],
        )  # fmt: skip

    workers = min(threads, b)
    if workers == 1:
        chunk(0, b)
        return
    from concurrent.futures import ThreadPoolExecutor

    edges = np.linspace(0, b, min(b, 4 * workers) + 1).astype(int)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(chunk, edges[:-1], edges[1:]))


def run(problem: Problem, threads: int) -> SimResult:
    """Roll every trial of ``problem`` (``threads`` for the compiled path) into a batch result."""
    p = problem
    b, n, nv = p.u.shape
    nq = p.q0.shape[1]
    q, v, tau = np.empty((b, n + 1, nq)), np.empty((b, n + 1, nv)), np.empty((b, n, nv))
    status = np.full(b, -1, dtype=np.int64)
    if p.packed is not None:
        _run_compiled(p, threads, q, v, tau, status)
    else:
        from twolink_pin.sim._kernels import rk4_pinocchio as _rk4_pinocchio

        for i in range(b):
            j = i if len(p.models) > 1 else 0
            status[i] = _rk4_pinocchio.rollout(
                p.models[j], p.dampings[j], p.u[i], p.dt, p.substeps, p.q0[i], p.v0[i], p.mode,
                p.kp, p.kd, p.qref[i], p.vref[i], p.lo, p.hi, p.w[i], p.noise_q[i],
                p.noise_v[i], p.max_speed, q[i], v[i], tau[i],
            )  # fmt: skip
    if nq == nv:
        q_meas = q + p.noise_q
    else:
        model = p.models[0]
        q_meas = np.array(
            [
                [pin.integrate(model, qi, ni) for qi, ni in zip(qb, nb, strict=True)]
                for qb, nb in zip(q, p.noise_q, strict=True)
            ]
        ).reshape(q.shape)
    at = tuple(None if s < 0 else int(s) for s in status)
    return SimResult(
        t=np.arange(n + 1) * p.dt, q=q, v=v, tau=tau, q_meas=q_meas, v_meas=v + p.noise_v,
        status=tuple("ok" if a is None else "diverged" for a in at), diverged_at=at,
        method="pinocchio" if p.packed is None else "numba", dt=p.dt,
    )  # fmt: skip
