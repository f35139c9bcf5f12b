"""The adversary suite (``sp.adversaries``); rollouts that know whether they started certified."""

import math
import pickle

import numpy as np
import pytest

import safeplan as sp

BOUND = 0.3


def _world():
    return sp.World(lower=[0, 0], upper=[1, 1],
                    obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])


@pytest.fixture(scope="module")
def planner():
    """The default B2 problem at n = 8000."""
    p = sp.Planner(_world(), sp.SingleIntegrator(dim=2, max_speed=1.0),
                   sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=BOUND, seed=0)
    p.solve(max_samples=8000)
    return p


@pytest.fixture(scope="module")
def box_planner():
    """B2 against a state-dependent box set."""
    lower, upper = [0.0, 0.0], [1.0, 1.0]
    xs = np.linspace(0, 1, 5)
    low = np.empty((5, 5, 2))
    high = np.empty((5, 5, 2))
    for i, x in enumerate(xs):
        for j, y in enumerate(xs):
            low[i, j] = [-0.1 - 0.1 * x, -0.15]
            high[i, j] = [0.05, 0.05 + 0.1 * y]
    boxes = sp.DisturbanceBoxes(lower, upper, low, high)
    p = sp.Planner(_world(), sp.SingleIntegrator(dim=2, max_speed=1.0),
                   sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance=boxes, seed=0)
    p.solve(max_samples=2000)
    return p, boxes


def test_every_member_is_admissible_for_a_ball(planner):
    rng = np.random.default_rng(0)
    suite = sp.adversaries(planner)
    assert {a.kind for a in suite} == {"constant", "obstacle_seeking", "bang_bang", "random",
                                       "gradient"}
    for adversary in suite:
        for t in rng.uniform(0, 5, 20):
            d = adversary(t, rng.uniform(0, 1, (50, 2)))
            assert d.shape == (50, 2)
            assert np.all(np.linalg.norm(d, axis=1) <= BOUND * (1 + 1e-12)), adversary.name


def test_every_member_is_admissible_for_boxes(box_planner):
    planner, boxes = box_planner
    rng = np.random.default_rng(1)
    for adversary in sp.adversaries(planner):
        for t in rng.uniform(0, 5, 10):
            x = rng.uniform(0, 1, (50, 2))
            d = adversary(t, x)
            for xi, di in zip(x, d):
                lo, hi = boxes.bounds(xi)
                assert np.all(di >= lo - 1e-12) and np.all(di <= hi + 1e-12), adversary.name


def test_suite_names_are_unique_and_deterministic(planner):
    names = [a.name for a in sp.adversaries(planner)]
    assert len(set(names)) == len(names)
    assert names == [a.name for a in sp.adversaries(planner)]
    assert names[:2] == ["vertex-0", "vertex-1"] and names[-1] == "gradient"
    assert len(names) == 8 + 8 + 1 + 2 + 2 * 3 + 1
    x = np.random.default_rng(2).uniform(0, 1, (20, 2))
    for a, b in zip(sp.adversaries(planner), sp.adversaries(planner)):
        assert np.array_equal(a(0.3, x), b(0.3, x))
    with pytest.raises(sp.InvalidParameterError):
        sp.adversaries(planner, scale=1.5)
    assert len(sp.adversaries(planner, seeds=(7,))) == len(names) - 4


def test_obstacle_seeking_points_at_the_nearest_obstacle_or_boundary(planner):
    seek = next(a for a in sp.adversaries(planner) if a.kind == "obstacle_seeking")
    d = seek(0.0, [[0.3, 0.3], [0.1, 0.95], [0.7, 0.5]])
    expected = 0.99 * BOUND * np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    assert np.allclose(d, expected, atol=1e-12)


def test_adversaries_pickle_and_read_well(planner):
    for adversary in sp.adversaries(planner):
        back = pickle.loads(pickle.dumps(adversary))
        assert (back.name, back.kind, back.scale) == (adversary.name, adversary.kind,
                                                     adversary.scale)
        x = np.random.default_rng(3).uniform(0, 1, (10, 2))
        assert np.array_equal(back(0.7, x), adversary(0.7, x))
        assert repr(adversary).startswith(f"Adversary(name='{adversary.name}'")


