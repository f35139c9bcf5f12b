"""The nearest rule's guard on the planar double integrator (4-D state) in the default world.

For each guard ``k`` (``nearest_candidates``): solve time, the kernel's share of free random
states, closed-loop runs from kernel starts (reached / collided / exited, under zero and under
the adversarial disturbance), and planned against achieved time from starts inside the
smallest of the kernels::

    python benches/guard_4d.py --n 8000 --guards 1 2 5
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))

from test_schemes import b2_world, goal, kernel_starts  # noqa: E402

import safeplan as sp  # noqa: E402

LOWER = np.array([0.0, 0.0, -1.0, -1.0])
UPPER = np.array([1.0, 1.0, 1.0, 1.0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8000)
    ap.add_argument("--guards", type=int, nargs="+", default=[1, 2, 5])
    ap.add_argument("--starts", type=int, default=200)
    args = ap.parse_args()
    world, target = b2_world(), goal()
    x = np.random.default_rng(44).uniform(LOWER, UPPER, (20000, 4))
    x = x[world.is_free(x[:, :2]) & ~target.contains(x[:, :2])]
    print(f"n = {args.n}; kernel share of {len(x)} free random states; {args.starts} kernel starts")
    planners = {}
    for k in args.guards:
        p = sp.Planner(world, sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0), target,
                       disturbance_bound=0.1, seed=0, initial_samples=args.n,
                       nearest_candidates=k)
        started = time.perf_counter()
        report = p.solve(max_samples=args.n)
        secs = time.perf_counter() - started
        planners[k] = p
        starts = kernel_starts(p, args.starts, 41, LOWER, UPPER)
        line = (f"guard {k}: solve {secs:.2f} s, graph {report.graph_bytes / 1e6:.1f} MB, "
                f"kernel {p.in_kernel(x).mean():.3f}")
        for mode in (None, "adversarial"):
            runs = [p.rollout(s, mode) for s in starts]
            line += (f"; {mode or 'zero'}: reached {sum(r.reached for r in runs)}, collided "
                     f"{sum(r.collided for r in runs)}, exited {sum(r.exited for r in runs)}")
        print(line, flush=True)
    common = kernel_starts(planners[max(args.guards)], 100, 7, LOWER, UPPER)
    for k, p in planners.items():
        planned = p.time_to_goal(common)
        run = np.array([p.rollout(s, None).time_to_goal for s in common])
        ok = np.isfinite(run)
        print(f"guard {k}: {ok.sum()} of {len(common)} common starts reached; mean planned T "
              f"{planned[ok].mean():.3f} s, mean rollout time {run[ok].mean():.3f} s")


if __name__ == "__main__":
    main()
