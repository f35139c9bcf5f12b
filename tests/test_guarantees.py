"""The two guarantees of the learning loop and the safety filter over the prior game.

Ground truth is the flown path (collision, exit, arrival), never the planner's values.
"""

import math

import numpy as np
import pytest

import safeplan as sp
from checks import raises_documented
from scenes import jet_through_the_gap, wall_with_gap

START = [0.1, 0.1]
#: Unfiltered runs of the learned ball that break its claim, of 5 (measured: 3 collide).
MEASURED_BROKEN = 3


def problem():
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    return world, sp.SingleIntegrator(dim=2, max_speed=1.0), sp.Ball(center=[0.8, 0.8], radius=0.1)


@pytest.fixture(scope="module")
def prior():
    world, dyn, goal = problem()
    p = sp.Planner(world, dyn, goal, disturbance_bound=0.3, seed=0)
    p.solve(max_samples=3000)
    return p


def test_filter_replaces_a_proposal_into_the_wall_and_keeps_a_safe_one(prior):
    f = sp.SafetyFilter(prior)
    assert f.control_period_secs == pytest.approx(prior.step_secs / 2)
    x = [0.37, 0.3]
    assert not f.admissible(x, [1.0, 0.0])
    assert f.admissible(x, [0.0, 1.0])
    u, intervened = f.filter(x, [1.0, 0.0])
    assert intervened and not np.allclose(u, [1.0, 0.0])
    u, intervened = f.filter(x, [0.0, 1.0])
    assert not intervened and np.allclose(u, [0.0, 1.0])
    assert (f.calls, f.interventions) == (2, 1)
    # Proposals beyond the control set are clipped first, as an actuator saturates.
    u, _ = f.filter(x, [0.0, 5.0])
    assert np.linalg.norm(u) == pytest.approx(1.0)
    assert "SafetyFilter(" in repr(f)


def test_filter_budget_is_the_priors_guaranteed_time(prior):
    f = sp.SafetyFilter(prior)
    budget = f.reset(START)
    assert budget == prior.time_to_goal(START) == f.guaranteed_time
    assert not f.admissible(START, [-0.7, -0.7])  # a detour cannot keep the prior's time
    assert math.isinf(f.reset())
    assert f.admissible(START, [-0.1, -0.1])


def test_filter_keeps_an_obstacle_seeking_proposer_out_of_the_wall(prior):
    """Full speed towards the wall, against a constant push of 0.99 R towards it too."""
    f = sp.SafetyFilter(prior)
    for start in ([0.1, 0.1], [0.3, 0.5], [0.2, 0.3]):
        f.reset()

        def proposer(t, x):
            return f.filter(x, [1.0, 0.0], t)[0]

        run = sp.simulate(proposer, start, sp.UniformField([0.297, 0.0]), planner=prior,
                          max_time_secs=3.0)
        assert not run.collided and not run.exited
        assert f.interventions > 0
        # Without the filter the same proposer hits the wall.
        bare = sp.simulate(lambda t, x: np.array([1.0, 0.0]), start,
                           sp.UniformField([0.297, 0.0]), planner=prior, max_time_secs=3.0)
        assert bare.collided


def test_filter_bad_input(prior):
    f = sp.SafetyFilter(prior)
    raises_documented(lambda: f.filter([0.1], [0.0, 0.0]), sp.DimensionError, "state")
    raises_documented(lambda: f.filter([0.1, 0.1], [np.nan, 0.0]), sp.InvalidParameterError,
                      "proposed")
    f.filter([0.1, 0.1], [0.0, 0.0], 1.0)
    raises_documented(lambda: f.filter([0.1, 0.1], [0.0, 0.0], 0.5), sp.InvalidParameterError,
                      "decrease")
    raises_documented(lambda: sp.SafetyFilter(prior, control_period_secs=0.0),
                      sp.InvalidParameterError, "control_period_secs")
    world, dyn, goal = problem()
    unsolved = sp.Planner(world, dyn, goal, disturbance_bound=0.3)
    raises_documented(lambda: sp.SafetyFilter(unsolved), sp.NotFittedError, "solve")


@pytest.fixture(scope="module")
def learned_ball():
    """The paper's mode learned on a path that misses the jet: a ball (0.03) far below the
    jet's 0.45. No residual falsifies it (``violation_tolerance=1``), so no fallback helps:
    whatever safety there is comes from the filter."""
    field = sp.UniformField([0.03, 0.0])
    c = sp.AnytimeController(*wall_with_gap(), conservative_bound=0.5, max_samples=6000,
                             sets="ball", guarantee="prior", violation_tolerance=1.0)
    c.advance(samples=6000)
    for start in ([0.2, 0.5], [0.3, 0.45], [0.25, 0.55]):
        c.drive(start, field)
    c.advance()
    yield c
    c.close()


def test_active_game_and_guaranteed_time(learned_ball):
    c = learned_ball
    assert [g["kind"] for g in c.bank] == ["prior", "ball"]
    start = [0.1, 0.5]
    c.select(start)
    game = c.active_game
    assert game.kind == "ball" and game.guarantee == "prior" and game.bound < 0.2
    assert game.set.kind == "ball" and game.set.bound == game.bound
    lo, hi = game.set.bounds([[0.1, 0.5], [0.9, 0.9]])
    assert lo.shape == (2, 2) and np.allclose(hi, game.bound)
    assert game.set.contains([0.1, 0.5], [0.0, 0.9 * game.bound])
    assert not game.set.contains([0.1, 0.5], [0.0, 0.45])
    with pytest.raises(AttributeError):
        game.bound = 0.0  # read-only
    prior = c._games[0].planner
    learned = c._games[1].planner
    assert c.guaranteed_time(start) == prior.time_to_goal(start)
    c.guarantee = "confidence"
    try:
        assert c.guaranteed_time(start) == learned.time_to_goal(start) < prior.time_to_goal(start)
    finally:
        c.guarantee = "prior"


def test_prior_guarantee_stays_safe_where_the_learned_ball_is_wrong(learned_ball):
    """The learned ball (0.03) is wrong inside the jet (0.45). Its own feedback, as
    "confidence" flies it, collides in 3 of 5 runs; flown by drive under "prior" the filter
    alone keeps every run safe and within the prior's guaranteed time (measured: 1–6
    interventions per run, flown 0.67–0.81 s against the prior's claims of 1.38–1.53 s)."""
    c = learned_ball
    field = jet_through_the_gap()
    starts = [[0.1, y] for y in (0.3, 0.4, 0.5, 0.6, 0.7)]
    prior, learned = c._games[0].planner, c._games[1].planner
    broken = 0
    for start in starts:
        bare = learned.rollout(start, field, allow_uncertified=True)
        broken += bare.collided or bare.exited or bare.time_to_goal > bare.certified_time
    assert broken >= MEASURED_BROKEN
    filtered = 0
    for start in starts:
        run = c.drive(start, field)
        assert run.guarantee == "prior"
        assert run.certified_time == prior.time_to_goal(start)
        assert run.reached and not run.collided and not run.exited
        assert run.time_to_goal <= run.certified_time
        filtered += c.last_interventions > 0
    assert filtered >= 3
    assert not c.bank[1]["falsified"] and c.active_game.kind == "ball"


def test_bad_guarantee():
    raises_documented(lambda: sp.AnytimeController(*problem(), conservative_bound=0.5,
                                                   guarantee="paper"),
                      sp.InvalidParameterError, "guarantee")
