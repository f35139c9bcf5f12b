"""Scenario files: a problem, a true disturbance and a run, in TOML.

The format is below; docs/design.md, "Python API and scenario files", puts it in context.

:func:`load_scenario` reads a file, :func:`parse_scenario` a string and
:func:`default_scenario` the embedded :data:`DEFAULT_SCENARIO`; each returns a
validated :class:`Scenario` of native objects, ready for
:class:`~safeplan.AnytimeController` and :func:`~safeplan.simulate`. Every mistake
raises :class:`~safeplan.exceptions.ScenarioError` with a one-line message that
names the file, the section and the key, for example
``scenario.toml: [disturbance] missing key 'strength'``. Unknown sections and
unknown keys are errors too, so that a typo is never silently ignored.

Format
------
"number" is a TOML integer or float (not a boolean; NaN and infinity are
rejected); ``dim`` is the world's dimension, 2 or 3; a key without a default is
required.

``[world]`` (required)
    ``lower``, ``upper`` : number[dim]
        Corners of the workspace box, ``lower < upper``.
    ``robot_radius`` : number >= 0, default 0.0
    ``obstacles`` : array of shape tables, default ``[]``
        Each ``{ type = ..., ... }`` with the keys of its type:
        ``"box"`` (``lower``, ``upper`` : number[dim]),
        ``"ball"`` (``center`` : number[dim], ``radius`` : number >= 0),
        ``"polygon"`` (``vertices`` : number[k][2], convex, 2-D worlds),
        ``"polyhedron"`` (``vertices`` : number[k][3], 3-D worlds).
``[goal]`` (required)
    One shape table, as an obstacle (``type`` plus its keys); a ball needs
    ``radius > 0``. It must have a free point inside the workspace. Optionally
    ``state_lower``, ``state_upper`` : number[state_dim - dim] bound the state
    coordinates beyond the position at the goal (``inf`` leaves one free): e.g. a
    double integrator asked to arrive at rest (the planner's ``goal_lower`` /
    ``goal_upper``).
``[dynamics]`` (required)
    ``type`` : one of
        ``"single_integrator"``: ``max_speed`` : number > 0; ``dim`` : int, default dim.
        ``"double_integrator"``: ``max_accel``, ``max_speed`` : number > 0;
        ``dim`` : int, default dim. The state is ``(p, v)``, of length ``2 dim``.
        ``"unicycle"`` (2-D worlds): ``speed``, ``max_turn_rate`` : number > 0.
        The state is ``(x, y, theta)``, theta in radians.
        ``"linear"``: ``A`` : number[dim][dim]; ``B`` : number[dim][m];
        ``offset`` : number[dim], default zeros; ``E`` : number[dim][p], default
        the identity; ``control_set`` : ``{ type = "ball", center = number[m],
        radius = number > 0 }`` or ``{ type = "box", lower = number[m], upper =
        number[m] }``.
``[disturbance]`` (required): the TRUE field, unknown to the controller
    ``conservative_bound`` : number > 0
        The prior bound ``R`` the controller starts from; it must be below the
        control authority (``max_speed``, ``speed`` or ``max_accel``; linear
        dynamics are not checked) and at least the field's largest ``|d|``.
    ``type`` : one of
        ``"uniform"``: ``value`` : number[p], ``p`` the dynamics' disturbance dimension.
        ``"vortex"`` (2-D disturbance): ``center`` : number[2]; ``strength`` :
        number >= 0; ``core_radius`` : number > 0, default 0.1.
        ``"grid"`` (2-D worlds): ``lower``, ``upper`` : number[2]; ``values`` :
        number[nx][ny][p], ``nx, ny >= 2``.
``[start]`` (required)
    ``state`` : number[state_dim]
        The start state; its position (the first dim coordinates) must lie in the
        workspace, out of collision (clearance > 0) and outside the goal; a
        double integrator's velocity components must not exceed ``max_speed``.
``[run]`` (optional)
    ``episodes`` : int >= 1, default 8
    ``alpha`` : number in (0, 1), default 0.05
        Significance level of the estimator's confidence bands.
    ``seed`` : int >= 0, default 0
    ``guarantee`` : ``"prior"`` (default) or ``"confidence"``
        What the runs' safety rests on (:class:`~safeplan.AnytimeController`):
        the prior bound alone, or the learned sets at level ``1 - alpha``.
    ``sets`` : ``"boxes"`` (default) or ``"ball"``
        The learned games' sets: the sound state-dependent sets, or the paper's
        global learned ball (conditional on the data covering the space).
    ``sensor_period_secs`` : number > 0, default the control period
        How often a run's state is sensed (one residual each); the simulator rounds
        it to a divisor or a multiple of the control period.
``[planner]`` (optional)
    ``max_samples`` : int >= 10, default :data:`safeplan.controller.MAX_SAMPLES`
        Sample budget of every game.
    ``first_episode_samples`` : int in [10, max_samples], default 2000
        Samples of the first plan, made before any data.
    any other key : an option of :class:`~safeplan.Planner` (``scheme``,
        ``theta``, ``initial_samples``, ...), passed through as
        :attr:`Scenario.planner_options`; unknown names are rejected.
"""

