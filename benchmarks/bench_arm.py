"""Overhead of ``Arm.forward_dynamics`` and ``Arm.linearize`` over raw Pinocchio calls.

Run from the repository root::

    python benchmarks/bench_arm.py                 # the paper's arm
    python benchmarks/bench_arm.py --arm ur5_robot # an example-robot-data arm

Each case is timed in batches of ``--number`` calls, ``--repeat`` rounds, each round timing
every case once so that a wrapper and its baseline see the same machine load. Printed: the
median time per call [µs] of each case, and the median over rounds of the paired ratio
(wrapper / raw). The raw baselines are what a user would write to get the same
result from Pinocchio directly:

- forward dynamics: ``pin.aba(model, data, q, v, tau - D v)`` (``tau`` when ``D = 0``);
- linearisation: ``pin.computeABADerivatives`` and the same (A, B) assembly (``np.zeros`` and
  slice assignment); the bare ``computeABADerivatives`` call is printed for reference.

Target: ratio < 3.
"""

from __future__ import annotations

import argparse
import statistics
import timeit
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from twolink_pin.model.arm import Arm
from twolink_pin.model.example_robots import example_robot_urdf


def _samples(
    funcs: dict[str, Callable[[], object]], number: int, repeat: int
) -> dict[str, list[float]]:
    """Time per call [µs] of each function, ``repeat`` batches each, interleaved per round."""
    samples: dict[str, list[float]] = {name: [] for name in funcs}
    for func in funcs.values():  # warm-up
        func()
    for _ in range(repeat):
        for name, func in funcs.items():
            samples[name].append(timeit.timeit(func, number=number) / number * 1e6)
    return samples


def _ratio(samples: dict[str, list[float]], mine: str, base: str) -> float:
    """Median over rounds of the paired ratio (same round: same machine load)."""
    return statistics.median(a / b for a, b in zip(samples[mine], samples[base], strict=True))


def _raw_linearize(
    model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, tau: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray]:
    ddq_dq, ddq_dv, minv = pin.computeABADerivatives(model, data, q, v, tau)
    a_mat = np.zeros((2 * n, 2 * n))
    a_mat[:n, n:] = np.eye(n)
    a_mat[n:, :n] = ddq_dq
    a_mat[n:, n:] = ddq_dv
    b_mat = np.zeros((2 * n, n))
    b_mat[n:] = minv
    return a_mat, b_mat


def main(argv: list[str] | None = None) -> int:
    """Time the cases and print medians and ratios; exit status 0."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--arm", default="paper", help="'paper' or an example-robot-data name")
    parser.add_argument("--number", type=int, default=500, help="calls per batch")
    parser.add_argument("--repeat", type=int, default=61, help="rounds (batches per case)")
    args = parser.parse_args(argv)

    arm = Arm.paper() if args.arm == "paper" else Arm.from_urdf(example_robot_urdf(args.arm))
    model, data, n = arm.model, arm.model.createData(), arm.nv
    rng = np.random.default_rng(0)
    q, v = rng.uniform(-1.0, 1.0, n), rng.normal(0.0, 1.0, n)
    tau = arm.gravity(q) + rng.normal(0.0, 1.0, n)
    damping = arm.damping

    # the wrapper and the raw calls compute the same thing
    np.testing.assert_allclose(arm.forward_dynamics(q, v, tau), pin.aba(model, data, q, v, tau))
    for mine, raw in zip(
        arm.linearize(q, v, tau), _raw_linearize(model, data, q, v, tau, n), strict=True
    ):
        np.testing.assert_allclose(mine, raw)

    samples = _samples(
        {
            "fd_arm": lambda: arm.forward_dynamics(q, v, tau),
            "fd_raw": (lambda: pin.aba(model, data, q, v, tau - damping * v))
            if np.any(damping)
            else (lambda: pin.aba(model, data, q, v, tau)),
            "lin_arm": lambda: arm.linearize(q, v, tau),
            "lin_raw": lambda: _raw_linearize(model, data, q, v, tau, n),
            "lin_pin": lambda: pin.computeABADerivatives(model, data, q, v, tau),
        },
        args.number,
        args.repeat,
    )
    med = {name: statistics.median(vals) for name, vals in samples.items()}
    print(f"arm: {args.arm} (nv = {n}); {args.repeat} rounds of {args.number} calls per case")
    print(
        f"forward_dynamics: Arm {med['fd_arm']:.2f} us, raw pin.aba {med['fd_raw']:.2f} us "
        f"(medians); ratio {_ratio(samples, 'fd_arm', 'fd_raw'):.2f}"
    )
    print(
        f"linearize:        Arm {med['lin_arm']:.2f} us, raw ABA derivatives + (A, B) "
        f"{med['lin_raw']:.2f} us; ratio {_ratio(samples, 'lin_arm', 'lin_raw'):.2f} "
        f"(bare computeABADerivatives {med['lin_pin']:.2f} us, "
        f"ratio {_ratio(samples, 'lin_arm', 'lin_pin'):.2f})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
