"""Time claims with and without the steering margins in a world of the learning campaigns.

``benches/safety.py``'s ``draw_problem(system, seed)`` (random convex obstacles, the prior
bound R, 4 000 samples for the single integrator): one planner with ``steering=True`` and one
with ``steering=False`` on it, ``--starts`` starts from ``sample_starts`` flown against the eight
constant fields ``0.99 R (cos a, sin a)``. Printed: the largest flown / certified time and the
runs that reached the goal more than half a step ``h`` after their claim (the campaigns'
"failed claim"). Seeds 45 and 47 are where the campaigns found certified single-integrator
starts flown late; here they were flown at up to 13.8 and 3.5 times their claim, and three fixes
since (BENCHMARKS.md, "The time claims kept") brought both to 0 late runs.

Usage::

    python benches/steering_claims.py                 # single integrator, seed 45
    python benches/steering_claims.py --seed 47 --starts 300
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import safeplan as sp

sys.path.insert(0, str(Path(__file__).resolve().parent))
import safety  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--system", default="single", choices=sorted(safety.SYSTEMS))
    parser.add_argument("--seed", type=int, default=45)
    parser.add_argument("--starts", type=int, default=150)
    args = parser.parse_args()
    problem = safety.draw_problem(args.system, args.seed)
    for steering in (True, False):
        p = sp.Planner(problem.world, problem.dynamics, problem.goal,
                       disturbance_bound=problem.bound, seed=args.seed,
                       initial_samples=problem.samples, steering=steering)
        p.solve(max_samples=problem.samples)
        starts = sp.sample_starts(p, args.starts, seed=3)
        worst, late = 0.0, 0
        for a in np.linspace(0, 2 * np.pi, 8, endpoint=False):
            field = sp.UniformField([0.99 * problem.bound * np.cos(a),
                                     0.99 * problem.bound * np.sin(a)])
            result = sp.monte_carlo(p, starts, field)
            worst = max(worst, float(np.max(result.time_to_goal / result.certified_time)))
            late += int(np.sum(result.time_to_goal > result.certified_time + 0.5 * p.step_secs))
        print(f"{args.system} seed {args.seed}, steering={steering}: worst flown / certified "
              f"{worst:.3f}, {late} of {8 * len(starts)} runs later than claimed by over h / 2",
              flush=True)


if __name__ == "__main__":
    main()