from __future__ import annotations

import difflib
import math
import sys
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from numpy.typing import NDArray

from .. import _core
from ..controller import MAX_SAMPLES
from ..exceptions import SafeplanError, ScenarioError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python < 3.11 only
    import tomli as tomllib

__all__ = [
    "DEFAULT_SCENARIO",
    "DEMO_SCENARIO",
    "Scenario",
    "default_scenario",
    "demo_scenario",
    "load_scenario",
    "parse_scenario",
]

#: The embedded default scenario (benchmark B2 of docs/design.md with a vortex), as TOML text.
DEFAULT_SCENARIO = f"""\
# safeplan default scenario: the unit square with a wall rising from the bottom
# edge, a disk goal behind it, a single integrator and a vortex disturbance.
# Format: the docstring of safeplan.app.scenario (help(safeplan.app.scenario)).

[world]
lower = [0.0, 0.0]            # workspace box, lower corner
upper = [1.0, 1.0]            # workspace box, upper corner
robot_radius = 0.0            # a point robot
obstacles = [
  {{ type = "box", lower = [0.4, -0.1], upper = [0.6, 0.7] }},   # the wall
]

[goal]                        # in workspace (position) coordinates
type = "ball"
center = [0.8, 0.8]
radius = 0.1

[dynamics]
type = "single_integrator"    # x' = u + d, |u| <= max_speed
max_speed = 1.0

[disturbance]                 # the TRUE field, unknown to the controller; used by the simulator
conservative_bound = 0.5      # R, the prior bound |d| <= R the controller starts from
type = "vortex"               # d(x) = strength R90 (x - center) / max(|x - center|, core_radius)
center = [0.5, 0.5]
strength = 0.2                # |d| <= strength everywhere
core_radius = 0.1

[start]
state = [0.1, 0.1]

[run]
episodes = 8                  # closed-loop episodes, learning between them
alpha = 0.05                  # significance level of the estimator's confidence bands
seed = 0                      # seeds the planners' samplers
guarantee = "confidence"      # the paper's: the learned game flown, its own time claimed
sets = "ball"                 # the paper's global learned ball (holds where the data cover)

[planner]                     # optional
max_samples = {MAX_SAMPLES:<16}# sample budget of every game
first_episode_samples = 2000  # samples of the first plan, before any data
scheme = "nearest"            # any other key is a keyword option of safeplan.Planner
"""

#: The embedded scenario of ``safeplan demo``, as TOML text: the default world with a double
#: integrator, which must brake before the wall's corner by as much as the bound it plans
#: against, so that a bound learned along its path lets it fly faster (a single integrator
#: flies the same geodesic whatever it learns: README, "The main job").
DEMO_SCENARIO = f"""\
# safeplan demo scenario: the unit square with a wall rising from the bottom edge, a disk
# goal behind it, a double integrator (a robot that must brake) and a vortex current it does
# not know. Format: the docstring of safeplan.app.scenario (help(safeplan.app.scenario)).

[world]
lower = [0.0, 0.0]            # workspace box, lower corner
upper = [1.0, 1.0]            # workspace box, upper corner
robot_radius = 0.0            # a point robot
obstacles = [
  {{ type = "box", lower = [0.4, -0.1], upper = [0.6, 0.7] }},   # the wall
]

[goal]                        # in workspace (position) coordinates
type = "ball"
center = [0.8, 0.8]
radius = 0.1

[dynamics]
type = "double_integrator"    # p'' = a + d, |a| <= max_accel, |v_i| <= max_speed
max_accel = 1.0
max_speed = 1.0

[disturbance]                 # the TRUE field, unknown to the controller; used by the simulator
conservative_bound = 0.3      # R, the prior bound |d| <= R on the acceleration
type = "vortex"               # d(x) = strength R90 (x - center) / max(|x - center|, core_radius)
center = [0.5, 0.5]
strength = 0.1                # |d| <= strength everywhere
core_radius = 0.1

[start]
state = [0.1, 0.1, 0.0, 0.0]  # position, then velocity: at rest

[run]
episodes = 8                  # closed-loop episodes, learning between them
alpha = 0.05                  # significance level of the estimator's confidence bands
seed = 0                      # seeds the planners' samplers
guarantee = "prior"           # safety rests on |d| <= R alone; learned inputs pass a filter
sets = "boxes"                # learned sets where the data cover, the prior ball elsewhere
sensor_period_secs = 0.025    # a state sensed every 25 ms (four times per control period)

[planner]                     # optional
max_samples = {MAX_SAMPLES:<16}# sample budget of every game
first_episode_samples = 4000  # samples of the first plan, before any data
"""

