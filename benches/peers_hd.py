"""Peers in 3-D and 4-D: hj-reachability against safeplan on the B2 world.

Two time-optimal reach-avoid games share the B2 world (workspace ``[0, 1]^2``, the closed box
``[0.4, 0.6] x [-0.1, 0.7]`` as obstacle, extended below the domain edge, leaving the workspace
forbidden) and its goal, the closed disk of centre (0.8, 0.8) and radius 0.1 on the positions
(any heading or velocity):

* ``unicycle`` (3-D state ``(x, y, theta)``, theta periodic in ``[-pi, pi)``)::

      x' = cos(theta) + d1,  y' = sin(theta) + d2,  theta' = u,  |u| <= 2,  |d| <= 0.1;

* ``double`` (4-D planar double integrator, state ``(p, v)``)::

      p' = v,  v' = a + d,  |a| <= 1 (a ball),  |d| <= 0.1,  |v_i| <= 1 (the state box).

There is no closed-form truth: the reference is hj-reachability on a fine grid (101 x 101 x 64
and 31^4), and its own convergence is reported (the same run on the coarser grids 71 x 71 x 46,
51 x 51 x 32 and 25^4, 21^4, scored against it). hj-reachability on the coarser grids (plus
still coarser ones, so that its error range overlaps safeplan's) and safeplan at several sample
counts are scored against the reference on the same held-out states.

hj-reachability setup. ``ControlAndDisturbanceAffineDynamics``: for the unicycle
``f = (cos theta, sin theta, 0)``, ``G_u = e_3``, ``G_d = [e_1 e_2]``, control set
``hj.sets.Box(-2, 2)``; for the double integrator ``f = (v, 0)``, ``G_u = G_d = [0; I]``,
control set ``hj.sets.Ball(0, 1)`` (the control set of ``sp.DoubleIntegrator``). The control
minimises the value, the disturbance (``hj.sets.Ball(0, 0.1)``) maximises it. The grid spans the
state box (``[0, 1]^2 x [-pi, pi)`` with the heading periodic, ``periodic_dims=2``; ``[0, 1]^2 x
[-1, 1]^2``), with the library's default ``extrapolate_away_from_zero`` on the other edges. The
initial value is ``max(l, g)`` with ``l`` the goal's signed distance in the positions and ``g``
positive in the forbidden set: ``g = max(-sdf_obstacle, sdf_state_box)``, the state box being
the workspace (and for the double integrator the velocity box), so that ``g = 0`` on its edge.
``SolverSettings.with_accuracy("high", ...)`` (WENO3 + TVD-RK3, float32), the library's
``backwards_reachable_tube`` Hamiltonian postprocessor and the value postprocessor
``V <- max(min(V, l), g)`` (reach-avoid), as in ``benches/peers_b2.py``. The value is
propagated back over ``[0, -T_max]`` in steps of ``--hj-dt`` with ``hj.step`` inside one
compiled ``jax.lax.scan``; after each step the value is interpolated multilinearly (the heading
wrapping around) at the evaluation states, so that the full value slices need not be kept (a
31^4 grid over 5 s would take 2 GB). The time to reach at a state is the first output time at
which its interpolated value is ``<= 0``, refined linearly in time between the bracketing
outputs; a state whose value stays positive up to ``T_max`` is unreachable. hj's solve time
therefore includes that interpolation at the evaluation states (small next to the PDE steps);
its "query s" is the first-crossing search alone. Wall time is reported for the first call
(JIT compile plus run) and for the fastest of ``--repeat`` further calls.

Held-out states. A pool of ``--candidates`` seeded uniform states of the state box whose
positions have clearance >= 0.02 from the obstacle and the workspace edge and >= 0.05 from the
goal circle (inside or outside it). The first ``--points`` pool states with a finite reference
time are the *reachable* set; the first ``--points`` pool states the reference finds unreachable
*robustly* are the *unreachable* set, the rule being: unreachable on the reference grid, with
reference value ``>= --unreach-margin`` (0.02) at ``T_max``, and unreachable on the first (the
finest) comparison grid too. If the pool holds fewer, fewer are used (printed).

safeplan: ``Planner(world, dyn, goal, disturbance_bound=0.1, seed=0, initial_samples=n)``
then ``solve(max_samples=n)``, one epoch with the default options; solve time is the report's
``seconds`` (fastest of ``--repeat`` identical seeded runs), query time is ``time_to_goal`` on
the held-out states (both sets).

Columns. mean / max |dT| and the bias mean dT = T - T_ref (< 0: optimistic) are over the
reference-reachable states the method calls reachable; "common |dT|" is the mean over the
reference-reachable states that *every* row calls reachable (the same states for all); FN = the
share of reference-reachable states called unreachable; FP = how many reference-unreachable
states the method calls reachable (for safeplan: certifies with a finite guaranteed time);
"reach share" = the share of the whole pool called reachable (for safeplan: its kernel,
``in_kernel``).

The reference runs are cached in ``--cache`` (``.npz``, keyed by problem, grid, horizon, output
step and pool); the other runs are timed every time.

Usage::

    python benches/peers_hd.py                          # both problems, full run
    python benches/peers_hd.py --problems unicycle      # one problem
    python benches/peers_hd.py --quick                  # small grids and n, a few minutes
    python benches/peers_hd.py --json out.json --cache /tmp/peers_cache
    python benches/peers_hd.py --uni-grids 51x51x32 --uni-n 4000 16000   # other grids or n
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import hjpeers  # noqa: E402
from hjpeers import fmt, hj_available, load_average, parse_options  # noqa: E402

import safeplan as sp  # noqa: E402

R = 0.1  # disturbance bound
WORKSPACE = (np.array([0.0, 0.0]), np.array([1.0, 1.0]))
OBSTACLE = (np.array([0.4, -0.1]), np.array([0.6, 0.7]))
GOAL_CENTER = np.array([0.8, 0.8])
GOAL_RADIUS = 0.1
SPEED, MAX_TURN = 1.0, 2.0  # unicycle
MAX_ACCEL, MAX_SPEED = 1.0, 1.0  # double integrator
CLEAR_OBSTACLE = 0.02
CLEAR_GOAL = 0.05


@dataclass
class Problem:
    """One game: state box, grids, sample counts and horizon."""

    name: str
    title: str
    lower: np.ndarray
    upper: np.ndarray
    periodic: tuple[int, ...]
    reference: tuple[int, ...]
    grids: tuple[tuple[int, ...], ...]
    samples: tuple[int, ...]
    horizon: float


PROBLEMS = {
    "unicycle": Problem(
        name="unicycle",
        title="3-D unicycle (speed 1, |u| <= 2, |d| <= 0.1)",
        lower=np.array([0.0, 0.0, -math.pi]),
        upper=np.array([1.0, 1.0, math.pi]),
        periodic=(2,),
        reference=(101, 101, 64),
        grids=((71, 71, 46), (51, 51, 32), (36, 36, 23), (26, 26, 16)),
        samples=(4000, 8000, 16000, 32000, 64000),
        horizon=3.0,
    ),
    "double": Problem(
        name="double",
        title="4-D double integrator (|a| <= 1, |v_i| <= 1, |d| <= 0.1)",
        lower=np.array([0.0, 0.0, -1.0, -1.0]),
        upper=np.array([1.0, 1.0, 1.0, 1.0]),
        periodic=(),
        reference=(31, 31, 31, 31),
        grids=((25, 25, 25, 25), (21, 21, 21, 21), (17, 17, 17, 17)),
        samples=(8000, 16000, 32000, 64000),
        horizon=5.0,
    ),
}

QUICK = {
    "unicycle": {"reference": (51, 51, 32), "grids": ((36, 36, 23), (26, 26, 16)),
                 "samples": (4000, 8000)},
    "double": {"reference": (17, 17, 17, 17), "grids": ((13, 13, 13, 13),),
               "samples": (8000,)},
}


def shape_name(shape: tuple[int, ...]) -> str:
    if len(set(shape)) == 1:
        return f"{shape[0]}^{len(shape)}"
    return "x".join(str(s) for s in shape)


def parse_shape(text: str) -> tuple[int, ...]:
    return tuple(int(s) for s in text.lower().split("x"))


# ---------------------------------------------------------------------------------------
# Held-out states
# ---------------------------------------------------------------------------------------


def box_distance(points: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Euclidean distance from 2-D points to a closed box (0 inside it)."""
    gap = np.maximum(np.maximum(lower - points, points - upper), 0.0)
    return np.linalg.norm(gap, axis=1)


