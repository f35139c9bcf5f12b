"""Goals on the full state: a double integrator asked to arrive at rest, a unicycle along a
heading. Checked against the adversary suite by closed loops, independent of the planner's
values: every certified start arrives with the bounded coordinates inside the goal's box."""

import pickle

import numpy as np
import pytest

import safeplan as sp

WORLD = sp.World(lower=[0, 0], upper=[1, 1],
                 obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.5])])
GOAL = sp.Ball(center=[0.8, 0.8], radius=0.12)


@pytest.fixture(scope="module")
def at_rest():
    dyn = sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.6)
    free = sp.Planner(WORLD, dyn, GOAL, disturbance_bound=0.1, seed=0)
    stop = sp.Planner(WORLD, dyn, GOAL, disturbance_bound=0.1, seed=0,
                      goal_lower=[-0.1, -0.1], goal_upper=[0.1, 0.1])
    for p in (free, stop):
        p.solve(max_samples=6000)
    return free, stop


def test_a_double_integrator_asked_to_stop_arrives_at_rest(at_rest):
    free, stop = at_rest
    lo, hi = stop.goal_bounds
    assert lo.tolist() == [-0.1, -0.1] and hi.tolist() == [0.1, 0.1] and free.goal_bounds is None
    starts = sp.sample_starts(stop, 15, seed=1)
    for adversary in sp.adversaries(stop):
        for run in (stop.rollout(s, adversary) for s in starts):
            assert run.reached and not run.collided and not run.exited, adversary.name
            assert np.abs(run.states[-1, 2:]).max() <= 0.1 + 1e-9, adversary.name
            # On the goal's boundary at the entry, to rounding.
            assert np.linalg.norm(run.states[-1, :2] - [0.8, 0.8]) <= 0.12 + 1e-9
    # Without the bounds the same planner arrives fast (measured: up to 0.6); stopping costs
    # time: at the starts both certify, the bounded times are the larger on average.
    fast = [free.rollout(s).states[-1, 2:] for s in starts]
    assert max(np.abs(v).max() for v in fast) > 0.3
    both = starts[np.isfinite(free.time_to_goal(starts))]
    assert np.mean(stop.time_to_goal(both)) > np.mean(free.time_to_goal(both))


def test_goal_bounds_survive_pickling_and_derive(at_rest):
    _, stop = at_rest
    back = pickle.loads(pickle.dumps(stop))
    assert [b.tolist() for b in back.goal_bounds] == [b.tolist() for b in stop.goal_bounds]
    some = stop.samples[:50]
    assert np.array_equal(back.time_to_goal(some), stop.time_to_goal(some))
    derived = stop.derive(disturbance_bound=0.05)
    assert [b.tolist() for b in derived.goal_bounds] == [[-0.1, -0.1], [0.1, 0.1]]


def test_a_unicycle_arrives_along_a_heading():
    unicycle = sp.Unicycle(speed=1.0, max_turn_rate=3.0)
    p = sp.Planner(WORLD, unicycle, sp.Ball(center=[0.8, 0.8], radius=0.15),
                   disturbance_bound=0.1, seed=0, goal_lower=[-0.5], goal_upper=[0.5])
    p.solve(max_samples=8000)
    starts = sp.sample_starts(p, 10, seed=2)
    for adversary in sp.adversaries(p):
        for run in (p.rollout(s, adversary) for s in starts):
            assert run.reached and not run.collided, adversary.name
            heading = (run.states[-1, 2] + np.pi) % (2 * np.pi) - np.pi
            assert abs(heading) <= 0.5 + 1e-9, (adversary.name, heading)


@pytest.mark.parametrize("kwargs, error, fragment", [
    ({"goal_lower": [-0.1, -0.1]}, sp.InvalidParameterError, "together"),
    ({"goal_lower": [-0.1], "goal_upper": [0.1]}, sp.DimensionError, "2 values"),
    ({"goal_lower": [0.2, 0.0], "goal_upper": [0.1, 0.1]}, sp.InvalidParameterError,
     "lower ≤ upper"),
    ({"goal_lower": [np.nan, 0.0], "goal_upper": [0.1, 0.1]}, sp.InvalidParameterError,
     "lower ≤ upper"),
    ({"goal_lower": [2.0, 2.0], "goal_upper": [3.0, 3.0]}, sp.InvalidProblemError,
     "miss the state box"),
    ({"goal_lower": "fast", "goal_upper": [0.1, 0.1]}, sp.DimensionError, "sequence"),
])
def test_bad_goal_bounds(kwargs, error, fragment):
    dyn = sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.6)
    with pytest.raises(error, match=fragment):
        sp.Planner(WORLD, dyn, GOAL, disturbance_bound=0.1, **kwargs)


def test_goal_bounds_need_coordinates_beyond_the_position_and_angles_in_range():
    with pytest.raises(sp.InvalidParameterError, match="no coordinates beyond the position"):
        sp.Planner(WORLD, sp.SingleIntegrator(), GOAL, goal_lower=[], goal_upper=[])
    with pytest.raises(sp.InvalidParameterError, match=r"\[−π, π\]"):
        sp.Planner(WORLD, sp.Unicycle(speed=0.5, max_turn_rate=3.0), GOAL,
                   goal_lower=[0.0], goal_upper=[4.0])
