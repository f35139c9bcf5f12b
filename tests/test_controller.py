"""The anytime controller: the bank, the switching and fallback rules, and concurrency."""

import threading
import time

import numpy as np
import pytest

import safeplan as sp
from checks import held_steps, raises_documented
from scenes import (
    block_between_two_routes,
    current_along_the_lower_route,
    jet_through_the_gap,
    wall_with_gap,
)

START = [0.1, 0.1]


def problem():
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    return world, sp.SingleIntegrator(dim=2, max_speed=1.0), sp.Ball(center=[0.8, 0.8], radius=0.1)


def weak_with_strong_corner():
    """0.1 to the right everywhere except x ≥ 0.7, y ≤ 0.5: 0.45 towards the wall."""
    g = np.linspace(0, 1, 11)
    x, y = np.meshgrid(g, g, indexing="ij")
    values = np.zeros((11, 11, 2))
    values[..., 0] = 0.1
    values[(x >= 0.7) & (y <= 0.5), 0] = -0.45
    return sp.GridField([0, 0], [1, 1], values)


@pytest.fixture(scope="module")
def learned():
    """A controller that has learned the weak field along the path from START."""
    field = weak_with_strong_corner()
    c = sp.AnytimeController(*problem(), conservative_bound=0.5, max_samples=8000, sets="ball")
    for k in range(3):
        c.advance(samples=2000 if k == 0 else None)
        c.select(START)
        run = c.drive(START, field)
        assert run.reached and not run.collided
    c.advance()
    yield c, field
    c.close()


def test_bank_learns_a_tighter_bound_that_holds(learned):
    c, _ = learned
    bounds = [g["bound"] for g in c.bank]
    assert bounds[:2] == [0.5, 0.5] and len(bounds) == 3  # coarse prior, refined prior
    # The learned bound certifies the field along the path (|d| = 0.1 there), tightly.
    assert 0.1 <= bounds[2] < 0.12
    assert [g["converged"] for g in c.bank] == [False, True, True]
    # Games share their samples (the warm start).
    prior, tight = c._games[1].planner, c._games[2].planner
    assert np.array_equal(prior.samples, tight.samples)
    # Nested sets: the tighter game is faster at every shared sample.
    assert (tight.sample_times <= prior.sample_times + 1e-12).all()
    assert c.select(START) == bounds[2]


def test_fallback_keeps_the_robot_safe_where_the_learned_bound_is_wrong(learned):
    """From the strong corner, never seen, the residuals exceed the learned bound at once."""
    c, field = learned
    start = [0.9, 0.1]
    assert c.select(start) < 0.12  # the learned game is in use at the start
    before = len(c.events)
    run = c.drive(start, field)
    events = [e["event"] for e in c.events[before:]]
    assert "falsified" in events and "fallback" in events
    assert not run.collided and not run.exited and run.reached
    assert c.active_bound == 0.5
    assert c.bank[2]["falsified"]
    # The falsifying observation was inside the strong corner, above the learned bound.
    seen = next(e for e in c.events[before:] if e["event"] == "falsified")
    assert seen["observed"] > 0.3 and seen["position"][0] > 0.6


def test_switch_only_to_converged_games_and_control_is_not_blocked():
    world, dyn, goal = problem()
    field = sp.UniformField([0.15, 0.0])
    with sp.AnytimeController(world, dyn, goal, conservative_bound=0.5, max_samples=6000,
                              sets="ball") as c:
        with pytest.raises(sp.NotFittedError):
            c.control(START)
        c.advance(samples=1500)
        c.drive(START, field)
        c.drive(START, field)  # one run gives fewer samples than a learned set needs (30)
        assert c.n_observations >= 30
        # The refit and the next game run while control(x) keeps answering from the prior.
        # advance returns once every game has converged; the budget only bounds a slow machine.
        worker = threading.Thread(target=c.advance, kwargs={"time_budget_secs": 120.0})
        worker.start()
        answers = 0
        while worker.is_alive():
            u = c.control(START)  # from the coarse prior: never the game being solved
            assert np.linalg.norm(u) == pytest.approx(1.0)
            answers += 1
            time.sleep(0.01)
        worker.join()
        assert answers > 5
        games = c.bank
        # The coarse prior, its refined copy and the learned game, all but the first converged.
        assert [g["kind"] for g in games] == ["prior", "prior", "ball"]
        assert [g["converged"] for g in games] == [False, True, True]
        assert c.select(START) == games[2]["bound"] < 0.2
        # Until converged, the tighter game is never selected.
        c2 = sp.AnytimeController(world, dyn, goal, conservative_bound=0.5, max_samples=6000,
                                  sets="ball")
        c2.advance(samples=1500)
        c2.drive(START, field)
        c2.drive(START, field)
        c2.advance(time_budget_secs=0.0)  # starts the refit only
        assert c2.select(START) == 0.5
        c2.close()


