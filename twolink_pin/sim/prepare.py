"""Checking the arguments of :func:`~twolink_pin.simulate` / :func:`~twolink_pin.simulate_batch`
(and their :class:`~twolink_pin.sim.options.RolloutOptions`) into the kernels' packed inputs
(:class:`Problem`, always with a leading trial axis B; :mod:`._kernels.inputs`), and running it
on the compiled or the Pinocchio path (:func:`run`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from twolink_pin._validation import (
    FloatArray,
    as_scalar,
    check_finite,
    holds_text_or_bool,
    plain_array,
)
from twolink_pin.exceptions import InputError
from twolink_pin.model.arm_like import arm_parts
from twolink_pin.sim import effect_inputs as fx
from twolink_pin.sim._kernels.inputs import (
    FB_CONTINUOUS,
    FB_NONE,
    FB_SAMPLED,
    FX_ELASTIC,
    FX_QUANTIZE,
    JOINT_FIELDS,
    KD,
    KP,
    Q_STEP,
    TAU_HI,
    TAU_LO,
    KernelInputs,
    KernelOutputs,
    KernelSettings,
    trials,
)
from twolink_pin.sim._kernels.packed_model import PackedModel, pack_model, unsupported_reason
from twolink_pin.sim.options import RolloutOptions, as_options
from twolink_pin.sim.records import PDFeedback, SimResult

#: a reference may start this far [rad] from q0 before it warns (or raises with ``strict``)
START_ATOL = 1e-9


@dataclass(frozen=True)
class Problem:
    """B trials ready for a kernel: the models and the packed kernel inputs (leading axis B).

    ``q0`` and ``v0`` are the nominal initial states ``(B, nq)``, ``(B, nv)``; the kernel
    inputs carry them with each trial's initial-state variation (if any) added.
    """

    models: list[Any]  # one pin.Model per arm (1 or B)
    dampings: list[FloatArray]
    packed: list[PackedModel] | None  # None: the Pinocchio path
    inputs: KernelInputs
    settings: KernelSettings
    q0: FloatArray
    v0: FloatArray


def _kernel_array(x: Any) -> FloatArray:
    """A C-contiguous, aligned, *writable* float64 copy or view: one numba signature for all."""
    return np.require(x, dtype=np.float64, requirements=("C", "A", "W"))


def _float_array(name: str, x: Any) -> FloatArray:
    """``x`` as a float array, or an :class:`InputError` naming ``name``."""
    if isinstance(x, np.ndarray) and x.dtype == np.float64 and type(x) is np.ndarray:
        return x
    x = plain_array(name, x)
    if holds_text_or_bool(x):
        raise InputError(
            f"{name}: expected real numbers, got {type(x).__name__} of text or booleans", name
        )
    try:
        arr = np.asarray(x)
        if arr.dtype.kind == "c":  # before the cast, which would drop the imaginary part
            raise InputError(
                f"{name}: expected real numbers, got dtype {arr.dtype} (complex)", name
            )
        return np.asarray(arr, dtype=float)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(
            f"{name}: expected real numbers, got {type(x).__name__} ({exc})", name
        ) from None


#: float64 arrays of ``(B, N + 1, nv)`` a rollout keeps (states, inputs, noise, outputs)
_ROLLOUT_ARRAYS = 12


def _check_rollout_size(shape: tuple[int, ...], nq: int, nv: int) -> None:
    """Refuse a rollout whose arrays would not fit the memory budget (a broadcast ``U`` of
    10^8 rows costs nothing until it is copied)."""
    from twolink_pin.experiments.memory_budget import format_size, memory_budget

    b = int(np.prod(shape[:-2])) if len(shape) > 2 else 1
    n = int(shape[-2])
    need = 8.0 * _ROLLOUT_ARRAYS * b * (n + 1) * (nq + nv)
    budget, source = memory_budget()
    if need > budget:
        raise InputError(
            f"U: a rollout of {b} x {n} samples on {nv} joints needs about {format_size(need)}, "
            f"over the memory budget of {format_size(budget)} ({source}); simulate fewer or "
            "shorter trials",
            "U",
        )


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
    if int(first.nv) < 1:  # a model with no joint has nothing to simulate
        name = "arm" if len(models) == 1 else "arms[0]"
        raise InputError(
            f"{name}: expected a model with at least one joint, got nq={first.nq}, nv={first.nv}",
            name,
        )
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


def _joint_table(
    feedback: PDFeedback | None, options: RolloutOptions, b: int, model: Any, dt: float
) -> FloatArray:
    """The kernels' per-joint parameters ``(B, nv, JOINT_FIELDS)`` (:mod:`._kernels.inputs`)."""
    nv = int(model.nv)
    joints = np.zeros((b, nv, JOINT_FIELDS))
    fx.fill_joint_table(joints, options.effects, model, dt, options.substeps)
    if feedback is not None:
        joints[:, :, KP], joints[:, :, KD] = feedback.gains(nv)
    limit = options.torque_limit
    if limit is None:
        joints[:, :, TAU_LO], joints[:, :, TAU_HI] = -np.inf, np.inf
    else:
        joints[:, :, TAU_LO], joints[:, :, TAU_HI] = limit.bounds(nv)
    return joints


