"""Soundness of the certificate: certified starts flown against the adversary suite.

For each system (2-D single integrator, unicycle at two speeds, planar double integrator; the
variants ``double-slow``, ``double-fast`` and ``unicycle-agile`` on request) and
each of three worlds (a and b with a robot radius, a box, a convex polygon and a disc; c a wall
before the goal, the default scenario's kind), one planner is solved at its default settings
(one epoch of ``--n`` samples, or the system's own default), ``--starts`` starts are drawn
inside its capture basin (``sample_starts``), and every start is flown with ``monte_carlo``
against every member of ``sp.adversaries(planner)``: constant fields at the vertex and edge
directions of the disturbance set, an obstacle-seeking field, bang-bang switching, random
piecewise-constant fields, and the planner's own gradient adversary.

A certified start *fails* when its run does not reach the goal (collision, exit or
time-out); its time is *exceeded* when the flown time is above the certified time. The script
prints, per system and world, the kernel share (free random states certified), the failures
per adversary, how many runs exceeded their certified time, and the largest flown / certified
time ratio and excess (in seconds and in steps ``h``)::

    python benches/soundness.py                      # all systems, both worlds
    python benches/soundness.py --systems unicycle --worlds a --starts 50
    python benches/soundness.py --json soundness.json
    python benches/soundness.py --seed 2           # another draw of starts
    python benches/soundness.py --systems unicycle --option nearest_candidates=1
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from hjpeers import parse_options

import safeplan as sp


def world_a() -> tuple[sp.World, sp.Ball]:
    """A box on the lower edge, a triangle in the middle and a disc upper left."""
    world = sp.World(lower=[0, 0], upper=[1, 1], robot_radius=0.01, obstacles=[
        sp.Box(lower=[0.35, 0.0], upper=[0.5, 0.45]),
        sp.Polygon(vertices=[[0.55, 0.6], [0.75, 0.55], [0.65, 0.75]]),
        sp.Ball(center=[0.25, 0.7], radius=0.1),
    ])
    return world, sp.Ball(center=[0.85, 0.85], radius=0.08)


def world_b() -> tuple[sp.World, sp.Ball]:
    """A wall from the top edge, a triangle on the bottom edge and a disc between them."""
    world = sp.World(lower=[0, 0], upper=[1, 1], robot_radius=0.02, obstacles=[
        sp.Box(lower=[0.2, 0.3], upper=[0.3, 1.0]),
        sp.Polygon(vertices=[[0.5, 0.0], [0.7, 0.0], [0.6, 0.5]]),
        sp.Ball(center=[0.55, 0.75], radius=0.08),
    ])
    return world, sp.Ball(center=[0.85, 0.3], radius=0.08)


def world_c() -> tuple[sp.World, sp.Ball]:
    """A wall rising from the bottom edge, a disc goal behind it (no robot radius)."""
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.5])])
    return world, sp.Ball(center=[0.8, 0.8], radius=0.15)


WORLDS = {"a": world_a, "b": world_b, "c": world_c}

# (dynamics, disturbance bound, samples)
SYSTEMS = {
    "single": (lambda: sp.SingleIntegrator(dim=2, max_speed=1.0), 0.3, 16_000),
    "unicycle": (lambda: sp.Unicycle(speed=1.0, max_turn_rate=3.0), 0.15, 16_000),
    # Half the speed, the same turn rate: a turn radius of a sixth of the workspace.
    "unicycle-slow": (lambda: sp.Unicycle(speed=0.5, max_turn_rate=3.0), 0.03, 16_000),
    "double": (lambda: sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.6), 0.12, 12_000),
    # Variants looked for failures (not in the default run, see --systems).
    "double-slow": (lambda: sp.DoubleIntegrator(dim=2, max_accel=0.5, max_speed=0.6), 0.05, 12_000),
    "double-fast": (lambda: sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0), 0.1, 12_000),
    "unicycle-agile": (lambda: sp.Unicycle(speed=0.5, max_turn_rate=5.0), 0.05, 12_000),
}
DEFAULT_SYSTEMS = ["double", "single", "unicycle", "unicycle-slow"]


def kernel_share(planner: sp.Planner, world: sp.World, goal: sp.Ball, seed: int = 5) -> float:
    """Share of free random states (outside the goal) that the planner certifies."""
    lo = np.asarray(world.lower, dtype=float)
    hi = np.asarray(world.upper, dtype=float)
    if planner.state_dim > len(lo):
        extra = planner.samples[:, len(lo):]
        lo = np.r_[lo, extra.min(axis=0)]
        hi = np.r_[hi, extra.max(axis=0)]
    x = np.random.default_rng(seed).uniform(lo, hi, (20_000, planner.state_dim))
    x = x[world.is_free(x[:, :2]) & ~goal.contains(x[:, :2])]
    return float(planner.in_kernel(x).mean())


def run(system: str, world_name: str, starts_count: int, n: int | None,
        options: dict | None = None, seed: int = 1) -> dict:
    make, bound, default_n = SYSTEMS[system]
    n = n or default_n
    world, goal = WORLDS[world_name]()
    planner = sp.Planner(world, make(), goal, disturbance_bound=bound, seed=0, initial_samples=n,
                         **(options or {}))
    started = time.perf_counter()
    planner.solve(max_samples=n)
    solve_secs = time.perf_counter() - started
    share = kernel_share(planner, world, goal)
    starts = sp.sample_starts(planner, starts_count, seed=seed)
    certified = planner.time_to_goal(starts)
    rows = []
    for adversary in sp.adversaries(planner):
        mc = sp.monte_carlo(planner, starts, adversary)
        ratio = mc.time_to_goal[mc.reached] / certified[mc.reached]
        excess = mc.time_to_goal[mc.reached] - certified[mc.reached]
        rows.append({
            "adversary": adversary.name,
            "runs": mc.runs,
            "failures": int((~mc.reached).sum()),
            "collisions": int(mc.collided.sum()),
            "exits": int(mc.exited.sum()),
            "max_time_ratio": float(ratio.max()) if len(ratio) else float("nan"),
            "exceeded": int((ratio > 1.0).sum()),
            "max_excess_secs": float(excess.max()) if len(excess) else float("nan"),
            "failed_starts": starts[~mc.reached].tolist(),
            "failed_certified": certified[~mc.reached].tolist(),
        })
    return {
        "system": system, "world": world_name, "samples": n, "bound": bound,
        "step_secs": planner.step_secs, "solve_secs": solve_secs, "kernel_share": share,
        "starts": len(starts), "adversaries": rows,
        "runs": sum(r["runs"] for r in rows), "failures": sum(r["failures"] for r in rows),
        "max_time_ratio": max(r["max_time_ratio"] for r in rows),
        "exceeded": sum(r["exceeded"] for r in rows),
        "max_excess_secs": max(r["max_excess_secs"] for r in rows),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--systems", nargs="+", choices=sorted(SYSTEMS), default=DEFAULT_SYSTEMS)
    ap.add_argument("--worlds", nargs="+", choices=sorted(WORLDS), default=sorted(WORLDS))
    ap.add_argument("--starts", type=int, default=200)
    ap.add_argument("--n", type=int, default=None, help="samples (default: the system's own)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the draw of starts")
    ap.add_argument("--json", default=None)
    ap.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                    help="a Planner keyword option, e.g. --option nearest_candidates=1")
    args = ap.parse_args()
    options = parse_options(args.option)
    results = []
    print("| system | world | n | h s | kernel share | certified runs | failures | exceeded | "
          "max flown/certified | max flown − certified s (in h) | solve s |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for system in args.systems:
        for world in args.worlds:
            r = run(system, world, args.starts, args.n, options, args.seed)
            results.append(r)
            print(f"| {system} | {world} | {r['samples']} | {r['step_secs']:.3f} | "
                  f"{r['kernel_share']:.3f} | {r['runs']} | {r['failures']} | {r['exceeded']} | "
                  f"{r['max_time_ratio']:.3f} | {r['max_excess_secs']:.3f} "
                  f"({r['max_excess_secs'] / r['step_secs']:.2f} h) | {r['solve_secs']:.1f} |",
                  flush=True)
            for a in r["adversaries"]:
                if a["failures"]:
                    print(f"    {a['adversary']}: {a['failures']} of {a['runs']} failed "
                          f"({a['collisions']} collisions, {a['exits']} exits)", flush=True)
                    for x, t in zip(a["failed_starts"], a["failed_certified"]):
                        print(f"        from {np.round(x, 4).tolist()} certified {t:.3f} s",
                              flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
