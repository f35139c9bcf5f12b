"""
A safety filter under a random policy (gymnasium)
=================================================

:class:`safeplan.gym.SafeplanEnv` is a scenario as a gymnasium environment;
:class:`~safeplan.gym.SafetyFilterWrapper` puts the certified safety filter between any policy
and the robot: an action whose motion could leave the prior game's capture basin is replaced by
the certified one. A policy of uniform random actions is flown from the same certified starts
with and without the filter.
"""

import matplotlib.pyplot as plt
import numpy as np

import safeplan as sp
from safeplan.gym import SafeplanEnv, SafetyFilterWrapper
from safeplan.plotting import plot_world

env = SafeplanEnv(max_episode_secs=3.0)
prior = env.prior_planner(max_samples=3000)
starts = sp.sample_starts(prior, 20, seed=0)


def fly(env, rng):
    ends, paths = [], []
    for start in starts:
        obs, _ = env.reset(options={"start": start})
        path, done = [obs[:2]], False
        while not done:
            obs, _, terminated, truncated, info = env.step(
                rng.uniform(env.action_space.low, env.action_space.high))
            path.append(obs[:2])
            done = terminated or truncated
        ends.append("unsafe" if info["collided"] or info["exited"] else
                    "reached" if info["reached"] else "time-out")
        paths.append(np.array(path))
    return ends, paths


fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
for ax, (name, wrapped) in zip(axes, [("unfiltered", env),
                                      ("filtered", SafetyFilterWrapper(env, prior))]):
    ends, paths = fly(wrapped, np.random.default_rng(0))
    plot_world(env.scenario.world, env.scenario.goal, ax=ax)
    for path, end in zip(paths, ends):
        ax.plot(path[:, 0], path[:, 1], color="tab:red" if end == "unsafe" else "tab:blue",
                lw=0.8)
    ax.set_title(f"{name}: {ends.count('unsafe')} of {len(ends)} unsafe, "
                 f"{ends.count('reached')} reached")