_SECTIONS = ("world", "goal", "dynamics", "disturbance", "start", "run", "planner")
_REQUIRED_SECTIONS = ("world", "goal", "dynamics", "disturbance", "start")
_SHAPE_KEYS = {
    "box": ("lower", "upper"),
    "ball": ("center", "radius"),
    "polygon": ("vertices",),
    "polyhedron": ("vertices",),
}
_DYNAMICS_KEYS = {
    "single_integrator": (("max_speed",), ("dim",)),
    "double_integrator": (("max_accel", "max_speed"), ("dim",)),
    "unicycle": (("speed", "max_turn_rate"), ()),
    "linear": (("A", "B", "control_set"), ("offset", "E")),
}
_FIELD_KEYS = {
    "uniform": (("value",), ()),
    "vortex": (("center", "strength"), ("core_radius",)),
    "grid": (("lower", "upper", "values"), ()),
}
_RUN_DEFAULTS = {"episodes": 8, "alpha": 0.05, "seed": 0, "guarantee": "prior", "sets": "boxes",
                 "sensor_period_secs": None}
_GUARANTEES = ("prior", "confidence")
_SETS = ("boxes", "ball")
_PLANNER_DEFAULTS = {"max_samples": MAX_SAMPLES, "first_episode_samples": 2000}


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario: the problem, the true disturbance and the run settings.

    ``eq=False``: the fields hold NumPy arrays and native objects, for which ``==``
    is not a plain boolean; compare fields instead.

    Attributes
    ----------
    world : World
    goal : Ball, Box, Polygon or Polyhedron
    dynamics : SingleIntegrator, LinearDynamics, Unicycle or DoubleIntegrator
    field : UniformField, VortexField or GridField
        The true disturbance, for the simulator only.
    conservative_bound : float
        The prior ``R`` of the controller, ``0 < R``.
    start : numpy.ndarray of float64, shape (state_dim,)
        The start state (read-only).
    episodes : int
    alpha : float
    seed : int
    guarantee : {"prior", "confidence"}
        The controller's guarantee (``AnytimeController(guarantee=...)``).
    sets : {"boxes", "ball"}
        The learned games' sets (``AnytimeController(sets=...)``).
    sensor_period_secs : float or None
        The runs' sensor period (``drive(sensor_period_secs=...)``); ``None``: the
        control period.
    max_samples : int
        Sample budget of every game (``AnytimeController(max_samples=...)``).
    first_episode_samples : int
        Samples of the first plan (``AnytimeController.advance(samples=...)``).
    planner_options : dict
        Keyword options of :class:`Planner` (``scheme``, ...), already validated.
    source : str
        The file name, ``"<default>"`` or the ``source`` given to :func:`parse_scenario`.
    raw : dict
        The parsed TOML, for reports.
    """

    world: _core.World
    goal: Any
    dynamics: Any
    field: Any
    conservative_bound: float
    start: NDArray[np.float64]
    episodes: int
    alpha: float
    seed: int
    guarantee: str
    sets: str
    max_samples: int
    first_episode_samples: int
    planner_options: dict[str, Any]
    source: str
    raw: dict[str, Any]
    sensor_period_secs: float | None = None


def load_scenario(path: str | PathLike[str]) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path : str or path-like
        A TOML file in the format of this module's docstring.

    Returns
    -------
    Scenario
        With ``source`` the path as given.

    Raises
    ------
    ScenarioError
        The file is not UTF-8, not valid TOML, or not a valid scenario; the message
        names the file and the offending key.
    OSError
        The file cannot be read.
    """
    source = str(path)
    data = Path(path).read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(f"{source}: invalid TOML: the file is not UTF-8 ({err})") from err
    return parse_scenario(text, source)