def prepare(
    arms: Sequence[Any],
    U: ArrayLike,
    dt: float,
    q0: ArrayLike | None,
    v0: ArrayLike | None,
    feedback: PDFeedback | None,
    reference: Any,
    options: RolloutOptions | None,
    *,
    seeds: Sequence[Any],
    batched: bool,
) -> Problem:
    """Check every argument (errors name it) and build the :class:`Problem`."""
    opts = as_options(options)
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
    _check_rollout_size(u.shape, nq, nv)  # before a copy or a mask of U is made
    check_finite("U", u)
    u = _kernel_array(u.reshape(-1, *u.shape[-2:]))
    b, n = u.shape[0], u.shape[1]
    if len(arms) not in (1, b):
        raise InputError(f"arms: expected 1 or B = {b} arms (one per trial), got {len(arms)}", "U")
    dt_ = as_scalar("dt", dt, low=0.0, strict=True)
    if feedback is not None and not isinstance(feedback, PDFeedback):
        raise InputError(
            f"feedback: expected a PDFeedback, got {type(feedback).__name__}", "feedback"
        )
    if feedback is not None and reference is None:
        raise InputError(
            "reference: required with feedback (what should the PD loop track?)", "reference"
        )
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
            _check_start(qref, q0_, opts.strict)
    v0_ = np.zeros((b, nv)) if v0 is None else _per_trial("v0", v0, (nv,), b, batched)
    joints = _joint_table(feedback, opts, b, models[0], dt_)
    mode = FB_NONE
    if feedback is not None:
        mode = FB_SAMPLED if feedback.mode == "sampled" else FB_CONTINUOUS
    effects = opts.effects
    fx.check_feedback_mode(effects, mode == FB_CONTINUOUS)
    fx.warn_stiff_friction(effects, models[0], q0_[0], dt_ / opts.substeps)
    w, noise_q, noise_v = np.zeros((b, n, nv)), np.zeros((b, n + 1, nv)), np.zeros((b, n + 1, nv))
    q_start, v_start = _kernel_array(q0_), _kernel_array(v0_)
    random = effects is not None and effects.random
    if opts.noise is not None or random:
        q_start, v_start = q_start.copy(), v_start.copy()
        for i in range(b):
            seed = seeds[i]
            rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
            if opts.noise is not None:
                w[i], noise_q[i], noise_v[i] = opts.noise.draw(rng, n, nv)
            if random:
                assert effects is not None
                dq0, dv0, eta = fx.draw_trial(effects, rng, n, nv, dt_)
                q_start[i] = _shift(models[0], q_start[i], dq0)
                v_start[i] += dv0
                w[i] += eta
    if effects is not None and effects.load is not None:
        w += fx.repeating_load(effects.load, n, nv, dt_)
    tau0 = fx.torque_before(effects, models, q_start, joints)
    packed = _pack(models, [p[1] for p in parts], opts.method)
    inputs = KernelInputs(
        joints=joints,
        q0=q_start,
        v0=v_start,
        u=u,
        q_ref=qref,
        v_ref=vref,
        w=w,
        noise_q=noise_q,
        noise_v=noise_v,
        tau0=tau0,
        theta0=fx.motor_start(effects, models, q_start, joints),
    )
    settings = KernelSettings(
        dt=dt_, substeps=opts.substeps, feedback=mode, max_speed=float(opts.max_speed),
        delay=0 if effects is None else effects.delay, effects=fx.flags(effects),
    )  # fmt: skip
    return Problem(models, [p[1] for p in parts], packed, inputs, settings, _kernel_array(q0_), v0_)


