"""Closed-loop simulation (``sp.simulate``) and Monte Carlo evaluation (``sp.monte_carlo``)."""

import math
import pickle

import numpy as np
import pytest

import safeplan as sp
from checks import raises_documented

FIELD = sp.VortexField(center=[0.5, 0.5], strength=0.2, core_radius=0.1)


@pytest.fixture(scope="module")
def planner():
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    p = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0),
                   sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=0.3, seed=0)
    p.solve(max_samples=4000)
    return p


def test_python_controller_and_field_match_the_native_path(planner):
    native = sp.simulate(planner, [0.1, 0.1], FIELD)
    calls = []
    hold = sp.HoldRule()

    def controller(t, x):
        calls.append(t)
        return hold.apply(t, planner.time_to_goal(x), planner.control(x), planner.step_secs)

    def field(t, position):
        return FIELD(position[None])[0]

    slow = sp.simulate(controller, [0.1, 0.1], field, planner=planner)
    assert native.reached and slow.reached and not slow.collided
    assert slow.time_to_goal == pytest.approx(native.time_to_goal, abs=1e-12)
    assert np.allclose(slow.states, native.states, atol=1e-12)
    # One call per control period, at the control times.
    h = planner.step_secs / 2
    assert np.allclose(np.diff(calls), h)


def test_rollout_reports_trajectory_and_outcome(planner):
    run = sp.simulate(planner, [0.1, 0.1], FIELD, control_period_secs=0.02,
                      sensor_period_secs=0.04, dt_secs=0.002)
    assert run.reached and not run.collided and not run.exited
    assert np.allclose(np.diff(run.times[:-1]), 0.04)
    assert run.states.shape == (len(run.times), 2)
    assert 0 < run.min_clearance < 0.1
    assert np.isclose(np.linalg.norm(run.states[-1] - [0.8, 0.8]), 0.1, atol=1e-9)


@pytest.mark.parametrize("fraction", [0.25, 0.3, 0.5, 1.0, 1.5, 2.0])
def test_records_never_straddle_a_control_update(planner, fraction):
    # Residuals of a record assume one held control per interval: a sensor period of 0.3
    # control periods once recorded intervals across updates, off by up to 0.26 here.
    current = sp.UniformField([0.2, -0.1])
    period = planner.step_secs / 2
    run = planner.rollout([0.1, 0.1], current, sensor_period_secs=fraction * period)
    assert run.reached
    steps = np.diff(run.times[:-1]) / period
    if fraction < 1:
        assert np.allclose(1 / steps, np.round(1 / steps)), steps[:4]
    else:
        assert np.allclose(steps, np.round(steps)), steps[:4]
    x, d = sp.residuals(run.times, run.states, run.controls, planner.dynamics, method="flow")
    if fraction <= 1:
        assert np.abs(d - [0.2, -0.1]).max() < 1e-9


def test_callback_errors_propagate(planner):
    def broken(t, x):
        raise RuntimeError("controller exploded")

    with pytest.raises(RuntimeError, match="exploded"):
        sp.simulate(broken, [0.1, 0.1], planner=planner)

    def bad_field(t, p):
        return [1.0, 2.0, 3.0]

    with pytest.raises(sp.DimensionError, match="disturbance"):
        sp.simulate(planner, [0.1, 0.1], bad_field)


class _Stop(Exception):
    pass


@pytest.mark.parametrize("failing", ["controller", "disturbance"])
def test_a_callback_exception_ends_the_run_at_once(planner, failing):
    # Once the run went on with d = 0 after a failed disturbance call and raised at the end.
    calls = {"controller": 0, "disturbance": 0}
    error = _Stop("third call")

    def count(kind):
        calls[kind] += 1
        if kind == failing and calls[kind] == 3:
            raise error

    def controller(t, x):
        count("controller")
        return planner.control(x)

    def field(t, position):
        count("disturbance")
        return FIELD(position[None])[0]

    with pytest.raises(_Stop) as info:
        sp.simulate(controller, [0.1, 0.1], field, planner=planner)
    assert info.value is error
    # Nothing is called after the failing call: the disturbance is evaluated four times per
    # RK4 step and the controller once per control period (ten steps).
    if failing == "disturbance":
        assert calls == {"controller": 1, "disturbance": 3}
    else:
        assert calls == {"controller": 3, "disturbance": 2 * 10 * 4}


