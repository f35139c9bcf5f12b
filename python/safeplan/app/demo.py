"""The embedded demo: :data:`~safeplan.app.scenario.DEMO_SCENARIO`, run end to end.

The default world (benchmark B2 of docs/design.md: a wall between start and goal) with a
double integrator, a true vortex current of strength 0.1 unknown to the robot, and the
prior bound ``R = 0.3`` on its acceleration: the robot plans against the prior, drives,
learns the current from its own residuals, and flies learned games whose inputs pass the
safety filter over the prior game, so that its safety still rests on ``|d| <= R`` alone (see
:mod:`safeplan.app.episodes`). Planned against ``R``, it must brake early before the
wall's corner; where the learned sets are tighter it carries more speed.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from .episodes import MONTE_CARLO_STARTS, run_scenario
from .scenario import demo_scenario

__all__ = ["run_demo"]


def run_demo(
    out_dir: str | Path,
    seed: int = 0,
    *,
    episodes: int | None = None,
    max_samples: int | None = None,
    monte_carlo_starts: int | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Runs the demo scenario and writes its results into ``out_dir``.

    Parameters
    ----------
    out_dir : str or path-like
    seed : int, default 0
    episodes, max_samples : int, optional
        Override the scenario's values (8 episodes,
        :data:`safeplan.controller.MAX_SAMPLES` samples per game). A
        ``max_samples`` below the first plan's 4000 samples lowers that plan to
        ``max_samples``.
    monte_carlo_starts : int, optional
        Starts of the final evaluation (default 200).
    progress : bool, default True

    Returns
    -------
    dict
        The contents of ``summary.json`` (see :func:`safeplan.app.episodes.run_scenario`).
    """
    scenario = dataclasses.replace(demo_scenario(), seed=int(seed))
    if episodes is not None:
        scenario = dataclasses.replace(scenario, episodes=int(episodes))
    if max_samples is not None:
        # A scenario's first plan never exceeds its budget (the file format's rule).
        first = min(scenario.first_episode_samples, int(max_samples))
        scenario = dataclasses.replace(scenario, max_samples=int(max_samples),
                                       first_episode_samples=first)
    starts = MONTE_CARLO_STARTS if monte_carlo_starts is None else int(monte_carlo_starts)
    return run_scenario(scenario, out_dir, progress=progress, monte_carlo_starts=starts)
