"""Your own dynamics (``sp.control_affine``): the table against the functions, the planner on
it against the built-in model of the same form, wrong constants, bad input, persistence."""

import pickle
import re

import numpy as np
import pytest

import safeplan as sp
from checks import raises_documented


def unicycle_f(X):
    return np.stack([np.cos(X[:, 2]), np.sin(X[:, 2]), np.zeros(len(X))], axis=1)


def unicycle_G(X):
    out = np.zeros((len(X), 3, 1))
    out[:, 2, 0] = 1.0
    return out


def custom_unicycle(nodes=(2, 2, 257), **kw):
    return sp.control_affine(unicycle_f, unicycle_G, E=np.eye(3)[:, :2],
                             control_set=sp.Box([-2.0], [2.0]),
                             state_lower=[0, 0, -np.pi], state_upper=[1, 1, np.pi],
                             nodes=list(nodes), angles=[2], **kw)


def world_and_goal():
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    return world, sp.Ball(center=[0.8, 0.8], radius=0.1)


def test_the_table_is_the_functions_within_its_interpolation_error():
    dyn = custom_unicycle()
    assert (dyn.state_dim, dyn.control_dim, dyn.disturbance_dim) == (3, 1, 2)
    assert dyn.periods == [None, None, 2 * np.pi]
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(0, 1, 500), rng.uniform(0, 1, 500),
                         rng.uniform(-np.pi, np.pi, 500)])
    U = rng.uniform(-2, 2, (500, 1))
    D = rng.uniform(-0.1, 0.1, (500, 2))
    truth = sp.Unicycle(speed=1.0, max_turn_rate=2.0).rate(X, U, D)
    spacing = 2 * np.pi / 256
    # Linear interpolation of cos and sin errs by at most spacing² / 8.
    assert np.abs(dyn.rate(X, U, D) - truth).max() <= spacing**2 / 8 + 1e-12
    c = dyn.constants
    assert c["max_speed"] == pytest.approx(np.sqrt(5), rel=1e-9)
    assert 0.99 < c["lipschitz"] <= 1.0
    assert c["metric_weights"] == pytest.approx([1, 1, 0.5])


def test_planner_on_the_table_matches_the_built_in_model():
    # Same game, same samples: the values agree to the table's error wherever both certify
    # (measured at 4000 samples: kernel 0.146 both, mean |dT| 0.0005).
    world, goal = world_and_goal()
    planners = []
    for dyn in (sp.Unicycle(speed=1.0, max_turn_rate=2.0), custom_unicycle()):
        p = sp.Planner(world, dyn, goal, disturbance_bound=0.1, seed=0, initial_samples=4000)
        p.solve(max_samples=4000)
        planners.append(p)
    rng = np.random.default_rng(1)
    X = np.column_stack([rng.uniform(0, 1, 3000), rng.uniform(0, 1, 3000),
                         rng.uniform(-np.pi, np.pi, 3000)])
    X = X[world.is_free(X[:, :2])]
    T_b, T_c = (p.time_to_goal(X) for p in planners)
    kb, kc = np.isfinite(T_b).mean(), np.isfinite(T_c).mean()
    assert kb > 0.1 and abs(kb - kc) < 0.01
    both = np.isfinite(T_b) & np.isfinite(T_c)
    assert np.abs(T_b[both] - T_c[both]).mean() < 0.005


def test_a_certified_state_of_the_table_reaches_the_goal_against_constant_fields():
    world, goal = world_and_goal()
    p = sp.Planner(world, custom_unicycle(), goal, disturbance_bound=0.1, seed=0)
    p.solve(max_samples=4000)
    starts = sp.sample_starts(p, 30, seed=2)
    for a in np.linspace(0, 2 * np.pi, 4, endpoint=False):
        field = sp.UniformField([0.099 * np.cos(a), 0.099 * np.sin(a)])
        result = sp.monte_carlo(p, starts, field)
        assert not result.collided.any() and not result.exited.any() and result.reached.all()
        # Within the claim, up to the tolerance soundness.py states for 3-D systems (1.39).
        assert np.all(result.time_to_goal <= 1.4 * result.certified_time)


