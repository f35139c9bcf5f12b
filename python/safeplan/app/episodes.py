"""The main job: episodes of plan, drive, observe, learn, re-plan, then an evaluation.

:func:`run_scenario` runs a :class:`~safeplan.app.scenario.Scenario` with an
:class:`~safeplan.AnytimeController`: before the first episode the prior game is
planned coarsely (``first_episode_samples``) so the robot can act at once; after
every episode the residuals of the run feed the estimator, whose refit runs in
its own thread while the games are solved. At the end, the final controller is
evaluated by Monte Carlo from random starts in its capture basin against a game
planned with the true bound, and the results are written to the output folder
(``summary.json``, figures, ``report.md``).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import _core
from ..controller import AnytimeController
from ..exceptions import UncertifiedStartError
from ..simulation import MonteCarloResult, monte_carlo, sample_starts

__all__ = ["MONTE_CARLO_STARTS", "run_scenario", "true_bound"]

#: Random starts of the final Monte Carlo evaluation.
MONTE_CARLO_STARTS = 200
# Episodes and evaluation rollouts that do not reach the goal end at the native default
# time-out (``max_time_secs`` of :func:`~safeplan.simulate`, stated once in the core).


def _number(value: Any) -> float | None:
    """A float for JSON: ``None`` when it is not finite."""
    value = float(value)
    return value if math.isfinite(value) else None


def true_bound(field: Any, world: _core.World, resolution: int = 201) -> float:
    """``sup |d|`` of a true field over the workspace box, on a fine grid.

    Parameters
    ----------
    field : UniformField, VortexField, GridField or callable
        The true field; called on ``(m, 2)`` positions.
    world : World
        Its first two coordinates span the grid.
    resolution : int, default 201
        Grid points per axis.

    Returns
    -------
    float
        The largest ``|d|`` at the grid points (obstacles included).
    """
    lo, hi = np.asarray(world.lower)[:2], np.asarray(world.upper)[:2]
    axes = [np.linspace(a, b, resolution) for a, b in zip(lo, hi)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
    return float(np.linalg.norm(field(pts), axis=1).max())


def _table_header() -> str:
    return (f"{'episode':>7} {'game':>6} {'guarantee':>10} {'bound':>13} {'samples':>8} "
            f"{'T flown':>9} {'T guar.':>9} {'reached':>8} {'collided':>9} {'min clear':>10} "
            f"{'fallbacks':>9}")


def _table_row(e: dict[str, Any]) -> str:
    def secs(v: float | None) -> str:
        return "inf" if v is None else f"{v:.3f} s"

    bound = f"{e['disturbance_bound']:.3f}"
    if e["bounds_used"][-1] != e["disturbance_bound"]:
        bound += f"→{e['bounds_used'][-1]:.3f}"
    return (f"{e['episode']:>7} {e['game']:>6} {e['guarantee']:>10} {bound:>13} "
            f"{e['samples']:>8} "
            f"{secs(e['time_to_goal']):>9} {secs(e['guaranteed_time']):>9} "
            f"{str(e['reached']):>8} {str(e['collided']):>9} {e['min_clearance']:>10.4f} "
            f"{e['fallbacks']:>9}")


def run_scenario(
    scenario: Any,
    out_dir: str | Path,
    *,
    progress: bool = True,
    monte_carlo_starts: int = MONTE_CARLO_STARTS,
    figures: bool = True,
) -> dict[str, Any]:
    """Runs the episodes of a scenario and writes the results into ``out_dir``.

    Parameters
    ----------
    scenario : Scenario
        From :func:`safeplan.app.scenario.load_scenario` or ``default_scenario()``.
    out_dir : str or path-like
        Created if missing; receives ``summary.json``, ``value.png``,
        ``disturbance.png``, ``episodes.png`` and ``report.md``.
    progress : bool, default True
        Show a tqdm progress bar and print the per-episode table.
    monte_carlo_starts : int, default 200
        Starts of the final evaluation (0 skips it).
    figures : bool, default True
        Draw the figures and the report.

    Returns
    -------
    dict
        The contents of ``summary.json``: ``episodes`` (one dict per episode with
        ``disturbance_bound``, ``reached``, ``collided``, ``time_to_goal`` (flown),
        ``guaranteed_time``, ``min_clearance``, ``samples``, ``fallbacks``,
        ``refined_to_certify``: whether the start had to be refined into a capture basin
        first), ``bank``
        (the bounds of the final bank), ``collisions``, ``true_bound``,
        ``monte_carlo``, ``seconds`` and the scenario's description. Non-finite
        numbers are ``None``.

    Raises
    ------
    UncertifiedStartError
        The start lies outside the capture basin of every game even after refining
        the prior game to the full sample budget; the message says why.
    """
    from tqdm.auto import tqdm  # type: ignore[import-untyped]

    started = time.monotonic()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    s = scenario
    sup = true_bound(s.field, s.world)
    # The scenario's [run] guarantee and sets: files default to the controller's sound ones;
    # the default scenario flies the paper's mode (a global learned ball, which holds only where
    # the data cover the states flown, under the "confidence" guarantee).
    controller = AnytimeController(
        s.world, s.dynamics, s.goal, conservative_bound=s.conservative_bound,
        max_samples=s.max_samples, alpha=s.alpha, sets=s.sets, guarantee=s.guarantee,
        seed=s.seed, **s.planner_options,
    )
    episodes: list[dict[str, Any]] = []
    runs: list[_core.Rollout] = []
    start = np.asarray(s.start, dtype=np.float64)
    bar = tqdm(total=s.episodes, unit="episode", desc="episodes", disable=not progress or None,
               leave=False)
    if progress:
        print(f"safeplan: {s.source}: {s.episodes} episodes, prior bound R = "
              f"{s.conservative_bound}, true sup |d| = {sup:.3f}")
        print(_table_header())
    try:
        for k in range(s.episodes):
            controller.advance(samples=s.first_episode_samples if k == 0 else None)
            reason = controller.why_uncertified(start)
            refined = reason is not None
            if refined:
                # Never fly an uncertified start: refine the prior game until it covers it.
                if progress:
                    tqdm.write(f"episode {k + 1}: {reason}; refining")
                controller.advance(until_certified=start)
                reason = controller.why_uncertified(start)
                if reason is not None:
                    raise UncertifiedStartError(f"{s.source}: episode {k + 1}: {reason}")
            controller.select(start)
            events_before = len(controller.events)
            bound = controller.active_bound
            game = controller.active_game.kind
            planner = controller.active_planner
            sensing = ({} if s.sensor_period_secs is None else
                       {"sensor_period_secs": s.sensor_period_secs})
            run = controller.drive(start, s.field, **sensing)
            guaranteed = float(run.certified_time)  # what the run's guarantee claimed
            fallbacks = sum(e["event"] == "fallback" for e in controller.events[events_before:])
            used = [bound] + [e["to"] for e in controller.events[events_before:]
                              if e["event"] in ("switch", "fallback")]
            runs.append(run)
            episodes.append({
                "episode": k + 1,
                "game": game,
                "disturbance_bound": bound,
                "bounds_used": used,
                "max_bound_used": max(used),
                "min_bound_used": min(used),
                "samples": int(planner.report.samples),
                "reached": bool(run.reached),
                "collided": bool(run.collided),
                "exited": bool(run.exited),
                "time_to_goal": _number(run.time_to_goal),
                "guarantee": run.guarantee,
                "guaranteed_time": _number(guaranteed),
                "min_clearance": float(run.min_clearance),
                "fallbacks": int(fallbacks),
                "refined_to_certify": refined,
            })
            bar.update()
            if progress:
                tqdm.write(_table_row(episodes[-1]))
        controller.advance()  # take up the last episode's data
    finally:
        bar.close()
        controller.close()

    evaluation = _evaluate(controller, s, monte_carlo_starts, sup)
    # Where the flown gain comes from: the prior game refined to the full sample budget.
    finest = [g for g in controller._games if g.kind == "prior" and g.converged(s.max_samples)]
    refined_time = (_number(finest[0].planner.rollout(start, s.field,
                                                      allow_uncertified=True).time_to_goal)
                    if finest else None)
    summary: dict[str, Any] = {
        "scenario": s.source,
        "seed": s.seed,
        "conservative_bound": s.conservative_bound,
        "true_bound": sup,
        "episodes": episodes,
        "bank": [g["bound"] for g in controller.bank],
        "bank_details": controller.bank,
        "collisions": sum(e["collided"] for e in episodes),
        "events": controller.events,
        "monte_carlo": evaluation,
        "prior_refined_time_to_goal": refined_time,
        "seconds": time.monotonic() - started,
    }
    if figures:
        from .report import write_report

        summary["figures"] = write_report(out, s, controller, runs, summary)
    summary["seconds"] = time.monotonic() - started
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default))
    if progress:
        _print_footer(summary, out)
    return summary


def _json_default(value: Any) -> Any:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _evaluate(controller: AnytimeController, s: Any, count: int, sup: float) -> dict[str, Any]:
    """Monte Carlo of the final controller against a game planned with the true bound."""
    if count <= 0:
        return {}
    final = controller.active_planner
    reference = final.derive(disturbance_bound=sup) if controller.active_bound != sup else final
    reference.solve(max_samples=s.max_samples)
    starts = sample_starts(final, count, seed=s.seed + 1)
    mine: MonteCarloResult = monte_carlo(final, starts, s.field)
    # The reference game may not certify every start of the final one's basin: fly them all.
    theirs: MonteCarloResult = monte_carlo(reference, starts, s.field,
                                           allow_uncertified=True)
    # How many of those starts the reference game itself certifies: its runs from the others
    # are flown without a claim.
    reference_certified = int(np.isfinite(reference.time_to_goal(starts)).sum())
    both = mine.reached & theirs.reached
    ratio = (float(mine.time_to_goal[both].mean() / theirs.time_to_goal[both].mean())
             if both.any() else math.nan)
    return {
        "final_bound": controller.active_bound,
        "final": mine.summary(),
        "true_bound_game": theirs.summary(),
        "true_bound_game_certified": reference_certified,
        "mean_time_ratio": _number(ratio),
    }


def _print_footer(summary: dict[str, Any], out: Path) -> None:
    mc = summary["monte_carlo"]
    if mc:
        f = mc["final"]
        print(f"Monte Carlo, {f['runs']} starts in the final kernel: {f['reached']} reached, "
              f"{f['collisions']} collisions; mean time {f['mean_time_to_goal'][0]:.3f} s = "
              f"{mc['mean_time_ratio']:.3f} x a game planned with the true bound")
    from .report import bank_summary

    print(f"bank: {bank_summary(summary['bank_details'])}; "
          f"collisions: {summary['collisions']}; {summary['seconds']:.1f} s")
    print(f"wrote {out / 'summary.json'}" + (f" and {out / 'report.md'}"
                                            if "figures" in summary else ""))