def test_a_python_controller_beyond_the_control_set_is_clipped(planner):
    # The single integrator's controls are the unit ball: (3, 4) saturates to (0.6, 0.8).
    run = sp.simulate(lambda t, x: np.array([3.0, 4.0]), [0.1, 0.1], planner=planner,
                      max_time_secs=0.2)
    np.testing.assert_allclose(run.controls, np.tile([0.6, 0.8], (len(run.times), 1)),
                               rtol=0, atol=1e-15)
    speed = np.linalg.norm(np.diff(run.states, axis=0), axis=1) / np.diff(run.times)
    np.testing.assert_allclose(speed, 1.0, rtol=1e-9)
    # Controls inside the set are used as given, bit for bit.
    inside = sp.simulate(lambda t, x: np.array([0.3, -0.2]), [0.1, 0.1], planner=planner,
                         max_time_secs=0.2)
    assert np.array_equal(inside.controls, np.tile([0.3, -0.2], (len(inside.times), 1)))


@pytest.mark.parametrize(
    ("call", "cls", "fragment"),
    [
        (lambda p: sp.simulate(p, [0.5, 0.3]), sp.InvalidProblemError, "collision"),
        (lambda p: sp.simulate(lambda t, x: np.array([0.1 + 1j, 0.0]), [0.1, 0.1], planner=p),
         sp.InvalidParameterError, "must hold real numbers"),
        (lambda p: sp.simulate(p, [0.1, 0.1], "gale"), sp.InvalidParameterError, "disturbance"),
        (lambda p: sp.simulate(p, [0.1, 0.1], control_period_secs=-1.0),
         sp.InvalidParameterError, "control_period_secs"),
        (lambda p: sp.simulate(42, [0.1, 0.1]), sp.InvalidParameterError, "callable"),
        (lambda p: sp.simulate(lambda t, x: x, [0.1, 0.1]), sp.InvalidParameterError, "planner="),
    ],
)
def test_bad_simulation_input(planner, call, cls, fragment):
    raises_documented(lambda: call(planner), cls, fragment)


def test_monte_carlo_is_parallel_ordered_and_summarised(planner):
    starts = sp.sample_starts(planner, 60, seed=3)
    assert starts.shape == (60, 2)
    assert planner.in_kernel(starts).all()
    assert planner.world.is_free(starts).all()
    result = sp.monte_carlo(planner, starts, FIELD)
    assert result.runs == 60 and result.reached.all() and not result.collided.any()
    # Each run equals the single-run simulation from the same start.
    one = sp.simulate(planner, starts[17], FIELD)
    assert result.time_to_goal[17] == one.time_to_goal
    rate, lo, hi = result.success_rate
    assert rate == 1.0 and 0.93 < lo < 1.0 and hi == pytest.approx(1.0)
    mean, mlo, mhi = result.mean_time
    assert mlo < mean < mhi
    summary = result.summary()
    assert summary["collisions"] == 0 and summary["runs"] == 60
    # Against the adversary of the planner's own bound nothing collides either.
    adversarial = sp.monte_carlo(planner, starts[:20], "adversarial")
    assert not adversarial.collided.any() and adversarial.reached.all()


def test_hold_rule_holds_the_certified_input_for_its_step():
    hold = sp._core.HoldRule()
    np.testing.assert_array_equal(hold.apply(0.0, math.inf, [9.0, 9.0], 0.1), [9.0, 9.0])
    np.testing.assert_array_equal(hold.apply(0.0, 1.0, [1.0, 0.0], 0.1), [1.0, 0.0])
    np.testing.assert_array_equal(hold.apply(0.05, math.inf, [2.0, 0.0], 0.1), [1.0, 0.0])
    np.testing.assert_array_equal(hold.apply(0.1, math.inf, [2.0, 0.0], 0.1), [2.0, 0.0])
    hold.reset()
    np.testing.assert_array_equal(hold.apply(0.01, math.inf, [3.0, 0.0], 0.1), [3.0, 0.0])


