"""Your own dynamics against the built-in model of the same form: solve time and values.

The built-in model and the same equations given to :func:`safeplan.control_affine` as NumPy
functions solve the same game on the same samples (same seed), one epoch at ``n`` samples:

* ``unicycle``: ``(v cos θ, v sin θ, ω)``, ``v = 1``, ``|ω| ≤ 2``, ``|d| ≤ 0.1`` on the
  position rates, in the default world (benchmark B2's wall and goal), 257 nodes along θ;
* ``double``: the planar double integrator ``p' = v, v' = a``, ``|a| ≤ 1`` (a ball),
  ``|v_i| ≤ 1``, ``|d| ≤ 0.1`` on the accelerations, same world; linear, so 2 nodes per axis.

Printed per system: the solve time of each (fastest of ``--repeat``), their ratio, the
kernel share of each on held-out random states, and how their times agree on the states
both certify (mean and largest |ΔT|). The table is an interpolant of the functions, so the
values differ by its error and by the different step pieces, not by more.

Usage::

    python benches/control_affine.py                  # n = 16000, both systems
    python benches/control_affine.py --n 8000 --systems unicycle
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import safeplan as sp


def world_and_goal():
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    return world, sp.Ball(center=[0.8, 0.8], radius=0.1)


def unicycle():
    def f(X):
        return np.stack([np.cos(X[:, 2]), np.sin(X[:, 2]), np.zeros(len(X))], axis=1)

    def G(X):
        out = np.zeros((len(X), 3, 1))
        out[:, 2, 0] = 1.0
        return out

    custom = sp.control_affine(f, G, E=np.eye(3)[:, :2], control_set=sp.Box([-2.0], [2.0]),
                               state_lower=[0, 0, -np.pi], state_upper=[1, 1, np.pi],
                               nodes=[2, 2, 257], angles=[2])
    return sp.Unicycle(speed=1.0, max_turn_rate=2.0), custom, 3


def double():
    def f(X):
        return np.concatenate([X[:, 2:], np.zeros((len(X), 2))], axis=1)

    def G(X):
        out = np.zeros((len(X), 4, 2))
        out[:, 2, 0] = out[:, 3, 1] = 1.0
        return out

    custom = sp.control_affine(f, G, E=np.eye(4)[:, 2:], control_set=sp.Ball([0.0, 0.0], 1.0),
                               state_lower=[0, 0, -1, -1], state_upper=[1, 1, 1, 1], nodes=2)
    return sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0), custom, 4


SYSTEMS = {"unicycle": unicycle, "double": double}


def solve(dyn, n, repeat):
    world, goal = world_and_goal()
    best, planner = np.inf, None
    for _ in range(repeat):
        planner = sp.Planner(world, dyn, goal, disturbance_bound=0.1, seed=0, initial_samples=n)
        report = planner.solve(max_samples=n)
        best = min(best, report.seconds)
    return planner, best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=16000, help="samples (16000)")
    parser.add_argument("--repeat", type=int, default=2, help="timed repeats, fastest kept (2)")
    parser.add_argument("--systems", nargs="+", default=list(SYSTEMS), choices=list(SYSTEMS))
    parser.add_argument("--points", type=int, default=4000, help="held-out states (4000)")
    args = parser.parse_args()
    print(f"n = {args.n}; solve seconds, fastest of {args.repeat}")
    print("system    built-in  custom  ratio  kernel built-in  kernel custom  mean |dT|  max |dT|")
    for name in args.systems:
        t0 = time.perf_counter()
        builtin, custom, dim = SYSTEMS[name]()
        build = time.perf_counter() - t0
        p_b, t_b = solve(builtin, args.n, args.repeat)
        p_c, t_c = solve(custom, args.n, args.repeat)
        rng = np.random.default_rng(1)
        lower, upper = custom.state_box
        X = lower + rng.uniform(size=(args.points, dim)) * (upper - lower)
        X = X[p_b.world.is_free(X[:, :2])]
        T_b, T_c = p_b.time_to_goal(X), p_c.time_to_goal(X)
        both = np.isfinite(T_b) & np.isfinite(T_c)
        d = np.abs(T_b[both] - T_c[both])
        print(f"{name:9s} {t_b:8.2f}  {t_c:6.2f}  {t_c / t_b:5.2f}  {np.isfinite(T_b).mean():15.3f}"
              f"  {np.isfinite(T_c).mean():13.3f}  {d.mean():9.4f}  {d.max():8.4f}"
              f"   (table built and checked in {build:.2f} s)", flush=True)


if __name__ == "__main__":
    main()
