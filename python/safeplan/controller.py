"""The data-driven anytime controller (the paper's Algorithm 1; docs/design.md, "Learning loop").

The robot starts with the game against the conservative prior ``|d| ≤ R``. It
learns the disturbance from the residuals of its own runs; whenever the
estimator certifies a tighter set, a new game is added to the *bank*, derived
from the nearest more conservative game on the same samples, and solved while
the robot keeps using the games it has. The controller switches to a tighter
game only once that game has converged and covers the current state, and falls
back to a more conservative game (ultimately the prior's) as soon as a residual
observed during a run exceeds the active game's set.

Every run flies under one of two guarantees (``guarantee=``). ``"prior"`` (the
default): safety rests on ``|d| ≤ R`` alone. A learned game's input passes the
least-restrictive safety filter over the prior game (:class:`SafetyFilter`): it is
applied only where every motion it can cause under ``|d| ≤ R`` stays free and ends
where the prior game certifies, and within the prior's guaranteed time; the prior's
input otherwise. The time guaranteed is the prior's. ``"confidence"``: safety at
level ``1 − α`` from the learned sets (the paper's), with the learned game's
guaranteed time. Each run (:meth:`AnytimeController.drive`) records the guarantee
and the time it guaranteed (:attr:`Rollout.guarantee`, :attr:`Rollout.certified_time`).

The bank's decisions (admissibility of observations, falsification, switching,
fallback, the guarantees and the filter) are the native core's (``_core.Bank``);
this module keeps the threads and the data.

A run never starts from a state no usable game certifies: :meth:`AnytimeController.drive`
raises :class:`~safeplan.UncertifiedStartError` there (or, with
``allow_uncertified=True``, flies and marks the rollout uncertified), and
:meth:`AnytimeController.advance` with ``until_certified=start`` refines the
prior game until it certifies the start.

The learned sets (``sets="boxes"``, the default) are sound by construction and
never looser than the prior: where data cover a state, the calibrated confidence
region widened by a Lipschitz margin, intersected with the prior ball; the prior
ball beyond (:meth:`Estimator.disturbance_field`). ``sets="ball"`` is the
paper's mode, a global ball ``|d| ≤ r`` with ``r`` learned on the visited
states: it holds only if the data cover the space, and is kept for reproduction.

Planner and estimator run concurrently: the estimator refits in its own thread
(its work releases the GIL) while :meth:`AnytimeController.advance` solves games,
and :meth:`AnytimeController.control` reads converged games only, so it is never
blocked by either.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._real import real, real_array
from .estimator import Estimator
from .exceptions import InvalidParameterError, NotFittedError, UncertifiedStartError
from .residuals import residuals

__all__ = ["ActiveGame", "AnytimeController", "Game"]

#: Fewest grid nodes per axis of the positions at which learned sets are evaluated.
SET_GRID = 41
#: Most grid nodes of a learned set in all (a 200 x 200 grid in 2-D, 34 per axis in 3-D).
SET_GRID_NODES = 40_000
#: Grid spacing of a learned set per coverage radius (see :func:`set_grid`).
SET_GRID_PER_COVERAGE = 4


def set_grid(lower: NDArray[np.float64], upper: NDArray[np.float64],
             coverage_radius: float) -> int:
    """Nodes per axis of a learned set's grid: a spacing of a quarter of the coverage radius.

    A node's set is the hull of its neighbours' (so that interpolation contains each node's
    set), so a node keeps a learned set only if its neighbours are covered too: a tube of data
    along a path (covered within the radius, three data spacings) keeps learned nodes only if
    the grid is several times finer than the tube. Measured on the data of one run from each
    of two starts, in a world with two routes (tests/test_controller.py, coverage radius 0.03):
    guaranteed times 1.6 % / 1.1 % below the prior's at 41 nodes per axis, 5.5 % / 7.6 % at
    81, 10.7 % / 11 % at 121, 12.0 % / 13.1 % at 133 (this rule). At least :data:`SET_GRID`,
    at most :data:`SET_GRID_NODES` nodes in all.
    """
    k = len(lower)
    most = int(SET_GRID_NODES ** (1.0 / k))
    if not (math.isfinite(coverage_radius) and coverage_radius > 0):
        return SET_GRID
    spacing = coverage_radius / SET_GRID_PER_COVERAGE
    extent = float(np.max(np.asarray(upper) - np.asarray(lower)))
    return int(min(most, max(SET_GRID, math.ceil(extent / spacing) + 1)))

#: Default sample budget of every game of the bank (the one place this default is stated).
MAX_SAMPLES = 16000


class Game:
    """One game of the bank, read-only: its planner and what the bank records of it.

    Made by :class:`AnytimeController` (the records live in its native bank).

    Parameters
    ----------
    bank : _core.Bank
        The bank that records the game.
    index : int
        Its index in the bank (0 is the prior game).
    kind : {"prior", "ball", "boxes"}
    planner : Planner
    boxes : DisturbanceBoxes or None
        The learned sets of a "boxes" game.

    Attributes
    ----------
    created : float
        ``time.monotonic()`` at insertion.
    """

    def __init__(self, bank: _core.Bank, index: int, kind: str, planner: _core.Planner,
                 boxes: _core.DisturbanceBoxes | None = None) -> None:
        self._bank = bank
        self.index = index
        self.kind = kind
        self.planner = planner
        self.boxes = boxes
        self.created = time.monotonic()

    def _record(self) -> dict[str, Any]:
        return self._bank.games[self.index]

    @property
    def bound(self) -> float:
        """``sup_x max_{d ∈ D(x)} |d|``: a ball's radius; for learned sets at most ``R``."""
        return float(self._record()["bound"])

    @property
    def status(self) -> str:
        """The last ``solve`` status (``"pending"`` before the first)."""
        return str(self._record()["status"])

    @property
    def samples(self) -> int:
        """Samples of its last completed epoch (recorded by the bank after each solve, so that
        inspecting the bank never touches a planner while another thread solves it)."""
        return int(self._record()["samples"])

    @property
    def falsified(self) -> bool:
        """An observed residual left its set: it is never used again."""
        return bool(self._record()["falsified"])

    @property
    def retired(self) -> bool:
        """A coarse plan superseded by a refined copy: used until the copy converges, never
        solved further."""
        return bool(self._record()["retired"])

    def converged(self, max_samples: int | None = None) -> bool:
        """Whether the game is solved at the full sample budget.

        Parameters
        ----------
        max_samples : int, optional
            Unused (the bank's budget applies); kept for compatibility.

        Returns
        -------
        bool
            ``status`` is ``"converged"`` or ``"unreachable"`` at the bank's budget.
        """
        return bool(self._record()["converged"])

    def __repr__(self) -> str:
        return (f"Game(kind={self.kind!r}, bound={self.bound:.4g}, samples={self.samples}, "
                f"status={self.status!r}, falsified={self.falsified})")