def test_a_coarse_table_is_refused_with_advice():
    with pytest.raises(sp.InvalidParameterError, match="give more nodes"):
        custom_unicycle(nodes=(2, 2, 9))


def test_declared_constants_are_checked_against_the_functions():
    with pytest.raises(sp.InvalidParameterError, match="max_speed"):
        custom_unicycle(max_speed=1.5)
    with pytest.raises(sp.InvalidParameterError, match="lipschitz"):
        custom_unicycle(lipschitz=0.5)
    ok = custom_unicycle(max_speed=3.0, lipschitz=2.0)
    assert ok.constants["max_speed"] == 3.0 and ok.constants["lipschitz"] == 2.0


def test_a_sharp_bump_between_nodes_fails_the_declared_constant_not_silently():
    # f has a spike the nodes miss: the table's own constants are small, the function's are
    # not, and a declared speed that holds for the table is caught at the check states.
    def f(X):
        return np.stack([1 + 5 * np.exp(-((X[:, 0] - 0.51) / 0.01) ** 2), 0 * X[:, 0]], axis=1)

    def G(X):
        return np.tile(np.eye(2), (len(X), 1, 1))

    args = dict(E=np.eye(2), control_set=sp.Ball([0.0, 0.0], 1.0), state_lower=[0, 0],
                state_upper=[1, 1], nodes=[11, 2])
    with pytest.raises(sp.InvalidParameterError):
        sp.control_affine(f, G, **args, tolerance=10.0, max_speed=2.5)


@pytest.mark.parametrize(
    ("kw", "cls", "fragment"),
    [
        (dict(f=lambda X: np.zeros((len(X), 2))), sp.DimensionError, "f must return shape"),
        (dict(G=lambda X: np.zeros((len(X), 3))), sp.DimensionError, "G must return shape"),
        (dict(f=lambda X: np.full((len(X), 3), np.nan)), sp.InvalidParameterError, "not finite"),
        (dict(nodes=[2, 2]), sp.DimensionError, "nodes"),
        (dict(nodes=[2, 2, 1]), sp.InvalidParameterError, "at least 2"),
        (dict(state_upper=[1, 1]), sp.DimensionError, "state_upper"),
        (dict(angles=[5]), sp.InvalidParameterError, "angles"),
        (dict(angles=[0]), sp.InvalidParameterError, "angles"),
        (dict(state_lower=[0, 0, -3.0]), sp.InvalidParameterError, "[−π, π]"),
        (dict(E=np.eye(2)), sp.DimensionError, "E"),
        (dict(tolerance=0.0), sp.InvalidParameterError, "tolerance"),
        (dict(position_dim=4), sp.InvalidParameterError, "position_dim"),
    ],
)
def test_bad_input_raises_a_documented_error(kw, cls, fragment):
    args = dict(f=unicycle_f, G=unicycle_G, E=np.eye(3)[:, :2], control_set=sp.Box([-2.0], [2.0]),
                state_lower=[0, 0, -np.pi], state_upper=[1, 1, np.pi], nodes=[2, 2, 257],
                angles=[2])
    args.update(kw)
    raises_documented(lambda: sp.control_affine(**args), cls, re.escape(fragment))


def test_the_table_must_cover_the_workspace():
    world = sp.World(lower=[0, 0], upper=[2, 1])
    with pytest.raises(sp.InvalidParameterError, match="do not cover the workspace"):
        sp.Planner(world, custom_unicycle(), sp.Ball(center=[1.8, 0.8], radius=0.1),
                   disturbance_bound=0.1)


def test_pickles_of_the_dynamics_and_its_planners_keep_the_table():
    dyn = custom_unicycle(nodes=(2, 2, 129))
    copy = pickle.loads(pickle.dumps(dyn))
    X = np.array([[0.3, 0.4, 1.0], [0.9, 0.1, -2.5]])
    U = np.array([[0.5], [-1.0]])
    assert np.array_equal(copy.rate(X, U), dyn.rate(X, U)) and copy.nodes == [2, 2, 129]
    world, goal = world_and_goal()
    p = sp.Planner(world, dyn, goal, disturbance_bound=0.1, seed=0)
    p.solve(max_samples=1000)
    q = pickle.loads(pickle.dumps(p))
    assert type(q.dynamics).__name__ == "ControlAffineDynamics"
    states = sp.sample_starts(p, 5, seed=0)
    assert np.array_equal(q.time_to_goal(states), p.time_to_goal(states))