@pytest.fixture(scope="module")
def walled():
    """A world with a walled-in cell around (0.2, 0.2): free, but no certificate there."""
    walls = [sp.Box(lower=[0.05, 0.05], upper=[0.35, 0.1]),
             sp.Box(lower=[0.05, 0.3], upper=[0.35, 0.35]),
             sp.Box(lower=[0.05, 0.05], upper=[0.1, 0.35]),
             sp.Box(lower=[0.3, 0.05], upper=[0.35, 0.35])]
    world = sp.World(lower=[0, 0], upper=[1, 1], obstacles=walls)
    p = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0),
                   sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=BOUND, seed=0)
    p.solve(max_samples=3000)
    return p


def test_uncertified_start_raises_unless_allowed(walled):
    bad = np.array([0.2, 0.2])
    assert walled.world.is_free(bad[None])[0] and np.isinf(walled.time_to_goal(bad))
    good = sp.sample_starts(walled, 3, seed=5)
    with pytest.raises(sp.UncertifiedStartError, match="not certified"):
        walled.rollout(bad)
    with pytest.raises(sp.UncertifiedStartError):
        sp.simulate(walled, bad)
    with pytest.raises(ValueError, match="row 2"):
        sp.monte_carlo(walled, np.vstack([good[:2], bad, good[2:]]))
    run = walled.rollout(bad, allow_uncertified=True)
    assert not run.certified and run.certified_time == math.inf and not run.reached
    mc = sp.monte_carlo(walled, np.vstack([good, bad]), allow_uncertified=True)
    assert np.isinf(mc.certified_time[-1]) and np.all(np.isfinite(mc.certified_time[:-1]))
    ok = walled.rollout(good[0])
    assert ok.certified and ok.certified_time == pytest.approx(walled.time_to_goal(good[0]))
    assert "certified=True" in repr(ok)
    # A Python controller is never refused; the run still says the start was not certified.
    run = sp.simulate(lambda t, x: walled.control(x), bad, planner=walled, max_time_secs=1.0)
    assert not run.certified


def test_callable_and_native_field_give_the_same_held_feedback_trajectory(planner):
    field = sp.VortexField(center=[0.5, 0.5], strength=0.25, core_radius=0.1)
    starts = sp.sample_starts(planner, 5, seed=6)
    for start in starts:
        native = sp.simulate(planner, start, field)
        slow = sp.simulate(planner, start, lambda t, p: field(p[None])[0])
        assert np.array_equal(native.states, slow.states)
        assert np.array_equal(native.controls, slow.controls)
        assert native.time_to_goal == slow.time_to_goal


def test_adversary_with_a_python_controller(planner):
    const = sp.adversaries(planner)[0]
    run = sp.simulate(lambda t, x: planner.control(x), [0.1, 0.1], const, planner=planner)
    native = planner.rollout([0.1, 0.1], const)
    assert run.reached and native.reached
    # The gradient adversary too (once refused with a Python controller).
    gradient = sp.simulate(lambda t, x: planner.control(x), [0.1, 0.1], sp.adversaries(planner)[-1],
                           planner=planner)
    assert gradient.reached and not gradient.collided


def test_certified_starts_survive_every_adversary(planner):
    starts = sp.sample_starts(planner, 20, seed=1)
    for adversary in sp.adversaries(planner):
        mc = sp.monte_carlo(planner, starts, adversary)
        # Measured (n = 8000, seed 0, these 20 starts, 26 members): 0 failures in 520 runs,
        # no collision, largest flown / certified time 0.99992 (vertex-6). Asserted: every run
        # reaches without collision, and within 5 % of its certified time.
        assert mc.reached.all(), (adversary.name, int((~mc.reached).sum()))
        assert not mc.collided.any()
        assert np.all(mc.time_to_goal <= 1.05 * mc.certified_time), adversary.name
        assert np.all(mc.certified_time == planner.time_to_goal(starts))
