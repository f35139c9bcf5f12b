"""The embedded demo: plan in the default world and fly one closed-loop episode.

The default world is benchmark B2 of DESIGN.md: the unit square with a box
wall rising from the bottom edge, a disk goal behind it, a single integrator
with ``|u| <= 1`` and a disturbance bound of 0.3. Its exact time to goal at the
start (0.1, 0.1) is known, so the demo reports how close the planner gets.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.path import Path as PolygonPath

from ._core import Ball, Box, Planner, SingleIntegrator, World
from .plotting import plot_value

#: Start state of the demo episode.
START = (0.1, 0.1)
#: Exact minimum time from START in the default world (DESIGN.md section 7, B2).
TRUE_START_TIME = 1.40447
#: Prior bound on the disturbance the planner guards against.
DISTURBANCE_BOUND = 0.3
#: The true disturbance of the episode: constant, at the bound, pushing away from the goal.
EPISODE_DISTURBANCE = (0.0, -0.3)
#: Episodes end after this long without reaching the goal.
HORIZON_SECS = 10.0


def default_problem():
    """The default world, dynamics and goal (benchmark B2).

    Returns
    -------
    world : World
    dynamics : SingleIntegrator
    goal : Ball
    """
    world = World(lower=[0.0, 0.0], upper=[1.0, 1.0],
                  obstacles=[Box(lower=[0.4, -0.1], upper=[0.6, 0.7])], robot_radius=0.0)
    return world, SingleIntegrator(dim=2, max_speed=1.0), Ball(center=[0.8, 0.8], radius=0.1)


def _obstacle_distance(obstacle, points: np.ndarray) -> np.ndarray:
    """Distance from 2-D points to an obstacle (0 inside it)."""
    if isinstance(obstacle, Box):
        lo, hi = np.asarray(obstacle.lower)[:2], np.asarray(obstacle.upper)[:2]
        return np.linalg.norm(np.maximum(np.maximum(lo - points, points - hi), 0.0), axis=1)
    if isinstance(obstacle, Ball):
        centre = np.asarray(obstacle.center)[:2]
        return np.maximum(np.linalg.norm(points - centre, axis=1) - obstacle.radius, 0.0)
    vertices = np.asarray(obstacle.vertices, dtype=float)[:, :2]
    a, b = vertices, np.roll(vertices, -1, axis=0)
    ab = b - a
    s = np.einsum("mkj,kj->mk", points[:, None, :] - a[None], ab) / np.einsum("kj,kj->k", ab, ab)
    nearest = a[None] + np.clip(s, 0.0, 1.0)[..., None] * ab[None]
    dist = np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)
    return np.where(PolygonPath(vertices).contains_points(points), 0.0, dist)


def _rollout(planner, world, goal, start, disturbance):
    """Fly the planner's feedback from ``start`` under a constant disturbance.

    The single integrator ``x' = u + d`` is integrated exactly in sub-steps of
    a tenth of the hold time; the control is re-evaluated every half time step
    ``h / 2`` and collisions and goal entry are checked after every sub-step.

    Returns
    -------
    dict
        ``path`` (k, 2), ``secs``, ``reached``, ``collided``.
    """
    hold = float(planner.step_secs) / 2.0
    dt = hold / 10.0
    x = np.asarray(start, dtype=float)
    d = np.asarray(disturbance, dtype=float)
    path, t = [x.copy()], 0.0
    reached = bool(goal.contains(x[None])[0])
    collided = not bool(world.is_free(x[None])[0])
    while not (reached or collided) and t < HORIZON_SECS:
        u = np.asarray(planner.control(x[None]), dtype=float)[0]
        for _ in range(10):
            x = x + dt * (u + d)
            t += dt
            path.append(x.copy())
            reached = bool(goal.contains(x[None])[0])
            collided = not bool(world.is_free(x[None])[0])
            if reached or collided:
                break
    return {"path": np.array(path), "secs": t, "reached": reached, "collided": collided}


def _progress(max_samples: int):
    """A tqdm bar and the solve callback that updates it."""
    from tqdm.auto import tqdm

    bar = tqdm(total=max_samples, unit="samples", desc="solving", disable=None, leave=False)

    def callback(report):
        bar.n = min(int(report.samples), max_samples)
        bar.set_postfix(sweeps=report.sweeps, residual=f"{report.residual:.1e}", refresh=False)
        bar.refresh()

    return bar, callback


def _number(value):
    """A float for JSON: ``None`` when it is not finite."""
    value = float(value)
    return value if math.isfinite(value) else None


def _print_table(summary: dict, out_dir: Path) -> None:
    episode = summary["episodes"][0]
    t_start = summary["time_to_goal_at_start"]
    error = "" if t_start is None else f" ({100 * (t_start / TRUE_START_TIME - 1):+.1f} %)"
    outcome = "reached" if episode["reached"] else "timed out"
    if episode["collided"]:
        outcome = "collided"
    flown = "-" if episode["time_to_goal"] is None else f"{episode['time_to_goal']:.3f} s"
    rows = [
        ("status", summary["status"]),
        ("samples", summary["samples"]),
        ("sweeps", summary["sweeps"]),
        ("solve time", f"{summary['solve_secs']:.2f} s"),
        ("value at start", "-" if summary["value_at_start"] is None
         else f"{summary['value_at_start']:.5f}"),
        ("time to goal at start", ("inf" if t_start is None else f"{t_start:.5f} s") + error),
        ("true T* at start", f"{TRUE_START_TIME:.5f} s"),
        ("closed loop", f"{outcome}, {flown}"),
        ("min clearance", f"{episode['min_clearance']:.4f} m"),
    ]
    print(f"safeplan demo: default world, disturbance bound {DISTURBANCE_BOUND}, "
          f"seed {summary['seed']}")
    for name, value in rows:
        print(f"  {name:<22} {value}")
    print(f"  wrote {out_dir / 'value.png'} and {out_dir / 'summary.json'}")


def run_demo(out_dir, seed=0, max_samples=20000, time_limit_secs=60.0, scheme=None) -> dict:
    """Solve the default problem, fly one episode, print a table and write the results.

    Parameters
    ----------
    out_dir : str or path-like
        Folder for ``value.png`` and ``summary.json``; created if missing.
    seed : int, default 0
        Seed of the planner's sampling.
    max_samples : int, default 20000
        Sample budget of the solve.
    time_limit_secs : float, default 60.0
        Wall-clock budget of the solve.
    scheme : str, optional
        Successor scheme of the planner; the planner's default when ``None``.

    Returns
    -------
    dict
        The contents of ``summary.json``: the solve report (``status``,
        ``samples``, ``sweeps``, ``epochs``, ``residual``, ``solve_secs``), the
        value and time to goal at the start against the true ``T*``, and
        ``episodes`` (one entry with ``disturbance_bound``, ``reached``,
        ``collided``, ``time_to_goal``, ``min_clearance``), ``bank``,
        ``collisions`` and ``true_bound``. Non-finite numbers are ``None``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    world, dynamics, goal = default_problem()
    options = {} if scheme is None else {"scheme": scheme}
    planner = Planner(world, dynamics, goal, disturbance_bound=DISTURBANCE_BOUND, seed=seed,
                      **options)
    bar, callback = _progress(max_samples)
    try:
        report = planner.solve(max_samples=max_samples, time_limit_secs=time_limit_secs,
                               callback=callback)
    finally:
        bar.close()

    start = np.asarray(START, dtype=float)[None]
    episode = _rollout(planner, world, goal, START, EPISODE_DISTURBANCE)
    clearance = min((float(_obstacle_distance(ob, episode["path"]).min())
                     for ob in world.obstacles), default=math.inf)
    summary = {
        "seed": seed,
        "scheme": scheme,
        "status": str(report.status),
        "samples": int(report.samples),
        "sweeps": int(report.sweeps),
        "epochs": int(report.epochs),
        "residual": _number(report.residual),
        "solve_secs": float(report.seconds),
        "start": list(START),
        "value_at_start": _number(planner.value(start)[0]),
        "time_to_goal_at_start": _number(planner.time_to_goal(start)[0]),
        "true_time_to_goal_at_start": TRUE_START_TIME,
        "episodes": [{
            "disturbance_bound": DISTURBANCE_BOUND,
            "disturbance": list(EPISODE_DISTURBANCE),
            "reached": episode["reached"],
            "collided": episode["collided"],
            "time_to_goal": episode["secs"] if episode["reached"] else None,
            "min_clearance": _number(clearance),
        }],
        "bank": [DISTURBANCE_BOUND],
        "collisions": int(episode["collided"]),
        "true_bound": float(np.linalg.norm(EPISODE_DISTURBANCE)),
    }

    # A figure outside pyplot: nothing global to switch or close.
    fig = Figure(figsize=(6.4, 5.2), layout="constrained")
    plot_value(planner, ax=fig.add_subplot(), trajectories=[episode["path"]])
    fig.savefig(out_dir / "value.png", dpi=120)
    with open(out_dir / "summary.json", "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2, allow_nan=False)
        f.write("\n")
    _print_table(summary, out_dir)
    return summary
