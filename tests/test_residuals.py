"""Disturbance samples from trajectories (``safeplan.residuals``)."""

import numpy as np
import pytest

import safeplan as sp
from checks import raises_documented

D = np.array([0.12, -0.07])


def zero_order_hold(times, x0, controls, d):
    """Exact single-integrator states under piecewise-constant controls and a constant d."""
    x = [np.asarray(x0, dtype=float)]
    for k in range(len(times) - 1):
        x.append(x[-1] + (controls[k] + d) * (times[k + 1] - times[k]))
    return np.array(x)


@pytest.fixture
def uneven():
    rng = np.random.default_rng(0)
    times = np.cumsum(rng.uniform(0.01, 0.05, 40))
    controls = rng.uniform(-1, 1, (40, 2))
    return times, zero_order_hold(times, [0.2, 0.3], controls, D), controls


def test_exact_for_held_controls_and_uneven_steps(uneven):
    times, states, controls = uneven
    dyn = sp.SingleIntegrator(dim=2, max_speed=1.0)
    x, y = sp.residuals(times, states, controls, dyn)
    assert x.shape == (38, 2) and y.shape == (38, 2)
    assert np.array_equal(x, states[1:-1])
    assert np.abs(y - D).max() < 1e-12
    # One-sided differences at the ends are exact here too (the motion is linear per interval).
    x2, y2 = sp.residuals(times, states, controls, dyn, ends="one_sided")
    assert x2.shape == (40, 2) and np.abs(y2 - D).max() < 1e-12


def test_single_integrator_rollout_recovers_a_uniform_field(default_world, default_goal):
    planner = sp.Planner(default_world, sp.SingleIntegrator(dim=2, max_speed=1.0), default_goal,
                         disturbance_bound=0.3, seed=0)
    planner.solve(max_samples=2000)
    run = planner.rollout([0.1, 0.1], sp.UniformField(D))
    x, y = sp.residuals(run.times, run.states, run.controls, planner.dynamics)
    assert len(x) > 10
    assert np.abs(y - D).max() < 1e-9


@pytest.mark.parametrize(
    "dynamics",
    [sp.Unicycle(speed=0.5, max_turn_rate=2.0), sp.DoubleIntegrator(dim=2, max_accel=1.0)],
    ids=["unicycle", "double_integrator"],
)
def test_higher_order_dynamics_recover_the_disturbance(dynamics):
    """Integrate finely with RK4, sample at 20 Hz; the residuals estimate d to O(Δt²)."""
    fine, every = 0.001, 50
    rng = np.random.default_rng(1)
    x = np.array([0.2, 0.2, 3.0]) if dynamics.state_dim == 3 else np.array([0.2, 0.2, 0.3, 0.0])
    states, controls, times = [], [], []
    for k in range(40):
        u = rng.uniform(-1, 1, (1, dynamics.control_dim))
        states.append(x.copy())
        controls.append(u[0])
        times.append(k * fine * every)
        for _ in range(every):
            def f(s, u=u):
                return dynamics.rate(s[None], u, D[None])[0]

            k1 = f(x)
            k2 = f(x + 0.5 * fine * k1)
            k3 = f(x + 0.5 * fine * k2)
            k4 = f(x + fine * k3)
            x = x + fine / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    states = np.array(states)
    if dynamics.state_dim == 3:
        states[:, 2] = (states[:, 2] + np.pi) % (2 * np.pi) - np.pi  # as a sensor reports it
    _, y = sp.residuals(times, states, np.array(controls), dynamics)
    assert y.shape == (38, 2)
    # Measured: 0.011 (unicycle: θ(t) has a kink where the turn rate changes, so the central
    # difference of cos θ is first order there, ≈ speed·Δω·Δt/4), 2e-14 (double integrator).
    assert np.abs(y - D).max() < (0.02 if dynamics.state_dim == 3 else 1e-9)
    # The flow residual integrates the known dynamics over each interval: no kink error.
    # Measured: 2e-13 (unicycle), 4e-14 (double integrator).
    at, flow = sp.residuals(times, states, np.array(controls), dynamics, method="flow")
    assert flow.shape == (39, 2) and at.shape == (39, dynamics.state_dim)
    assert np.abs(flow - D).max() < 1e-10
    # Placed halfway along each interval's motion, in the sensor's range of headings.
    np.testing.assert_allclose(at[:, :2], 0.5 * (states[:-1, :2] + states[1:, :2]), atol=0.02)
    if dynamics.state_dim == 3:
        assert np.all(np.abs(at[:, 2]) <= np.pi)


@pytest.mark.parametrize(
    ("mutate", "cls", "fragment"),
    [
        (lambda t, x, u: (np.r_[t[:5], t[4], t[6:]], x, u), sp.InvalidParameterError,
         "strictly increasing"),
        (lambda t, x, u: (t[::-1], x, u), sp.InvalidParameterError, "strictly increasing"),
        (lambda t, x, u: (t, x[:-1], u), sp.DimensionError, "states must have shape"),
        (lambda t, x, u: (t, x, u[:, :1]), sp.DimensionError, "controls must have shape"),
        (lambda t, x, u: (t[:2], x[:2], u[:2]), sp.DimensionError, "at least 3"),
        (lambda t, x, u: (t, np.where(x > 0.5, np.nan, x), u), sp.InvalidParameterError, "finite"),
        (lambda t, x, u: (t, x + 0j, u), sp.InvalidParameterError, "states must hold real numbers"),
    ],
)
def test_bad_trajectories(uneven, mutate, cls, fragment):
    t, x, u = mutate(*uneven)
    dyn = sp.SingleIntegrator(dim=2, max_speed=1.0)
    raises_documented(lambda: sp.residuals(t, x, u, dyn), cls, fragment)


def test_unknown_ends_option(uneven):
    dyn = sp.SingleIntegrator(dim=2, max_speed=1.0)
    raises_documented(lambda: sp.residuals(*uneven, dyn, ends="both"), sp.InvalidParameterError,
                      "ends")
