"""Loading long URDF chains: time and peak memory of ``Arm.from_urdf`` against raw Pinocchio.

Each load runs in a fresh process (so its peak resident memory is its own): ``ours`` is
``Arm.from_urdf(text)``, ``pinocchio`` is the floor, ``pin.buildModelFromXML(text)`` and one
``createData()``. A chain past ``MAX_JOINTS`` (100) is refused by ours before any model is built,
so for it only the refusal is timed (the floor is skipped past ``--floor-max`` links: one
``pin.Data`` of 400 joints takes about 4 GB).

    python benchmarks/bench_urdf_chain.py --links 25 50 100 200 400
    PYTHONPATH=/path/to/other/checkout python benchmarks/bench_urdf_chain.py  # another version

Prints per chain length the median wall time [s] over ``--repeats`` processes, the peak RSS
[MB] and the ratio ours / floor.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
n, which = int(sys.argv[1]), sys.argv[2]
links = ['<link name="base"/>']
joints = []
for i in range(n):
    links.append(f'<link name="l{i}"><inertial><origin xyz="0.05 0 0"/><mass value="1"/>'
                 '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>'
                 '</inertial></link>')
    parent = "base" if i == 0 else f"l{i - 1}"
    joints.append(f'<joint name="j{i}" type="revolute"><parent link="{parent}"/>'
                  f'<child link="l{i}"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>'
                  '<limit lower="-3" upper="3" effort="10" velocity="10"/></joint>')
text = '<robot name="chain">' + "".join(links + joints) + "</robot>"
if which == "ours":
    from twolink_pin import Arm
    from twolink_pin.exceptions import ModelError
else:
    import pinocchio as pin
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
outcome = "loaded"
if which == "ours":
    try:
        Arm.from_urdf(text)
    except ModelError as exc:
        outcome = "refused: " + str(exc)[:60]
else:
    pin.buildModelFromXML(text).createData()
seconds = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"s": seconds, "mb": peak / 1024, "extra_mb": (peak - base) / 1024,
                  "outcome": outcome}))
"""


def _run(n: int, which: str) -> dict[str, float | str]:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(n), which],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--links", type=int, nargs="+", default=[25, 50, 100, 200, 400])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--floor-max", type=int, default=200, help="largest n for the floor")
    args = parser.parse_args()
    print(f"{'links':>6} {'ours s':>8} {'ours MB':>8} {'floor s':>8} {'floor MB':>9} {'ratio':>6}"
          "  outcome")  # fmt: skip
    for n in args.links:
        ours = [_run(n, "ours") for _ in range(args.repeats)]
        t_ours = statistics.median(float(r["s"]) for r in ours)
        mb_ours = max(float(r["mb"]) for r in ours)
        if n <= args.floor_max:
            floor = [_run(n, "pinocchio") for _ in range(args.repeats)]
            t_floor = statistics.median(float(r["s"]) for r in floor)
            mb_floor = max(float(r["mb"]) for r in floor)
            tail = f"{t_floor:8.3f} {mb_floor:9.0f} {t_ours / t_floor:6.2f}"
        else:
            tail = f"{'-':>8} {'-':>9} {'-':>6}"
        print(f"{n:6d} {t_ours:8.3f} {mb_ours:8.0f} {tail}  {ours[0]['outcome']}")


if __name__ == "__main__":
    main()
