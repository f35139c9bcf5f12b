"""Pieces shared by the hj-reachability peer benchmarks, ``peers_b2.py`` and ``peers_hd.py``.

Both scripts set up the same kind of reach-avoid game in hj-reachability, read the time to
reach off the value in the same way, time both methods the same way, print the same machine
details and compare the two methods' solve times at equal error with the same interpolation.
Those pieces live here once so that the two scripts cannot drift apart in how they measure;
what differs between them (the games, the held-out points, the scoring, the tables' layout)
stays in each script.
"""

from __future__ import annotations

import hashlib
import math
import os
import platform
import subprocess
import time

import numpy as np

import safeplan as sp

# ---------------------------------------------------------------------------------------
# Machine details
# ---------------------------------------------------------------------------------------


def git_commit(path: str) -> str:
    """Short commit of the checkout holding ``path``, ``+dirty`` if it has tracked changes.

    Printed with every run so that a result can be tied to the code that produced it.
    """
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=path, capture_output=True, text=True,
            check=True,
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=path,
            capture_output=True, text=True, check=True,
        )
        return out.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def native_build(full_path: bool = False) -> str:
    """Fingerprint of the loaded native module: sha256 prefix and modification time.

    The commit alone does not say which build of ``_core`` ran (others may rebuild it);
    ``full_path`` names the file by its path rather than its base name.
    """
    path = sp._core.__file__
    try:
        with open(path, "rb") as fh:
            digest = hashlib.sha256(fh.read()).hexdigest()[:12]
        stamp = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(os.path.getmtime(path)))
    except OSError:
        return "unknown"
    return f"{path if full_path else os.path.basename(path)} sha256 {digest}, built {stamp} UTC"


def load_average() -> str:
    """The 1/5/15-minute load average: timings on a shared machine mean little without it."""
    try:
        return "/".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def machine_line(commits: str) -> str:
    """The ``machine: ...`` line both scripts print first; ``commits`` says which code ran."""
    return (
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, safeplan {sp.__version__}, {commits}, "
        f"load average {load_average()}"
    )


def hj_line() -> str:
    """hj-reachability's and JAX's versions, JAX's device and the solver settings used here."""
    import hj_reachability as hj
    import jax

    return (
        f"hj-reachability {hj.__version__}, JAX {jax.__version__} on "
        f"{jax.devices()[0].platform}, float32, accuracy 'high' (WENO3 + TVD-RK3)"
    )