def pool_states(problem: Problem, count: int, seed: int) -> np.ndarray:
    """``count`` seeded uniform states of the state box with the clearance rules."""
    rng = np.random.default_rng(seed)
    kept: list[np.ndarray] = []
    total = 0
    while total < count:
        cand = rng.uniform(problem.lower, problem.upper, size=(2 * count, len(problem.lower)))
        pos = cand[:, :2]
        edge = np.minimum(pos - WORKSPACE[0], WORKSPACE[1] - pos).min(axis=1)
        goal_gap = np.abs(np.linalg.norm(pos - GOAL_CENTER, axis=1) - GOAL_RADIUS)
        keep = (
            (box_distance(pos, *OBSTACLE) >= CLEAR_OBSTACLE)
            & (edge >= CLEAR_OBSTACLE)
            & (goal_gap >= CLEAR_GOAL)
        )
        kept.append(cand[keep])
        total += int(keep.sum())
    return np.vstack(kept)[:count]


# ---------------------------------------------------------------------------------------
# hj-reachability
# ---------------------------------------------------------------------------------------


def hj_dynamics(problem: Problem):
    """The game as ``hj.ControlAndDisturbanceAffineDynamics``."""
    import hj_reachability as hj
    import jax.numpy as jnp

    if problem.name == "unicycle":
        # x' = cos th + d1, y' = sin th + d2, th' = u; |u| <= 2 (min), |d| <= R (max).
        return hjpeers.affine_game(
            hj.sets.Box(jnp.array([-MAX_TURN]), jnp.array([MAX_TURN])),
            R,
            f=lambda x: jnp.array([SPEED * jnp.cos(x[2]), SPEED * jnp.sin(x[2]), 0.0]),
            g_u=lambda x: jnp.array([[0.0], [0.0], [1.0]]),
            g_d=lambda x: jnp.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]),
        )
    # p' = v, v' = a + d; |a| <= 1 (min), |d| <= R (max).
    return hjpeers.affine_game(
        hj.sets.Ball(jnp.zeros(2), jnp.array(MAX_ACCEL)),
        R,
        f=lambda x: jnp.concatenate([x[2:], jnp.zeros(2)]),
        g_u=lambda x: jnp.concatenate([jnp.zeros((2, 2)), jnp.eye(2)]),
        g_d=lambda x: jnp.concatenate([jnp.zeros((2, 2)), jnp.eye(2)]),
    )


