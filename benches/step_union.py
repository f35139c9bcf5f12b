"""Step lengths mixed: what a planner could gain from holding inputs for different steps.

A sampled game's error beyond 2-D is mostly the conservative bias of its successor rule, paid
once per step ``h``, and its false negatives are the capture basin eroding by about a sample
spacing per step near barriers; both shrink with longer steps, but long held inputs die near
walls (BENCHMARKS.md, "The guarded rule as the max over its candidates": theta = 1.5 to 2
brings the 3-D error to 0.007-0.009 s and loses a third to a half of the reachable states).
A planner whose branches may hold an input for one of several steps would take the long steps
in the open and the short ones near barriers. This script measures a lower bound of that gain
without building it: planners of the same game at several ``theta`` (so several steps), and
their union, the least of their times at each state. The union is itself a certificate: every
planner's time is an upper bound of the time its feedback needs under every disturbance of
the same set, so a controller that at each state follows the planner with the least time, and
adopts a new input only within the held one's budget (its time less the time since), keeps the
least claim. A planner with mixed steps inside one game is at least as good as the union,
since it can also mix the steps along a path.

Scored as ``benches/peers_hd.py`` scores safeplan, against its cached hj-reachability reference
(run ``peers_hd.py --reference-only --cache DIR`` first); the unreachable held-out states are
the reference's robustly unreachable ones by its value margin alone (no comparison grid)::

    python benches/step_union.py --cache DIR --n 16000 32000 --thetas 0.5 1.0 1.5
    python benches/step_union.py --cache DIR --problem double --n 16000 --thetas 0.5 1.0
"""

from __future__ import annotations

import argparse

import numpy as np
import peers_hd
from hjpeers import parse_options

import safeplan as sp


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", choices=sorted(peers_hd.PROBLEMS), default="unicycle")
    ap.add_argument("--cache", default=".peers_cache")
    ap.add_argument("--n", type=int, nargs="+", default=[16000, 32000])
    ap.add_argument("--thetas", type=float, nargs="+", default=[0.5, 1.0, 1.5])
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                    help="a Planner option for every planner (repeatable)")
    args = ap.parse_args()
    # The reference's cache key reads these.
    args.hj_horizon, args.hj_dt, args.refresh, args.unreach_margin = None, 0.01, False, 0.02
    problem = peers_hd.PROBLEMS[args.problem]
    pool = peers_hd.pool_states(problem, 10000, 0)
    ref = peers_hd.reference_run(problem, pool, args)
    t_pool = ref["pred_pool"]
    reach = np.isfinite(t_pool)
    robust = ~reach & (ref["final_value"] >= args.unreach_margin)
    reach_idx = np.flatnonzero(reach)[: args.points]
    unreach_idx = np.flatnonzero(robust)[: args.points]
    held = pool[np.concatenate([reach_idx, unreach_idx])]
    t_ref = t_pool[reach_idx]
    n_reach = len(reach_idx)
    world, dyn, goal = peers_hd.safeplan_parts(problem)
    options = parse_options(args.option)
    print(f"{problem.title}: {n_reach} reachable / {len(unreach_idx)} unreachable held-out "
          f"states, T_ref mean {t_ref.mean():.3f} s")
    print("| n | planner | h s | solve s | mean \\|ΔT\\| s | mean ΔT s | FN | FP | reach share |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    for n in args.n:
        preds, kernels, total = [], [], 0.0
        for theta in args.thetas:
            planner = sp.Planner(world, dyn, goal, disturbance_bound=peers_hd.R, seed=0,
                                 initial_samples=n, theta=theta, **options)
            report = planner.solve(max_samples=n)
            total += report.seconds
            preds.append(planner.time_to_goal(held))
            kernels.append(planner.in_kernel(pool))
            row(n, f"theta = {theta:g}", planner.step_secs, report.seconds, preds[-1], t_ref,
                n_reach, kernels[-1])
        union = np.min(np.stack(preds), axis=0)
        row(n, "union (least time)", float("nan"), total, union, t_ref, n_reach,
            np.any(np.stack(kernels), axis=0))


def row(n: int, name: str, h: float, secs: float, pred: np.ndarray, t_ref: np.ndarray,
        n_reach: int, kernel: np.ndarray) -> None:
    s = peers_hd.score(pred, t_ref, n_reach, np.zeros(n_reach, dtype=bool))
    print(f"| {n} | {name} | {h:.3f} | {secs:.2f} | {s['mean_abs_err']:.4f} | "
          f"{s['mean_signed_err']:+.4f} | {100 * s['false_negative_frac']:.1f} % | "
          f"{s['false_positives']} | {100 * kernel.mean():.1f} % |", flush=True)


if __name__ == "__main__":
    main()
