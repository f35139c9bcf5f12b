"""Time claims in 2-D: certified times against exact ones, and flown against certified.

Two problems with exact minimum times, a single integrator (``|u| <= 1``):

* ``b2``: benchmark B2 (the wall, the disk goal; ``tests/groundtruth.py``'s visibility-graph
  truth ``T* = (D_geo - rho) / (1 - r)``) at disturbance bound ``r``;
* ``drift``: the open unit square, a known current ``c`` across the route (``LinearDynamics``
  with ``offset = (c, 0)``) and ``|d| <= 0.01``, from (0.3, 0.1) to the disk of radius 0.06
  at (0.3, 0.9): the Zermelo crossing, ``T* = 0.74 / sqrt(1 - c^2)`` without disturbance.

Printed per case: the solve time, the mean ``T - T*`` at certified held-out points (``b2``;
negative is optimistic), the share not certified, and the largest flown / certified time of 100
certified starts flown against the eight constant fields at the vertices of the disturbance
set (``b2``) or of the start flown without disturbance (``drift``), where a ratio above 1 is a
time claim the run did not keep.

Usage::

    python benches/time_claims.py                         # default settings
    python benches/time_claims.py --cell-radius 0.15      # with cell probes in 2-D
    python benches/time_claims.py --no-steering           # without steering margins
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import safeplan as sp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import groundtruth as gt  # noqa: E402


def b2(r: float, n: int, options: dict) -> str:
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 1, size=(6000, 2))
    pts = pts[gt.clearance_mask(pts) & gt.goal_boundary_mask(pts)][:2000]
    truth = gt.b2_time(pts, r=r)
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
    p = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0), goal, disturbance_bound=r,
                   seed=0, initial_samples=n, **options)
    report = p.solve(max_samples=n)
    T = p.time_to_goal(pts)
    fin = np.isfinite(T)
    bias = float(np.mean(T[fin] - truth[fin]))
    worst = 0.0
    for a in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        field = sp.UniformField([0.99 * r * np.cos(a), 0.99 * r * np.sin(a)])
        result = sp.monte_carlo(p, pts[fin][:100], field)
        worst = max(worst, float(np.max(result.time_to_goal / result.certified_time)))
    return (f"b2     r = {r:<5} n = {n:6d}: solve {report.seconds:5.2f} s  mean T - T* "
            f"{bias:+.4f}  not certified {1 - fin.mean():.3f}  worst flown / certified {worst:.3f}")


def drift(c: float, n: int, options: dict) -> str:
    world = sp.World(lower=[0, 0], upper=[1, 1])
    goal = sp.Ball(center=[0.3, 0.9], radius=0.06)
    dyn = sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2), offset=[c, 0.0],
                            control_set=sp.Ball(center=[0, 0], radius=1.0))
    p = sp.Planner(world, dyn, goal, disturbance_bound=0.01, seed=0, initial_samples=n,
                   **options)
    report = p.solve(max_samples=n)
    start = [0.3, 0.1]
    certified = p.time_to_goal(start)
    flown = p.rollout(start, None).time_to_goal
    exact = 0.74 / np.sqrt(1 - c * c)
    return (f"drift  c = {c:<5} n = {n:6d}: solve {report.seconds:5.2f} s  certified "
            f"{certified:.3f}  exact (no disturbance) {exact:.3f}  flown {flown:.3f}  "
            f"flown / certified {flown / certified:.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, nargs="+", default=[4000, 16000])
    parser.add_argument("--bounds", type=float, nargs="+", default=[0.01, 0.1, 0.3],
                        help="disturbance bounds of b2")
    parser.add_argument("--currents", type=float, nargs="+", default=[0.0, 0.45, 0.7],
                        help="currents of drift")
    parser.add_argument("--cell-radius", type=float, default=None,
                        help="the planner's cell_radius (default: its own, 0 in 2-D)")
    parser.add_argument("--no-steering", action="store_true",
                        help="the nearest sample's time without steering margins")
    args = parser.parse_args()
    options: dict = {} if args.cell_radius is None else {"cell_radius": args.cell_radius}
    if args.no_steering:
        options["steering"] = False
    for n in args.n:
        for r in args.bounds:
            print(b2(r, n, options), flush=True)
        for c in args.currents:
            print(drift(c, n, options), flush=True)


if __name__ == "__main__":
    main()