def test_state_dependent_boxes_games():
    world, dyn, goal = problem()
    field = sp.VortexField(center=[0.5, 0.5], strength=0.2, core_radius=0.1)
    with sp.AnytimeController(world, dyn, goal, conservative_bound=0.5, max_samples=4000,
                              sets="boxes") as c:
        c.advance(samples=2000)
        c.drive(START, field)
        c.drive(START, field)
        c.advance()
        kinds = [g["kind"] for g in c.bank]
        assert kinds == ["prior", "prior", "boxes"]
        # The learned set lies in the prior ball: its bound is R (the ball applies beyond the
        # data), never the box corner R√2, and it is chosen over the prior at equal bound.
        assert c.bank[2]["bound"] <= 0.5
        assert c.select(START) == c.bank[2]["bound"] and c.bank[2]["active"]
        prior, learned = c._games[1].planner, c._games[2].planner
        # Beyond the data the learned game plays the prior's own polygon, so it equals the prior
        # there; near the path the clipped polygon's vertices differ from the prior's and the
        # discrete values need not be ordered (measured: 0.55 % of the samples up to 0.05 s
        # slower, mean 0.98097 against 0.98107 s).
        a, b = learned.sample_times, prior.sample_times
        assert np.isfinite(a).sum() >= np.isfinite(b).sum()
        fin = np.isfinite(a) & np.isfinite(b)
        assert (a[fin] > b[fin] + 1e-12).mean() < 0.02 and a[fin].mean() <= b[fin].mean()
        run = c.drive(START, field)
        assert run.reached and not run.collided


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"sets": "spheres"}, "sets"),
        ({"alpha": 1.0}, "alpha"),
        ({"min_improvement": 0.0}, "min_improvement"),
        ({"violation_tolerance": -1.0}, "violation_tolerance"),
        ({"max_samples": 0}, "max_samples"),
        ({"conservative_bound": 1.5}, "control authority"),
        ({"conservative_bound": np.complex128(0.5)}, "complex"),
        ({"alpha": np.complex128(0.05)}, "complex"),
    ],
)
def test_bad_controller_parameters(kwargs, fragment):
    world, dyn, goal = problem()
    args = {"conservative_bound": 0.5, **kwargs}
    cls = (sp.InvalidProblemError if fragment == "control authority"
           else sp.InvalidParameterError)
    raises_documented(lambda: sp.AnytimeController(world, dyn, goal, **args), cls, fragment)


def test_bad_advance_budget():
    world, dyn, goal = problem()
    with sp.AnytimeController(world, dyn, goal, conservative_bound=0.5) as c:
        raises_documented(lambda: c.advance(-1.0), sp.InvalidParameterError, "time_budget_secs")
        raises_documented(lambda: c.advance(samples=0), sp.InvalidParameterError, "samples")


