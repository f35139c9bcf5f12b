"""The gymnasium environment and the safety-filter wrapper."""

import importlib.util
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import safeplan as sp

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from safeplan.gym import ENV_ID, SafeplanEnv, SafetyFilterWrapper  # noqa: E402

PERIOD = 0.05


@pytest.fixture(scope="module")
def prior():
    """The default scenario's prior game (R = 0.5), solved once."""
    env = SafeplanEnv()
    return env.prior_planner(max_samples=4000)


def unicycle_planner(scenario):
    """The scenario's world and goal with a unicycle (speed 1, turn rate 2) against 0.1."""
    car = sp.Unicycle(speed=1.0, max_turn_rate=2.0)
    return sp.Planner(scenario.world, car, scenario.goal, disturbance_bound=0.1, seed=0)


def toward_goal(state):
    """Full speed straight at the goal's centre (blind to the wall)."""
    direction = np.array([0.8, 0.8]) - state[:2]
    return direction / max(np.linalg.norm(direction), 1e-12)


def test_the_environment_passes_gymnasiums_checker():
    env = gymnasium.make(ENV_ID, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's warnings are failures here
        check_env(env.unwrapped, skip_render_check=False)
    frame = env.unwrapped.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3  # not blank


def test_an_episode_steps_the_same_simulator_as_simulate():
    """The environment's path under a feedback equals ``simulate``'s with the same feedback
    and control period: one simulator, stepped a period at a time."""
    scenario = sp.default_scenario()
    # A start from which the straight line misses the wall, so that the run reaches the goal.
    start = np.array([0.75, 0.2])
    env = SafeplanEnv(scenario, control_period_secs=PERIOD)
    obs, info = env.reset(options={"start": start})
    states, total = [obs], 0.0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(toward_goal(obs))
        states.append(obs)
        total += reward
    assert info["reached"] and not info["collided"] and not info["exited"]
    assert math.isclose(-total, info["t"], rel_tol=1e-12)
    run = sp.simulate(
        lambda t, x: toward_goal(x),
        start,
        scenario.field,
        planner=env.planner,
        control_period_secs=PERIOD,
        sensor_period_secs=PERIOD,
    )
    assert run.reached
    assert len(run.states) == len(states)
    np.testing.assert_allclose(np.array(states), run.states, atol=1e-9)
    assert math.isclose(run.time_to_goal, info["t"], abs_tol=1e-9)


def test_a_collision_terminates_the_episode():
    env = SafeplanEnv(disturbance=None)
    env.reset(options={"start": [0.3, 0.3]})
    for _ in range(100):
        _, _, terminated, truncated, info = env.step(np.array([1.0, 0.0]))  # into the wall
        if terminated or truncated:
            break
    assert terminated and info["collided"] and not info["reached"]
    assert 0.08 <= info["t"] <= 0.15  # the wall is 0.1 away at speed 1
    with pytest.raises(sp.InvalidParameterError, match="reset"):
        env.step(np.array([-1.0, 0.0]))
    env.reset(options={"start": [0.3, 0.3]})
    env.step(np.array([-1.0, 0.0]))  # a new episode steps again


def test_time_out_truncates_and_actions_saturate():
    env = SafeplanEnv(disturbance=None, max_episode_secs=0.3)
    env.reset(options={"start": [0.2, 0.2]})
    steps = 0
    truncated = terminated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(np.array([0.0, 0.0]))
        steps += 1
    assert truncated and not terminated and steps == 6
    np.testing.assert_allclose(obs, [0.2, 0.2])
    # An action of norm 10 is clipped to the speed 1: 0.05 moved in one period.
    env.reset(options={"start": [0.2, 0.2]})
    obs, *_ = env.step(np.array([10.0, 0.0]))
    np.testing.assert_allclose(obs, [0.25, 0.2], atol=1e-12)


def test_a_callable_disturbance_sees_the_episodes_time():
    seen = []

    def push(t, position):
        seen.append(t)
        return np.zeros(2)

    env = SafeplanEnv(disturbance=push)
    env.reset(options={"start": [0.2, 0.2]})
    for _ in range(3):
        env.step(np.zeros(2))
    assert min(seen) == 0.0 and 2 * PERIOD < max(seen) <= 3 * PERIOD + 1e-12
    env.reset(options={"start": [0.2, 0.2]})
    seen.clear()
    env.step(np.zeros(2))
    assert max(seen) <= PERIOD + 1e-12


def test_random_starts_are_seeded_and_free():
    env = SafeplanEnv(random_start=True)
    a, _ = env.reset(seed=3)
    b, _ = env.reset(seed=3)
    c, _ = env.reset(seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    world = env.scenario.world
    starts = np.array([env.reset()[0] for _ in range(50)])
    assert world.is_free(starts).all() and not env.scenario.goal.contains(starts).any()


def test_spaces_follow_the_dynamics():
    scenario = sp.default_scenario()
    uni = unicycle_planner(scenario)
    env = SafeplanEnv(scenario, planner=uni, disturbance=None)
    np.testing.assert_allclose(env.observation_space.low, [0, 0, -np.pi])
    np.testing.assert_allclose(env.observation_space.high, [1, 1, np.pi])
    np.testing.assert_allclose(env.action_space.low, [-2.0])
    obs, _ = env.reset(options={"start": [0.2, 0.2, 0.0]})
    obs, *_ = env.step(np.array([0.0]))
    np.testing.assert_allclose(obs, [0.25, 0.2, 0.0], atol=1e-12)
    di = sp.Planner(
        scenario.world,
        sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.5),
        scenario.goal,
        disturbance_bound=0.1,
    )
    env = SafeplanEnv(scenario, planner=di, disturbance=None)
    np.testing.assert_allclose(env.observation_space.high, [1, 1, 0.5, 0.5])


@pytest.mark.parametrize(
    "kwargs, error",
    [
        ({"control_period_secs": 0.0}, sp.InvalidParameterError),
        ({"max_episode_secs": float("nan")}, sp.InvalidParameterError),
        ({"render_mode": "human"}, sp.InvalidParameterError),
        ({"disturbance": "windy"}, sp.InvalidParameterError),
        ({"disturbance": 3.0}, sp.InvalidParameterError),
    ],
)
def test_bad_settings_are_refused(kwargs, error):
    with pytest.raises(error):
        SafeplanEnv(**kwargs)


def test_bad_actions_and_starts_are_refused():
    env = SafeplanEnv()
    env.reset()
    with pytest.raises(sp.DimensionError):
        env.step(np.zeros(3))
    with pytest.raises(sp.InvalidParameterError):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(sp.InvalidProblemError):
        env.reset(options={"start": [0.5, 0.3]})  # inside the wall
    with pytest.raises(sp.InvalidProblemError):
        env.reset(options={"start": [1.5, 0.3]})  # outside the workspace


def test_the_filter_keeps_a_random_policy_safe(prior):
    """A random policy from random certified starts: unfiltered it collides or leaves the
    workspace in most episodes; filtered, never, under the scenario's field (inside the prior
    bound) and under the obstacle-seeking member of the adversary suite."""
    rng = np.random.default_rng(0)
    starts = sp.sample_starts(prior, 20, seed=5)
    raw = SafeplanEnv(planner=prior, max_episode_secs=3.0)
    unsafe_raw = 0
    for start in starts:
        raw.reset(options={"start": start})
        terminated = truncated = False
        while not (terminated or truncated):
            _, _, terminated, truncated, info = raw.step(rng.uniform(-1, 1, 2))
        unsafe_raw += info["collided"] or info["exited"]
    assert unsafe_raw >= 15, unsafe_raw  # measured: 19 of 20
    seeking = next(a for a in sp.adversaries(prior) if a.kind == "obstacle_seeking")
    for disturbance in ("scenario", seeking):
        env = SafetyFilterWrapper(
            SafeplanEnv(planner=prior, disturbance=disturbance, max_episode_secs=3.0), prior
        )
        unsafe = interventions = 0
        for start in starts:
            _, info = env.reset(options={"start": start})
            assert math.isfinite(info["guaranteed_time"])
            terminated = truncated = False
            while not (terminated or truncated):
                _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
                interventions += info["intervened"]
            unsafe += info["collided"] or info["exited"]
        assert unsafe == 0
        assert interventions > 0


def test_the_filter_leaves_a_certified_action_alone(prior):
    env = SafetyFilterWrapper(SafeplanEnv(planner=prior), prior)
    start = sp.sample_starts(prior, 1, seed=1)[0]
    env.reset(options={"start": start})
    certified = prior.control(start[None, :])[0]
    _, _, _, _, info = env.step(certified)
    assert not info["intervened"]
    np.testing.assert_allclose(info["applied_action"], certified)


def test_the_filter_refuses_uncertified_starts():
    """A unicycle 0.02 from the wall and facing it cannot turn away in time: no guarantee."""
    scenario = sp.default_scenario()
    car = unicycle_planner(scenario)
    car.solve(max_samples=4000)
    uncertified = np.array([0.38, 0.3, 0.0])
    assert not np.isfinite(car.time_to_goal(uncertified[None, :])[0])
    env = SafetyFilterWrapper(SafeplanEnv(planner=car, disturbance=None), car)
    with pytest.raises(sp.UncertifiedStartError):
        env.reset(options={"start": uncertified})
    lenient = SafetyFilterWrapper(
        SafeplanEnv(planner=car, disturbance=None), car, require_certified_start=False
    )
    _, info = lenient.reset(options={"start": uncertified})
    assert info["guaranteed_time"] == math.inf


def test_the_filter_needs_a_solved_prior():
    env = SafeplanEnv()
    with pytest.raises(sp.NotFittedError):
        SafetyFilterWrapper(env, env.planner)


def test_the_example_runs_and_the_filter_holds():
    """examples/gym_safety_filter.py, briefly: the same counts the README quotes, in kind."""
    path = Path(__file__).resolve().parents[1] / "examples" / "gym_safety_filter.py"
    spec = importlib.util.spec_from_file_location("gym_safety_filter", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    results = module.main(["--episodes", "12", "--samples", "2000"])
    assert results["filtered"]["unsafe"] == 0 and results["filtered"]["interventions"] > 0
    assert results["unfiltered"]["unsafe"] >= 6  # 165 of 200 at 4000 samples
