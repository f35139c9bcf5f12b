"""One task of a campaign, run where it is sent: a solve and its rollouts, or a learning run.

:func:`run_task` takes a task of :meth:`Campaign.tasks
<safeplan.app.campaign_spec.Campaign.tasks>` and returns its rows (plain dicts). It never
raises for a failing task: a task that fails as a whole gives one row with its ``error``; a
start that cannot be flown gives its own row with the error, and the other starts are flown.
"""

from __future__ import annotations

import json
import tempfile
import time
import traceback
from typing import Any

__all__ = ["LEARNING_COLUMNS", "ROLLOUT_COLUMNS", "run_task"]

#: Result columns of a rollout row (after the task's parameters).
ROLLOUT_COLUMNS = ("adversary", "start_index", "start", "samples", "solve_secs", "certified_time",
                   "reached", "collided", "exited", "time_to_goal", "min_clearance", "error")
#: Result columns of a learning-episode row.
LEARNING_COLUMNS = ("episode", "guarantee", "sets", "disturbance_bound", "samples", "reached",
                    "collided", "exited", "time_to_goal", "guaranteed_time", "min_clearance",
                    "fallbacks", "error")


def run_task(task: dict[str, Any]) -> list[dict[str, Any]]:
    """The rows of one task; see the module docstring.

    Parameters
    ----------
    task : dict
        From :meth:`Campaign.tasks`.

    Returns
    -------
    list of dict
        Each with the task's parameters (``task_id``, ``scenario``, ``seed`` and the options)
        and the result columns of its kind.
    """
    params = {"task_id": task["task_id"], "scenario": task["scenario"], "seed": task["seed"],
              **task["options"]}
    try:
        rows = _rollouts(task) if task["task"] == "rollouts" else _learning(task)
    except Exception as err:  # recorded, never raised: the campaign goes on
        return [{**params, "error": _describe(err)}]
    return [{**params, **row} for row in rows]


def _describe(err: BaseException) -> str:
    last = traceback.extract_tb(err.__traceback__)[-1:] if err.__traceback__ else []
    where = f" (at {last[0].filename.rsplit('/', 1)[-1]}:{last[0].lineno})" if last else ""
    return f"{type(err).__name__}: {err}{where}"


def _planner_options(task: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in task["options"].items() if k not in ("guarantee", "sets")}


def _rollouts(task: dict[str, Any]) -> list[dict[str, Any]]:
    from .. import _core
    from ..simulation import monte_carlo, sample_starts
    from .scenario import parse_scenario

    s = parse_scenario(task["scenario_text"], task["scenario"])
    planner = _core.Planner(s.world, s.dynamics, s.goal, disturbance_bound=s.conservative_bound,
                            seed=task["seed"], **{**s.planner_options, **_planner_options(task)})
    began = time.perf_counter()
    report = planner.solve(max_samples=task["max_samples"] or s.max_samples)
    solved = {"samples": int(report.samples), "solve_secs": time.perf_counter() - began}
    starts = sample_starts(planner, task["starts"], seed=task["seed"])
    rows = []
    for name, disturbance in _adversaries(planner, s.field, task["adversaries"]):
        runs: list[Any] = []
        failed: dict[int, str] = {}
        try:
            runs = [monte_carlo(planner, starts, disturbance)]
        except Exception:
            # Which start: fly them one by one, each error on its own row.
            for i, x in enumerate(starts):
                try:
                    runs.append(monte_carlo(planner, x[None, :], disturbance))
                except Exception as err:
                    failed[i] = _describe(err)
                    runs.append(None)
        flat = _flatten(runs, len(starts))
        for i, x in enumerate(starts):
            row = {"adversary": name, "start_index": i, "start": json.dumps(x.tolist()), **solved}
            if i in failed:
                rows.append({**row, "error": failed[i]})
                continue
            result, j = flat[i]
            rows.append({**row, "certified_time": float(result.certified_time[j]),
                         "reached": bool(result.reached[j]), "collided": bool(result.collided[j]),
                         "exited": bool(result.exited[j]),
                         "time_to_goal": float(result.time_to_goal[j]),
                         "min_clearance": float(result.min_clearance[j]), "error": ""})
    return rows


def _flatten(runs: list[Any], count: int) -> list[Any]:
    """``(result, row)`` of each start, from one result for all or one result per start."""
    if len(runs) == 1 and count != 1:
        return [(runs[0], j) for j in range(count)]
    return [(r, 0) for r in runs]


def _adversaries(planner: Any, field: Any, names: list[str]) -> list[tuple[str, Any]]:
    """The disturbances a campaign names, in order, each once."""
    from .. import _core

    suite = _core.adversaries(planner)
    chosen: dict[str, Any] = {}
    for name in names:
        if name == "field":
            chosen["field"] = field
        elif name == "none":
            chosen["none"] = _core.UniformField([0.0] * int(planner.dynamics.disturbance_dim))
        else:
            members = [a for a in suite if name == "suite" or a.name == name
                       or a.name.startswith(name + "-")]
            if not members:
                known = ", ".join(sorted({a.name for a in suite}))
                raise ValueError(f"no adversary named {name!r} (the suite has {known}; "
                                 f"also 'suite', 'field' and 'none')")
            chosen.update((a.name, a) for a in members)
    return list(chosen.items())


def _learning(task: dict[str, Any]) -> list[dict[str, Any]]:
    import dataclasses

    from .episodes import run_scenario
    from .scenario import parse_scenario

    s = parse_scenario(task["scenario_text"], task["scenario"])
    options = task["options"]
    changes: dict[str, Any] = {"seed": task["seed"],
                               "planner_options": {**s.planner_options, **_planner_options(task)}}
    for key in ("guarantee", "sets"):
        if key in options:
            changes[key] = options[key]
    if task["episodes"]:
        changes["episodes"] = task["episodes"]
    if task["max_samples"]:
        changes["max_samples"] = task["max_samples"]
        changes["first_episode_samples"] = min(s.first_episode_samples, task["max_samples"])
    s = dataclasses.replace(s, **changes)
    with tempfile.TemporaryDirectory(prefix="safeplan-task-") as out:
        summary = run_scenario(s, out, progress=False, monte_carlo_starts=0, figures=False)
    return [{"episode": e["episode"], "guarantee": e["guarantee"], "sets": s.sets,
             "disturbance_bound": e["disturbance_bound"], "samples": e["samples"],
             "reached": e["reached"], "collided": e["collided"], "exited": e["exited"],
             "time_to_goal": _finite(e["time_to_goal"]),
             "guaranteed_time": _finite(e["guaranteed_time"]),
             "min_clearance": e["min_clearance"], "fallbacks": e["fallbacks"], "error": ""}
            for e in summary["episodes"]]


def _finite(value: float | None) -> float:
    return float("inf") if value is None else float(value)