def interpolation_stencil(
    problem: Problem, shape: tuple[int, ...], points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Flat node indices and weights ``(m, 2^d)`` of multilinear interpolation at ``points``.

    Periodic dimensions wrap (nodes at ``lower + k (upper - lower) / n``); the others are
    clamped to the grid (nodes at ``lower + k (upper - lower) / (n - 1)``).
    """
    d = len(shape)
    m = len(points)
    lo_idx = np.empty((m, d), dtype=np.int64)
    hi_idx = np.empty((m, d), dtype=np.int64)
    w_hi = np.empty((m, d))
    for i, n in enumerate(shape):
        span = problem.upper[i] - problem.lower[i]
        if i in problem.periodic:
            pos = np.mod((points[:, i] - problem.lower[i]) / (span / n), n)
            i0 = np.minimum(np.floor(pos).astype(np.int64), n - 1)
            lo_idx[:, i], hi_idx[:, i] = i0, (i0 + 1) % n
        else:
            pos = np.clip((points[:, i] - problem.lower[i]) / (span / (n - 1)), 0, n - 1)
            i0 = np.minimum(np.floor(pos).astype(np.int64), n - 2)
            lo_idx[:, i], hi_idx[:, i] = i0, i0 + 1
        w_hi[:, i] = pos - i0
    strides = np.array([int(np.prod(shape[i + 1:])) for i in range(d)], dtype=np.int64)
    idx = np.zeros((m, 2**d), dtype=np.int64)
    wts = np.ones((m, 2**d))
    for corner in range(2**d):
        for i in range(d):
            upper = (corner >> (d - 1 - i)) & 1
            idx[:, corner] += (hi_idx[:, i] if upper else lo_idx[:, i]) * strides[i]
            wts[:, corner] *= w_hi[:, i] if upper else 1.0 - w_hi[:, i]
    return idx.astype(np.int32), wts.astype(np.float32)


def run_hj(
    problem: Problem,
    shape: tuple[int, ...],
    points: np.ndarray,
    horizon: float,
    dt: float,
    repeat: int,
) -> dict:
    """Solve the game on an hj grid; times to reach and final values at ``points``."""
    import hj_reachability as hj
    import jax
    import jax.numpy as jnp

    grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
        hj.sets.Box(jnp.asarray(problem.lower), jnp.asarray(problem.upper)),
        shape,
        periodic_dims=problem.periodic if problem.periodic else None,
    )
    states = grid.states
    target, obstacle = hjpeers.goal_and_obstacle(
        states[..., :2], GOAL_CENTER, GOAL_RADIUS, OBSTACLE
    )
    # Signed distance to the state box, negative inside (the periodic heading is unbounded).
    bounded = [i for i in range(len(shape)) if i not in problem.periodic]
    blo = jnp.asarray(problem.lower[bounded])
    bhi = jnp.asarray(problem.upper[bounded])
    box_sdf = jnp.maximum(blo - states[..., bounded], states[..., bounded] - bhi).max(axis=-1)
    avoid = jnp.maximum(obstacle, box_sdf)  # positive in the forbidden set
    settings, times, initial = hjpeers.reach_avoid(target, avoid, horizon, dt)
    dynamics = hj_dynamics(problem)
    idx_np, wts_np = interpolation_stencil(problem, shape, points)
    idx, wts = jnp.asarray(idx_np), jnp.asarray(wts_np)

    @jax.jit
    def solve(initial, idx, wts):
        def at_points(v):
            return (v.ravel()[idx] * wts).sum(axis=-1)

        def body(carry, t_next):
            t, v = carry
            v = hj.step(settings, dynamics, grid, t, v, t_next, progress_bar=False)
            return (t_next, v), at_points(v)

        _, out = jax.lax.scan(body, (times[0], initial), times[1:])
        return jnp.concatenate([at_points(initial)[None], out])

    values, first_secs, run_secs = hjpeers.time_calls(lambda: solve(initial, idx, wts), repeat)

    t0 = time.perf_counter()
    vp = np.asarray(values, dtype=np.float64).T  # (m, K + 1)
    pred = hjpeers.first_crossing(vp, -np.asarray(times, dtype=np.float64))
    query_secs = time.perf_counter() - t0
    return {
        "method": "hj-reachability",
        "resolution": shape_name(shape),
        "shape": list(shape),
        "nodes": int(np.prod(shape)),
        "first_call_secs": first_secs,
        "seconds": run_secs,
        "query_secs": query_secs,
        "pred_pool": pred,
        "final_value": vp[:, -1],
    }


def pool_key(problem: Problem, shape: tuple[int, ...], pool: np.ndarray, args) -> str:
    digest = hashlib.sha256(np.ascontiguousarray(pool).tobytes()).hexdigest()[:10]
    return (
        f"{problem.name}_{'x'.join(map(str, shape))}_T{args.hj_horizon or problem.horizon:g}"
        f"_dt{args.hj_dt:g}_pool{len(pool)}-{digest}"
    )


def reference_run(problem: Problem, pool: np.ndarray, args) -> dict:
    """The reference grid's run at the pool, from the cache if there."""
    import hj_reachability as hj

    shape = problem.reference
    horizon = args.hj_horizon or problem.horizon
    name = f"hj{hj.__version__}_{pool_key(problem, shape, pool, args)}.npz"
    path = os.path.join(args.cache, name)
    if os.path.exists(path) and not args.refresh:
        data = np.load(path)
        print(f"  reference {shape_name(shape)}: from cache {path}")
        return {
            "resolution": shape_name(shape),
            "first_call_secs": float(data["first_call_secs"]),
            "pred_pool": data["pred_pool"],
            "final_value": data["final_value"],
            "cached": path,
        }
    row = run_hj(problem, shape, pool, horizon, args.hj_dt, repeat=0)
    os.makedirs(args.cache, exist_ok=True)
    np.savez_compressed(
        path,
        pred_pool=row["pred_pool"],
        final_value=row["final_value"],
        first_call_secs=row["first_call_secs"],
    )
    print(f"  reference {shape_name(shape)}: {row['first_call_secs']:.1f} s, cached in {path}")
    return {
        "resolution": row["resolution"],
        "first_call_secs": row["first_call_secs"],
        "pred_pool": row["pred_pool"],
        "final_value": row["final_value"],
        "cached": None,
    }


# ---------------------------------------------------------------------------------------
# safeplan
# ---------------------------------------------------------------------------------------


def safeplan_parts(problem: Problem):
    world = sp.World(
        lower=WORKSPACE[0],
        upper=WORKSPACE[1],
        obstacles=[sp.Box(lower=OBSTACLE[0], upper=OBSTACLE[1])],
        robot_radius=0.0,
    )
    goal = sp.Ball(center=GOAL_CENTER, radius=GOAL_RADIUS)
    if problem.name == "unicycle":
        dyn = sp.Unicycle(speed=SPEED, max_turn_rate=MAX_TURN)
    else:
        dyn = sp.DoubleIntegrator(dim=2, max_accel=MAX_ACCEL, max_speed=MAX_SPEED)
    return world, dyn, goal


def run_safeplan(problem: Problem, n: int, held: np.ndarray, pool: np.ndarray, repeat: int,
                 options: dict | None = None):
    """Solve with safeplan at ``n`` samples in one epoch; times at the held-out states."""
    world, dyn, goal = safeplan_parts(problem)
    row, planner = hjpeers.run_safeplan(world, dyn, goal, R, n, held, repeat, **(options or {}))
    row["reach_share"] = float(planner.in_kernel(pool).mean())
    return row


# ---------------------------------------------------------------------------------------
# Scoring and ratios
# ---------------------------------------------------------------------------------------


def score(pred: np.ndarray, t_ref: np.ndarray, n_reach: int, common: np.ndarray) -> dict:
    """Statistics of ``pred`` on the held-out states (first ``n_reach`` reachable)."""
    reach, unreach = pred[:n_reach], pred[n_reach:]
    finite = np.isfinite(reach)
    err = reach[finite] - t_ref[finite]
    abs_err = np.abs(err)
    common_err = np.abs(reach[common] - t_ref[common])
    return {
        "mean_abs_err": float(abs_err.mean()) if finite.any() else math.nan,
        "max_abs_err": float(abs_err.max()) if finite.any() else math.nan,
        "mean_signed_err": float(err.mean()) if finite.any() else math.nan,
        "common_abs_err": float(common_err.mean()) if common.any() else math.nan,
        "false_negative_frac": float(1.0 - finite.mean()),
        "false_positives": int(np.isfinite(unreach).sum()),
    }


def compare(rows: list[dict], err_key: str, label: str) -> list[dict]:
    """Print and return safeplan / hj solve-time ratios at equal error ``err_key``."""
    hj_rows, sp_rows = hjpeers.peer_curves(rows)
    out: list[dict] = []
    if not hj_rows or not sp_rows:
        return out
    print(f"\nSolve-time ratio safeplan / hj-reachability at equal {label} (hj's time "
          "interpolated log-log\nbetween its grids; hj without its JIT compile, and with it):")
    print("| safeplan run | error s | safeplan s | hj s at that error | ratio "
          "| ratio vs hj 1st call |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in sp_rows:
        entry, how, bound = hjpeers.ratio_at_equal_error(
            r, hj_rows, err_key, {"error": r[err_key], "error_key": err_key}
        )
        out.append(entry)
        print(
            f"| {r['resolution']} | {r[err_key]:.4f} | {r['seconds']:.3f} | "
            f"{fmt(entry['hj_seconds'], '.3f')} ({how}) | "
            f"{hjpeers.ratio_cell(entry['ratio'], bound, '.2f')} | "
            f"{hjpeers.ratio_cell(entry['ratio_vs_first_call'], bound, '.2f')} |"
        )
    return out


# ---------------------------------------------------------------------------------------
# Main
# ---------------------------------------------------------------------------------------


def print_table(rows: list[dict], n_reach: int, n_unreach: int) -> None:
    columns = [
        ("method", 18, "<"), ("res.", 10, ">"), ("solve s", 8, ">"), ("1st call s", 10, ">"),
        ("query s", 7, ">"), ("mean |dT|", 9, ">"), ("max |dT|", 8, ">"), ("mean dT", 8, ">"),
        ("common |dT|", 11, ">"), ("FN", 7, ">"), ("FP", 9, ">"), ("reach share", 11, ">"),
    ]
    hjpeers.print_columns(columns, (
        [
            row["method"], row["resolution"], f"{row['seconds']:.3f}",
            fmt(row.get("first_call_secs"), ".2f"), f"{row['query_secs']:.3f}",
            fmt(row["mean_abs_err"], ".4f"), fmt(row["max_abs_err"], ".4f"),
            fmt(row["mean_signed_err"], "+.4f"), fmt(row["common_abs_err"], ".4f"),
            f"{100 * row['false_negative_frac']:.1f}%", f"{row['false_positives']}/{n_unreach}",
            f"{100 * row['reach_share']:.1f}%",
        ]
        for row in rows
    ))
    print(
        f"|dT| and mean dT (T - T_ref, < 0: optimistic) over the {n_reach} reference-reachable "
        "states the row calls reachable;\ncommon |dT| over those every row calls reachable; "
        f"FN = share of the {n_reach} called unreachable; FP = reference-unreachable\nstates "
        "called reachable; reach share = pool share called reachable (safeplan: in_kernel). "
        "hj solve s = fastest run\nafter the JIT compile (1st call s = compile + run); "
        "safeplan solve s = SolveReport.seconds."
    )


def run_problem(problem: Problem, args, hj_note: str | None) -> dict:
    horizon = args.hj_horizon or problem.horizon
    print(f"\n=== {problem.title} ===")
    pool = pool_states(problem, args.candidates, args.seed)
    result: dict = {"problem": problem.name, "title": problem.title, "horizon": horizon,
                    "reference": shape_name(problem.reference),
                    "grids": [shape_name(g) for g in problem.grids],
                    "samples": list(problem.samples), "pool": len(pool)}
    if hj_note is not None:
        print(f"hj-reachability: {hj_note}; no reference, nothing to score")
        result["skipped"] = hj_note
        return result

    ref = reference_run(problem, pool, args)
    if args.reference_only:
        result["reference_first_call_secs"] = ref["first_call_secs"]
        return result
    hj_rows = []
    for shape in problem.grids:
        row = run_hj(problem, shape, pool, horizon, args.hj_dt, args.repeat)
        hj_rows.append(row)
        print(f"  hj {row['resolution']:>10}: first call {row['first_call_secs']:.2f} s, "
              f"run {row['seconds']:.2f} s", flush=True)

    t_pool = ref["pred_pool"]
    reach_pool = np.isfinite(t_pool)
    robust = ~reach_pool & (ref["final_value"] >= args.unreach_margin)
    if hj_rows:
        robust &= ~np.isfinite(hj_rows[0]["pred_pool"])
    reach_idx = np.flatnonzero(reach_pool)[: args.points]
    unreach_idx = np.flatnonzero(robust)[: args.points]
    late = int((t_pool[reach_pool] > horizon - 0.5).sum())
    print(
        f"pool: {len(pool)} states (seed {args.seed}); reference {shape_name(problem.reference)}"
        f" calls {reach_pool.mean():.1%} reachable (T_ref in [{t_pool[reach_pool].min():.3f}, "
        f"{t_pool[reach_pool].max():.3f}] s, {late} within 0.5 s of T_max = {horizon:g} s), "
        f"{robust.sum()} robustly unreachable\n(reference unreachable, value >= "
        f"{args.unreach_margin:g} at T_max"
        + (f", unreachable on {hj_rows[0]['resolution']}" if hj_rows else "")
        + f"); held out: {len(reach_idx)} reachable, {len(unreach_idx)} unreachable"
    )
    held_idx = np.concatenate([reach_idx, unreach_idx])
    held = pool[held_idx]
    n_reach, n_unreach = len(reach_idx), len(unreach_idx)
    t_ref = t_pool[reach_idx]
    result.update({
        "reference_first_call_secs": ref["first_call_secs"],
        "reference_cached": ref["cached"],
        "reference_reach_share": float(reach_pool.mean()),
        "reference_robust_unreachable": int(robust.sum()),
        "reference_late": late,
        "held_reachable": n_reach,
        "held_unreachable": n_unreach,
        "t_ref_mean": float(t_ref.mean()),
    })
    print(f"T_ref on the held-out reachable: mean {t_ref.mean():.3f} s, "
          f"max {t_ref.max():.3f} s")

    rows: list[dict] = []
    for row in hj_rows:
        full = row.pop("pred_pool")
        row["reach_share"] = float(np.isfinite(full).mean())
        row["pred"] = full[held_idx]
        del row["final_value"]
        rows.append(row)
    for n in problem.samples:
        row = run_safeplan(problem, n, held, pool, args.repeat, parse_options(args.option))
        rows.append(row)
        print(f"  safeplan n={n}: {row['seconds']:.2f} s", flush=True)

    common = np.ones(n_reach, dtype=bool)
    for row in rows:
        common &= np.isfinite(row["pred"][:n_reach])
    for row in rows:
        row.update(score(row.pop("pred"), t_ref, n_reach, common))
    result["common_states"] = int(common.sum())

    print(f"\nReference {shape_name(problem.reference)} (first call "
          f"{ref['first_call_secs']:.1f} s) against itself on the coarser grids (its convergence):")
    for row in rows:
        if row["method"] == "hj-reachability":
            print(f"  mean |T_ref - T_{row['resolution']}| = {row['mean_abs_err']:.4f} s "
                  f"(max {row['max_abs_err']:.4f}, FN {100 * row['false_negative_frac']:.1f}%, "
                  f"FP {row['false_positives']})")
    print(f"\n{problem.title}: {n_reach} reachable / {n_unreach} unreachable held-out states, "
          f"common set {common.sum()} states")
    print_table(rows, n_reach, n_unreach)
    result["ratios"] = compare(rows, "mean_abs_err", "mean |dT| (each row's own states)")
    result["ratios_common"] = compare(rows, "common_abs_err", "common |dT| (the same states)")
    result["rows"] = rows
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problems", nargs="+", choices=sorted(PROBLEMS),
                        default=["unicycle", "double"])
    parser.add_argument("--quick", action="store_true", help="small grids and n")
    parser.add_argument("--json", metavar="PATH", help="save the results as JSON")
    parser.add_argument("--cache", default=".peers_cache",
                        help="directory of the cached reference runs (.peers_cache)")
    parser.add_argument("--refresh", action="store_true", help="recompute cached references")
    parser.add_argument("--points", type=int, default=1000,
                        help="held-out states of each kind (1000)")
    parser.add_argument("--candidates", type=int, default=10000, help="pool size (10000)")
    parser.add_argument("--reference-only", action="store_true",
                        help="compute (or load) the reference runs into the cache and stop")
    parser.add_argument("--seed", type=int, default=0, help="seed of the pool (0)")
    parser.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                        help="a safeplan Planner option, e.g. --option nearest_candidates=1")
    parser.add_argument("--repeat", type=int, default=2, help="timed repeats, fastest kept (2)")
    parser.add_argument("--hj-horizon", type=float, default=None,
                        help="T_max, seconds (3.0 for the unicycle, 5.0 for the double integrator)")
    parser.add_argument("--hj-dt", type=float, default=0.01, help="output step, s (0.01)")
    parser.add_argument("--unreach-margin", type=float, default=0.02,
                        help="reference value at T_max of a robustly unreachable state (0.02)")
    for key, flag in (("unicycle", "uni"), ("double", "di")):
        parser.add_argument(f"--{flag}-ref", type=parse_shape, metavar="SHAPE",
                            help=f"{key} reference grid, e.g. "
                            f"{'x'.join(map(str, PROBLEMS[key].reference))}")
        parser.add_argument(f"--{flag}-grids", type=parse_shape, nargs="+", metavar="SHAPE",
                            help=f"{key} comparison grids, finest first")
        parser.add_argument(f"--{flag}-n", type=int, nargs="+", metavar="N",
                            help=f"{key} safeplan sample counts")
    args = parser.parse_args(argv)

    problems = []
    for name in args.problems:
        p = PROBLEMS[name]
        if args.quick:
            p = Problem(**{**p.__dict__, **QUICK[name]})
        flag = "uni" if name == "unicycle" else "di"
        over = {k: getattr(args, f"{flag}_{a}") for k, a in
                (("reference", "ref"), ("grids", "grids"), ("samples", "n"))}
        p = Problem(**{**p.__dict__, **{k: tuple(v) for k, v in over.items() if v}})
        problems.append(p)

    sp_source = os.path.dirname(os.path.abspath(sp.__file__))
    print(hjpeers.machine_line(
        f"script commit {hjpeers.git_commit(HERE)}, "
        f"safeplan source commit {hjpeers.git_commit(sp_source)}"
    ))
    build = hjpeers.native_build(full_path=True)
    print(f"native module: {build}")
    hj_note = hj_available()
    if hj_note is None:
        print(f"{hjpeers.hj_line()}, output every {args.hj_dt} s")

    results = [run_problem(p, args, hj_note) for p in problems]
    print(
        f"\nNote: timings on a shared, noisy machine (fastest of {args.repeat} repeats, load "
        f"average now {load_average()}); JAX and safeplan both use every core."
    )
    if args.json:
        out = {
            "benchmark": "peers in 3-D and 4-D",
            "argv": sys.argv[1:] if argv is None else argv,
            "points": args.points,
            "candidates": args.candidates,
            "seed": args.seed,
            "repeat": args.repeat,
            "hj_dt": args.hj_dt,
            "unreach_margin": args.unreach_margin,
            "commit": hjpeers.git_commit(HERE),
            "safeplan_commit": hjpeers.git_commit(sp_source),
            "cores": os.cpu_count(),
            "load_average_end": load_average(),
            "native_build": build,
            "results": results,
        }
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
        print(f"saved {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
