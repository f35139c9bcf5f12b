"""Peers on benchmark B2: hj-reachability against safeplan.

B2 is defined in docs/design.md, "Benchmarks with ground truth".

One run solves the same time-optimal reach-avoid game

    x' = u + d,  |u| <= 1,  |d| <= 0.3,  x in [0, 1]^2,
    obstacle: the closed box [0.4, 0.6] x [-0.1, 0.7] (extended below the domain edge),
    goal: the closed disk of centre (0.8, 0.8) and radius 0.1,

with

* hj-reachability (JAX on CPU, grid level sets) at 51^2, 101^2 and 201^2 nodes (plus
  11^2, 21^2 and 31^2, so that its error range overlaps safeplan's), and
* safeplan at n = 2000 ... 32000 samples (default scheme, one epoch) and with
  ``scheme="igame"`` at n = 2000 and 8000,

and scores both against the visibility-graph truth of ``tests/groundtruth.py``
(``T* = (D_geo(x, c) - rho)^+ / (1 - r)``, pure NumPy/SciPy, shared with neither method)
on the same held-out points: seeded uniform points with clearance >= 0.02 from the obstacle
and >= 0.05 from the goal circle.

hj-reachability setup. ``ControlAndDisturbanceAffineDynamics`` with ``f = 0``,
``G_u = G_d = I``, control set ``hj.sets.Ball(0, 1)`` (the control minimises the value),
disturbance set ``hj.sets.Ball(0, 0.3)`` (it maximises). Initial value
``max(l, g)`` with ``l`` the goal's signed distance and ``g = -sdf_obstacle`` (positive
inside the box); ``SolverSettings.with_accuracy("high", ...)`` (WENO3 + TVD-RK3) with the
library's ``backwards_reachable_tube`` Hamiltonian postprocessor and the value
postprocessor ``V <- max(min(V, l), g)`` (reach-avoid). The value is propagated backward
over ``[0, -T_max]`` and stored every ``--hj-dt`` seconds. The minimum time to reach at a
point is the first output time at which its value, interpolated bilinearly in space
(``scipy.interpolate.RegularGridInterpolator`` on every stored slice), is ``<= 0``, refined
by linear interpolation in time between the two bracketing slices; a point whose value
stays positive up to ``T_max`` is unreachable. Wall time is reported for the first call
(JIT compile plus run) and, separately, for the fastest of ``--repeat`` further calls
(run only).

safeplan: ``Planner(world, dyn, goal, disturbance_bound=0.3, seed=0, initial_samples=n)``
then ``solve(max_samples=n)``, a single epoch; solve time is the report's ``seconds``
(fastest of ``--repeat`` identical, seeded runs), query time is ``time_to_goal`` on the
held-out points.

Errors: mean and max |dT| are over the held-out points the method calls reachable (its
time is finite); the points it calls unreachable are counted separately (every held-out
point is reachable in truth). The signed mean of ``T - T*`` shows whether a method is
optimistic (< 0) or conservative (> 0).

Usage::

    python benches/peers_b2.py                 # full run
    python benches/peers_b2.py --quick         # 21^2, 51^2 and n = 2000, 8000 only
    python benches/peers_b2.py --json out.json # also save every number
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))
sys.path.insert(0, HERE)

import hjpeers  # noqa: E402
from hjpeers import fmt, hj_available, load_average  # noqa: E402

import groundtruth as gt  # noqa: E402
import safeplan as sp  # noqa: E402

R = 0.3  # disturbance bound
MAX_SPEED = 1.0
OBSTACLE = (np.array([0.4, -0.1]), np.array([0.6, 0.7]))

FULL_GRIDS = (51, 101, 201)
#: Coarser hj grids, added so that hj's error range overlaps safeplan's and the time
#: ratios at equal accuracy are interpolated rather than extrapolated.
COARSE_GRIDS = (11, 21, 31)
FULL_SAMPLES = (2000, 4000, 8000, 16000, 32000)
FULL_IGAME = (2000, 8000)
QUICK_GRIDS = (21, 51)
QUICK_SAMPLES = (2000, 8000)
QUICK_IGAME = (2000,)


# ---------------------------------------------------------------------------------------
# Held-out points and scoring
# ---------------------------------------------------------------------------------------


def held_out_points(count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``count`` seeded uniform points of the B2 evaluation set and their true times."""
    rng = np.random.default_rng(seed)
    kept: list[np.ndarray] = []
    total = 0
    while total < count:
        cand = rng.uniform(gt.LOWER, gt.UPPER, size=(4 * count, 2))
        cand = cand[gt.clearance_mask(cand, 0.02) & gt.goal_boundary_mask(cand, min_dist=0.05)]
        cand = cand[np.isfinite(gt.b2_time(cand, R))]
        kept.append(cand)
        total += len(cand)
    points = np.vstack(kept)[:count]
    return points, gt.b2_time(points, R)


