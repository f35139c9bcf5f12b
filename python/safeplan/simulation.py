"""Closed-loop simulation and Monte Carlo evaluation.

:func:`simulate` drives one run of a planner's feedback, an
:class:`~safeplan.AnytimeController`, or any Python controller ``u = f(t, x)``
against a true disturbance field; :func:`monte_carlo` runs a planner's feedback
from many starts in parallel (all cores, GIL released) and summarises the
outcomes with confidence intervals.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .exceptions import InvalidParameterError

__all__ = ["MonteCarloResult", "monte_carlo", "sample_starts", "simulate"]


def simulate(
    controller: Any,
    start: ArrayLike,
    disturbance: Any = None,
    *,
    planner: _core.Planner | None = None,
    dt_secs: float | None = None,
    control_period_secs: float | None = None,
    sensor_period_secs: float | None = None,
    max_time_secs: float | None = None,
    allow_uncertified: bool = False,
) -> _core.Rollout:
    """One closed-loop run.

    Integrates ``x' = g(x, u) + E d_true(x)`` with RK4 at ``dt_secs``, holds each
    control for ``control_period_secs``, records the state every
    ``sensor_period_secs``, checks every RK4 step for collision (exact swept
    motion) and stops on entering the goal, on collision, on leaving the state box
    or at ``max_time_secs``.

    Parameters
    ----------
    controller : Planner, AnytimeController or callable
        A :class:`Planner` drives its own robust feedback (native, fastest). An
        :class:`AnytimeController` drives its current game and watches the run for
        residuals above its bound (falling back at once). A callable
        ``controller(t, state) -> control`` is called once per control period; then
        ``planner`` must give the problem (world, dynamics, goal). Its controls
        outside the dynamics' control set are clipped to it (the nearest point of
        a ball, each coordinate clamped into a box), as an actuator saturates;
        the run records the clipped controls.
    start : array_like, shape (state_dim,)
    disturbance : None, "adversarial", Adversary, UniformField, VortexField, GridField or callable
        The true disturbance: ``None`` is zero; ``"adversarial"`` (and the gradient
        :class:`Adversary`) pushes against the steepest descent of the planner's value
        (``planner``, or the controller's game in use at the start) with the planner's
        bound, re-aimed at every control period; it and the other members of
        :func:`adversaries` work with any controller; a callable
        ``d(t, position) -> (disturbance_dim,)`` is the slow path.
    planner : Planner, optional
        The problem for a callable controller (default: the controller's own).
    dt_secs, control_period_secs, sensor_period_secs : float, optional
        Defaults: control period ``h / 2`` of the planner's step, sensor period the
        control period, RK4 step a tenth of the control period.
    max_time_secs : float, optional
        Time-out; default 20 s.
    allow_uncertified : bool, default False
        A :class:`Planner` controller: fly a start it does not certify
        (``time_to_goal(start)`` is ``inf``) instead of raising. Other controllers
        are never refused.

    Returns
    -------
    Rollout
        Times, states, controls; ``reached``, ``collided``, ``exited``,
        ``time_to_goal``, ``min_clearance``, and ``certified`` and
        ``certified_time`` of the start (for the planner of the problem).

    Raises
    ------
    InvalidProblemError
        The start is in collision or outside the state box.
    UncertifiedStartError
        A :class:`Planner` controller does not certify the start and
        ``allow_uncertified`` is false.
    InvalidParameterError
        Invalid periods, a disturbance of an unknown kind, or a controller that is
        not callable.
    NotFittedError
        The planner has not been solved (a callable controller needs only its problem:
        the run is then uncertified, ``certified_time`` ``inf``).
    Exception
        Whatever a callable controller or disturbance raises: the first exception
        ends the run at once (no further call is made) and propagates unchanged.
    """
    from .controller import AnytimeController

    timing: dict[str, Any] = dict(
        dt_secs=dt_secs,
        control_period_secs=control_period_secs,
        sensor_period_secs=sensor_period_secs,
        max_time_secs=max_time_secs,
    )
    if isinstance(controller, _core.Planner):
        return _core.simulate(
            controller, start, disturbance, allow_uncertified=allow_uncertified, **timing
        )
    if isinstance(controller, AnytimeController):
        return controller.drive(start, disturbance, **timing)
    if not callable(controller):
        raise InvalidParameterError(
            "controller must be a Planner, an AnytimeController or a callable f(t, state)"
        )
    if planner is None:
        raise InvalidParameterError("a callable controller needs planner= for the problem")
    return _core.simulate(planner, start, disturbance, controller=controller, **timing)


def sample_starts(
    planner: _core.Planner, count: int, seed: int = 0, *, margin: float = 0.0
) -> NDArray[np.float64]:
    """``count`` uniform random states inside the planner's capture basin, outside the goal.

    Parameters
    ----------
    planner : Planner
        A solved planner.
    count : int
    seed : int, default 0
    margin : float, default 0.0
        Least clearance from the obstacles.

    Returns
    -------
    ndarray of shape (count, state_dim)

    Raises
    ------
    InvalidProblemError
        Fewer than one draw in 10 000 lands in the basin.
    """
    from .exceptions import InvalidProblemError

    rng = np.random.default_rng(seed)
    world = planner.world
    lower = np.asarray(world.lower)
    upper = np.asarray(world.upper)
    extra = planner.state_dim - len(lower)
    found: list[NDArray[np.float64]] = []
    drawn = 0
    while sum(len(f) for f in found) < count:
        batch = rng.uniform(lower, upper, (4 * count + 64, len(lower)))
        if extra:
            samples = planner.samples
            lo, hi = samples[:, len(lower) :].min(axis=0), samples[:, len(lower) :].max(axis=0)
            batch = np.hstack([batch, rng.uniform(lo, hi, (len(batch), extra))])
        drawn += len(batch)
        ok = world.clearance(batch[:, : len(lower)]) > margin
        ok &= ~planner.goal.contains(batch[:, : len(lower)])
        ok[ok] = planner.in_kernel(batch[ok])
        found.append(batch[ok])
        if drawn > 10_000 * max(count, 1) and not found[-1].size:
            raise InvalidProblemError("the capture basin is (almost) empty: no start found")
    return np.vstack(found)[:count]


@dataclass(frozen=True)
class MonteCarloResult:
    """Outcomes of many rollouts and their summary statistics.

    Rates carry 95 % Wilson score intervals; the mean time to goal (over the runs
    that reached it) carries a 95 % normal interval.

    Attributes
    ----------
    starts : ndarray of shape (m, state_dim)
        The start of each run.
    reached, collided, exited : ndarray of bool, shape (m,)
        The outcome of each run.
    time_to_goal : ndarray of shape (m,)
        Time of goal entry in seconds, ``inf`` where the goal was not reached.
    min_clearance : ndarray of shape (m,)
        Least clearance to the obstacles along each run.
    certified_time : ndarray of shape (m,)
        The planner's ``time_to_goal`` at each start (its certificate), ``inf``
        where it certifies none (only with ``allow_uncertified=True``).
    """

    starts: NDArray[np.float64]
    reached: NDArray[np.bool_]
    collided: NDArray[np.bool_]
    exited: NDArray[np.bool_]
    time_to_goal: NDArray[np.float64]
    min_clearance: NDArray[np.float64]
    certified_time: NDArray[np.float64]

    @property
    def runs(self) -> int:
        """Number of runs."""
        return len(self.reached)

    @property
    def success_rate(self) -> tuple[float, float, float]:
        """Fraction that reached the goal: ``(rate, low, high)``."""
        return _wilson(int(self.reached.sum()), self.runs)

    @property
    def collision_rate(self) -> tuple[float, float, float]:
        """Fraction that collided: ``(rate, low, high)``."""
        return _wilson(int(self.collided.sum()), self.runs)

    @property
    def mean_time(self) -> tuple[float, float, float]:
        """Mean time to goal over the runs that reached it: ``(mean, low, high)``."""
        t = self.time_to_goal[self.reached]
        if len(t) == 0:
            return (math.inf, math.inf, math.inf)
        half = 1.96 * t.std(ddof=1) / math.sqrt(len(t)) if len(t) > 1 else math.inf
        return (float(t.mean()), float(t.mean() - half), float(t.mean() + half))

    def summary(self) -> dict[str, Any]:
        """The statistics as a JSON-ready dict."""
        return {
            "runs": self.runs,
            "reached": int(self.reached.sum()),
            "collisions": int(self.collided.sum()),
            "exits": int(self.exited.sum()),
            "success_rate": list(self.success_rate),
            "collision_rate": list(self.collision_rate),
            "mean_time_to_goal": list(self.mean_time),
            "min_clearance": float(self.min_clearance.min()) if self.runs else math.nan,
        }


def _wilson(k: int, n: int) -> tuple[float, float, float]:
    if n == 0:
        return (math.nan, 0.0, 1.0)
    z = 1.96
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (p, max(0.0, centre - half), min(1.0, centre + half))


def monte_carlo(
    planner: _core.Planner,
    starts: ArrayLike,
    disturbance: Any = None,
    *,
    allow_uncertified: bool = False,
    **timing: Any,
) -> MonteCarloResult:
    """Rolls out a planner's feedback from every start, in parallel on all cores.

    Parameters
    ----------
    planner : Planner
        A solved planner.
    starts : array_like, shape (m, state_dim)
        E.g. from :func:`sample_starts`.
    disturbance : None, "adversarial", Adversary, UniformField, VortexField or GridField
        Native disturbances only (Python callables would serialise on the GIL); e.g.
        each member of :func:`adversaries` in turn.
    allow_uncertified : bool, default False
        Fly starts the planner does not certify instead of raising.
    **timing
        ``dt_secs``, ``control_period_secs``, ``sensor_period_secs``,
        ``max_time_secs`` as in :func:`simulate`.

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    UncertifiedStartError
        A start is not certified (``planner.time_to_goal`` is ``inf`` there) and
        ``allow_uncertified`` is false; the message names its row. No run is flown.
    InvalidProblemError
        A start is in collision or outside the state box.
    """
    runs = _core.rollouts(planner, starts, disturbance, allow_uncertified=allow_uncertified,
                          **timing)
    return MonteCarloResult(
        starts=np.asarray(starts, dtype=np.float64),
        reached=np.array([r.reached for r in runs], dtype=bool),
        collided=np.array([r.collided for r in runs], dtype=bool),
        exited=np.array([r.exited for r in runs], dtype=bool),
        time_to_goal=np.array([r.time_to_goal for r in runs]),
        min_clearance=np.array([r.min_clearance for r in runs]),
        certified_time=np.array([r.certified_time for r in runs]),
    )


Controller = Callable[[float, NDArray[np.float64]], ArrayLike]
