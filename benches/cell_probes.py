"""The failing case of the cell probes: the slow unicycle behind a wall, by probe radius.

World c of ``benches/soundness.py`` (a wall rising from the bottom edge, the goal behind it),
the unicycle with speed 0.5, turn rate 3 and ``|d| <= 0.03``, solved to ``--n`` samples (epochs
from 1 000), with the cell probes' radius ``--radius`` (``cell_radius``). For each seed of
``--seeds``, 50 starts are drawn in the capture basin and flown against every member of
``sp.adversaries``. Prints the kernel share (of 20 000 uniform free states outside the goal),
the failures, how many runs reached the goal later than certified, the largest flown /
certified ratio and the solve time::

    python benches/cell_probes.py --n 12000 --radius 0.15 --seeds 1 2 3 4
    python benches/cell_probes.py --n 12000 --radius 0
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import safeplan as sp


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=12_000, help="samples (12000)")
    ap.add_argument("--radius", type=float, default=None, help="cell_radius (default: 3-D's)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    args = ap.parse_args()
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.5])])
    goal = sp.Ball(center=[0.8, 0.8], radius=0.15)
    planner = sp.Planner(world, sp.Unicycle(speed=0.5, max_turn_rate=3.0), goal,
                         disturbance_bound=0.03, seed=0, cell_radius=args.radius)
    report = planner.solve(max_samples=args.n)
    rng = np.random.default_rng(5)
    x = np.column_stack([rng.uniform(0, 1, (20_000, 2)), rng.uniform(-np.pi, np.pi, 20_000)])
    outside = np.hypot(x[:, 0] - 0.8, x[:, 1] - 0.8) > 0.15
    free = np.asarray(world.is_free(x[:, :2])) & outside
    kernel = float(np.isfinite(planner.time_to_goal(x[free])).mean())
    runs = failures = exceeded = 0
    worst = 1.0
    started = time.perf_counter()
    for seed in args.seeds:
        starts = sp.sample_starts(planner, 50, seed=seed)
        for adversary in sp.adversaries(planner):
            mc = sp.monte_carlo(planner, starts, adversary)
            runs += mc.runs
            failures += int((~mc.reached).sum())
            ok = mc.reached
            ratio = mc.time_to_goal[ok] / mc.certified_time[ok]
            exceeded += int((ratio > 1.0 + 1e-9).sum())
            if ratio.size:
                worst = max(worst, float(ratio.max()))
    print(f"n = {args.n}, cell_radius = {planner.cell_radius}: kernel {kernel:.3f}, "
          f"failures {failures} / {runs}, exceeded {exceeded}, max flown/certified "
          f"{worst:.3f}, solve {report.seconds:.1f} s (runs {time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