def test_hold_rule_takes_a_new_input_only_within_the_held_inputs_budget():
    hold = sp.HoldRule()
    np.testing.assert_array_equal(hold.apply(0.0, 1.0, [1.0, 0.0], 0.1), [1.0, 0.0])
    # Half a step on, the held input still guarantees 0.95 s: a new one worth more is refused.
    np.testing.assert_array_equal(hold.apply(0.05, 0.97, [2.0, 0.0], 0.1), [1.0, 0.0])
    np.testing.assert_array_equal(hold.apply(0.05, 0.94, [2.0, 0.0], 0.1), [2.0, 0.0])
    # After a whole step of the held input, any certified input.
    np.testing.assert_array_equal(hold.apply(0.16, 5.0, [3.0, 0.0], 0.1), [3.0, 0.0])


def test_hold_rule_drops_an_input_held_for_another_game():
    hold = sp.HoldRule()
    np.testing.assert_array_equal(hold.apply(0.0, 1.0, [1.0, 0.0], 0.1, game=1), [1.0, 0.0])
    # Game 2's time is above game 1's budget, but that budget is in game 1's times.
    np.testing.assert_array_equal(hold.apply(0.05, 1.5, [2.0, 0.0], 0.1, game=2), [2.0, 0.0])
    np.testing.assert_array_equal(hold.apply(0.06, 1.6, [3.0, 0.0], 0.1, game=2), [2.0, 0.0])
    # Back in game 1, nothing is held for it: its own input runs.
    np.testing.assert_array_equal(hold.apply(0.07, 1.9, [4.0, 0.0], 0.1, game=1), [4.0, 0.0])


def test_gradient_adversary_drives_a_python_controller_as_the_native_loop(planner):
    # The gradient adversary was once refused with a controller (so `AnytimeController.drive`
    # could not be flown against it). Aimed the same way, the planner's feedback driven from
    # Python with the held-input rule flies the native run.
    gradient = sp.adversaries(planner)[-1]
    assert gradient.kind == "gradient"
    start = np.array([0.1, 0.1])
    native = planner.rollout(start, gradient)
    hold = sp._core.HoldRule()

    def feedback(t, x):
        return hold.apply(t, planner.time_to_goal(x), planner.control(x), planner.step_secs)

    driven = sp.simulate(feedback, start, gradient, planner=planner)
    assert driven.reached and native.reached
    np.testing.assert_allclose(driven.states, native.states, atol=1e-12)
    # Not the zero field: the adversary pushes.
    calm = planner.rollout(start)
    assert calm.time_to_goal < native.time_to_goal


def test_a_callable_controller_flies_an_unsolved_planners_problem():
    """The planner only gives the problem: the run is uncertified; the control period must be
    given, as the planner has no step to default it from."""
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    planner = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0),
                         sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=0.3)
    run = sp.simulate(lambda t, x: np.array([1.0, 0.0]), [0.1, 0.3], None, planner=planner,
                      control_period_secs=0.05)
    assert run.collided and not run.certified and run.certified_time == np.inf
    assert 0.29 <= run.times[-1] <= 0.31  # the wall is 0.3 away at speed 1
    with pytest.raises(sp.NotFittedError):
        sp.simulate(lambda t, x: np.array([1.0, 0.0]), [0.1, 0.3], None, planner=planner)
    with pytest.raises(sp.NotFittedError):
        sp.simulate(planner, [0.1, 0.3], control_period_secs=0.05)


def test_rollouts_and_solve_reports_pickle_to_themselves():
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    planner = sp.Planner(world, sp.Unicycle(speed=1.0, max_turn_rate=2.0),
                         sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=0.1, seed=0)
    report = planner.solve(max_samples=3000)
    start = sp.sample_starts(planner, 1, seed=0)[0]
    runs = (planner.rollout(start, "adversarial"),
            planner.rollout(start)._flown_under("prior", 2.0))
    for run in runs:
        back = pickle.loads(pickle.dumps(run))
        assert repr(back) == repr(run) and back.guarantee == run.guarantee
        for name in ("times", "states", "controls"):
            np.testing.assert_array_equal(getattr(back, name), getattr(run, name))
        assert (back.certified, back.certified_time, back.time_to_goal) == (
            run.certified, run.certified_time, run.time_to_goal)
    again = pickle.loads(pickle.dumps(report))
    assert repr(again) == repr(report)
    assert (again.status, again.samples, again.seconds, again.residual) == (
        report.status, report.samples, report.seconds, report.residual)
