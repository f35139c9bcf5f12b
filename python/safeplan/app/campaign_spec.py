"""Campaign files: a grid of scenarios × seeds × planner options × adversaries, in TOML.

:func:`load_campaign` reads a file, :func:`parse_campaign` a string; each returns a validated
:class:`Campaign` whose :meth:`Campaign.tasks` are plain dictionaries (picklable, cheap to ship
to a worker). :func:`safeplan.campaign` runs them. Mistakes raise
:class:`~safeplan.exceptions.ScenarioError` naming the file, the section and the key, as
scenario files do.

Format
------
``[campaign]`` (required)
    ``task`` : ``"rollouts"`` (default) or ``"learning"``
        ``"rollouts"``: each task solves the prior game of a scenario (its
        ``conservative_bound``) and flies its feedback from ``starts`` random certified
        states against each adversary; one row per rollout. ``"learning"``: each task runs
        the scenario's episodes with the learning controller
        (:func:`~safeplan.app.episodes.run_scenario`); one row per episode.
    ``scenarios`` : list of strings, default ``["default"]``
        Scenario files, relative to the campaign file, or ``"default"`` (the embedded one).
    ``seeds`` : int >= 1 (seeds ``0 .. seeds-1``) or a list of ints >= 0, default 1
        Each scenario is run once per seed (the planners' and the starts' seed).
    ``starts`` : int >= 1, default 20
        Rollouts: certified random starts per task.
    ``max_samples`` : int >= 10, optional
        Overrides the scenarios' sample budgets.
    ``episodes`` : int >= 1, optional
        Learning: overrides the scenarios' episodes.
    ``adversaries`` : list of strings, default ``["suite", "field"]``
        Rollouts: what the disturbance does. ``"suite"``: every member of
        :func:`safeplan.adversaries`; a member's name (``"obstacle-seeking"``,
        ``"gradient"``, ...) or the stem of several (``"vertex"``, ``"random"``,
        ``"bang-bang"``); ``"field"``: the scenario's true field; ``"none"``: no disturbance.
``[options]`` (optional)
    Each key a keyword of :class:`~safeplan.Planner` (``scheme``, ``theta``, ...), or for
    learning tasks also ``guarantee`` and ``sets``; each value a list of values to try (a
    single value is a list of one). Every combination is a task per scenario and seed.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

from .scenario import DEFAULT_SCENARIO, _did_you_mean, _Parser, parse_scenario, tomllib

__all__ = ["TASK_KINDS", "Campaign", "load_campaign", "parse_campaign"]

#: What a campaign's tasks do.
TASK_KINDS = ("rollouts", "learning")
_CAMPAIGN_KEYS = ("task", "scenarios", "seeds", "starts", "max_samples", "episodes", "adversaries")
#: Options of a learning task that are the controller's, not the planner's.
_CONTROLLER_OPTIONS = ("guarantee", "sets")


@dataclass(frozen=True)
class Campaign:
    """A validated campaign.

    Attributes
    ----------
    task : {"rollouts", "learning"}
    scenarios : tuple of (str, str)
        ``(name, TOML text)`` per scenario, each already validated.
    seeds : tuple of int
    starts : int
    max_samples : int or None
    episodes : int or None
    adversaries : tuple of str
    options : dict
        Option name to the tuple of its values.
    source : str
    """

    task: str
    scenarios: tuple[tuple[str, str], ...]
    seeds: tuple[int, ...]
    starts: int = 20
    max_samples: int | None = None
    episodes: int | None = None
    adversaries: tuple[str, ...] = ("suite", "field")
    options: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    source: str = "<string>"

    def tasks(self) -> list[dict[str, Any]]:
        """Every task: a dict of plain values, with a stable ``task_id``.

        The id hashes what the task computes (scenario text, seed, options and the
        campaign's settings), so a restarted campaign recognises the tasks it has done.
        """
        names = sorted(self.options)
        out = []
        for (name, text), seed, values in itertools.product(
                self.scenarios, self.seeds, itertools.product(*(self.options[k] for k in names))):
            task = {
                "task": self.task, "scenario": name, "scenario_text": text, "seed": seed,
                "options": dict(zip(names, values)), "starts": self.starts,
                "max_samples": self.max_samples, "episodes": self.episodes,
                "adversaries": list(self.adversaries),
            }
            digest = hashlib.sha256(json.dumps(task, sort_keys=True).encode()).hexdigest()
            out.append({"task_id": digest[:16], **task})
        return out

    @property
    def option_names(self) -> list[str]:
        """The option names, sorted (the table's option columns)."""
        return sorted(self.options)


def load_campaign(path: str | PathLike[str]) -> Campaign:
    """Read and validate a campaign file (format: this module's docstring).

    Parameters
    ----------
    path : str or path-like
        The campaign file; its scenario paths are relative to its folder.

    Returns
    -------
    Campaign

    Raises
    ------
    ScenarioError
        A malformed campaign, or a malformed scenario it names.
    OSError
        A file cannot be read.
    """
    path = Path(path)
    return parse_campaign(path.read_text(encoding="utf-8"), str(path), base=path.parent)


def parse_campaign(text: str, source: str = "<string>",
                   base: str | PathLike[str] = ".") -> Campaign:
    """Parse and validate campaign TOML text.

    Parameters
    ----------
    text : str
        TOML in the format of this module's docstring.
    source : str, default "<string>"
        Name used in error messages and stored as :attr:`Campaign.source`.
    base : str or path-like, default "."
        The folder the scenario paths are relative to.

    Returns
    -------
    Campaign

    Raises
    ------
    ScenarioError
        As :func:`load_campaign`.
    """
    p = _Parser(source)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        p.fail("campaign", f"invalid TOML: {err}", err)
    for name in raw:
        if name not in ("campaign", "options"):
            p.fail(name, "unknown section (expected [campaign], [options])")
    if "campaign" not in raw:
        p.fail("campaign", "missing section")
    s = "campaign"
    t = p.table(s, "", raw["campaign"], (), _CAMPAIGN_KEYS)
    task = p.string(s, "task", t.get("task", "rollouts"))
    if task not in TASK_KINDS:
        p.fail(s, f"task must be 'rollouts' or 'learning', got {task!r}")
    scenarios = []
    for i, entry in enumerate(_list(p, s, "scenarios", t.get("scenarios", ["default"]))):
        name = p.string(s, f"scenarios[{i}]", entry)
        if name == "default":
            scenario_text = DEFAULT_SCENARIO
        else:
            file = Path(base) / name
            try:
                scenario_text = file.read_text(encoding="utf-8")
            except OSError as err:
                p.fail(s, f"scenarios[{i}]: cannot read {file}: {err.strerror or err}", err)
        parse_scenario(scenario_text, name)  # its own errors name the scenario
        scenarios.append((name, scenario_text))
    seeds_value = t.get("seeds", 1)
    if isinstance(seeds_value, list):
        seeds = tuple(p.integer(s, f"seeds[{i}]", v, minimum=0) for i, v in enumerate(seeds_value))
        if not seeds or len(set(seeds)) != len(seeds):
            p.fail(s, "seeds must be a non-empty list of distinct integers")
    else:
        seeds = tuple(range(p.integer(s, "seeds", seeds_value, minimum=1)))
    named = _list(p, s, "adversaries", t.get("adversaries", ["suite", "field"]))
    adversaries = tuple(p.string(s, f"adversaries[{i}]", a) for i, a in enumerate(named))
    options = {}
    given = raw.get("options", {})
    for key, value in p.table("options", "", given, (), tuple(given)).items():
        values = tuple(value) if isinstance(value, list) else (value,)
        if not values:
            p.fail("options", f"{key} must have at least one value")
        if key in _CONTROLLER_OPTIONS and task != "learning":
            p.fail("options", f"{key} is an option of learning tasks only")
        options[key] = values
    campaign = Campaign(
        task=task, scenarios=tuple(scenarios), seeds=seeds,
        starts=p.integer(s, "starts", t.get("starts", 20), minimum=1),
        max_samples=(None if "max_samples" not in t
                     else p.integer(s, "max_samples", t["max_samples"], minimum=10)),
        episodes=(None if "episodes" not in t
                  else p.integer(s, "episodes", t["episodes"], minimum=1)),
        adversaries=adversaries, options=options, source=source,
    )
    _check_options(p, campaign)
    return campaign


def _list(p: _Parser, section: str, key: str, value: Any) -> list[Any]:
    if not isinstance(value, list) or not value:
        p.fail(section, f"{key} must be a non-empty list, got {value!r}")
    return value


def _check_options(p: _Parser, c: Campaign) -> None:
    """Every combination of options builds a planner (cheap: construction only validates), and
    every adversary names members of the suite of each scenario (a coarse solve names them)."""
    from .. import _core

    for name, text in c.scenarios if c.task == "rollouts" else ():
        sc = parse_scenario(text, name)
        coarse = _core.Planner(sc.world, sc.dynamics, sc.goal,
                               disturbance_bound=sc.conservative_bound)
        coarse.solve(max_samples=50)
        members = [a.name for a in _core.adversaries(coarse)]
        for i, wanted in enumerate(c.adversaries):
            if wanted in ("suite", "field", "none") or any(
                    m == wanted or m.startswith(wanted + "-") for m in members):
                continue
            stems = sorted({m.rsplit("-", 1)[0] if m[-1].isdigit() else m for m in members})
            known = ["suite", "field", "none", *stems]
            p.fail("campaign", f"adversaries[{i}]: {name} has no adversary {wanted!r}"
                               f"{_did_you_mean(wanted, known + members)} (expected one of "
                               f"{', '.join(known)}, or a member's name such as {members[0]!r})")
    name, text = c.scenarios[0]
    sc = parse_scenario(text, name)
    for values in itertools.product(*(c.options[k] for k in c.option_names)):
        options = {k: v for k, v in zip(c.option_names, values) if k not in _CONTROLLER_OPTIONS}
        p.native("options", "", lambda o=options: _core.Planner(
            sc.world, sc.dynamics, sc.goal, disturbance_bound=sc.conservative_bound,
            **{**sc.planner_options, **o}))
        for key in _CONTROLLER_OPTIONS:
            allowed = {"guarantee": ("prior", "confidence"), "sets": ("boxes", "ball")}[key]
            value = dict(zip(c.option_names, values)).get(key, allowed[0])
            if value not in allowed:
                p.fail("options", f"{key} must be one of {allowed}, got {value!r}")
