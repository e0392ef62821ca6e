"""Cost of identifying an arm from one trial, and (``--accuracy``) issue 13's accuracy targets.

Run from the repository root::

    python benchmarks/bench_identify.py              # Panda timings, N = 8000
    python benchmarks/bench_identify.py --accuracy   # + UR5 payload and two-link numbers

Issue 13's target: the identification of a 7-DOF Panda trial (N = 8000, fingers locked) takes
<= 2 s. The trial: a quintic between two configurations over 6 s of 8 s at 1 ms, the model's
inverse dynamics as feedforward plus PD feedback, on a true arm whose links differ from the
model's (random consistent perturbations) and which carries a 1 kg payload at the hand, with
1e-4 rad of output noise. The baseline measured in the same run is the regressor alone: N
calls of ``pin.computeJointTorqueRegressor`` (what a per-sample identification would cost just
to form its equations). Every time is the median of ``--repeat`` runs, interleaved with the
baseline so both see the same load; BLAS runs single-threaded, as in the tests (on a shared
2-core machine OpenBLAS threads make these small factorizations several times slower).

``--accuracy`` (about 2 minutes) prints (a) the UR5 with a 2 kg payload at ``tool0`` the model
does not know: the payload estimates with standard errors after one and after three trials
of 5 s moves (6 s trials, seeds 0, 1, 2); (b) the two-link arm with all 20 link parameters
unknown: the largest relative error of the base parameters on exact data, on noise-free
simulated trials (energy and torque formulations), and with noise the share of 100 seeded
runs whose true base parameters lie within 3 standard errors; (c) the energy formulation
against the torque one, with and without noise; (d) the cutoff's trade-off between
noise-driven bias (it grows as about the fifth power of the cutoff) and the filter's
commutation error.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_limits

from twolink_pin import (
    Arm,
    Noise,
    PDFeedback,
    RolloutOptions,
    example_robot_urdf,
    quintic_reference,
    simulate,
)
from twolink_pin.identification import TrialData, identify
from twolink_pin.identification._arm_update import arm_with, dynamic_parameters
from twolink_pin.identification.parameters import random_body

FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
PANDA_START = np.array([0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8])
PANDA_GOAL = np.array([1.0, 0.2, -0.6, -1.4, 0.7, 2.4, -0.4])


def _median(funcs: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Median wall time [s] of each function, interleaved."""
    times: dict[str, list[float]] = {k: [] for k in funcs}
    for f in funcs.values():
        f()
    for _ in range(repeat):
        for k, f in funcs.items():
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def _panda_trial(n: int, dt: float) -> tuple[Arm, object, np.ndarray]:
    model = Arm.from_urdf(example_robot_urdf("panda"), locked_joints=FINGERS)
    rng = np.random.default_rng(0)
    pi = dynamic_parameters(model)
    for j in range(len(pi)):  # each link 0-20 % off, in mass, centre and inertia alike
        pi[j] = 0.85 * pi[j] + 0.15 * random_body(rng, max(pi[j][0], 0.1), 0.1)
    tcp = model.model.frames[model.frame_id("panda_hand_tcp")]
    payload = tcp.placement.act(pin.Inertia.FromSphere(1.0, 0.04))
    pi[tcp.parentJoint - 1] += payload.toDynamicParameters()
    true = arm_with(model, pi)
    ref = quintic_reference(PANDA_START, PANDA_GOAL, N=n, dt=dt, duration=0.75 * n * dt)
    m, d = model.model, model.data
    u = np.array([pin.rnea(m, d, ref.q[k], ref.v[k], ref.a[k]) for k in range(n)])
    fb = PDFeedback(kp=[600, 600, 600, 600, 250, 150, 50], kd=[30, 30, 30, 30, 10, 6, 2])
    res = simulate(
        true,
        u,
        dt,
        feedback=fb,
        reference=ref,
        options=RolloutOptions(noise=Noise(position=1e-4)),
        seed=1,
    )
    return model, res, pi.reshape(-1)


