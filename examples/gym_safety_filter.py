"""A random policy in the default scenario, with and without the certified safety filter.

Each episode starts at a random state the prior game certifies and lets a policy that draws a
uniform random action every control period fly for up to 3 s under the scenario's true field
(a vortex, inside the prior bound). Without the filter the policy hits the wall or leaves the
workspace in most episodes; with :class:`safeplan.gym.SafetyFilterWrapper` it never does, and
the filter says how often it stepped in.

Usage::

    python examples/gym_safety_filter.py                  # 200 episodes each way
    python examples/gym_safety_filter.py --episodes 20 --samples 2000
"""

from __future__ import annotations

import argparse

import numpy as np

import safeplan as sp
from safeplan.gym import SafeplanEnv, SafetyFilterWrapper


def fly(env, starts, rng) -> dict[str, int]:
    """Counts of unsafe ends (collision or exit), goal entries and interventions."""
    counts = {"episodes": 0, "unsafe": 0, "reached": 0, "steps": 0, "interventions": 0}
    for start in starts:
        env.reset(options={"start": start})
        terminated = truncated = False
        while not (terminated or truncated):
            action = rng.uniform(env.action_space.low, env.action_space.high)
            _, _, terminated, truncated, info = env.step(action)
            counts["steps"] += 1
            counts["interventions"] += bool(info.get("intervened", False))
        counts["episodes"] += 1
        counts["unsafe"] += bool(info["collided"] or info["exited"])
        counts["reached"] += bool(info["reached"])
    return counts


def main(argv: list[str] | None = None) -> dict[str, dict[str, int]]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--samples", type=int, default=4000, help="samples of the prior game")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    env = SafeplanEnv(max_episode_secs=3.0)
    prior = env.prior_planner(max_samples=args.samples)
    starts = sp.sample_starts(prior, args.episodes, seed=args.seed)
    results = {
        "unfiltered": fly(env, starts, np.random.default_rng(args.seed)),
        "filtered": fly(SafetyFilterWrapper(env, prior), starts, np.random.default_rng(args.seed)),
    }
    for name, c in results.items():
        print(
            f"{name:>10}: {c['unsafe']} of {c['episodes']} episodes collided or left the "
            f"workspace, {c['reached']} reached the goal, {c['interventions']} of {c['steps']} "
            "actions replaced"
        )
    return results


if __name__ == "__main__":
    main()