def test_drive_holds_the_certified_input_between_certified_states():
    # The double integrator's prior game at 8000 samples (as tests/test_schemes.py's
    # higher_runs plans it): on the way from these two kernel starts a state certifies no
    # input, or one only for more than the held input's budget, while the last certified
    # one's step lasts; drive holds that input, as Planner.rollout does, and flies the same run.
    world = sp.World([0, 0], [1, 1], [sp.Box([0.4, -0.1], [0.6, 0.7])])
    goal = sp.Ball([0.8, 0.8], 0.1)
    dyn = sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0)
    with sp.AnytimeController(world, dyn, goal, conservative_bound=0.1, max_samples=8000,
                              initial_samples=8000, seed=0) as c:
        c.advance(samples=8000)
        planner = c.active_planner
        for start in ([0.0629, 0.4896, 0.5594, -0.8121], [0.1226, 0.2581, -0.1885, 0.9384]):
            assert planner.in_kernel(start)
            rolled = planner.rollout(start)
            assert held_steps(planner, rolled)
            run = c.drive(start)
            assert run.reached and not run.collided and not run.exited
            np.testing.assert_allclose(run.states, rolled.states, atol=1e-12)
            np.testing.assert_allclose(run.controls, rolled.controls, atol=1e-12)


def test_an_uncertified_start_is_refused_or_refined_never_flown_silently():
    """The issue's case: at the first episode's 2000 samples the prior game (R = 0.5) does not
    certify the start in front of the gap, and flying it anyway collides."""
    field = jet_through_the_gap()
    start = [0.1, 0.5]
    with sp.AnytimeController(*wall_with_gap(), conservative_bound=0.5, max_samples=8000) as c:
        raises_documented(lambda: c.drive(start), sp.NotFittedError, "advance")
        c.advance(samples=2000)
        assert c.certifying(start) == []
        raises_documented(lambda: c.drive(start, field), sp.UncertifiedStartError,
                          r"capture basin .* 2000 samples.*until_certified")
        assert c.n_observations == 0  # nothing was flown
        flown = c.drive(start, field, allow_uncertified=True)
        assert not flown.certified and flown.collided  # what the loop did before
        assert any(e["event"] == "uncertified_start" for e in c.events)
        # Refining until the start is covered: the prior game at 4000 samples certifies it.
        result = c.advance(until_certified=start)
        assert result["certified"] and c.why_uncertified(start) is None
        assert c.certifying(start)[0]["samples"] == 4000
        run = c.drive(start, field)
        assert run.certified and run.reached and not run.collided
    # A cap below what is needed refines and reports failure instead.
    with sp.AnytimeController(*wall_with_gap(), conservative_bound=0.5, max_samples=8000) as c:
        c.advance(samples=500)
        assert not c.advance(until_certified=start, samples=2000)["certified"]
        assert "2000 samples" in c.why_uncertified(start)


def test_learned_sets_never_exceed_the_prior_bound():
    """The learned game's bound is at most R: 0.5 (not the box corner 0.707), and a valid
    prior R = 0.75 is no longer rejected as a bound of 1.06 above the control authority."""
    field = jet_through_the_gap()
    for prior in (0.5, 0.75):
        with sp.AnytimeController(*problem(), conservative_bound=prior, max_samples=3000,
                                  sets="boxes") as c:
            c.advance(samples=3000)
            c.drive(START, field)
            c.drive([0.1, 0.3], field)
            c.advance()
            learned = [g for g in c.bank if g["kind"] == "boxes"]
            assert learned and learned[0]["bound"] <= prior
            assert learned[0]["converged"]