def timings(repeat: int) -> None:
    n, dt = 8000, 1e-3
    model, res, phi = _panda_trial(n, dt)
    trial = TrialData.from_sim(res)
    q, v = res.q, res.v
    a = np.gradient(v, dt, axis=0)
    m, d = model.model, model.data

    def baseline() -> object:
        for k in range(n):
            pin.computeJointTorqueRegressor(m, d, q[k], v[k], a[k])
        return None

    def run(parameters: str, **kw: object) -> Callable[[], object]:
        def f() -> object:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return identify(model, trial, parameters, **kw)  # type: ignore[arg-type]

        return f

    funcs: dict[str, Callable[[], object]] = {
        "baseline: N x computeJointTorqueRegressor": baseline,
        'identify "all" (70 link + 21 joint unknowns)': run("all"),
        'identify "links"': run("links"),
        'identify "payload@panda_hand_tcp"': run("payload@panda_hand_tcp"),
        'identify "all", decimation=1 (every sample)': run("all", decimation=1),
    }
    med = _median(funcs, repeat)
    base = med["baseline: N x computeJointTorqueRegressor"]
    print(f"Panda (7 joints), one trial of N = {n} samples at dt = {dt} s; {repeat} repeats")
    print(f"{'case':50s} {'median [s]':>11s} {'x baseline':>11s}")
    for k, t in med.items():
        print(f"{k:50s} {t:11.3f} {t / base:11.2f}")
    result: Any = run("all")()
    print(f"target <= 2 s: {'met' if med[list(med)[1]] <= 2.0 else 'NOT met'}; "
          f"'all': {result.base.n} base parameters, condition number "
          f"{result.condition_number:.3g}")  # fmt: skip
    links: Any = run("links")()
    z = np.abs(links.base_estimates - links.base_values(phi)) / links.base_standard_errors
    print(f"'links' against the true arm: |error| / SE median {np.median(z):.2f}, max "
          f"{z.max():.1f} over {links.base.n} base parameters")  # fmt: skip


def accuracy() -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identification"))
    import ident_setups as s

    ur5 = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    true = s.with_payload(ur5, "tool0", s.PAYLOAD)
    trials = [s.ur5_trial(true, ur5, seed) for seed in range(3)]
    truth = s.PAYLOAD.toDynamicParameters()
    print("(a) UR5, 2 kg payload at tool0 unknown to the model, q noise 1e-4 rad")
    for label, tr in (("1 trial ", trials[:1]), ("3 trials", trials)):
        r = identify(ur5, tr, "payload@tool0")
        m, se = r.estimate("payload@tool0.m")
        print(f"  {label}: mass {m:.6f} +- {se:.2g} kg (error {100 * (m / 2 - 1):+.4f} %)")
        for name, t, e, sd in zip(r.names, truth, r.estimates, r.standard_errors, strict=True):
            print(f"    {name:22s} true {t:+.6f}  estimate {e:+.6f} +- {sd:.2g}")
    print("(b) two-link arm, all 20 link parameters unknown (6 base parameters)")
    worst = {"exact data (sampled tau, cutoff=None)": 0.0, "noise-free trial, energy": 0.0,
             "noise-free trial, torque (default)": 0.0}  # fmt: skip
    for seed in range(5):
        arm = s.random_two_link(seed)
        phi = s.link_phi(arm)
        cases = {
            "exact data (sampled tau, cutoff=None)": (s.exact_trial(arm, seed), {"cutoff": None}),
            "noise-free trial, energy": (
                TrialData.from_sim(s.two_link_trial(arm), velocity=True),
                {"formulation": "energy"},
            ),
            "noise-free trial, torque (default)": (s.two_link_trial(arm), {}),
        }
        for name, (tr, kw) in cases.items():
            r = identify(Arm.paper(), tr, "links", **kw)  # type: ignore[arg-type]
            t = r.base_values(phi)
            worst[name] = max(worst[name], float(np.max(np.abs(r.base_estimates - t) / np.abs(t))))
    for name, err in worst.items():
        print(f"  {name:40s} max relative error over 5 seeded arms: {err:.2g}")
    arm = s.random_two_link(3)
    phi = s.link_phi(arm)
    z = []
    for seed in range(100):
        r = identify(Arm.paper(), s.two_link_trial(arm, seed=seed, sigma=1e-4), "links")
        z.append((r.base_estimates - r.base_values(phi)) / r.base_standard_errors)
    inside = (np.abs(np.array(z)) < 3).mean(axis=0)
    print(f"  q noise 1e-4 rad, 100 seeds: within 3 SE per base parameter {inside.round(2)}")
    print(f"  mean z {np.mean(z, axis=0).round(2)}, std z {np.std(z, axis=0).round(2)}")