def test_a_goal_on_the_full_state_asks_the_table_to_arrive_at_rest():
    def f(X):
        return np.concatenate([X[:, 2:], np.zeros((len(X), 2))], axis=1)

    def G(X):
        out = np.zeros((len(X), 4, 2))
        out[:, 2, 0] = out[:, 3, 1] = 1.0
        return out

    dyn = sp.control_affine(f, G, E=np.eye(4)[:, 2:], control_set=sp.Ball([0.0, 0.0], 1.0),
                            state_lower=[0, 0, -1, -1], state_upper=[1, 1, 1, 1], nodes=2)
    world = sp.World(lower=[0, 0], upper=[1, 1])
    goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
    rest = sp.Planner(world, dyn, goal, disturbance_bound=0.05, seed=0,
                      goal_lower=[-0.1, -0.1], goal_upper=[0.1, 0.1])
    free = sp.Planner(world, dyn, goal, disturbance_bound=0.05, seed=0)
    for p in (rest, free):
        p.solve(max_samples=6000)
    # Inside the goal at speed the free goal is reached, the goal at rest is not yet: it needs
    # braking (or a loop back); from rest further away both are reached, the one at rest later.
    fast = [0.8, 0.8, 0.7, 0.7]
    assert free.time_to_goal(fast) == 0.0 and rest.time_to_goal(fast) > 0.1
    still = [0.3, 0.3, 0.0, 0.0]
    assert free.time_to_goal(still) < rest.time_to_goal(still) < np.inf


def test_a_state_dependent_e_drives_the_table_and_its_residuals():
    # A unicycle pushed along its heading only (a gust on its forward speed): E(x) = (cos θ,
    # sin θ, 0). The table's rate matches, flow residuals recover a constant gust, and central
    # differences, which divide by one E, are refused.
    def E(X):
        out = np.zeros((len(X), 3, 1))
        out[:, 0, 0], out[:, 1, 0] = np.cos(X[:, 2]), np.sin(X[:, 2])
        return out

    dyn = sp.control_affine(unicycle_f, unicycle_G, E=E, control_set=sp.Box([-2.0], [2.0]),
                            state_lower=[0, 0, -np.pi], state_upper=[1, 1, np.pi],
                            nodes=[2, 2, 257], angles=[2])
    assert dyn.disturbance_varies and dyn.disturbance_dim == 1
    X = np.array([[0.5, 0.5, 0.3], [0.2, 0.8, -2.0]])
    rate = dyn.rate(X, np.array([[0.5], [-1.0]]), np.array([[0.2], [0.2]]))
    np.testing.assert_allclose(rate[:, :2], 1.2 * np.c_[np.cos(X[:, 2]), np.sin(X[:, 2])],
                               atol=1e-4)
    world, goal = world_and_goal()
    p = sp.Planner(world, dyn, goal, disturbance_bound=0.2, seed=0)
    p.solve(max_samples=2000)
    start = sp.sample_starts(p, 1, seed=0)[0]
    run = p.rollout(start, sp.UniformField([0.15]))
    assert run.reached and not run.collided
    _, d = sp.residuals(run.times, run.states, run.controls, dyn, method="flow")
    assert np.abs(d - 0.15).max() < 1e-3
    with pytest.raises(sp.InvalidParameterError, match="method='flow'"):
        sp.residuals(run.times, run.states, run.controls, dyn)
    with pytest.raises(sp.InvalidParameterError, match="from E at the state"):
        sp.control_affine(unicycle_f, unicycle_G, E=E, control_set=sp.Box([-2.0], [2.0]),
                          state_lower=[0, 0, -np.pi], state_upper=[1, 1, np.pi],
                          nodes=[2, 2, 9], angles=[2], tolerance=0.05)
