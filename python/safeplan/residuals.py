"""Disturbance samples from measured trajectories: ``ẋ_numerical − g(x, u)``."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._real import real_array
from .exceptions import DimensionError, InvalidParameterError

__all__ = ["residuals"]


def residuals(
    times: ArrayLike,
    states: ArrayLike,
    controls: ArrayLike,
    dynamics: Any,
    *,
    ends: str = "drop",
    method: str = "central",
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Samples of the unknown disturbance along a trajectory.

    ``method="central"`` (the default): at each interior sample ``i`` the derivative
    is the second-order central difference for uneven steps (``h₋ = t_i − t_{i−1}``,
    ``h₊ = t_{i+1} − t_i``)::

        ẋ_i ≈ (h₋² x_{i+1} − h₊² x_{i−1} + (h₊² − h₋²) x_i) / (h₋ h₊ (h₋ + h₊)),

    and the known part is ``g(x_i, ·)`` averaged over the two control intervals
    with the same weights the difference gives them, ``(h₊ g(x_i, u_{i−1}) +
    h₋ g(x_i, u_i)) / (h₋ + h₊)`` (``controls[i]`` is held from ``times[i]``
    on, as :class:`safeplan.Rollout` records it). For the single integrator with
    a constant disturbance this is exact. The residual is mapped to disturbance
    coordinates by least squares through the dynamics' ``E`` (the identity for
    the single integrator).

    Where ``g`` depends on the state and the control changes at ``t_i`` (the
    unicycle's heading turns at a new rate), the state has a kink there and the
    difference is only first order: error about ``speed · Δω · Δt / 4``.

    ``method="flow"``: one sample per interval ``[t_i, t_{i+1}]``, the constant
    disturbance under which the known dynamics, integrated from ``x_i`` with the
    held control ``u_i`` (RK4), arrive at ``x_{i+1}`` (least squares through the
    flow's sensitivity to ``d``, exact for the built-in dynamics, whose flows are
    affine in a constant ``d``), placed at the state halfway along that motion. It
    is exact for a constant disturbance whatever the control does between samples
    (no kink error), and is what :class:`AnytimeController` learns from and checks
    its games with; ``ends`` does not apply.

    Measurement noise of size ``s`` in the states becomes noise of size about
    ``s / Δt`` in the residuals: sample more coarsely, or smooth the states,
    before differencing noisy measurements.

    Parameters
    ----------
    times : array_like, shape (k,)
        Strictly increasing sample times, seconds (steps may be uneven).
    states : array_like, shape (k, state_dim)
        Measured states.
    controls : array_like, shape (k, control_dim)
        The control applied from each sample time on (the last row is unused).
    dynamics : SingleIntegrator, LinearDynamics, Unicycle or DoubleIntegrator
        The known dynamics ``g``.
    ends : {"drop", "one_sided"}, default "drop"
        ``"drop"``: the first and last samples, which have no central difference,
        are left out (``k − 2`` rows). ``"one_sided"``: they get first-order
        one-sided differences with the control of their interval (``k`` rows, less
        accurate at the two ends).
    method : {"central", "flow"}, default "central"
        As described above.

    Returns
    -------
    X : ndarray of shape (k − 2, state_dim), (k, state_dim) or (k − 1, state_dim)
        The states at which the disturbance was sampled (``"flow"``: ``k − 1`` rows).
    Y : ndarray of shape (k − 2, disturbance_dim), (k, disturbance_dim) or (k − 1, disturbance_dim)
        The disturbance samples.

    Raises
    ------
    DimensionError
        Mismatched lengths or widths, or fewer than 3 samples.
    InvalidParameterError
        NaN or infinite values, times that are not strictly increasing (repeated
        times included: drop duplicated sensor readings first), an unknown
        ``ends``, or ``method="central"`` for dynamics whose ``E`` depends on the state.
    """
    if ends not in ("drop", "one_sided"):
        raise InvalidParameterError(f"ends must be 'drop' or 'one_sided', got {ends!r}")
    if method not in ("central", "flow"):
        raise InvalidParameterError(f"method must be 'central' or 'flow', got {method!r}")
    t = real_array(times, "times")
    x = real_array(states, "states")
    u = real_array(controls, "controls")
    n_state, n_control = int(dynamics.state_dim), int(dynamics.control_dim)
    if t.ndim != 1:
        raise DimensionError(f"times must have shape (k,), got {t.shape}")
    k = t.shape[0]
    if x.shape != (k, n_state):
        raise DimensionError(f"states must have shape ({k}, {n_state}), got {x.shape}")
    if u.shape != (k, n_control):
        raise DimensionError(f"controls must have shape ({k}, {n_control}), got {u.shape}")
    if k < (3 if method == "central" else 2):
        need = "3 samples are needed for central differences" if method == "central" else (
            "2 samples are needed")
        raise DimensionError(f"at least {need}, got {k}")
    for name, a in (("times", t), ("states", x), ("controls", u)):
        if not np.isfinite(a).all():
            raise InvalidParameterError(f"{name} must be finite")
    periodic = [i for i, period in enumerate(dynamics.periods) if period is not None]
    if periodic:
        x = x.copy()
        for i in periodic:  # a periodic coordinate (the heading) is differenced unwrapped
            x[:, i] = np.unwrap(x[:, i], period=dynamics.periods[i])
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0))
        raise InvalidParameterError(
            f"times must be strictly increasing; times[{i + 1}] = {t[i + 1]} follows "
            f"times[{i}] = {t[i]} (drop repeated sensor readings first)"
        )
    if method == "flow":
        return _flow_residuals(steps, x, u, dynamics, periodic)
    if getattr(dynamics, "disturbance_varies", False):
        raise InvalidParameterError(
            "E depends on the state in these dynamics: use method='flow' (central differences "
            "divide by one E)")
    hm, hp = steps[:-1, None], steps[1:, None]
    xdot = (hm**2 * x[2:] - hp**2 * x[:-2] + (hp**2 - hm**2) * x[1:-1]) / (hm * hp * (hm + hp))
    xi = x[1:-1]
    g = (hp * dynamics.rate(xi, u[:-2]) + hm * dynamics.rate(xi, u[1:-1])) / (hm + hp)
    r = xdot - g
    if ends == "one_sided":
        first = (x[1] - x[0]) / steps[0] - dynamics.rate(x[:1], u[:1])[0]
        last = (x[-1] - x[-2]) / steps[-1] - dynamics.rate(x[-1:], u[-2:-1])[0]
        r = np.vstack([first, r, last])
        xi = x
    e = np.asarray(dynamics.disturbance_matrix)
    d, *_ = np.linalg.lstsq(e, r.T, rcond=None)
    return xi.copy(), np.ascontiguousarray(d.T)


def _flow_residuals(steps: NDArray[np.float64], x: NDArray[np.float64], u: NDArray[np.float64],
                    dynamics: Any, periodic: list[int],
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The ``method="flow"`` samples: one per interval (``x`` unwrapped), by the native
    dynamics (RK4 with the held control and a constant disturbance, least squares through
    the flow's sensitivity to it)."""
    middle, d = dynamics._flow_residuals(x[:-1], u[:-1], x[1:], steps)
    for i in periodic:  # back into the range the sensor reports, [-P/2, P/2)
        period = dynamics.periods[i]
        middle[:, i] = (middle[:, i] + 0.5 * period) % period - 0.5 * period
    return middle, np.ascontiguousarray(d)
