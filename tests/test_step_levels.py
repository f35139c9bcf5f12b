"""Step levels: branches that hold their input for 2h, 4h, ... besides h.

The ground truth of the certificate is the closed loop (RK4 with an exact swept collision
check) against the adversary suite: from a certified start every member must reach the goal,
within the claim plus half a step. The feedback must hold each input for its own level's step,
which :meth:`Planner.control_steps` reports.
"""

import numpy as np
import pytest

import safeplan as sp
from scenes import box_triangle_disc


def unicycle_planner(levels: int, n: int = 4000, speed: float = 1.0) -> sp.Planner:
    world, goal = box_triangle_disc()
    planner = sp.Planner(world, sp.Unicycle(speed=speed, max_turn_rate=3.0), goal,
                         disturbance_bound=0.15, seed=0, initial_samples=n, step_levels=levels)
    planner.solve(max_samples=n)
    return planner


@pytest.fixture(scope="module")
def levels3() -> sp.Planner:
    return unicycle_planner(3)


def test_control_steps_are_the_levels_steps(levels3):
    h = levels3.step_secs
    states = sp.sample_starts(levels3, 40, seed=1)
    steps = levels3.control_steps(states)
    assert steps.shape == (40,)
    assert set(np.round(steps / h, 9)) <= {1.0, 2.0, 4.0}
    assert len(set(np.round(steps / h, 9))) > 1  # the levels are used
    assert isinstance(levels3.control_steps(states[0]), float)
    one = unicycle_planner(1, n=2000)
    np.testing.assert_array_equal(one.control_steps(states), one.step_secs)


def test_levels_keep_every_certificate_against_the_suite(levels3):
    # 30 certified starts against the 26 members of the suite, each flown with the held-input
    # rule at the default control period h / 2.
    starts = sp.sample_starts(levels3, 30, seed=2)
    certified = levels3.time_to_goal(starts)
    assert np.isfinite(certified).all()
    failed, late = [], []
    for adversary in sp.adversaries(levels3):
        runs = sp.monte_carlo(levels3, starts, adversary)
        failed += [(adversary.name, i) for i in np.flatnonzero(~runs.reached)]
        over = runs.time_to_goal - certified
        late += [(adversary.name, i, o) for i, o in enumerate(over)
                 if runs.reached[i] and o > 0.5 * levels3.step_secs]
    assert not failed, failed
    assert not late, late


def test_levels_enlarge_the_capture_basin(levels3):
    # Measured at 4 000 samples in this world: 0.061 of the free states with one level, 0.066
    # with three (a long step erodes the basin less often near the walls).
    world, goal = box_triangle_disc()
    x = np.random.default_rng(5).uniform([0, 0, -np.pi], [1, 1, np.pi], (4000, 3))
    x = x[world.is_free(x[:, :2]) & ~goal.contains(x[:, :2])]
    one = unicycle_planner(1).in_kernel(x).mean()
    three = levels3.in_kernel(x).mean()
    assert three > one, (one, three)


@pytest.mark.parametrize("options", [
    {"step_levels": 0},
    {"step_levels": 5},
    {"step_levels": 2, "scheme": "igame"},
    {"step_levels": 2, "steering": True},
])
def test_levels_the_rule_cannot_mix_are_refused(options):
    world, goal = box_triangle_disc()
    with pytest.raises(sp.InvalidParameterError, match="step_levels"):
        sp.Planner(world, sp.SingleIntegrator(dim=2), goal, disturbance_bound=0.1, **options)


def test_the_default_is_three_levels_for_3d_states_only():
    world, goal = box_triangle_disc()
    unicycle = sp.Planner(world, sp.Unicycle(speed=1.0, max_turn_rate=3.0), goal,
                          disturbance_bound=0.15)
    double = sp.Planner(world, sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.6), goal,
                        disturbance_bound=0.12)
    single = sp.Planner(world, sp.SingleIntegrator(dim=2), goal, disturbance_bound=0.1)
    assert (unicycle.step_levels, double.step_levels, single.step_levels) == (3, 1, 1)
    assert single.steering  # the 2-D default keeps its margins
    assert sp.Planner(world, sp.Unicycle(speed=1.0, max_turn_rate=3.0), goal,
                      disturbance_bound=0.15, step_levels=1).step_levels == 1