def _shift(model: Any, q: FloatArray, dq: FloatArray) -> FloatArray:
    """``q`` moved by the tangent vector ``dq`` (plain addition when ``nq == nv``)."""
    if model.nq == model.nv:
        return q + dq
    return np.asarray(pin.integrate(model, q, dq))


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


def _run_compiled(p: Problem, threads: int, outputs: KernelOutputs) -> None:
    """The compiled kernel over all trials: chunks of trials in ``threads`` Python threads."""
    from twolink_pin.sim._kernels import rk4_numba as kernel

    assert p.packed is not None
    ints = p.packed[0].ints
    b = p.inputs.u.shape[0]
    params = _kernel_array(
        np.broadcast_to(np.stack([pk.params for pk in p.packed]), (b, p.packed[0].params.size))
    )

    def chunk(start: int, stop: int) -> None:
        kernel.rollout_trials(
            ints,
            params[start:stop],
            trials(p.inputs, start, stop),
            p.settings,
            trials(outputs, start, stop),
        )

    workers = min(threads, b)
    if workers == 1:
        chunk(0, b)
        return
    from concurrent.futures import ThreadPoolExecutor

    edges = np.linspace(0, b, min(b, 4 * workers) + 1).astype(int)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(chunk, edges[:-1], edges[1:]))


def _motor_outputs(settings: KernelSettings, b: int, n: int, nv: int) -> dict[str, FloatArray]:
    """The motor-side outputs of a rollout with elastic joints (none without)."""
    if not settings.effects & FX_ELASTIC:
        return {}
    return {"q_motor": np.empty((b, n + 1, nv)), "v_motor": np.empty((b, n + 1, nv))}


def run(problem: Problem, threads: int) -> SimResult:
    """Roll every trial of ``problem`` (``threads`` for the compiled path) into a batch result."""
    p, x = problem, problem.inputs
    b, n, nv = x.u.shape
    nq = x.q0.shape[1]
    out = KernelOutputs(
        q=np.empty((b, n + 1, nq)),
        v=np.empty((b, n + 1, nv)),
        tau=np.empty((b, n, nv)),
        status=np.full(b, -1, dtype=np.int64),
        tau_cmd=np.empty((b, n, nv)),
        **_motor_outputs(p.settings, b, n, nv),
    )
    if p.packed is not None:
        _run_compiled(p, threads, out)
    else:
        from twolink_pin.sim._kernels import rk4_pinocchio

        rk4_pinocchio.rollout_trials(p.models, p.dampings, x, p.settings, out)
    q, v = out.q, out.v
    elastic = bool(p.settings.effects & FX_ELASTIC)
    if elastic:  # the encoders sit on the motors
        q, v = out.q_motor, out.v_motor
    if nq == nv and p.settings.effects & FX_QUANTIZE:
        q_meas = np.stack(
            [fx.measured_positions(q[i], x.noise_q[i], x.joints[i, :, Q_STEP]) for i in range(b)]
        )
    elif nq == nv:
        q_meas = q + x.noise_q
    else:
        model = p.models[0]
        q_meas = np.array(
            [
                [pin.integrate(model, qi, ni) for qi, ni in zip(qb, nb, strict=True)]
                for qb, nb in zip(q, x.noise_q, strict=True)
            ]
        ).reshape(q.shape)
    at = tuple(None if s < 0 else int(s) for s in out.status)
    return SimResult(
        t=np.arange(n + 1) * p.settings.dt, q=out.q, v=out.v, tau=out.tau, tau_cmd=out.tau_cmd,
        q_meas=q_meas, q_motor=out.q_motor if elastic else None,
        v_motor=out.v_motor if elastic else None,
        v_meas=v + x.noise_v, status=tuple("ok" if a is None else "diverged" for a in at),
        diverged_at=at, method="pinocchio" if p.packed is None else "numba", dt=p.settings.dt,
    )  # fmt: skip