def default_scenario() -> Scenario:
    """The embedded :data:`DEFAULT_SCENARIO`, parsed (``source = "<default>"``)."""
    return parse_scenario(DEFAULT_SCENARIO, "<default>")


def demo_scenario() -> Scenario:
    """The embedded :data:`DEMO_SCENARIO` of ``safeplan demo``, parsed (``source = "<demo>"``)."""
    return parse_scenario(DEMO_SCENARIO, "<demo>")


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text.

    Parameters
    ----------
    text : str
        TOML in the format of this module's docstring.
    source : str, default "<string>"
        Name used in error messages and stored as :attr:`Scenario.source`.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Invalid TOML, a missing or unknown section or key, a value of the wrong type,
        shape or range, a problem the native classes reject, or a start state in
        collision, outside the workspace or inside the goal.
    """
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{source}: invalid TOML: {_one_line(str(err))}") from err
    return _Parser(source).scenario(raw)


# ---------------------------------------------------------------------------------------
# Implementation
# ---------------------------------------------------------------------------------------


def _did_you_mean(name: str, known: Any, form: str = "'{}'") -> str:
    """``"; did you mean 'x'?"`` for the closest of ``known`` to a mistyped ``name``, or ``""``."""
    close = difflib.get_close_matches(name, [str(k) for k in known], n=1, cutoff=0.6)
    return f"; did you mean {form.format(close[0])}?" if close else ""


def _one_line(message: str) -> str:
    return " ".join(message.split())


def _describe(value: Any) -> str:
    """A short repr of a TOML value for messages."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class _Parser:
    """Validates one scenario; every error names ``source``, the section and the key."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.velocity_bound = math.inf  # a double integrator's max_speed

    # -- errors -------------------------------------------------------------------------

    def fail(self, section: str, message: str, err: BaseException | None = None) -> NoReturn:
        text = _one_line(f"{self.source}: [{section}] {message}")
        if err is None:
            raise ScenarioError(text)
        raise ScenarioError(text) from err

    def native(self, section: str, where: str, build: Any) -> Any:
        """Call a native constructor; re-raise its errors as ScenarioError."""
        try:
            return build()
        except (SafeplanError, TypeError, OverflowError) as err:
            prefix = f"{where}: " if where else ""
            self.fail(section, f"{prefix}{err}", err)

    # -- tables and keys ----------------------------------------------------------------

    def table(
        self,
        section: str,
        where: str,
        value: Any,
        required: tuple[str, ...],
        optional: tuple[str, ...] = (),
    ) -> dict[str, Any]:
        """Check that ``value`` is a table with all ``required`` keys and no others."""
        label = where or "the section"
        if not isinstance(value, dict):
            self.fail(section, f"{label} must be a table, got {_describe(value)}")
        prefix = f"{where}." if where else ""
        for key in required:
            if key not in value:
                self.fail(section, f"missing key '{prefix}{key}'")
        known = (*required, *optional)
        for key in value:
            if key not in known:
                expected = ", ".join(f"'{k}'" for k in known) or "none"
                self.fail(section, f"unknown key '{prefix}{key}'{_did_you_mean(key, known)} "
                                   f"(expected {expected})")
        return value

    def number(self, section: str, key: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(section, f"{key} must be a number, got {_describe(value)}")
        if not math.isfinite(value):
            self.fail(section, f"{key} must be a finite number, got {value}")
        return float(value)

    def positive(self, section: str, key: str, value: Any, *, allow_zero: bool = False) -> float:
        x = self.number(section, key, value)
        if x < 0 or (x == 0 and not allow_zero):
            self.fail(section, f"{key} must be {'>= 0' if allow_zero else '> 0'}, got {x:g}")
        return x

    def integer(self, section: str, key: str, value: Any, *, minimum: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(section, f"{key} must be an integer, got {_describe(value)}")
        if value < minimum:
            self.fail(section, f"{key} must be at least {minimum}, got {value}")
        return value

    def array(self, section: str, key: str, value: Any, shape: tuple[int | None, ...]) -> NDArray:
        """A nested list of numbers of the given shape (``None``: any length >= 1)."""
        self._check_nested(section, key, value, shape, key)
        return np.array(value, dtype=np.float64)

    def _check_nested(
        self, section: str, key: str, value: Any, shape: tuple[int | None, ...], at: str
    ) -> None:
        if not shape:
            self.number(section, at, value)
            return
        want = shape[0]
        kind = "list of numbers" if len(shape) == 1 else f"{len(shape)}-level nested list"
        if not isinstance(value, list):
            self.fail(section, f"{at} must be a {kind}, got {_describe(value)}")
        if want is not None and len(value) != want:
            self.fail(section, f"{at} must be a {kind} of length {want}, got length "
                               f"{len(value)}: {_describe(value)}")
        if not value:
            self.fail(section, f"{at} must not be empty")
        for i, item in enumerate(value):
            self._check_nested(section, key, item, shape[1:], f"{at}[{i}]")

    def ragged(self, section: str, key: str, value: Any, depth: int) -> NDArray:
        """A rectangular nested list of numbers of ``depth`` levels, any lengths."""
        self._check_nested(section, key, value, (None,) * depth, key)
        dims: list[int] = []
        probe = value
        for _ in range(depth):
            dims.append(len(probe))
            probe = probe[0]
        self._check_rectangular(section, value, dims, key)
        return np.array(value, dtype=np.float64)

    def _check_rectangular(self, section: str, value: Any, dims: list[int], at: str) -> None:
        if len(value) != dims[0]:
            self.fail(section, f"{at} must have {dims[0]} entries like the first at its level, "
                               f"got {len(value)}: the nested list is not rectangular")
        if len(dims) > 1:
            for i, item in enumerate(value):
                self._check_rectangular(section, item, dims[1:], f"{at}[{i}]")

    def string(self, section: str, key: str, value: Any) -> str:
        if not isinstance(value, str):
            self.fail(section, f"{key} must be a string, got {_describe(value)}")
        return value

    def choice(self, section: str, key: str, value: Any, options: Any) -> str:
        name = self.string(section, key, value)
        if name not in options:
            names = [f"'{o}'" for o in options]
            listed = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
            self.fail(section, f"{key} {name!r} is unknown{_did_you_mean(name, options)} "
                               f"(expected {listed})")
        return name

    # -- sections -----------------------------------------------------------------------

    def scenario(self, raw: dict[str, Any]) -> Scenario:
        for name in raw:
            if name not in _SECTIONS:
                expected = ", ".join(f"[{s}]" for s in _SECTIONS)
                hint = _did_you_mean(name, _SECTIONS, "[{}]")
                self.fail(name, f"unknown section{hint} (expected {expected})")
        for name in _REQUIRED_SECTIONS:
            if name not in raw:
                self.fail(name, "missing section")
        for name in _SECTIONS:
            if name in raw and not isinstance(raw[name], dict):
                self.fail(name, f"must be a table, got {_describe(raw[name])}")

        world = self.world(raw["world"])
        dim = world.dim
        goal_raw = dict(raw["goal"])
        bounds = {k: goal_raw.pop(k) for k in ("state_lower", "state_upper") if k in goal_raw}
        goal = self.shape("goal", "", goal_raw, dim, goal=True)
        dynamics, authority = self.dynamics(raw["dynamics"], dim)
        field, bound = self.disturbance(raw["disturbance"], dim, dynamics, authority)
        run = self.run(raw.get("run", {}))
        planner = self.planner(raw.get("planner", {}))
        max_samples = planner.pop("max_samples")
        first = planner.pop("first_episode_samples")
        planner.update(self.goal_bounds(bounds, dynamics.state_dim - dim))
        # The planner's own checks: the goal (in the workspace, with a free point), then the
        # options. Construction only validates, so this is cheap.
        self.native("goal", "", lambda: _core.Planner(
            world, dynamics, goal, disturbance_bound=bound, seed=run["seed"]))
        self.native("planner", "", lambda: _core.Planner(
            world, dynamics, goal, disturbance_bound=bound, seed=run["seed"], **planner))
        start = self.start(raw["start"], world, dynamics, goal)
        return Scenario(
            world=world, goal=goal, dynamics=dynamics, field=field,
            conservative_bound=bound, start=start, episodes=run["episodes"],
            alpha=run["alpha"], seed=run["seed"], guarantee=run["guarantee"], sets=run["sets"],
            max_samples=max_samples,
            first_episode_samples=first, planner_options=planner, source=self.source, raw=raw,
            sensor_period_secs=run["sensor_period_secs"],
        )

    def goal_bounds(self, bounds: dict[str, Any], extra: int) -> dict[str, Any]:
        """``goal_lower`` / ``goal_upper`` planner options from ``[goal] state_lower/upper``."""
        if not bounds:
            return {}
        if len(bounds) != 2:
            self.fail("goal", "give state_lower and state_upper together")
        out = {}
        for key, name in (("state_lower", "goal_lower"), ("state_upper", "goal_upper")):
            value = bounds[key]
            if not isinstance(value, list) or len(value) != extra or any(
                    isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v)
                    for v in value):
                self.fail("goal", f"{key} must be a list of {extra} numbers (the state "
                                  f"coordinates beyond the position; inf leaves one free), got "
                                  f"{_describe(value)}")
            out[name] = [float(v) for v in value]
        return out

    def world(self, section: Any) -> _core.World:
        s = "world"
        t = self.table(s, "", section, ("lower", "upper"), ("robot_radius", "obstacles"))
        lower = self.array(s, "lower", t["lower"], (None,))
        if len(lower) not in (2, 3):
            self.fail(s, f"lower must have 2 or 3 numbers (the dimension), got {len(lower)}")
        dim = len(lower)
        upper = self.array(s, "upper", t["upper"], (dim,))
        for i in range(dim):
            if not lower[i] < upper[i]:
                self.fail(s, f"lower[{i}] = {lower[i]:g} must be below upper[{i}] = {upper[i]:g}")
        radius = self.positive(s, "robot_radius", t.get("robot_radius", 0.0), allow_zero=True)
        obstacles_raw = t.get("obstacles", [])
        if not isinstance(obstacles_raw, list):
            self.fail(s, f"obstacles must be an array of tables, got {_describe(obstacles_raw)}")
        obstacles = [
            self.shape(s, f"obstacles[{i}]", o, dim) for i, o in enumerate(obstacles_raw)
        ]
        return self.native(s, "", lambda: _core.World(
            lower=lower, upper=upper, obstacles=obstacles, robot_radius=radius))

    def shape(self, s: str, where: str, value: Any, dim: int, *, goal: bool = False) -> Any:
        """A Box, Ball, Polygon or Polyhedron from ``{type = ..., ...}``."""
        prefix = f"{where}." if where else ""
        label = where or "the section"
        if not isinstance(value, dict):
            self.fail(s, f"{label} must be a table, got {_describe(value)}")
        if "type" not in value:
            self.fail(s, f"missing key '{prefix}type'")
        kind = self.choice(s, f"{prefix}type", value["type"], _SHAPE_KEYS)
        t = self.table(s, where, value, ("type", *_SHAPE_KEYS[kind]))
        if kind == "polygon" and dim != 2:
            self.fail(s, f"{prefix}type 'polygon' needs a 2-D world, got {dim}-D")
        if kind == "polyhedron" and dim != 3:
            self.fail(s, f"{prefix}type 'polyhedron' needs a 3-D world, got {dim}-D")
        if kind == "box":
            lower = self.array(s, f"{prefix}lower", t["lower"], (dim,))
            upper = self.array(s, f"{prefix}upper", t["upper"], (dim,))
            return self.native(s, where, lambda: _core.Box(lower=lower, upper=upper))
        if kind == "ball":
            center = self.array(s, f"{prefix}center", t["center"], (dim,))
            radius = self.positive(s, f"{prefix}radius", t["radius"], allow_zero=not goal)
            return self.native(s, where, lambda: _core.Ball(center=center, radius=radius))
        vertices = self.array(s, f"{prefix}vertices", t["vertices"], (None, dim))
        build = _core.Polygon if kind == "polygon" else _core.Polyhedron
        return self.native(s, f"{prefix}vertices", lambda: build(vertices=vertices))

    def dynamics(self, section: Any, dim: int) -> tuple[Any, float | None]:
        """The dynamics and their control authority (``None`` for linear dynamics)."""
        s = "dynamics"
        if not isinstance(section, dict) or "type" not in section:
            self.fail(s, "missing key 'type'")
        kind = self.choice(s, "type", section["type"], _DYNAMICS_KEYS)
        required, optional = _DYNAMICS_KEYS[kind]
        t = self.table(s, "", section, ("type", *required), optional)
        if kind in ("single_integrator", "double_integrator"):
            ddim = self.integer(s, "dim", t.get("dim", dim), minimum=1)
            if ddim != dim:
                self.fail(s, f"dim must be the world's dimension {dim}, got {ddim}")
            if kind == "single_integrator":
                speed = self.positive(s, "max_speed", t["max_speed"])
                return self.native(s, "", lambda: _core.SingleIntegrator(
                    dim=dim, max_speed=speed)), speed
            accel = self.positive(s, "max_accel", t["max_accel"])
            speed = self.positive(s, "max_speed", t["max_speed"])
            self.velocity_bound = speed
            return self.native(s, "", lambda: _core.DoubleIntegrator(
                dim=dim, max_accel=accel, max_speed=speed)), accel
        if kind == "unicycle":
            if dim != 2:
                self.fail(s, f"type 'unicycle' needs a 2-D world, got {dim}-D")
            speed = self.positive(s, "speed", t["speed"])
            turn = self.positive(s, "max_turn_rate", t["max_turn_rate"])
            return self.native(s, "", lambda: _core.Unicycle(
                speed=speed, max_turn_rate=turn)), speed
        a = self.array(s, "A", t["A"], (dim, dim))
        b = self.ragged(s, "B", t["B"], 2)
        if b.shape[0] != dim:
            self.fail(s, f"B must have {dim} rows (the world's dimension), got {b.shape[0]}")
        m = b.shape[1]
        offset = self.array(s, "offset", t["offset"], (dim,)) if "offset" in t else None
        e = None
        if "E" in t:
            e = self.ragged(s, "E", t["E"], 2)
            if e.shape[0] != dim:
                self.fail(s, f"E must have {dim} rows (the world's dimension), got {e.shape[0]}")
        control_set = self.control_set(t["control_set"], m)
        return self.native(s, "", lambda: _core.LinearDynamics(
            A=a, B=b, offset=offset, control_set=control_set, E=e)), None

    def control_set(self, value: Any, m: int) -> Any:
        s, where = "dynamics", "control_set"
        if not isinstance(value, dict):
            self.fail(s, f"control_set must be a table, got {_describe(value)}")
        if "type" not in value:
            self.fail(s, "missing key 'control_set.type'")
        kind = self.choice(s, "control_set.type", value["type"], ("ball", "box"))
        t = self.table(s, where, value, ("type", *_SHAPE_KEYS[kind]))
        if kind == "ball":
            center = self.array(s, "control_set.center", t["center"], (m,))
            radius = self.positive(s, "control_set.radius", t["radius"])
            return self.native(s, where, lambda: _core.Ball(center=center, radius=radius))
        lower = self.array(s, "control_set.lower", t["lower"], (m,))
        upper = self.array(s, "control_set.upper", t["upper"], (m,))
        return self.native(s, where, lambda: _core.Box(lower=lower, upper=upper))

    def disturbance(
        self, section: Any, dim: int, dynamics: Any, authority: float | None
    ) -> tuple[Any, float]:
        s = "disturbance"
        for key in ("conservative_bound", "type"):
            if key not in section:
                self.fail(s, f"missing key '{key}'")
        kind = self.choice(s, "type", section["type"], _FIELD_KEYS)
        required, optional = _FIELD_KEYS[kind]
        t = self.table(s, "", section, ("conservative_bound", "type", *required), optional)
        bound = self.positive(s, "conservative_bound", t["conservative_bound"])
        if authority is not None and bound >= authority:
            name = dynamics.control_authority_parameter
            self.fail(s, f"conservative_bound {bound:g} must be below the control authority "
                         f"[dynamics] {name} = {authority:g}")
        p = dynamics.disturbance_dim
        if kind == "uniform":
            value = self.array(s, "value", t["value"], (p,))
            field = self.native(s, "", lambda: _core.UniformField(value=value))
        elif kind == "vortex":
            if p != 2:
                self.fail(s, f"type 'vortex' is a 2-D disturbance, but the dynamics take {p}-D")
            center = self.array(s, "center", t["center"], (2,))
            strength = self.positive(s, "strength", t["strength"], allow_zero=True)
            core = self.positive(s, "core_radius", t.get("core_radius", 0.1))
            field = self.native(s, "", lambda: _core.VortexField(
                center=center, strength=strength, core_radius=core))
        else:
            if dim != 2:
                self.fail(s, f"type 'grid' needs a 2-D world, got {dim}-D")
            lower = self.array(s, "lower", t["lower"], (2,))
            upper = self.array(s, "upper", t["upper"], (2,))
            values = self.ragged(s, "values", t["values"], 3)
            nx, ny, q = values.shape
            if nx < 2 or ny < 2:
                self.fail(s, f"values must have shape (nx, ny, p) with nx, ny >= 2, got "
                             f"({nx}, {ny}, {q})")
            if q != p:
                self.fail(s, f"values must have shape (nx, ny, {p}) ({p} the dynamics' "
                             f"disturbance dimension), got ({nx}, {ny}, {q})")
            field = self.native(s, "values", lambda: _core.GridField(
                lower=lower, upper=upper, values=values))
        if field.dim != p:
            self.fail(s, f"the field has {field.dim} components, but the dynamics take {p}")
        if field.sup_norm > bound:
            self.fail(s, f"the field's largest |d| = {field.sup_norm:g} exceeds "
                         f"conservative_bound {bound:g}: the prior must bound the true field")
        return field, bound

    def run(self, section: Any) -> dict[str, Any]:
        s = "run"
        t = self.table(s, "", section, (), tuple(_RUN_DEFAULTS))
        t = {**_RUN_DEFAULTS, **t}
        alpha = self.number(s, "alpha", t["alpha"])
        if not 0.0 < alpha < 1.0:
            self.fail(s, f"alpha must lie in (0, 1), got {alpha:g}")
        for key, allowed in (("guarantee", _GUARANTEES), ("sets", _SETS)):
            value = self.string(s, key, t[key])
            if value not in allowed:
                names = " or ".join(f"'{a}'" for a in allowed)
                self.fail(s, f"{key} must be {names}, got {value!r}"
                             f"{_did_you_mean(value, allowed)}")
        return {
            "episodes": self.integer(s, "episodes", t["episodes"], minimum=1),
            "alpha": alpha,
            "seed": self.integer(s, "seed", t["seed"], minimum=0),
            "guarantee": t["guarantee"],
            "sets": t["sets"],
            "sensor_period_secs": (None if t["sensor_period_secs"] is None else
                                   self.positive(s, "sensor_period_secs", t["sensor_period_secs"])),
        }

    def planner(self, section: Any) -> dict[str, Any]:
        s = "planner"
        for key, home in (("seed", "[run] seed"),
                          ("alpha", "[run] alpha"),
                          ("disturbance_bound", "[disturbance] conservative_bound"),
                          ("disturbance", "[disturbance]")):
            if key in section:
                self.fail(s, f"key '{key}' is not a planner option; the scenario sets it "
                             f"in {home}")
        options = {**_PLANNER_DEFAULTS, **section}
        max_samples = self.integer(s, "max_samples", options["max_samples"], minimum=10)
        first = self.integer(s, "first_episode_samples", options["first_episode_samples"],
                             minimum=10)
        if first > max_samples:
            self.fail(s, f"first_episode_samples {first} must not exceed max_samples "
                         f"{max_samples}")
        options["max_samples"] = max_samples
        options["first_episode_samples"] = first
        return options

    def start(self, section: Any, world: _core.World, dynamics: Any, goal: Any) -> NDArray:
        s = "start"
        t = self.table(s, "", section, ("state",))
        n = dynamics.state_dim
        state = self.array(s, "state", t["state"], (n,))
        shown = "[" + ", ".join(f"{x:g}" for x in state) + "]"
        dim = world.dim
        position = state[:dim]
        if np.any(position < world.lower) or np.any(position > world.upper):
            self.fail(s, f"state {shown} lies outside the workspace "
                         f"[world] lower..upper")
        if world.clearance(np.array([position]))[0] <= 0.0:
            self.fail(s, f"state {shown} is in collision with an obstacle")
        if isinstance(dynamics, _core.DoubleIntegrator):
            speed = float(np.max(np.abs(state[dim:])))
            limit = self.velocity_bound
            if speed > limit:
                self.fail(s, f"state {shown} has a velocity component {speed:g} above "
                             f"[dynamics] max_speed = {limit:g}")
        if goal.contains(np.array([position]))[0]:
            self.fail(s, f"state {shown} lies inside the goal")
        state.setflags(write=False)
        return state