def fmt(x, spec: str) -> str:
    """``format(x, spec)``, or ``-`` for a missing (``None`` or NaN) number in a table."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return format(x, spec)


# ---------------------------------------------------------------------------------------
# hj-reachability
# ---------------------------------------------------------------------------------------


def hj_available() -> str | None:
    """The reason hj-reachability cannot run, or ``None`` if it can.

    The peers are optional: without hj-reachability the scripts say so and carry on.
    """
    try:
        import hj_reachability  # noqa: F401
        import jax  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        return f"hj-reachability / JAX not importable: {exc}"
    return None


def affine_game(control_space, disturbance_bound: float, f, g_u, g_d):
    """``x' = f(x) + G_u(x) u + G_d(x) d`` as ``hj.ControlAndDisturbanceAffineDynamics``.

    Every peer game has this form: the control (in ``control_space``) minimises the value,
    the disturbance (the 2-D ball of radius ``disturbance_bound``) maximises it; ``f``,
    ``g_u`` and ``g_d`` map a state to the drift and the two input matrices.
    """
    import hj_reachability as hj
    import jax.numpy as jnp

    class Game(hj.ControlAndDisturbanceAffineDynamics):
        def __init__(self) -> None:
            super().__init__(
                control_mode="min",
                disturbance_mode="max",
                control_space=control_space,
                disturbance_space=hj.sets.Ball(jnp.zeros(2), jnp.array(disturbance_bound)),
            )

        def open_loop_dynamics(self, state, time):
            return f(state)

        def control_jacobian(self, state, time):
            return g_u(state)

        def disturbance_jacobian(self, state, time):
            return g_d(state)

    return Game()


def goal_and_obstacle(pos, goal_center, goal_radius, obstacle) -> tuple:
    """``(l, -sdf_obstacle)`` on a grid's positions ``pos`` (``(..., 2)``, a JAX array).

    ``l`` is the signed distance to the goal disk, ``-sdf_obstacle`` the negated signed
    distance to the closed box ``obstacle = (lower, upper)`` (positive inside it): the two
    level sets every peer game starts from.
    """
    import jax.numpy as jnp

    target = jnp.linalg.norm(pos - jnp.asarray(goal_center), axis=-1) - goal_radius
    lo, hi = jnp.asarray(obstacle[0]), jnp.asarray(obstacle[1])
    q = jnp.maximum(lo - pos, pos - hi)
    obstacle_sdf = jnp.linalg.norm(jnp.maximum(q, 0.0), axis=-1) + jnp.minimum(q.max(axis=-1), 0.0)
    return target, -obstacle_sdf


def reach_avoid(target, avoid, horizon: float, dt: float) -> tuple:
    """Solver settings, output times and initial value of the time-optimal reach-avoid game.

    ``target`` is negative in the goal, ``avoid`` positive in the forbidden set. Accuracy
    "high" (WENO3 + TVD-RK3), the library's ``backwards_reachable_tube`` Hamiltonian
    postprocessor and the value postprocessor ``V <- max(min(V, l), g)``; the outputs run
    back from 0 to ``-horizon`` every ``dt`` and the initial value is ``max(l, g)``. Both
    scripts must pose the game the same way for their numbers to be comparable.
    """
    import hj_reachability as hj
    import jax.numpy as jnp

    settings = hj.SolverSettings.with_accuracy(
        "high",
        hamiltonian_postprocessor=hj.solver.backwards_reachable_tube,
        value_postprocessor=lambda t, v: jnp.maximum(jnp.minimum(v, target), avoid),
    )
    steps = int(round(horizon / dt))
    times = jnp.linspace(0.0, -steps * dt, steps + 1)
    initial = jnp.maximum(target, avoid)
    return settings, times, initial


def time_calls(solve, repeat: int) -> tuple:
    """``(values, first_secs, run_secs)`` of a JAX computation ``solve()``.

    The first call includes the JIT compile, so it is timed apart; ``run_secs`` is the
    fastest of ``repeat`` further calls (``inf`` if ``repeat`` is 0) and ``values`` the
    first call's result.
    """
    t0 = time.perf_counter()
    values = solve().block_until_ready()
    first_secs = time.perf_counter() - t0
    run_secs = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        solve().block_until_ready()
        run_secs = min(run_secs, time.perf_counter() - t0)
    return values, first_secs, run_secs


def first_crossing(vp: np.ndarray, t_abs: np.ndarray) -> np.ndarray:
    """First time each row of ``vp`` (states x output times) is ``<= 0``; inf if never.

    The time to reach read off hj's value at the points: the first output time ``t_abs``
    (increasing, from 0) at which the value is ``<= 0``, refined linearly in time between
    the two bracketing outputs.
    """
    below = vp <= 0.0
    hit = below.any(axis=1)
    first = np.argmax(below, axis=1)
    pred = np.full(len(vp), np.inf)
    pred[hit & (first == 0)] = 0.0
    later = np.flatnonzero(hit & (first > 0))
    k = first[later]
    v_prev, v_next = vp[later, k - 1], vp[later, k]
    frac = v_prev / np.maximum(v_prev - v_next, 1e-300)
    pred[later] = t_abs[k - 1] + frac * (t_abs[k] - t_abs[k - 1])
    return pred


# ---------------------------------------------------------------------------------------
# safeplan
# ---------------------------------------------------------------------------------------


def run_safeplan(world, dyn, goal, bound: float, n: int, points: np.ndarray, repeat: int,
                 **options) -> tuple[dict, sp.Planner]:
    """Solve with safeplan at ``n`` samples in one epoch; a result row and the last planner.

    ``Planner(world, dyn, goal, disturbance_bound=bound, seed=0, initial_samples=n,
    **options)`` then ``solve(max_samples=n)``, ``max(repeat, 1)`` identical seeded times:
    the row's ``seconds`` is the fastest report's ``seconds``, its ``query_secs`` and
    ``pred`` those of ``time_to_goal(points)``. Anything but one converged epoch is an error:
    the peers compare single-epoch solves.
    """
    solve_secs = math.inf
    planner = None
    for _ in range(max(repeat, 1)):
        planner = sp.Planner(
            world, dyn, goal, disturbance_bound=bound, seed=0, initial_samples=n, **options
        )
        report = planner.solve(max_samples=n)
        if report.status != "converged" or report.epochs != 1:
            raise RuntimeError(f"safeplan n={n}: status {report.status}, {report.epochs} epochs")
        solve_secs = min(solve_secs, report.seconds)
    assert planner is not None
    t0 = time.perf_counter()
    pred = planner.time_to_goal(points)
    query_secs = time.perf_counter() - t0
    row = {
        "method": f"safeplan ({planner.scheme})",
        "resolution": f"n={n}",
        "samples": n,
        "scheme": planner.scheme,
        "seconds": solve_secs,
        "query_secs": query_secs,
        "pred": pred,
    }
    return row, planner


# ---------------------------------------------------------------------------------------
# Tables and time ratios at equal error
# ---------------------------------------------------------------------------------------


def print_columns(columns: list[tuple[str, int, str]], cell_rows) -> None:
    """Print a Markdown table: ``columns`` as ``(name, width, "<" or ">")``, then the rows.

    The widths pad the cells so that the table also reads as plain text in a terminal.
    """
    print("| " + " | ".join(f"{name:{al}{w}}" for name, w, al in columns) + " |")
    print("|" + "|".join(("-" * (w + 1) + ":") if al == ">" else "-" * (w + 2)
                         for _, w, al in columns) + "|")
    for cells in cell_rows:
        print("| " + " | ".join(f"{c:{al}{w}}" for c, (_, w, al) in zip(cells, columns)) + " |")


def time_at_error(
    curve: list[dict], err: float, key: str = "seconds", err_key: str = "mean_abs_err"
) -> tuple[float | None, str]:
    """Solve time at which a method's error curve reaches ``err`` (log-log interpolation).

    ``curve`` is sorted from coarse to fine. Returns ``(seconds, how)``; ``None`` if the
    curve never reaches ``err``.
    """
    errs = [c[err_key] for c in curve]
    secs = [c[key] for c in curve]
    if errs[0] <= err:
        return secs[0], f"already at {curve[0]['resolution']} (upper bound)"
    for i in range(1, len(curve)):
        if errs[i] <= err < errs[i - 1]:
            e0, e1 = math.log(errs[i - 1]), math.log(errs[i])
            s0, s1 = math.log(secs[i - 1]), math.log(secs[i])
            t = math.exp(s0 + (math.log(err) - e0) / (e1 - e0) * (s1 - s0))
            return t, f"between {curve[i - 1]['resolution']} and {curve[i]['resolution']}"
    return None, f"not reached by {curve[-1]['resolution']}"


def peer_curves(rows: list[dict], skip_schemes: tuple[str, ...] = ()) -> tuple[list, list]:
    """The two methods' error curves: hj rows by node count, safeplan rows by sample count.

    Safeplan rows whose scheme is in ``skip_schemes`` stay off the curve (they are another
    method's points, not finer runs of the same one).
    """
    hj_rows = sorted(
        (r for r in rows if r["method"] == "hj-reachability"), key=lambda r: r["nodes"]
    )
    sp_rows = sorted(
        (r for r in rows
         if r["method"].startswith("safeplan") and r["scheme"] not in skip_schemes),
        key=lambda r: r["samples"],
    )
    return hj_rows, sp_rows


def ratio_at_equal_error(
    row: dict, curve: list[dict], err_key: str, error_fields: dict
) -> tuple[dict, str, str]:
    """The solve-time ratio safeplan / hj at one run's error, the other method interpolated.

    ``row`` is a run of either method and ``curve`` the other method's error curve, along
    which that method's time is interpolated to ``row[err_key]``. For a safeplan row the
    ratio against hj's first call (JIT compile + run) is given too. Where the other curve is
    already at that error on its coarsest run, the ratio is a bound (lower for a safeplan
    row, upper for an hj row). Returns ``(entry, how, bound)``: the JSON entry (with
    ``error_fields`` after ``at``), how the time was found, and ``">= "``, ``"<= "`` or
    ``""`` to print before the ratio.
    """
    on_safeplan = row["method"].startswith("safeplan")
    err = row[err_key]
    t_other, how = time_at_error(curve, err, "seconds", err_key)
    if on_safeplan:
        sp_secs, hj_secs = row["seconds"], t_other
    else:
        sp_secs, hj_secs = t_other, row["seconds"]
    entry = {
        "at": f"{'safeplan' if on_safeplan else 'hj'} {row['resolution']}",
        **error_fields,
        "safeplan_seconds": sp_secs,
        "hj_seconds": hj_secs,
    }
    if on_safeplan:
        t_first, _ = time_at_error(curve, err, "first_call_secs", err_key)
        entry["hj_first_call_secs"] = t_first
    entry["how"] = ("hj " if on_safeplan else "safeplan ") + how
    entry["ratio"] = None if t_other is None else sp_secs / hj_secs
    if on_safeplan:
        entry["ratio_vs_first_call"] = None if t_first is None else row["seconds"] / t_first
    already = how.startswith("already")
    entry["ratio_is"] = (
        ("lower bound" if on_safeplan else "upper bound") if already else "estimate"
    )
    bound = (">= " if on_safeplan else "<= ") if already else ""
    return entry, how, bound


def ratio_cell(ratio: float | None, bound: str, spec: str) -> str:
    """A ratio as printed in the tables: ``-`` if unknown, else ``bound``, the number, ``x``."""
    return "-" if ratio is None else f"{bound}{ratio:{spec}}x"


def parse_options(items: list[str]) -> dict:
    """``NAME=VALUE`` strings as Planner keyword options (numbers where they parse, and
    ``true`` / ``false`` as booleans)."""
    options: dict = {}
    for item in items:
        name, value = item.split("=", 1)
        if value.lower() in ("true", "false"):
            options[name] = value.lower() == "true"
            continue
        try:
            options[name] = int(value)
        except ValueError:
            try:
                options[name] = float(value)
            except ValueError:
                options[name] = value
    return options