def test_the_set_grid_is_fine_enough_to_keep_what_paths_teach():
    # Data along two paths (one per route around the block) cover a tube about three data
    # spacings wide. A node keeps a learned set only if its neighbours are covered too, so on
    # the fixed 41 x 41 grid once used nothing is learned: guaranteed times equal the prior's.
    # The grid has a spacing of a quarter of the coverage radius, here capped at 200 per axis:
    # measured 1.2 % and 1.5 % below the prior's with the steering margins (1.6 % and 3.4 %
    # without; 7.0 % and 5.5 % when the margins could lower the nearest sample's time, whose
    # claims failed near obstacles: a smaller learned set shortens the margins, but no longer
    # below the nearest sample's time). (Before the sensor samples
    # were aligned with the control updates the residuals were wrong by up to 0.26, the fit
    # smooth, the coverage radius 0.03 and the gains 12-13 %: they came from noise.)
    world, dyn, goal = block_between_two_routes()
    truth = current_along_the_lower_route()
    prior = sp.Planner(world, dyn, goal, disturbance_bound=0.5, seed=0)
    prior.solve(max_samples=8000)
    starts = np.array([[0.1, 0.53], [0.1, 0.47]])
    data = []
    for s in starts:
        run = prior.rollout(s, truth, sensor_period_secs=0.01)
        data.append(sp.residuals(run.times, run.states, run.controls, dyn, method="flow"))
    x, y = np.vstack([d[0] for d in data]), np.vstack([d[1] for d in data])
    est = sp.Estimator().fit(x, y)
    grid = sp.controller.set_grid(np.zeros(2), np.ones(2), est.coverage_radius())
    assert grid == 200
    prior_times = prior.time_to_goal(starts)
    for nodes, low, high in ((sp.controller.SET_GRID, 0.995, 1.0), (grid, 0.9, 0.993)):
        boxes = est.disturbance_field([0, 0], [1, 1], (nodes, nodes), prior_bound=0.5)
        # Sound where the data are: the truth lies in every set there.
        assert all(boxes.contains(p, d) for p, d in zip(x[::5], truth(x[::5])))
        learned = prior.derive(disturbance=boxes)
        learned.solve(max_samples=8000)
        ratio = learned.time_to_goal(starts) / prior_times
        assert np.all((ratio >= low) & (ratio <= high)), (nodes, ratio)


def learning_in_a_vortex():
    """A controller after three runs from START in a vortex, with a learned boxes game."""
    world, dyn, goal = problem()
    field = sp.VortexField(center=[0.5, 0.5], strength=0.2)
    c = sp.AnytimeController(world, dyn, goal, conservative_bound=0.5, max_samples=4000)
    for k in range(3):
        c.advance(samples=2000 if k == 0 else None)
        c.select(START)
        c.drive(START, field)
    return c, field


def test_a_pickled_controller_flies_and_learns_as_the_original():
    # Mid-learning, with a boxes game in the bank (a grid set clipped to the prior ball) and
    # a fit possibly still running: the copy has the same bank, data and events, flies the
    # same run, and refines to the same bank.
    import pickle

    c, field = learning_in_a_vortex()
    assert any(g["kind"] == "boxes" for g in c.bank)
    d = pickle.loads(pickle.dumps(c))
    assert d.bank == c.bank and d.events == c.events
    assert np.array_equal(d.data()[0], c.data()[0]) and np.array_equal(d.data()[1], c.data()[1])
    a, b = c.drive(START, field), d.drive(START, field)
    assert np.array_equal(a.states, b.states) and a.certified_time == b.certified_time
    c.advance()
    d.advance()
    assert d.bank == c.bank
    c.close()
    d.close()


def test_control_passes_a_learned_input_only_where_the_prior_filter_admits_it():
    # Under "prior", control() filters statelessly: the returned input is the learned game's
    # only where the filter over the prior admits it, the prior's own input elsewhere.
    c, field = learning_in_a_vortex()
    c.advance()
    prior = max((g for g in c.games if g.kind == "prior"), key=lambda g: g.samples).planner
    filt = sp.SafetyFilter(prior)
    # Beside the wall, where the learned game's tighter set lets it pass closer than the
    # prior's bound allows (measured: 71 of 3 000 such states replaced).
    rng = np.random.default_rng(4)
    states = np.c_[rng.uniform(0.3, 0.4, 1000), rng.uniform(0.0, 0.8, 1000)]
    states = states[np.isfinite(prior.time_to_goal(states))]
    learned = replaced = 0
    for x in states:
        u = c.control(x)
        game = c.active_game
        if game.kind == "prior":
            continue
        raw = c.active_planner.control(x)
        if np.array_equal(u, raw) and filt.admissible(x, raw):
            learned += 1
        else:
            assert not filt.admissible(x, raw) and np.array_equal(u, prior.control(x))
            replaced += 1
    assert learned > 0 and replaced > 0, (learned, replaced)
    c.close()