def score(pred: np.ndarray, truth: np.ndarray) -> dict:
    """Error statistics of predicted times against the (finite) truth."""
    finite = np.isfinite(pred)
    err = pred[finite] - truth[finite]
    abs_err = np.abs(err)
    return {
        "mean_abs_err": float(abs_err.mean()) if finite.any() else math.nan,
        "max_abs_err": float(abs_err.max()) if finite.any() else math.nan,
        "mean_signed_err": float(err.mean()) if finite.any() else math.nan,
        "unreachable_frac": float(1.0 - finite.mean()),
    }


# ---------------------------------------------------------------------------------------
# hj-reachability
# ---------------------------------------------------------------------------------------


def run_hj(nodes: int, points: np.ndarray, horizon: float, dt: float, repeat: int) -> dict:
    """Solve B2 with hj-reachability on a ``nodes x nodes`` grid; times at ``points``."""
    import hj_reachability as hj
    import jax.numpy as jnp
    from scipy.interpolate import RegularGridInterpolator

    grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
        hj.sets.Box(np.array(gt.LOWER), np.array(gt.UPPER)), (nodes, nodes)
    )
    target, avoid = hjpeers.goal_and_obstacle(grid.states, gt.B2_CENTER, gt.B2_RADIUS, OBSTACLE)
    settings, times, initial = hjpeers.reach_avoid(target, avoid, horizon, dt)
    # x' = u + d, |u| <= 1 (minimises), |d| <= R (maximises).
    dynamics = hjpeers.affine_game(
        hj.sets.Ball(jnp.zeros(2), jnp.array(MAX_SPEED)),
        R,
        f=lambda x: jnp.zeros(2),
        g_u=lambda x: jnp.eye(2),
        g_d=lambda x: jnp.eye(2),
    )

    def solve():
        return hj.solve(settings, dynamics, grid, times, initial, progress_bar=False)

    values, first_secs, run_secs = hjpeers.time_calls(solve, repeat)

    # Bilinear interpolation of every stored slice, then the first zero crossing in time.
    t0 = time.perf_counter()
    vals = np.moveaxis(np.asarray(values, dtype=np.float64), 0, -1)  # (nx, ny, K + 1)
    axes = tuple(np.asarray(c, dtype=np.float64) for c in grid.coordinate_vectors)
    vp = RegularGridInterpolator(axes, vals, method="linear")(points)  # (m, K + 1)
    pred = hjpeers.first_crossing(vp, -np.asarray(times, dtype=np.float64))
    query_secs = time.perf_counter() - t0

    return {
        "method": "hj-reachability",
        "resolution": f"{nodes}^2",
        "nodes": nodes,
        "first_call_secs": first_secs,
        "seconds": run_secs,
        "query_secs": query_secs,
        "pred": pred,
    }


# ---------------------------------------------------------------------------------------
# safeplan
# ---------------------------------------------------------------------------------------


def run_safeplan(n: int, scheme: str | None, points: np.ndarray, repeat: int) -> dict:
    """Solve B2 with safeplan at ``n`` samples in one epoch; times at ``points``."""
    world = sp.World(
        lower=gt.LOWER, upper=gt.UPPER, obstacles=[sp.Box(lower=OBSTACLE[0], upper=OBSTACLE[1])]
    )
    goal = sp.Ball(center=gt.B2_CENTER, radius=gt.B2_RADIUS)
    dyn = sp.SingleIntegrator(dim=2, max_speed=MAX_SPEED)
    options = {} if scheme is None else {"scheme": scheme}
    row, _ = hjpeers.run_safeplan(world, dyn, goal, R, n, points, repeat, **options)
    return row


# ---------------------------------------------------------------------------------------
# Time ratios at comparable accuracy
# ---------------------------------------------------------------------------------------


def compare(rows: list[dict]) -> list[dict]:
    """Print and return the solve-time ratios safeplan / hj-reachability at equal mean |dT|.

    Both directions: hj's time interpolated to each safeplan run's error, and safeplan's
    time interpolated to each hj grid's error (log-log, along each method's own curve).
    """
    hj_rows, sp_rows = hjpeers.peer_curves(rows, skip_schemes=("igame",))
    out: list[dict] = []
    if not hj_rows or not sp_rows:
        return out
    print()
    print(
        "Solve-time ratio safeplan / hj-reachability at equal mean abs dT (the other method's "
        "time\ninterpolated log-log along its own error curve; hj times exclude the JIT compile):"
    )
    errors = "mean_abs_err"
    for r in sp_rows:
        entry, how, bound = hjpeers.ratio_at_equal_error(r, hj_rows, errors, {errors: r[errors]})
        out.append(entry)
        ratio_first = entry["ratio_vs_first_call"]
        print(
            f"  safeplan {r['resolution']:>8} (mean {r['mean_abs_err']:.4f}, {r['seconds']:.3f} s)"
            f" vs hj {fmt(entry['hj_seconds'], '.4f')} s ({how}): "
            f"ratio {hjpeers.ratio_cell(entry['ratio'], bound, ',.0f')}"
            + ("" if ratio_first is None else f" ({ratio_first:.2f}x vs hj's compile + run)")
        )
    for h in hj_rows:
        entry, how, bound = hjpeers.ratio_at_equal_error(h, sp_rows, errors, {errors: h[errors]})
        out.append(entry)
        print(
            f"  hj {h['resolution']:>14} (mean {h['mean_abs_err']:.4f}, {h['seconds']:.3f} s)"
            f" vs safeplan {fmt(entry['safeplan_seconds'], '.3f')} s ({how}): "
            f"ratio {hjpeers.ratio_cell(entry['ratio'], bound, ',.0f')}"
        )
    return out


