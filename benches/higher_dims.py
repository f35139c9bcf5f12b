"""Successor rules for the unicycle (3-D state) and the planar double integrator (4-D state).

The default world, disturbance bound 0.1. For each rule (``nearest``, ``nearest:K`` with the
guard ``nearest_candidates=K``, ``barycentric``): solve time, graph size, the kernel's share
of free random states, closed-loop runs from kernel starts (reached / collided / exited, under
zero and under the adversarial disturbance), and planned against achieved time from starts
inside every rule's kernel::

    python benches/higher_dims.py --dynamics double --n 8000 --rules nearest:1 nearest:2 nearest:5
    python benches/higher_dims.py --dynamics unicycle --n 8000 --rules nearest barycentric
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

DYNAMICS = {
    "unicycle": (lambda: sp.Unicycle(speed=1.0, max_turn_rate=2.0),
                 np.array([0.0, 0.0, -np.pi]), np.array([1.0, 1.0, np.pi])),
    "double": (lambda: sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0),
               np.array([0.0, 0.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0, 1.0])),
}


def options(rule: str) -> dict:
    scheme, _, guard = rule.partition(":")
    return {"scheme": scheme, **({"nearest_candidates": int(guard)} if guard else {})}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dynamics", choices=sorted(DYNAMICS), default="double")
    ap.add_argument("--n", type=int, default=8000)
    ap.add_argument("--rules", nargs="+", default=["nearest:1", "nearest:2", "nearest:5"])
    ap.add_argument("--starts", type=int, default=200)
    args = ap.parse_args()
    dynamics, lower, upper = DYNAMICS[args.dynamics]
    world, target = b2_world(), goal()
    x = np.random.default_rng(44).uniform(lower, upper, (20000, len(lower)))
    x = x[world.is_free(x[:, :2]) & ~target.contains(x[:, :2])]
    print(f"{args.dynamics}, n = {args.n}; kernel share of {len(x)} free random states; "
          f"{args.starts} kernel starts")
    planners = {}
    for rule in args.rules:
        p = sp.Planner(world, dynamics(), target, disturbance_bound=0.1, seed=0,
                       initial_samples=args.n, **options(rule))
        started = time.perf_counter()
        report = p.solve(max_samples=args.n)
        secs = time.perf_counter() - started
        planners[rule] = p
        starts = kernel_starts(p, args.starts, 41, lower, upper)
        line = (f"{rule} (guard {p.nearest_candidates}): solve {secs:.2f} s, graph "
                f"{report.graph_bytes / 1e6:.1f} MB, kernel {p.in_kernel(x).mean():.3f}")
        for mode in (None, "adversarial"):
            runs = [p.rollout(s, mode) for s in starts]
            line += (f"; {mode or 'zero'}: reached {sum(r.reached for r in runs)}, collided "
                     f"{sum(r.collided for r in runs)}, exited {sum(r.exited for r in runs)}")
        print(line, flush=True)
    inside = np.all([p.in_kernel(x) for p in planners.values()], axis=0)
    common = x[inside][:100]
    for rule, p in planners.items():
        planned = p.time_to_goal(common)
        run = np.array([p.rollout(s, None).time_to_goal for s in common])
        ok = np.isfinite(run)
        print(f"{rule}: {ok.sum()} of {len(common)} common starts reached; mean planned T "
              f"{planned[ok].mean():.3f} s, mean rollout time {run[ok].mean():.3f} s")


if __name__ == "__main__":
    main()
