"""Your own robot: control-affine dynamics from vectorised NumPy functions.

:func:`control_affine` evaluates ``f``, ``G`` (and ``E`` if it is a function) in one batch
on a regular grid over the state box and returns a :class:`~safeplan.ControlAffineDynamics`,
the table the native planner steps (multilinear interpolation, the midpoint rule). Before
returning it checks the table against the functions on random states: the interpolant must
stay within ``tolerance`` of them (else: more nodes), and the declared ``max_speed`` and
``lipschitz`` must hold for the functions (else: the declared constant is wrong). The
certificate is then about the interpolant, which differs from the functions by at most the
measured error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._real import real, real_array
from .exceptions import DimensionError, InvalidParameterError

__all__ = ["control_affine"]

#: Random states at which the table is checked against the functions.
CHECK_STATES = 4000


def control_affine(
    f: Callable[[NDArray[np.float64]], ArrayLike],
    G: Callable[[NDArray[np.float64]], ArrayLike],
    E: ArrayLike | Callable[[NDArray[np.float64]], ArrayLike],
    control_set: Any,
    state_lower: ArrayLike,
    state_upper: ArrayLike,
    nodes: int | Sequence[int],
    *,
    position_dim: int = 2,
    angles: Sequence[int] = (),
    max_speed: float | None = None,
    lipschitz: float | None = None,
    tolerance: float = 1e-3,
    seed: int = 0,
) -> _core.ControlAffineDynamics:
    """Control-affine dynamics ``x' = f(x) + G(x) u + E d`` from NumPy functions.

    Parameters
    ----------
    f : callable
        ``f(X) -> (k, n)`` for states ``X`` of shape ``(k, n)``, vectorised: it is called
        with every grid node at once and with the check states, never one state at a time.
    G : callable
        ``G(X) -> (k, n, m)``, vectorised likewise.
    E : array_like of shape (n, p), or callable
        How the disturbance enters: a constant matrix, or ``E(X) -> (k, n, p)``, vectorised
        like ``f``, tabulated on the same grid (residuals then need ``method="flow"``, the
        one :class:`AnytimeController` uses).
    control_set : Ball or Box
        The controls, of dimension ``m``.
    state_lower, state_upper : array_like, shape (n,)
        The box the table covers: its positions must cover the world's box; its other
        coordinates are the planner's state box (a speed bound, say). An angle's box is
        ``[-pi, pi]``.
    nodes : int or sequence of int
        Grid nodes per coordinate (at least 2 each). Coordinates on which ``f`` and ``G``
        are affine need 2.
    position_dim : int, default 2
        The first ``position_dim`` coordinates are the position (the world's dimension).
    angles : sequence of int, default ()
        Coordinates that are angles, wrapped into ``[-pi, pi)``.
    max_speed, lipschitz : float, optional
        Declared bounds on ``|f(x) + G(x) u|`` and on its Lipschitz constant in ``x`` over
        the box and the controls. Checked against the functions at random states and
        pairs (and against the table); the planner uses the larger of the declared and
        the table's own.
    tolerance : float, default 1e-3
        Largest allowed ``|f_table + G_table u - f - G u|`` at the check states, relative to
        the table's ``max_speed``.
    seed : int, default 0
        Seeds the check states.

    Returns
    -------
    ControlAffineDynamics

    Raises
    ------
    DimensionError
        ``f`` or ``G`` returns an array of the wrong shape, or the arguments' shapes do not
        agree.
    InvalidParameterError
        Non-finite values from the functions, bad parameters, a table farther than
        ``tolerance`` from the functions (the message names the state and suggests more
        nodes), or a declared constant that the functions exceed (the message names a
        witness).

    Examples
    --------
    A unicycle written as control-affine dynamics:

    >>> import numpy as np
    >>> import safeplan as sp
    >>> def f(X):
    ...     return np.stack([np.cos(X[:, 2]), np.sin(X[:, 2]), 0 * X[:, 2]], axis=1)
    >>> def G(X):
    ...     out = np.zeros((len(X), 3, 1)); out[:, 2, 0] = 1.0; return out
    >>> car = sp.control_affine(f, G, E=np.eye(3)[:, :2], control_set=sp.Box([-2.0], [2.0]),
    ...                         state_lower=[0, 0, -np.pi], state_upper=[1, 1, np.pi],
    ...                         nodes=[2, 2, 257], angles=[2])
    >>> car.rate([[0.5, 0.5, 0.0]], [[1.0]])
    array([[1., 0., 1.]])
    """
    lower = real_array(state_lower, "state_lower").ravel()
    upper = real_array(state_upper, "state_upper").ravel()
    n = len(lower)
    if len(upper) != n:
        raise DimensionError(f"state_upper must have {n} values like state_lower, got {len(upper)}")
    counts = [int(nodes)] * n if isinstance(nodes, (int, np.integer)) else [int(k) for k in nodes]
    if len(counts) != n:
        raise DimensionError(f"nodes must be one int or {n} ints, got {len(counts)}")
    if any(k < 2 for k in counts):
        raise InvalidParameterError(f"nodes must be at least 2 per coordinate, got {counts}")
    if math.prod(counts) > 4_000_000:
        raise InvalidParameterError(f"nodes {counts} make {math.prod(counts)} grid nodes; "
                                    "at most 4 000 000")
    tol = real(tolerance, "tolerance")
    if not (math.isfinite(tol) and tol > 0):
        raise InvalidParameterError(f"tolerance must be finite and > 0, got {tolerance}")
    axes = [np.linspace(a, b, k) for a, b, k in zip(lower, upper, counts)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n)
    fv, gv = _evaluate(f, G, grid, n)
    m = gv.shape[2]
    e_table: Any = E
    if callable(E):
        ev = _evaluate_e(E, grid, n)
        e_table = ev.reshape(*counts, n, ev.shape[2])
    dyn = _core.ControlAffineDynamics(
        position_dim, lower, upper, fv.reshape(*counts, n), gv.reshape(*counts, n, m), e_table,
        control_set, angles=list(angles), max_speed=max_speed, lipschitz=lipschitz)
    rng = np.random.default_rng(seed)
    states = lower + rng.uniform(size=(CHECK_STATES, n)) * (upper - lower)
    _check_table(dyn, f, G, states, tol)
    if callable(E):
        _check_e(dyn, E, states, tol)
    _check_declared(dyn, f, G, states, max_speed, lipschitz, rng)
    return dyn


def _evaluate(f: Callable, G: Callable, X: NDArray[np.float64], n: int
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``f(X)`` and ``G(X)``, shapes and values checked."""
    fv = np.asarray(f(X), dtype=np.float64)
    if fv.shape != (len(X), n):
        raise DimensionError(f"f must return shape ({len(X)}, {n}) for {len(X)} states, "
                             f"got {fv.shape}")
    gv = np.asarray(G(X), dtype=np.float64)
    if gv.ndim != 3 or gv.shape[:2] != (len(X), n):
        raise DimensionError(f"G must return shape ({len(X)}, {n}, m) for {len(X)} states, "
                             f"got {gv.shape}")
    for name, v in (("f", fv), ("G", gv)):
        if not np.all(np.isfinite(v)):
            bad = np.argwhere(~np.isfinite(v.reshape(len(X), -1)))[0, 0]
            raise InvalidParameterError(f"{name} is not finite at the state {X[bad].tolist()}")
    return fv, gv


def _evaluate_e(E: Callable, X: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """``E(X)``, shape and values checked."""
    ev = np.asarray(E(X), dtype=np.float64)
    if ev.ndim != 3 or ev.shape[:2] != (len(X), n):
        raise DimensionError(f"E must return shape ({len(X)}, {n}, p) for {len(X)} states, "
                             f"got {ev.shape}")
    if not np.all(np.isfinite(ev)):
        bad = np.argwhere(~np.isfinite(ev.reshape(len(X), -1)))[0, 0]
        raise InvalidParameterError(f"E is not finite at the state {X[bad].tolist()}")
    return ev


def _check_e(dyn: _core.ControlAffineDynamics, E: Callable, X: NDArray[np.float64],
             tol: float) -> None:
    """The table of ``E`` against the function: column ``j`` is the rate of the unit
    disturbance ``e_j`` less the rate without disturbance."""
    n, m, p = dyn.state_dim, dyn.control_dim, dyn.disturbance_dim
    truth = _evaluate_e(E, X, n)
    zero_u, zero_d = np.zeros((len(X), m)), np.zeros((len(X), p))
    base = dyn.rate(X, zero_u, zero_d)
    table = np.stack([dyn.rate(X, zero_u, np.tile(np.eye(p)[j], (len(X), 1))) - base
                      for j in range(p)], axis=2)
    err = np.linalg.norm((table - truth).reshape(len(X), -1), axis=1)
    scale = max(float(np.abs(truth).max()), 1e-300)
    worst = int(np.argmax(err))
    if err[worst] > tol * scale:
        raise InvalidParameterError(
            f"the table of {dyn.nodes} nodes is {err[worst]:.3g} from E at the state "
            f"{X[worst].tolist()}, above tolerance {tol:g} x max |E| {scale:.4g}: give more "
            "nodes on the coordinates along which E curves")


def _vertices(dyn: _core.ControlAffineDynamics) -> NDArray[np.float64]:
    """Controls at which the rates are compared: a box's vertices, or a ball's centre and
    the ends of its axes."""
    cs = dyn.control_set
    m = dyn.control_dim
    if isinstance(cs, _core.Box):
        lo, hi = np.asarray(cs.lower), np.asarray(cs.upper)
        corners = np.array(np.meshgrid(*[[0, 1]] * m, indexing="ij")).reshape(m, -1).T
        return lo + corners * (hi - lo)
    c = np.asarray(cs.center)
    r = float(cs.radius)
    return np.vstack([c, c + r * np.eye(m), c - r * np.eye(m)])


def _rates(f: Callable, G: Callable, X: NDArray[np.float64], U: NDArray[np.float64],
           n: int) -> NDArray[np.float64]:
    """``f(x) + G(x) u`` for every state and every control: shape ``(len(U), len(X), n)``."""
    fv, gv = _evaluate(f, G, X, n)
    return fv[None] + np.einsum("knm,jm->jkn", gv, U)


def _check_table(dyn: _core.ControlAffineDynamics, f: Callable, G: Callable,
                 X: NDArray[np.float64], tol: float) -> None:
    n = dyn.state_dim
    U = _vertices(dyn)
    truth = _rates(f, G, X, U, n)
    table = np.stack([dyn.rate(X, np.tile(u, (len(X), 1))) for u in U])
    err = np.linalg.norm(table - truth, axis=2)
    scale = max(float(dyn.constants["max_speed"]), 1e-300)
    worst = np.unravel_index(np.argmax(err), err.shape)
    if err[worst] > tol * scale:
        raise InvalidParameterError(
            f"the table of {dyn.nodes} nodes is {err[worst]:.3g} from f + G u at the state "
            f"{X[worst[1]].tolist()} (control {U[worst[0]].tolist()}), above tolerance "
            f"{tol:g} x max_speed {scale:.4g}: give more nodes on the coordinates along which "
            "f or G curve")


def _check_declared(dyn: _core.ControlAffineDynamics, f: Callable, G: Callable,
                    X: NDArray[np.float64], max_speed: float | None, lipschitz: float | None,
                    rng: np.random.Generator) -> None:
    if max_speed is None and lipschitz is None:
        return
    n = dyn.state_dim
    U = _vertices(dyn)
    rates = _rates(f, G, X, U, n)
    if max_speed is not None:
        speeds = np.linalg.norm(rates, axis=2)
        j, k = np.unravel_index(np.argmax(speeds), speeds.shape)
        if speeds[j, k] > float(max_speed) * (1 + 1e-9):
            raise InvalidParameterError(
                f"max_speed {max_speed:g} is wrong: |f + G u| = {speeds[j, k]:.6g} at the state "
                f"{X[k].tolist()} with the control {U[j].tolist()}")
    if lipschitz is not None:
        lower, upper = dyn.state_box
        step = 1e-3 * (upper - lower) * rng.uniform(-1, 1, size=X.shape)
        Y = np.clip(X + step, lower, upper)
        moved = np.linalg.norm(Y - X, axis=1)
        keep = moved > 0
        slopes = (np.linalg.norm(_rates(f, G, Y[keep], U, n) - rates[:, keep], axis=2)
                  / moved[keep])
        j, k = np.unravel_index(np.argmax(slopes), slopes.shape)
        if slopes[j, k] > float(lipschitz) * (1 + 1e-6):
            raise InvalidParameterError(
                f"lipschitz {lipschitz:g} is wrong: |Δ(f + G u)| / |Δx| = {slopes[j, k]:.6g} near "
                f"the state {X[keep][k].tolist()} with the control {U[j].tolist()}")
