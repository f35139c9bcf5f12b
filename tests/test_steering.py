"""Steering margins: where the control sets the velocity, a successor's value adds the time to
steer to each of its nearest samples, so certified times are upper bounds that runs keep."""

import pickle

import numpy as np
import pytest

import groundtruth as gt
import safeplan as sp
import scenes

WALL = sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])
GOAL = sp.Ball(center=[0.8, 0.8], radius=0.1)


def b2(r, steering=None, **options):
    world = sp.World(lower=[0, 0], upper=[1, 1], obstacles=[WALL])
    p = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0), GOAL, disturbance_bound=r,
                   seed=0, initial_samples=4000, steering=steering, **options)
    p.solve(max_samples=4000)
    return p


def held_out(k=400):
    pts = np.random.default_rng(0).uniform(0, 1, size=(3 * k, 2))
    return pts[gt.clearance_mask(pts) & gt.goal_boundary_mask(pts)][:k]


def test_steering_is_on_where_the_control_sets_the_velocity_and_off_elsewhere():
    world = sp.World(lower=[0, 0], upper=[1, 1], obstacles=[WALL])
    single = sp.Planner(world, sp.SingleIntegrator(dim=2), GOAL, disturbance_bound=0.1)
    assert single.steering and single.nearest_candidates == 1 and single.cell_radius == 0
    drift = sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2), offset=[0.3, 0.0],
                              control_set=sp.Ball(center=[0, 0], radius=1.0))
    assert sp.Planner(world, drift, GOAL, disturbance_bound=0.1).steering
    turning = sp.LinearDynamics(A=[[0, -1], [1, 0]], B=np.eye(2),
                                control_set=sp.Ball(center=[0, 0], radius=1.0))
    assert not sp.Planner(world, turning, GOAL, disturbance_bound=0.1).steering
    assert not sp.Planner(world, sp.Unicycle(), GOAL, disturbance_bound=0.1).steering
    # A 3-D single integrator's margins replace its cell probes.
    box3 = sp.World(lower=[0, 0, 0], upper=[1, 1, 1])
    ball3 = sp.Ball(center=[0.8, 0.8, 0.8], radius=0.1)
    three = sp.Planner(box3, sp.SingleIntegrator(dim=3), ball3, disturbance_bound=0.1)
    assert three.steering and three.cell_radius == 0
    # The other rules, and an explicit guard or probes, keep their own successor values.
    for options in ({"scheme": "igame"}, {"scheme": "barycentric"}, {"nearest_candidates": 2},
                    {"cell_radius": 0.15}, {"rebuild_growth": 1.5}, {"steering": False}):
        assert not sp.Planner(world, sp.SingleIntegrator(dim=2), GOAL, disturbance_bound=0.1,
                              **options).steering


@pytest.mark.parametrize(("dynamics", "options", "match"), [
    (sp.Unicycle(), {"steering": True}, "steering: needs a control that sets the state's velocity"),
    (sp.LinearDynamics(A=[[0, -1], [1, 0]], B=np.eye(2),
                       control_set=sp.Ball(center=[0, 0], radius=1.0)),
     {"steering": True}, "steering: needs a control that sets the state's velocity"),
    (sp.SingleIntegrator(dim=2), {"steering": True, "cell_radius": 0.1},
     "steering: margins the plain 'nearest' rule only, not cell probes"),
    (sp.SingleIntegrator(dim=2), {"steering": True, "scheme": "igame"},
     "steering: margins the plain 'nearest' rule only"),
    (sp.SingleIntegrator(dim=2), {"steering": True, "nearest_candidates": 3},
     "steering: margins the plain 'nearest' rule only, not a guard of 3 samples"),
    (sp.SingleIntegrator(dim=2), {"steering": "yes"}, "option steering: expected True, False"),
    (sp.SingleIntegrator(dim=2), {"steering": 1}, "option steering: expected True, False"),
])
def test_steering_where_it_cannot_apply_is_refused_by_name(dynamics, options, match):
    world = sp.World(lower=[0, 0], upper=[1, 1], obstacles=[WALL])
    with pytest.raises(sp.InvalidParameterError, match=match):
        sp.Planner(world, dynamics, GOAL, disturbance_bound=0.1, **options)


