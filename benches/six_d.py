"""A 6-D system where grids cannot go: the double integrator in a 3-D world.

State ``(p, v)`` in ``R^6``: ``p' = v``, ``v' = a + d``, ``|a| <= 1`` (a ball), ``|v_i| <= 0.6``
(the state box; leaving it is forbidden), ``|d| <= 0.1`` (a ball on the accelerations). The world
is the unit cube with robot radius 0.02, a wall ``[0.4, 0.6] x [0, 0.7] x [0, 1]`` rising from
one side and a ball of radius 0.1 at (0.25, 0.75, 0.5); the goal is the ball of radius 0.12 at
(0.8, 0.8, 0.5) on the positions, any velocity.

The planner is solved at its default settings in epochs until ``--max-samples`` or
``--time-limit`` (600 s), and the script prints per epoch the samples, the step, the kernel
share (of ``--states`` free random states, velocities uniform in the box) and the solve time so
far; then the peak memory of the process, and the closed loop: ``--starts`` starts drawn in the
capture basin (``sample_starts``) flown with ``monte_carlo`` against every member of
``sp.adversaries(planner)`` (constant fields at the corners of the disturbance set's bounding
cube and more, obstacle-seeking, bang-bang, random piecewise-constant, gradient), with the
failures (collision, exit, time-out) and the largest flown / certified time.

Why grids cannot: a grid of ``k`` nodes per axis holds ``k^6`` nodes; at ``k = 25`` (the 4-D
reference's resolution was 31, and 25 was still 0.07 s off it) that is 2.4e8 nodes, 0.98 GB for
one float32 array of values, and a WENO3 / TVD-RK3 step keeps several such arrays (the value, the
stage values, the upwind derivatives in six directions), so it does not fit in 8 GB; ``k = 15``
(1.1e7 nodes, 45 MB an array) fits, at a resolution far coarser than any problem here was
solved at. The script prints those sizes; it does not run a grid solver.

Usage::

    python benches/six_d.py                                  # up to 600 s of solving
    python benches/six_d.py --max-samples 8000 --starts 20   # a quick look
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np

import safeplan as sp


def problem() -> tuple[sp.World, sp.Ball, sp.DoubleIntegrator]:
    world = sp.World(lower=[0, 0, 0], upper=[1, 1, 1], robot_radius=0.02, obstacles=[
        sp.Box(lower=[0.4, 0.0, 0.0], upper=[0.6, 0.7, 1.0]),
        sp.Ball(center=[0.25, 0.75, 0.5], radius=0.1),
    ])
    goal = sp.Ball(center=[0.8, 0.8, 0.5], radius=0.12)
    return world, goal, sp.DoubleIntegrator(dim=3, max_accel=1.0, max_speed=0.6)


def free_states(world: sp.World, goal: sp.Ball, count: int, seed: int) -> np.ndarray:
    """Uniform states with a free position outside the goal, velocities in the box."""
    rng = np.random.default_rng(seed)
    x = rng.uniform([0, 0, 0, -0.6, -0.6, -0.6], [1, 1, 1, 0.6, 0.6, 0.6], (count, 6))
    return x[world.is_free(x[:, :3]) & ~goal.contains(x[:, :3])]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-samples", type=int, default=10**7)
    ap.add_argument("--time-limit", type=float, default=600.0, help="solve time limit, s (600)")
    ap.add_argument("--initial-samples", type=int, default=4000)
    ap.add_argument("--starts", type=int, default=100)
    ap.add_argument("--states", type=int, default=20_000)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    for k in (15, 21, 25, 31):
        nodes = k**6
        print(f"a grid of {k}^6: {nodes:.2e} nodes, {nodes * 4 / 1e9:.2f} GB per float32 array")
    world, goal, dynamics = problem()
    planner = sp.Planner(world, dynamics, goal, disturbance_bound=0.1, seed=0,
                         initial_samples=args.initial_samples)
    states = free_states(world, goal, args.states, seed=5)
    epochs = []

    def progress(report: sp.SolveReport) -> None:
        if epochs and epochs[-1]["samples"] == report.samples:
            return
        epochs.append({"samples": report.samples, "seconds": report.seconds,
                       "graph_bytes": report.graph_bytes})
        print(f"  epoch {report.epochs}: n = {report.samples}, {report.seconds:.1f} s, "
              f"graph {report.graph_bytes / 1e6:.0f} MB", flush=True)

    started = time.perf_counter()
    report = planner.solve(max_samples=args.max_samples, time_limit_secs=args.time_limit,
                           callback=progress)
    wall = time.perf_counter() - started
    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    share = float(planner.in_kernel(states).mean())
    print(f"solve: {report.status}, n = {report.samples}, h = {planner.step_secs:.3f} s, "
          f"{wall:.1f} s wall, peak memory {peak_gb:.2f} GB, kernel share {share:.3f} "
          f"of {len(states)} free states", flush=True)
    starts = sp.sample_starts(planner, args.starts, seed=1)
    certified = planner.time_to_goal(starts)
    rows = []
    for adversary in sp.adversaries(planner):
        mc = sp.monte_carlo(planner, starts, adversary)
        ratio = mc.time_to_goal[mc.reached] / certified[mc.reached]
        rows.append({"adversary": adversary.name, "runs": mc.runs,
                     "failures": int((~mc.reached).sum()),
                     "collisions": int(mc.collided.sum()), "exits": int(mc.exited.sum()),
                     "max_time_ratio": float(ratio.max()) if len(ratio) else float("nan")})
        if rows[-1]["failures"]:
            print(f"    {adversary.name}: {rows[-1]['failures']} of {mc.runs} failed", flush=True)
    runs = sum(r["runs"] for r in rows)
    failures = sum(r["failures"] for r in rows)
    print(f"closed loop: {len(starts)} certified starts x {len(rows)} adversaries = {runs} runs, "
          f"{failures} failures, max flown/certified "
          f"{max(r['max_time_ratio'] for r in rows):.3f}, mean certified "
          f"{certified.mean():.3f} s", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"report": {"status": report.status, "samples": report.samples,
                                  "seconds": report.seconds}, "wall_secs": wall,
                       "peak_gb": peak_gb, "kernel_share": share,
                       "step_secs": planner.step_secs, "epochs": epochs,
                       "adversaries": rows}, f, indent=2)


if __name__ == "__main__":
    main()
