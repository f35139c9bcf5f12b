"""What the steering margins cost: solve time and graph size with and without them.

Benchmark B2 (the wall, the disk goal; a single integrator, ``|u| <= 1``) at disturbance bound
``r``, one epoch at each ``n``: ``Planner(..., steering=True)`` and ``steering=False`` solved
alternately ``--repeat`` times, the fastest of each reported with its graph size, its sweeps
and the ratio. Both run in the same process one after the other, so a busy machine slows
both alike; compare the ratio, not the seconds, across runs.

Usage::

    python benches/steering_cost.py                       # r = 0.1, n = 4 000 and 16 000
    python benches/steering_cost.py --n 4000 16000 64000 --r 0.3
"""

from __future__ import annotations

import argparse

import safeplan as sp


def solve(n: int, r: float, steering: bool) -> sp.SolveReport:
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
    p = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0), goal, disturbance_bound=r,
                   seed=0, initial_samples=n, steering=steering)
    return p.solve(max_samples=n)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, nargs="+", default=[4000, 16000])
    parser.add_argument("--r", type=float, default=0.1)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    print(f"{'n':>7} {'margins s':>10} {'graph MB':>9} {'no margins s':>13} {'graph MB':>9} "
          f"{'ratio':>6}")
    for n in args.n:
        best: dict[bool, sp.SolveReport] = {}
        for _ in range(args.repeat):
            for steering in (True, False):
                report = solve(n, args.r, steering)
                if steering not in best or report.seconds < best[steering].seconds:
                    best[steering] = report
        on, off = best[True], best[False]
        print(f"{n:>7} {on.seconds:>10.2f} {on.graph_bytes / 1e6:>9.1f} {off.seconds:>13.2f} "
              f"{off.graph_bytes / 1e6:>9.1f} {on.seconds / off.seconds:>6.2f}", flush=True)


if __name__ == "__main__":
    main()
