"""gymnasium environments: a scenario as an environment, and the certified safety filter.

:class:`SafeplanEnv` is one robot of a scenario in its world, stepped one control period at a
time by the same simulator that :func:`safeplan.simulate` uses (RK4, exact swept collision
checks, exact goal entry). :class:`SafetyFilterWrapper` lets any policy act and replaces an
action that would leave the prior game's capture basin by the certified one
(:class:`safeplan.SafetyFilter`), saying in ``info`` when it did.

Requires the optional ``gymnasium`` package (``pip install 'safeplan[gym]'``).

Examples
--------
>>> import numpy as np
>>> import safeplan as sp
>>> from safeplan.gym import SafeplanEnv, SafetyFilterWrapper
>>> env = SafeplanEnv()                                   # the default scenario
>>> obs, info = env.reset(seed=0)
>>> obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
>>> prior = env.prior_planner(max_samples=4000)           # doctest: +SKIP
>>> safe = SafetyFilterWrapper(env, prior)                # doctest: +SKIP
"""

from __future__ import annotations

import math
from os import PathLike
from typing import Any, SupportsFloat

import numpy as np
from numpy.typing import NDArray

from . import _core
from .app.scenario import Scenario, default_scenario, load_scenario
from .exceptions import InvalidParameterError, UncertifiedStartError

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "safeplan.gym needs gymnasium: pip install 'safeplan[gym]' (or pip install gymnasium)"
    ) from err

__all__ = ["ENV_ID", "SafeplanEnv", "SafetyFilterWrapper"]

#: The registered id: ``gymnasium.make("safeplan/Scenario-v0", scenario=...)`` after
#: ``import safeplan.gym``.
ENV_ID = "safeplan/Scenario-v0"

#: Disturbances the simulator evaluates natively and that do not depend on the time.
_TIME_FREE_KINDS = ("constant", "obstacle_seeking", "gradient")