@dataclass(frozen=True)
class ActiveGame:
    """The game in use, read-only (:attr:`AnytimeController.active_game`).

    Attributes
    ----------
    kind : {"prior", "ball", "boxes"}
    guarantee : {"prior", "confidence"}
        The controller's guarantee: under ``"prior"`` a learned game's inputs pass the safety
        filter over the prior game.
    bound : float
        ``sup_x max_{d ∈ D(x)} |d|`` of its set (at most ``R``).
    set : GameSet
        Its disturbance set: ``bounds(positions)``, ``contains(positions, d)``.
    samples : int
        Samples of its last completed epoch.
    index : int
        Its index in the bank (0 is the prior game).
    """

    kind: str
    guarantee: str
    bound: float
    set: _core.GameSet
    samples: int
    index: int


class AnytimeController:
    """A bank of games that gets faster as it learns the disturbance, staying safe.

    Parameters
    ----------
    world : World
    dynamics : SingleIntegrator, LinearDynamics, Unicycle or DoubleIntegrator
    goal : Box, Ball, Polygon or Polyhedron
    conservative_bound : float
        The prior ``R`` with ``|d(x)| ≤ R`` everywhere, trusted unconditionally.
    max_samples : int, default 16000
        Sample budget of every game; a game has converged when solved at it.
    alpha : float, default 0.05
        Significance level of the estimator's simultaneous confidence bands.
    guarantee : {"prior", "confidence"}, default "prior"
        What runs rest on. ``"prior"``: ``|d| ≤ R`` alone; a learned game's inputs pass
        the safety filter over the prior game (:class:`SafetyFilter`), and the time
        guaranteed is the prior's. ``"confidence"``: the learned sets at level
        ``1 − α`` (the paper's); the game in use is flown unfiltered and its own time is
        guaranteed. Also which games certify a start: under ``"prior"`` the prior
        games only.
    sets : {"boxes", "ball"}, default "boxes"
        The games added from data. ``"boxes"``: state-dependent learned sets, the
        calibrated confidence box widened by a Lipschitz margin where data cover the
        state, intersected with the prior ball, and the prior ball elsewhere
        (:meth:`Estimator.disturbance_field`): never looser than the prior.
        ``"ball"``: the paper's mode, balls ``|d| ≤ r`` with ``r`` the estimator's
        bound over the visited states, played everywhere: conditional on the data
        covering the space (far from the data it is an extrapolation).
    min_improvement : float, default 0.1
        A new ball game is added only if its bound is below ``1 − min_improvement``
        times the tightest valid one.
    violation_tolerance : float, default 0.01
        Slack on observed residuals before a game counts as falsified (numerical
        differentiation error).
    max_fit_samples : int, default 1500
        Most residuals given to one fit (evenly thinned beyond), bounding its cost.
    estimator : Estimator, optional
        The estimator to clone for each fit (default ``Estimator()``).
    seed : int, default 0
        Seed of the games' samplers (all games share their samples).
    **planner_options
        Options of :class:`Planner` for every game.

    Raises
    ------
    InvalidParameterError, InvalidProblemError, DimensionError
        As :class:`Planner` for the prior game, or for invalid parameters here.
    """

    def __init__(
        self,
        world: _core.World,
        dynamics: Any,
        goal: Any,
        *,
        conservative_bound: float,
        max_samples: int = MAX_SAMPLES,
        alpha: float = 0.05,
        guarantee: str = "prior",
        sets: str = "boxes",
        min_improvement: float = 0.1,
        violation_tolerance: float = 0.01,
        max_fit_samples: int = 1500,
        estimator: Estimator | None = None,
        seed: int = 0,
        **planner_options: Any,
    ) -> None:
        if guarantee not in ("prior", "confidence"):
            raise InvalidParameterError(
                f"guarantee must be 'prior' or 'confidence', got {guarantee!r}")
        if sets not in ("ball", "boxes"):
            raise InvalidParameterError(f"sets must be 'boxes' or 'ball', got {sets!r}")
        for name, value, lo, hi in (
            ("alpha", alpha, 0.0, 1.0),
            ("min_improvement", min_improvement, 0.0, 1.0),
        ):
            if not (lo < real(value, name) < hi):
                raise InvalidParameterError(f"{name} must lie in ({lo}, {hi}), got {value}")
        if not (math.isfinite(real(violation_tolerance, "violation_tolerance"))
                and violation_tolerance >= 0):
            raise InvalidParameterError(
                f"violation_tolerance must be finite and ≥ 0, got {violation_tolerance}"
            )
        if int(max_samples) < 10 or int(max_fit_samples) < 10:
            raise InvalidParameterError("max_samples and max_fit_samples must be at least 10")
        self.world = world
        self.dynamics = dynamics
        self.goal = goal
        self.conservative_bound = real(conservative_bound, "conservative_bound")
        self.max_samples = int(max_samples)
        self.alpha = float(alpha)
        self.sets = sets
        self.guarantee = guarantee
        self.min_improvement = float(min_improvement)
        self.violation_tolerance = float(violation_tolerance)
        self.max_fit_samples = int(max_fit_samples)
        self._template = estimator if estimator is not None else Estimator()
        prior = _core.Planner(
            world, dynamics, goal, disturbance_bound=self.conservative_bound, seed=seed,
            **planner_options,
        )
        self._bank = _core.Bank(prior, max_samples=self.max_samples,
                                violation_tolerance=self.violation_tolerance)
        self._games: list[Game] = [Game(self._bank, 0, "prior", prior)]
        self._position_dim = len(world.lower)
        self._x: list[NDArray[np.float64]] = []
        self._y: list[NDArray[np.float64]] = []
        self._fitted_on = 0
        self._estimator: Estimator | None = None
        self._unused: Estimator | None = None
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="safeplan-fit")
        self._fit: Future[Estimator] | None = None
        self._fit_error: BaseException | None = None
        self.events: list[dict[str, Any]] = []
        #: Control periods of the last :meth:`drive` at which the safety filter replaced the
        #: learned game's input (0 under ``"confidence"``).
        self.last_interventions = 0

    # -- inspection -------------------------------------------------------------------------

    @property
    def _active(self) -> Game:
        return self._games[self._bank.active]

    @property
    def bank(self) -> list[dict[str, Any]]:
        """The games, most conservative first, as dicts.

        Each has ``bound``, ``kind``, ``samples``, ``status``, ``converged``,
        ``falsified``, ``retired`` and ``active``.
        """
        records = self._bank.games
        order = sorted(range(len(records)),
                       key=lambda i: (records[i]["kind"] != "prior", -records[i]["bound"]))
        return [records[i] for i in order]

    @property
    def games(self) -> list[Game]:
        """The games in insertion order (0 is the prior game), each with its kind, bound,
        status and planner (:class:`Game`); the list is a copy."""
        return list(self._games)

    @property
    def active_bound(self) -> float:
        """The bound of the game in use."""
        return self._active.bound

    @property
    def active_planner(self) -> _core.Planner:
        """The planner of the game in use."""
        return self._active.planner

    @property
    def active_game(self) -> ActiveGame:
        """The game in use, read-only: kind, guarantee, bound and its disturbance set."""
        g = self._active
        return ActiveGame(kind=g.kind, guarantee=self.guarantee, bound=g.bound,
                          set=self._bank.game_set(g.index), samples=g.samples, index=g.index)

    def guaranteed_time(self, state: ArrayLike) -> float:
        """The time to goal the controller guarantees from ``state`` under its guarantee.

        What a run of :meth:`drive` from there would claim. Under ``"prior"``, the time of
        the prior game the switching rule uses there if it certifies the state, else of the
        prior game with the most samples that does; under ``"confidence"``, that of the game
        the switching rule would use there (or of the most conservative usable game
        certifying the state).

        Parameters
        ----------
        state : array_like, shape (state_dim,)

        Returns
        -------
        float
            Seconds; ``inf`` where no game certifies the state under the guarantee.

        Raises
        ------
        DimensionError
            A state of the wrong length.
        InvalidParameterError
            A state that is not finite.
        """
        return float(self._bank.guaranteed_time(real_array(state, "state"),
                                                self.guarantee))

    @property
    def estimator(self) -> Estimator | None:
        """The latest fitted estimator (``None`` before the first fit)."""
        return self._estimator

    @property
    def n_observations(self) -> int:
        """Disturbance samples collected so far."""
        return sum(len(y) for y in self._y)

    def data(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The collected disturbance samples ``(positions, disturbances)``.

        Returns
        -------
        positions : ndarray of shape (k, position_dim)
        disturbances : ndarray of shape (k, disturbance_dim)
        """
        if not self._x:
            return np.zeros((0, self._position_dim)), np.zeros((0, self.dynamics.disturbance_dim))
        return np.vstack(self._x), np.vstack(self._y)

    # -- observations -----------------------------------------------------------------------

    def observe(self, times: ArrayLike, states: ArrayLike, controls: ArrayLike) -> int:
        """Adds the residuals of a trajectory to the data; checks them against the bank.

        One residual per sampling interval (:func:`residuals` with ``method="flow"``:
        exact for a constant disturbance between samples). Every game whose set an
        observed residual leaves (by more than ``violation_tolerance``) is falsified; if
        it is the active one, the controller falls back at once to the tightest valid
        converged game (or the prior's).

        Parameters
        ----------
        times : array_like, shape (k,)
            Strictly increasing sample times, seconds.
        states : array_like, shape (k, state_dim)
            The measured states.
        controls : array_like, shape (k, control_dim)
            The control applied from each sample time on.

        Returns
        -------
        int
            The number of disturbance samples added.
        """
        if len(np.asarray(times)) < 2:
            return 0
        x, d = residuals(times, states, controls, self.dynamics, method="flow")
        positions = x[:, : self._position_dim]
        self._x.append(positions)
        self._y.append(d)
        for state, p, v in zip(x, positions, d):
            self._check(p, v, state)
        return len(d)

    def observe_rollout(self, rollout: _core.Rollout) -> int:
        """Adds the residuals of a :class:`Rollout` to the data (:meth:`observe` on it).

        Parameters
        ----------
        rollout : Rollout
            A closed-loop run, e.g. from :meth:`drive` or :meth:`Planner.rollout`.

        Returns
        -------
        int
            The number of disturbance samples added.
        """
        return self.observe(rollout.times, rollout.states, rollout.controls)

    def _check(self, position: NDArray[np.float64], d: NDArray[np.float64], state: Any) -> None:
        """Falsifies the games the observation ``d`` at ``position`` contradicts (the bank's
        rule, with its fallback to the tightest usable game that certifies ``state``)."""
        self.events.extend(self._bank.observe(real_array(state, "state"),
                                              position, d))

    # -- control ------------------------------------------------------------------------------

    def _select(self, state: NDArray[np.float64]) -> Game:
        """Switches down to the tightest converged valid game that covers the state."""
        self.events.extend(self._bank.select(state))
        return self._active

    def select(self, state: ArrayLike) -> float:
        """Applies the switching rule at ``state``; returns the bound of the game in use.

        The rule moves to the tightest converged, unfalsified game whose capture basin
        contains the state: the smallest bound; at equal bound (learned sets have the
        prior's bound beyond the data) a current game before a retired coarse plan (so a
        coarse plan in use gives way to its refined copy), then the smaller certified time
        at the state.

        Parameters
        ----------
        state : array_like, shape (state_dim,)

        Returns
        -------
        float
            The bound of the game in use after the rule.
        """
        return self._select(real_array(state, "state")).bound

    def control(self, state: ArrayLike) -> NDArray[np.float64]:
        """The robust control of the game in use at one state, after the switching rule.

        Parameters
        ----------
        state : array_like, shape (state_dim,)

        Returns
        -------
        ndarray of shape (control_dim,)
            The game's robust feedback (:meth:`Planner.control`); hold it for at most the
            game's step. Under ``"prior"``, a learned game's input passes the safety filter
            over the prior game with the most samples that certifies the state
            (:meth:`SafetyFilter.admissible`, held for half the prior's step): where its
            motion could leave what the prior certifies, the prior's input is returned. This
            keeps every call's successor certified by the prior; the time budget of a run (the
            prior's guaranteed time at its start) needs the run's clock: fly with
            :meth:`drive` for that.

        Raises
        ------
        NotFittedError
            Before the prior game has completed its first epoch.
        """
        x = real_array(state, "state")
        game = self._select(x)
        if game.samples == 0:
            raise NotFittedError("no game is solved yet: call advance() first")
        u = game.planner.control(x)
        if self.guarantee == "prior" and game.kind != "prior":
            priors = [self._games[i] for i, _ in self._bank.certifying(x, "prior")
                      if self._games[i].kind == "prior"]
            if priors:
                prior = max(priors, key=lambda g: g.samples).planner
                if not _core.SafetyFilter(prior).admissible(x, u):
                    u = prior.control(x)
        return u

    def certifying(self, state: ArrayLike) -> list[dict[str, Any]]:
        """The usable games that certify ``state`` (a finite time to goal there) under the
        controller's guarantee: under ``"prior"`` the prior games only.

        A game is usable when it has completed an epoch and is not falsified.

        Parameters
        ----------
        state : array_like, shape (state_dim,)

        Returns
        -------
        list of dict
            ``bound``, ``kind``, ``samples`` and ``time_to_goal`` of each, most
            conservative first; empty when no usable game certifies the state.

        Raises
        ------
        DimensionError
            A state of the wrong length.
        """
        x = real_array(state, "state")
        found = dict(self._bank.certifying(x, self.guarantee))
        out = []
        for g in sorted(self._games, key=lambda g: (g.kind != "prior", -g.bound)):
            if g.index in found:
                out.append({"bound": g.bound, "kind": g.kind, "samples": g.samples,
                            "time_to_goal": float(found[g.index])})
        return out

    def why_uncertified(self, state: ArrayLike) -> str | None:
        """Why no usable game certifies ``state``, or ``None`` if one does.

        Parameters
        ----------
        state : array_like, shape (state_dim,)

        Returns
        -------
        str or None
            A sentence naming the games tried and what to do.
        """
        x = real_array(state, "state")
        if self.certifying(x):
            return None
        solved = [g for g in self._games if g.samples > 0 and not g.falsified
                  and (self.guarantee == "confidence" or g.kind == "prior")]
        if not solved:
            return "no game is solved yet: call advance() first"
        if not bool(self.world.is_free(x[None, : self._position_dim])[0]):
            return f"the start {x.tolist()} is not free (in an obstacle or outside the world)"
        tried = ", ".join(f"{g.kind} game (bound {g.bound:.3g}, {g.samples} samples)"
                          for g in solved)
        most = max(g.samples for g in solved)
        hint = (f"refine with advance(until_certified=start) (more than {most} samples)"
                if most < self.max_samples else
                f"even at the full budget of {self.max_samples} samples; the start may lie "
                "outside the capture basin of the prior game (a larger max_samples can "
                "still certify states near the basin's edge)")
        which = ("prior game (the guarantee 'prior' rests on them alone)"
                 if self.guarantee == "prior" else "usable game")
        return (f"the start {x.tolist()} is outside the capture basin of every {which} "
                f"({tried}): {hint}")

    def drive(
        self, start: ArrayLike, disturbance: Any = None, *, allow_uncertified: bool = False,
        **timing: Any,
    ) -> _core.Rollout:
        """One closed-loop run under the controller's guarantee, with the switching and
        fallback rules applied online.

        The run starts only from a state that a usable game certifies under the
        guarantee (a finite ``time_to_goal``; under ``"prior"`` a prior game). At every
        control period the bank's pilot (in the native core) applies the switching
        rule, the game in use's feedback with the held-input rule of
        :meth:`Planner.rollout` (where the game certifies no input at a state, the last
        certified input is held until its step has elapsed) and, under ``"prior"``
        whenever the game in use is a learned one, the safety filter over the prior
        game (:class:`SafetyFilter`, with the prior's guaranteed time at the start as
        its budget). The residual of each sensor sample is checked as soon as the next
        one arrives (a residual outside the game in use's set falsifies it and the bank
        falls back); the run's residuals are added to the data at the end.

        Parameters
        ----------
        start : array_like, shape (state_dim,)
            A free start state inside the capture basin of a usable game.
        disturbance : None, UniformField, VortexField, GridField, Adversary or callable
            The true disturbance (see :func:`safeplan.simulate`).
        allow_uncertified : bool, default False
            Fly from an uncertified start anyway (the feedback of the game in use, a best
            effort, unfiltered); the result's :attr:`Rollout.certified` is ``False``.
        **timing
            ``dt_secs``, ``control_period_secs``, ``sensor_period_secs`` and
            ``max_time_secs`` as in :meth:`Planner.rollout`.

        Returns
        -------
        Rollout
            The run, with :attr:`Rollout.guarantee` the guarantee it flew under and
            :attr:`Rollout.certified_time` the time that guarantee claimed at the start
            (a reached run slower than it is a failed claim); its residuals have been
            added to the data. :attr:`last_interventions` counts the control periods at
            which the filter replaced the game's input.

        Raises
        ------
        UncertifiedStartError
            No usable game certifies ``start`` and ``allow_uncertified`` is false;
            the message says why (see :meth:`why_uncertified`) and how to refine.
        NotFittedError
            Before the prior game has completed its first epoch.
        """
        x0 = real_array(start, "start")
        if not any(g.samples for g in self._games):
            raise NotFittedError("no game is solved yet: call advance() first")
        reason = self.why_uncertified(x0)
        if reason is not None and not allow_uncertified:
            raise UncertifiedStartError(f"{reason}; pass allow_uncertified=True to fly it anyway")
        history: list[tuple[float, NDArray[np.float64], NDArray[np.float64]]] = []

        def check(t: float, x: NDArray[np.float64]) -> None:
            # The residual of the last control interval, exact for a constant disturbance
            # whatever the heading did meanwhile ("flow"; central differences across a change
            # of the turn rate err by about speed · Δω · Δt / 4 and falsified sound games).
            if history and t > history[-1][0]:
                t1, x1, u1 = history[-1]
                at, d = residuals([t1, t], [x1, x], [u1, u1], self.dynamics, method="flow")
                self._check(at[0, : self._position_dim], d[0], x)

        self.last_interventions = 0
        if reason is not None:
            self.events.append({"event": "uncertified_start", "start": x0.tolist(),
                                "reason": reason})
            hold = _core.HoldRule()
            guaranteed = math.inf

            def policy(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
                check(t, x)
                u = np.asarray(self.control(x), dtype=np.float64)
                game = self._active
                u = hold.apply(t, game.planner.time_to_goal(x), u, game.planner.control_steps(x),
                               game=game.index)
                history.append((t, x.copy(), u))
                return u
        else:
            self._select(x0)
            period = timing.get("control_period_secs")
            if period is None:
                period = 0.5 * float(self._active.planner.step_secs or 0.0)
            guaranteed = self._bank.start_run(x0, self.guarantee, period)
            self.events.extend(self._bank.run_events())
            timing = {**timing, "control_period_secs": period}

            def policy(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
                check(t, x)
                u, _ = self._bank.run_control(t, x)
                self.events.extend(self._bank.run_events())
                history.append((t, x.copy(), u))
                return u

        planner = self._active.planner
        run = _core.simulate(planner, x0, disturbance, controller=policy, **timing)
        if reason is None:
            self.last_interventions = int(self._bank.run_interventions)
        run = run._flown_under(self.guarantee, guaranteed)
        self.observe_rollout(run)
        return run

    # -- work ---------------------------------------------------------------------------------

    def advance(
        self, time_budget_secs: float | None = None, *, samples: int | None = None,
        until_certified: ArrayLike | None = None,
    ) -> dict[str, Any]:
        """Works on the bank, within a time budget, while the estimator refits.

        Starts a refit in the background when new data arrived since the last one,
        adds the game it certifies when it finishes, and solves the games (the newest
        unconverged first) until the budget is spent, or until every game has reached
        its target and no refit is running.

        Parameters
        ----------
        time_budget_secs : float, optional
            Wall-clock budget; ``None``: until there is nothing left to do.
        samples : int, optional
            Only plan the prior game to this many samples (at most ``max_samples``)
            and return: an early, coarse plan to act on at once. It is then used
            until a refined copy on the same samples, solved to ``max_samples`` by
            later calls, has converged; games added from data are always solved to
            ``max_samples`` (only converged games are switched to).
        until_certified : array_like of shape (state_dim,), optional
            A start to certify: grow the prior game (doubling its samples, up to
            ``samples`` or else ``max_samples``) only until a usable game certifies
            this state, then return. ``certified`` in the result says whether one
            does.

        Returns
        -------
        dict
            ``bank`` (as :attr:`bank`), ``active_bound``, ``fitting`` (whether a
            refit is still running) and, with ``until_certified``, ``certified``.
        """
        if time_budget_secs is None:
            deadline = math.inf
        else:
            budget = real(time_budget_secs, "time_budget_secs")
            if not (math.isfinite(budget) and budget >= 0):
                raise InvalidParameterError(
                    f"time_budget_secs must be finite and ≥ 0, got {time_budget_secs}"
                )
            deadline = time.monotonic() + budget
        prior_target = self.max_samples if samples is None else min(int(samples), self.max_samples)
        if prior_target < 1:
            raise InvalidParameterError(f"samples must be positive, got {samples}")
        self._harvest()
        self._try_add()
        if self._fit is None and self.n_observations > self._fitted_on:
            self._start_fit()
        prior = self._games[0]
        if until_certified is not None:
            return self._refine_until(real_array(until_certified, "until_certified"),
                                      prior_target, deadline)
        if samples is not None:
            # Only the first plan, coarse, to act on at once.
            if prior.samples < prior_target and not prior.retired:
                self._solve(prior, prior_target, deadline)
            return {"bank": self.bank, "active_bound": self.active_bound,
                    "fitting": self._fit is not None}
        if prior.samples == 0:
            self._solve(prior, self.max_samples, deadline)
        if prior is self._active and not prior.converged(self.max_samples) and not any(
            g.kind == "prior" and g is not prior for g in self._games
        ):
            # The coarse plan in use is never solved further (control reads it meanwhile):
            # a refined copy on the same samples takes over once converged.
            self._bank.retire(prior.index)
            self._add("prior", prior.planner.derive(disturbance_bound=prior.bound))
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            todo = [
                g for g in self._games
                if g is not self._active and not g.falsified and not g.retired
                and not g.converged(self.max_samples)
            ]
            if todo:
                game = min(todo, key=lambda g: (g.bound, -g.samples))
                self._solve(game, self.max_samples, min(deadline, time.monotonic() + 0.5))
                self._try_add()
            elif self._fit is not None:
                try:
                    self._fit.result(timeout=None if math.isinf(remaining) else remaining)
                except Exception:  # noqa: BLE001, S110 - recorded by _harvest
                    pass
            else:
                break
            self._harvest()
        return {"bank": self.bank, "active_bound": self.active_bound,
                "fitting": self._fit is not None}

    def _refine_until(
        self, start: NDArray[np.float64], cap: int, deadline: float
    ) -> dict[str, Any]:
        """Grows the prior game in use, doubling its samples up to ``cap``, until a usable
        game certifies ``start`` or the deadline passes."""
        game = next((g for g in self._games if g.kind == "prior" and not g.retired),
                    self._games[0])
        while not self.certifying(start) and time.monotonic() < deadline:
            if game.samples >= cap:
                break
            target = cap if game.samples == 0 else min(cap, 2 * game.samples)
            if game.samples == 0:
                target = min(cap, 1000)
            self._solve(game, target, deadline)
            if game.samples < target and game.status not in ("converged", "unreachable"):
                break  # out of time
        certified = bool(self.certifying(start))
        self.events.append({"event": "refined", "samples": game.samples, "certified": certified})
        return {"bank": self.bank, "active_bound": self.active_bound,
                "fitting": self._fit is not None, "certified": certified}

    def _solve(self, game: Game, target: int, deadline: float) -> None:
        """Solves ``game`` towards ``target`` samples until ``deadline`` (monotonic)."""
        budget = None if math.isinf(deadline) else max(0.0, deadline - time.monotonic())
        report = game.planner.solve(max_samples=target, time_limit_secs=budget)
        self._bank.solved(game.index, report.status, report.samples)

    def _add(self, kind: str, planner: _core.Planner,
             boxes: _core.DisturbanceBoxes | None = None) -> Game:
        """Adds a game to the bank (which refuses a set looser than the prior)."""
        index = self._bank.add(kind, planner)
        game = Game(self._bank, index, kind, planner, boxes)
        self._games.append(game)
        return game

    def _start_fit(self) -> None:
        x, y = self.data()
        if len(x) > self.max_fit_samples:
            keep = np.linspace(0, len(x) - 1, self.max_fit_samples).round().astype(int)
            x, y = x[keep], y[keep]
        self._fitted_on = self.n_observations
        params = self._template.get_params()
        self._fit = self._executor.submit(lambda: Estimator(**params).fit(x, y))

    def _harvest(self) -> None:
        """Takes a finished fit and adds the game it certifies."""
        if self._fit is None or not self._fit.done():
            return
        future, self._fit = self._fit, None
        try:
            est = future.result()
        except Exception as err:  # a failed fit leaves the bank as it is
            self._fit_error = err
            self.events.append({"event": "fit_failed", "error": str(err)})
            return
        self._estimator = est
        self._unused = est
        self._try_add()

    def _try_add(self) -> None:
        """Adds the game of the latest unused fit, unless a learned game is still solving."""
        if self._unused is None:
            return
        if any(g.kind != "prior" and not g.falsified and not g.converged(self.max_samples)
               for g in self._games):
            return  # one learned game in progress at a time; it will use the latest fit
        est, self._unused = self._unused, None
        self._add_game(est)

    def _add_game(self, est: Estimator) -> None:
        valid = [g for g in self._games if not g.falsified]
        lo = np.asarray(self.world.lower)
        hi = np.asarray(self.world.upper)
        x, _ = self.data()
        R = self.conservative_bound
        if self.sets == "ball":
            # The paper's bound: the sup over the visited states, where the band holds.
            r = est.disturbance_bound(x[:: max(1, len(x) // 2000)], R, self.alpha)
            tightest = min(g.bound for g in valid)
            if r >= tightest * (1 - self.min_improvement):
                return
            parent = min((g for g in valid if g.bound >= r and g.boxes is None),
                         key=lambda g: (g.bound, -g.samples))
            planner = parent.planner.derive(disturbance_bound=r)
            self._add("ball", planner)
        else:
            # The learned set: box ∩ prior ball where data cover, the prior ball elsewhere.
            grid = set_grid(lo, hi, est.coverage_radius())
            axes = [np.linspace(a, b, grid) for a, b in zip(lo, hi)]
            nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lo))
            _, _, covered = est.disturbance_boxes(nodes, R, self.alpha)
            if not covered.any():
                return
            boxes = est.disturbance_field(lo, hi, (grid,) * len(lo), R, self.alpha)
            base = max((g for g in valid if g.kind == "prior"), key=lambda g: g.samples)
            self._add("boxes", base.planner.derive(disturbance=boxes), boxes)
        self.events.append({"event": "added", "bound": self._games[-1].bound,
                            "kind": self._games[-1].kind})

    def close(self) -> None:
        """Stops the estimator's thread (after a running fit)."""
        self._executor.shutdown(wait=True)

    def __getstate__(self) -> dict[str, Any]:
        """Pickle support: the games (planners as solved), the bank's records, the data, the
        fits and the events. A fit still running is waited for and kept (the next
        :meth:`advance` adds its game, as it would have); the estimator's thread is not pickled
        (a new one starts on load), nor a run in progress.
        """
        state = self.__dict__.copy()
        del state["_executor"]
        if self._fit is not None:
            try:
                est = self._fit.result()
            except Exception as err:  # as _harvest: a failed fit is recorded, the bank unchanged
                state["_fit_error"] = err
                state["events"] = [*self.events, {"event": "fit_failed", "error": str(err)}]
            else:
                state["_estimator"] = state["_unused"] = est
            state["_fit"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="safeplan-fit")

    def __enter__(self) -> AnytimeController:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        bounds = ", ".join(f"{g['bound']:.3g}" + ("*" if g["active"] else "") for g in self.bank)
        return f"AnytimeController(bank=[{bounds}], observations={self.n_observations})"