# ---------------------------------------------------------------------------------------
# Main
# ---------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="small subset (under a minute)")
    parser.add_argument("--json", metavar="PATH", help="save the results as JSON")
    parser.add_argument("--points", type=int, default=2000, help="held-out points (2000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the held-out points (0)")
    parser.add_argument("--repeat", type=int, default=3, help="timed repeats, fastest kept (3)")
    parser.add_argument("--hj-horizon", type=float, default=3.0, help="T_max, seconds (3.0)")
    parser.add_argument("--hj-dt", type=float, default=0.01, help="output spacing, s (0.01)")
    parser.add_argument("--no-hj", action="store_true", help="skip hj-reachability")
    parser.add_argument(
        "--no-coarse", action="store_true", help="skip the extra coarse hj grids 11^2 to 31^2"
    )
    args = parser.parse_args(argv)

    grids = QUICK_GRIDS if args.quick else FULL_GRIDS
    if not args.quick and not args.no_coarse:
        grids = tuple(sorted(set(COARSE_GRIDS) | set(grids)))
    samples = QUICK_SAMPLES if args.quick else FULL_SAMPLES
    igame = QUICK_IGAME if args.quick else FULL_IGAME

    points, truth = held_out_points(args.points, args.seed)
    print(
        f"B2 peers: {len(points)} held-out points (seed {args.seed}), truth T* in "
        f"[{truth.min():.3f}, {truth.max():.3f}] s, mean {truth.mean():.3f} s"
    )
    print(hjpeers.machine_line(f"commit {hjpeers.git_commit(HERE)}"))
    build = hjpeers.native_build()  # read once: others may rebuild the file while this runs
    print(f"native module: {build}")

    rows: list[dict] = []
    hj_note = "skipped (--no-hj)" if args.no_hj else hj_available()
    if hj_note is None:
        print(f"{hjpeers.hj_line()}, T_max {args.hj_horizon} s, output every {args.hj_dt} s")
        for nodes in grids:
            row = run_hj(nodes, points, args.hj_horizon, args.hj_dt, args.repeat)
            rows.append(row)
            print(
                f"  hj {row['resolution']:>6}: first call {row['first_call_secs']:.2f} s, "
                f"run {row['seconds']:.2f} s",
                flush=True,
            )
    else:
        print(f"hj-reachability: {hj_note}")

    for n in samples:
        rows.append(run_safeplan(n, None, points, args.repeat))
        print(f"  safeplan default n={n}: {rows[-1]['seconds']:.2f} s", flush=True)
    for n in igame:
        rows.append(run_safeplan(n, "igame", points, args.repeat))
        print(f"  safeplan igame n={n}: {rows[-1]['seconds']:.2f} s", flush=True)

    for row in rows:
        row.update(score(row.pop("pred"), truth))

    print()
    columns = [
        ("method", 22, "<"),
        ("res.", 8, ">"),
        ("solve s", 8, ">"),
        ("1st call s", 10, ">"),
        ("query s", 7, ">"),
        ("mean abs dT", 11, ">"),
        ("max abs dT", 10, ">"),
        ("mean dT", 8, ">"),
        ("unreach.", 8, ">"),
    ]
    hjpeers.print_columns(
        columns,
        (
            [
                row["method"],
                row["resolution"],
                f"{row['seconds']:.3f}",
                fmt(row.get("first_call_secs"), ".2f"),
                f"{row['query_secs']:.3f}",
                fmt(row["mean_abs_err"], ".4f"),
                fmt(row["max_abs_err"], ".4f"),
                fmt(row["mean_signed_err"], "+.4f"),
                f"{100 * row['unreachable_frac']:.2f}%",
            ]
            for row in rows
        ),
    )
    print(
        "solve s: hj = fastest run after JIT compile (1st call s = compile + run); safeplan = "
        "SolveReport.seconds.\nabs dT over the points the method calls reachable; "
        "dT = T - T* (> 0: conservative); unreach. = held-out points called unreachable."
    )

    ratios = compare(rows)

    print(
        "\nNote: timings on a shared, noisy 2-core machine (fastest of "
        f"{args.repeat} repeats, load average now {load_average()}); JAX and safeplan both "
        "use every core."
    )

    if args.json:
        out = {
            "benchmark": "B2 peers",
            "command": "python benches/peers_b2.py" + (" --quick" if args.quick else ""),
            "points": len(points),
            "seed": args.seed,
            "repeat": args.repeat,
            "hj_horizon": args.hj_horizon,
            "hj_dt": args.hj_dt,
            "hj_note": hj_note,
            "commit": hjpeers.git_commit(HERE),
            "cores": os.cpu_count(),
            "load_average_end": load_average(),
            "native_build": build,
            "rows": rows,
            "ratios": ratios,
            "grids": list(grids),
        }
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
        print(f"saved {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