def _vector(value: Any, name: str, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """``value`` as a finite float vector of ``shape``, or the documented error."""
    from .exceptions import DimensionError

    x = np.asarray(value, dtype=float).reshape(-1)
    if x.shape != shape:
        raise DimensionError(f"{name} must have shape {shape}, got {np.shape(value)}")
    if not np.all(np.isfinite(x)):
        raise InvalidParameterError(f"{name} must be finite, got {x}")
    return x


def _bounds_of(region: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The bounding box of a control set (a :class:`Ball` or a :class:`Box`)."""
    if isinstance(region, _core.Ball):
        centre = np.asarray(region.center, dtype=float)
        return centre - region.radius, centre + region.radius
    return np.asarray(region.lower, dtype=float), np.asarray(region.upper, dtype=float)


class SafeplanEnv(gymnasium.Env):  # type: ignore[type-arg]
    """A scenario as a gymnasium environment: reach the goal, in minimum time, without collision.

    The observation is the state (positions first), the action the control, held for one
    control period; actions outside the control set are clipped to it, as an actuator
    saturates. The reward is ``-control_period_secs`` per step (``-`` the flown time over an
    episode); an episode terminates on entering the goal, on touching an obstacle and on
    leaving the state box (the workspace, or a speed bound), and is truncated at
    ``max_episode_secs``. ``info`` holds ``t`` (seconds), ``reached``, ``collided``,
    ``exited`` and ``min_clearance`` (over the last step). The step that leaves the state box
    returns its end state clipped into the box (the observation space); :attr:`state` keeps it
    as it is. A step after the episode ended raises :class:`InvalidParameterError`.

    Parameters
    ----------
    scenario : Scenario, str or path-like, optional
        The world, dynamics, goal, true disturbance, start and prior bound (a file is read
        with :func:`safeplan.load_scenario`); default :func:`safeplan.default_scenario`.
    disturbance : None, "scenario", "adversarial", field, Adversary or callable, default "scenario"
        The true disturbance (a field: :class:`UniformField`, :class:`VortexField` or
        :class:`GridField`): ``"scenario"`` is the scenario's field; ``None`` is zero; a
        callable is ``d(t, position)`` with ``t`` the episode's time. ``"adversarial"`` and
        the ``"gradient"`` :class:`Adversary` need ``planner`` solved. Time-dependent members of
        the adversary suite (``"bang_bang"``, ``"random"``) are called with the episode's time.
    planner : Planner, optional
        The problem (its world, dynamics and goal); default a new, unsolved
        :class:`Planner` of the scenario at its prior bound, with its planner options.
        :meth:`prior_planner` solves it.
    control_period_secs : float, default 0.05
        How long each action is held.
    max_episode_secs : float, default 10.0
        Time-out.
    random_start : bool, default False
        Start each episode at a uniform random free state outside the goal (seeded by
        :meth:`reset`), instead of the scenario's start. ``options={"start": state}`` in
        :meth:`reset` overrides both.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` draws the world, the goal and the episode's path.

    Raises
    ------
    InvalidParameterError
        A period or time-out that is not finite and positive, a render mode other than
        ``"rgb_array"``, or a disturbance of an unknown kind.
    ScenarioError
        A scenario file that is not valid.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        scenario: Scenario | str | PathLike[str] | None = None,
        *,
        disturbance: Any = "scenario",
        planner: _core.Planner | None = None,
        control_period_secs: float = 0.05,
        max_episode_secs: float = 10.0,
        random_start: bool = False,
        render_mode: str | None = None,
    ) -> None:
        if scenario is None:
            scenario = default_scenario()
        elif not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario)
        for name, value in (
            ("control_period_secs", control_period_secs),
            ("max_episode_secs", max_episode_secs),
        ):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InvalidParameterError(
                    f"{name} must be a finite positive number, got {value!r}"
                )
        if render_mode not in (None, "rgb_array"):
            raise InvalidParameterError(
                f"render_mode must be None or 'rgb_array', got {render_mode!r}"
            )
        self.scenario = scenario
        self.planner = (
            planner
            if planner is not None
            else _core.Planner(
                scenario.world,
                scenario.dynamics,
                scenario.goal,
                disturbance_bound=scenario.conservative_bound,
                seed=scenario.seed,
                **scenario.planner_options,
            )
        )
        self.control_period_secs = float(control_period_secs)
        self.max_episode_secs = float(max_episode_secs)
        self.random_start = bool(random_start)
        self.render_mode = render_mode
        self._disturbance = self._native_or_timed(
            scenario.field
            if isinstance(disturbance, str) and disturbance == "scenario"
            else disturbance
        )
        lower, upper = self.planner.state_bounds
        self.observation_space: spaces.Box = spaces.Box(lower, upper, dtype=np.float64)
        low, high = _bounds_of(self.planner.dynamics.control_set)
        self.action_space: spaces.Box = spaces.Box(low, high, dtype=np.float64)
        self._state = np.asarray(scenario.start, dtype=float).copy()
        self._t = 0.0
        self._ended = False
        self._path: list[NDArray[np.float64]] = []

    def _native_or_timed(self, disturbance: Any) -> Any:
        """The disturbance as the simulator takes it at each step (which restarts its clock)."""
        if disturbance is None or isinstance(
            disturbance, (_core.UniformField, _core.VortexField, _core.GridField)
        ):
            return disturbance
        if isinstance(disturbance, str):
            if disturbance != "adversarial":
                raise InvalidParameterError(
                    f"unknown disturbance {disturbance!r}: 'scenario', 'adversarial' or None"
                )
            return disturbance
        if isinstance(disturbance, _core.Adversary) and disturbance.kind in _TIME_FREE_KINDS:
            return disturbance
        if callable(disturbance):
            return lambda t, position: disturbance(self._t + t, position)
        raise InvalidParameterError(
            "disturbance must be None, 'scenario', 'adversarial', a field, an Adversary or a "
            "callable d(t, position)"
        )

    @property
    def state(self) -> NDArray[np.float64]:
        """The current state (a copy)."""
        return self._state.copy()

    @property
    def t(self) -> float:
        """The episode's time, seconds."""
        return self._t

    def prior_planner(self, max_samples: int | None = None, **solve_options: Any) -> _core.Planner:
        """Solves the environment's planner (the prior game) and returns it, for the filter.

        Parameters
        ----------
        max_samples : int, optional
            Default: the scenario's ``first_episode_samples``.
        **solve_options
            Passed to :meth:`Planner.solve`.
        """
        samples = self.scenario.first_episode_samples if max_samples is None else max_samples
        self.planner.solve(max_samples=samples, **solve_options)
        return self.planner

    def _checked_start(self, start: Any) -> NDArray[np.float64]:
        """``start`` as a free state of the state box, or the documented error."""
        from .exceptions import InvalidProblemError

        x = _vector(start, "start", self.observation_space.shape)
        lower, upper = self.planner.state_bounds
        periodic = np.array([p is not None for p in self.planner.dynamics.periods])
        inside = periodic | ((x >= lower) & (x <= upper))
        dim = self.planner.world.dim
        if not inside.all() or not self.planner.world.is_free(x[None, :dim])[0]:
            raise InvalidProblemError(
                f"start {x.tolist()} is in collision or outside the state box"
            )
        return x

    def _random_free_state(self) -> NDArray[np.float64]:
        lower, upper = self.planner.state_bounds
        dim = self.planner.world.dim
        for _ in range(100_000):
            x = self.np_random.uniform(lower, upper)
            if (
                self.planner.world.is_free(x[None, :dim])[0]
                and not self.planner.goal.contains(x[None, :dim])[0]
            ):
                return x
        raise InvalidParameterError("no free start found in 100 000 draws")

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Starts an episode.

        Parameters
        ----------
        seed : int, optional
            Seeds the environment's generator (random starts).
        options : dict, optional
            ``{"start": state}``: start there.

        Raises
        ------
        InvalidProblemError
            A given start in collision or outside the state box.
        """
        super().reset(seed=seed)
        if options and "start" in options:
            start = self._checked_start(options["start"])
        elif self.random_start:
            start = self._random_free_state()
        else:
            start = self._checked_start(self.scenario.start)
        self._state = start.copy()
        self._t = 0.0
        self._ended = False
        self._path = [self._state.copy()]
        return self._state.copy(), {"t": 0.0}

    def step(
        self, action: Any
    ) -> tuple[NDArray[np.float64], SupportsFloat, bool, bool, dict[str, Any]]:
        """Holds ``action`` for one control period.

        Raises
        ------
        DimensionError
            An action of the wrong length.
        InvalidParameterError
            An action that is not finite, or a step after the episode ended (terminated or
            truncated: call :meth:`reset`).
        """
        u = _vector(action, "action", self.action_space.shape)
        if self._ended:
            raise InvalidParameterError(
                "the episode has ended (terminated or truncated): call reset()"
            )
        period = min(self.control_period_secs, self.max_episode_secs - self._t)
        run = _core.simulate(
            self.planner,
            self._state,
            self._disturbance,
            controller=lambda t, x: u,
            control_period_secs=period,
            sensor_period_secs=period,
            max_time_secs=period,
        )
        elapsed = float(run.times[-1])
        self._state = np.asarray(run.states[-1], dtype=float).copy()
        self._t += elapsed
        self._path.append(self._state.copy())
        terminated = bool(run.reached or run.collided or run.exited)
        truncated = not terminated and self._t >= self.max_episode_secs - 1e-12
        self._ended = terminated or truncated
        info = {
            "t": self._t,
            "reached": bool(run.reached),
            "collided": bool(run.collided),
            "exited": bool(run.exited),
            "min_clearance": float(run.min_clearance),
        }
        observation = np.clip(self._state, self.observation_space.low, self.observation_space.high)
        return observation, -elapsed, terminated, truncated, info

    def render(self) -> NDArray[np.uint8] | None:
        """The world, the goal and the episode's path as an RGB image (``"rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        from .plotting import plot_world

        fig, ax = plt.subplots(figsize=(4, 4), dpi=80)
        try:
            plot_world(self.planner.world, self.planner.goal, ax=ax)
            path = np.asarray(self._path)
            ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=1.5)
            ax.plot(*path[-1, :2], "o", color="tab:blue", mec="black")
            fig.canvas.draw()
            image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()  # type: ignore[attr-defined]
        finally:
            plt.close(fig)
        return image


class SafetyFilterWrapper(gymnasium.ActionWrapper):  # type: ignore[type-arg]
    """Lets any policy act, replacing an action that would leave the prior's capture basin.

    At every step the proposed action goes through :meth:`SafetyFilter.filter` of the solved
    ``prior`` game (the least-restrictive filter): where every end state of the held action
    under every disturbance of the prior set is certified by the prior, the action is
    applied; otherwise the prior's certified input is. ``info["intervened"]`` says whether
    the action was replaced and ``info["applied_action"]`` what was applied; the episode's
    ``info`` at reset holds ``guaranteed_time``, the prior's time to goal at the start.

    Safety rests on the prior bound alone: an episode from a certified start never collides
    or leaves the state box under a true disturbance inside the prior set.

    Parameters
    ----------
    env : SafeplanEnv, or a wrapper of one
    prior : Planner
        The prior game of the same problem, solved (e.g. ``env.prior_planner()``).
    require_certified_start : bool, default True
        Raise :class:`UncertifiedStartError` at :meth:`reset` where the prior certifies no
        input at the start (no guarantee holds there); ``False`` flies it anyway.

    Raises
    ------
    NotFittedError
        ``prior`` has not been solved.
    InvalidParameterError
        ``env`` does not wrap a :class:`SafeplanEnv`.
    """

    def __init__(
        self,
        env: gymnasium.Env,
        prior: _core.Planner,
        *,
        require_certified_start: bool = True,  # type: ignore[type-arg]
    ) -> None:
        super().__init__(env)
        base = env.unwrapped
        if not isinstance(base, SafeplanEnv):
            raise InvalidParameterError(f"env must wrap a SafeplanEnv, got {type(base).__name__}")
        self._base = base
        self.prior = prior
        self.require_certified_start = require_certified_start
        self.filter = _core.SafetyFilter(prior, control_period_secs=base.control_period_secs)
        self._intervened = False
        self._applied: NDArray[np.float64] | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        observation, info = self.env.reset(seed=seed, options=options)
        state = self._base.state
        budget = self.filter.reset(state)
        if self.require_certified_start and not math.isfinite(budget):
            raise UncertifiedStartError(
                f"the prior game certifies no input at the start {state.tolist()}: no guarantee "
                "holds there (solve the prior with more samples, or pass "
                "require_certified_start=False)"
            )
        info = dict(info, guaranteed_time=budget)
        return observation, info

    def action(self, action: Any) -> NDArray[np.float64]:
        proposal = np.asarray(action, dtype=float).reshape(-1)
        applied, intervened = self.filter.filter(self._base.state, proposal, self._base.t)
        self._intervened, self._applied = bool(intervened), applied
        return applied

    def step(
        self, action: Any
    ) -> tuple[NDArray[np.float64], SupportsFloat, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(self.action(action))
        info = dict(info, intervened=self._intervened, applied_action=self._applied)
        return observation, reward, terminated, truncated, info


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="safeplan.gym:SafeplanEnv")