def choices() -> None:
    """The measurements behind the defaults: formulation and cutoff."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identification"))
    import ident_setups as s

    ur5 = Arm.from_urdf(example_robot_urdf("ur5_robot"))
    true = s.with_payload(ur5, "tool0", s.PAYLOAD)
    print("(c) formulation: UR5 payload mass [kg] from one trial (true 2)")
    for sigma in (0.0, 1e-4):
        sim = s.ur5_trial(true, ur5, 0, sigma=sigma)
        clean = TrialData.from_sim(sim, velocity=True)
        torque = identify(ur5, sim, "payload@tool0").estimate("payload@tool0.m")[0]
        energy = identify(ur5, clean, "payload@tool0", formulation="energy")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # from positions only, energy sees less
            energy_q = identify(ur5, sim, "payload@tool0", formulation="energy", cutoff=3.0)
        print(
            f"  q noise {sigma:g} rad: torque (q only) {torque:.6f}; energy with recorded "
            f"velocities {energy.estimate('payload@tool0.m')[0]:.6f}, from q only (3 Hz) "
            f"{energy_q.estimate('payload@tool0.m')[0]:.6f}"
        )
    print("(d) cutoff: two-link base parameters over 20 seeds, q noise 1e-4 rad (z = error/SE)")
    arm = s.random_two_link(3)
    phi = s.link_phi(arm)
    sims = [s.two_link_trial(arm, seed=seed, sigma=1e-4) for seed in range(20)]
    for cutoff in (2.0, 3.0, 5.0, 10.0):
        z = []
        for sim in sims:
            r = identify(Arm.paper(), sim, "links", cutoff=cutoff)
            z.append((r.base_estimates - r.base_values(phi)) / r.base_standard_errors)
        za = np.abs(np.array(z))
        print(
            f"  {cutoff:4.0f} Hz: max |mean z| {np.abs(np.mean(z, axis=0)).max():.2f}, "
            f"share within 3 SE {np.mean(za < 3):.3f}"
        )
    print("    UR5 payload over 8 seeds, worst |mean z| of its 10 parameters")
    truth = s.PAYLOAD.toDynamicParameters()
    sims = [s.ur5_trial(true, ur5, seed) for seed in range(8)]
    for cutoff in (2.0, 3.0, 5.0, 10.0):
        z = [(r.estimates - truth) / r.standard_errors for r in
             (identify(ur5, sim, "payload@tool0", cutoff=cutoff) for sim in sims)]  # fmt: skip
        mass = np.array([abs(zz[0]) for zz in z])
        print(
            f"  {cutoff:4.0f} Hz: worst |mean z| {np.abs(np.mean(z, axis=0)).max():.2f} "
            f"(mass {mass.mean():.2f})"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--accuracy", action="store_true", help="also issue 13's accuracy set-ups")
    args = parser.parse_args()
    with threadpool_limits(limits=1, user_api="blas"):  # small matrices: threads only contend
        timings(args.repeat)
        if args.accuracy:
            accuracy()
            choices()


if __name__ == "__main__":
    main()
