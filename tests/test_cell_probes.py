"""Cell probes: a sample's input certified from the states around it too (``cell_radius``)."""

import pickle

import numpy as np
import pytest

import safeplan as sp


def wall_world():
    """World c of ``benches/soundness.py``: a wall from the bottom edge, the goal behind it."""
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.5])])
    return world, sp.Ball(center=[0.8, 0.8], radius=0.15)


def slow_unicycle(**options):
    world, goal = wall_world()
    return sp.Planner(world, sp.Unicycle(speed=0.5, max_turn_rate=3.0), goal,
                      disturbance_bound=0.03, seed=0, **options)


def test_the_default_radius_follows_the_state_dimension():
    world, goal = wall_world()
    assert slow_unicycle().cell_radius == 0.15
    for dynamics in (sp.SingleIntegrator(dim=2),
                     sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.6)):
        assert sp.Planner(world, dynamics, goal, disturbance_bound=0.1).cell_radius == 0
    assert slow_unicycle(scheme="igame").cell_radius == 0
    assert slow_unicycle(cell_radius=0.3).cell_radius == 0.3
    assert slow_unicycle(cell_radius=None).cell_radius == 0.15


@pytest.mark.parametrize(("options", "match"), [
    ({"cell_radius": -0.1}, r"cell_radius: must be in \[0, 1\]"),
    ({"cell_radius": 1.5}, r"cell_radius: must be in \[0, 1\]"),
    ({"cell_radius": float("nan")}, r"cell_radius: must be in \[0, 1\]"),
    ({"cell_radius": "wide"}, "option cell_radius: expected a number"),
    ({"cell_radius": 0.1, "scheme": "igame"}, "cell_radius: probes the cells"),
    ({"cell_radius": 0.1, "rebuild_growth": 1.5, "nearest_candidates": 1},
     "cell_radius: probes the cells"),
])
def test_a_bad_radius_is_refused(options, match):
    with pytest.raises(sp.InvalidParameterError, match=match):
        slow_unicycle(**options)


def test_probes_shrink_the_kernel_and_survive_a_pickle():
    plain = slow_unicycle(cell_radius=0.0)
    probed = slow_unicycle()
    for p in (plain, probed):
        p.solve(max_samples=2000)
    np.testing.assert_array_equal(plain.samples, probed.samples)
    t0, t1 = plain.sample_times, probed.sample_times
    # A probed row has the plain row's branches and more, so no sample the plain game leaves
    # out is certified. (The times need not all grow: with the nearest guard's veto a guard
    # that leaves the smaller basin leaves the max too; measured lower at 4 of 2 000 samples.)
    assert not np.any(np.isfinite(t1) & ~np.isfinite(t0))
    # They bite: measured 1 321 certified samples without probes, 922 with them.
    assert np.isfinite(t1).sum() < 0.8 * np.isfinite(t0).sum()
    copy = pickle.loads(pickle.dumps(probed))
    assert copy.cell_radius == probed.cell_radius
    states = probed.samples[::7]
    np.testing.assert_array_equal(copy.time_to_goal(states), probed.time_to_goal(states))