def test_certified_times_are_not_below_the_true_times_where_the_set_is_small():
    # B2 at r = 0.01 against its visibility-graph truth, 400 held-out points, measured: with
    # the margins mean T - T* +0.0082 s and none below the truth (least 0.0000); without them
    # mean -0.0131 s, least -0.0441 s.
    pts = held_out()
    truth = gt.b2_time(pts, r=0.01)
    steered = b2(0.01).time_to_goal(pts)
    assert np.all(np.isfinite(steered))
    assert np.mean(steered - truth) > 0.0
    assert np.min(steered - truth) > -1e-3
    plain = b2(0.01, steering=False).time_to_goal(pts)
    assert np.mean(plain - truth) < -0.005


def test_flown_times_keep_the_claim_against_the_vertex_fields():
    # 60 certified starts flown against the eight constant fields at 0.99 r: measured worst
    # flown / certified 1.004 (without the margins 1.086).
    r = 0.01
    p = b2(r)
    starts = held_out(60)
    worst = 0.0
    for a in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        field = sp.UniformField([0.99 * r * np.cos(a), 0.99 * r * np.sin(a)])
        result = sp.monte_carlo(p, starts, field)
        assert np.all(result.reached) and not np.any(result.collided)
        worst = max(worst, float(np.max(result.time_to_goal / result.certified_time)))
    assert worst <= 1.01


def test_a_known_current_is_crossed_within_a_claim_above_the_exact_time():
    # The Zermelo crossing of a current of 0.7: exact time 0.74 / sqrt(1 - 0.49) = 1.036 s
    # without disturbance. Without the margins the claim was 0.945 s and the flight 1.058 s.
    world = sp.World(lower=[0, 0], upper=[1, 1])
    dyn = sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2), offset=[0.7, 0.0],
                            control_set=sp.Ball(center=[0, 0], radius=1.0))
    p = sp.Planner(world, dyn, sp.Ball(center=[0.3, 0.9], radius=0.06), disturbance_bound=0.01,
                   seed=0, initial_samples=4000)
    p.solve(max_samples=4000)
    exact = 0.74 / np.sqrt(1 - 0.7 ** 2)
    claim = p.time_to_goal([0.3, 0.1])
    flown = p.rollout([0.3, 0.1], None)
    assert flown.reached
    assert exact <= claim <= 1.03 * exact
    assert flown.time_to_goal <= claim


def test_a_saved_planner_keeps_its_margins():
    p = b2(0.1)
    q = pickle.loads(pickle.dumps(p))
    assert q.steering
    pts = held_out(100)
    np.testing.assert_array_equal(q.time_to_goal(pts), p.time_to_goal(pts))


def test_the_capture_basin_is_the_nearest_rules_and_its_claims_hold_at_a_narrow_gap():
    # A gap of 0.12 against |d| <= 0.5 at 3 000 samples. Measured: without the nearest's veto
    # the margins doubled the basin (0.47 -> 0.91 of the square) and certified starts were
    # flown up to 2.8x their claim under constant fields; with it the basin is the plain
    # rule's and the worst flown / certified 0.920 over 60 starts x 9 fields.
    world, dyn, goal = scenes.wall_with_gap()
    pts = np.random.default_rng(0).uniform(0, 1, (4000, 2))
    planners = [sp.Planner(world, dyn, goal, disturbance_bound=0.5, seed=0, initial_samples=1000,
                           steering=steering) for steering in (None, False)]
    for p in planners:
        p.solve(max_samples=3000)
    steered, plain = (np.isfinite(p.time_to_goal(pts)) for p in planners)
    np.testing.assert_array_equal(steered, plain)
    p = planners[0]
    starts = sp.sample_starts(p, 60, seed=1)
    fields = [sp.UniformField([0.495 * np.cos(a), 0.495 * np.sin(a)])
              for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    for field in fields + [scenes.jet_through_the_gap()]:
        result = sp.monte_carlo(p, starts, field)
        assert np.all(result.reached) and not np.any(result.collided)
        assert np.max(result.time_to_goal / result.certified_time) <= 1.0
