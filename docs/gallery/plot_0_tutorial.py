"""
Tutorial: from a world to a learning robot
==========================================

A point robot in the unit square must reach a disc behind a wall, in minimum time, against an
unknown current of which only a bound ``|d| ≤ R`` is known. This tutorial builds the problem,
solves the game, reads its certificate, flies the feedback against strong adversaries, and lets
the robot learn the current and tighten its plan.
"""

# %%
# The problem
# -----------
# A world is a box with obstacles; the goal a region; the dynamics ``ẋ = u + d`` with
# ``|u| ≤ 1``.
import matplotlib.pyplot as plt
import numpy as np

import safeplan as sp
from safeplan.plotting import plot_kernels, plot_value

world = sp.World(lower=[0, 0], upper=[1, 1],
                 obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
dynamics = sp.SingleIntegrator(dim=2, max_speed=1.0)

# %%
# The game against the prior bound
# --------------------------------
# ``solve`` is anytime: it refines in epochs until the sample budget or the time limit, and can
# be called again to refine further.
planner = sp.Planner(world, dynamics, goal, disturbance_bound=0.3, seed=0)
report = planner.solve(max_samples=8000)
print(report.status, report.samples, "samples")

# %%
# The certificate: from a state with a finite ``time_to_goal`` the feedback reaches the goal
# without collision, within that time, under every disturbance with ``|d| ≤ 0.3``.
start = np.array([0.1, 0.1])
print("guaranteed time from the start:", planner.time_to_goal(start))
print("why (0.5, 0.5) is not certified:", planner.why_uncertified([0.5, 0.5]))

# %%
# The claim is checked against an adversary suite, not only the planner's own worst case: the
# constant fields at the disturbance set's vertices, a field pushing towards the nearest
# obstacle, switching and random fields, and the gradient adversary.
starts = sp.sample_starts(planner, 20, seed=1)
worst = 0.0
for adversary in sp.adversaries(planner):
    runs = sp.monte_carlo(planner, starts, adversary)
    assert runs.reached.all() and not runs.collided.any(), adversary.name
    worst = max(worst, float(np.max(runs.time_to_goal / runs.certified_time)))
print(f"{len(sp.adversaries(planner))} adversaries x 20 starts: all reached, "
      f"largest flown / certified time {worst:.3f}")

# %%
# The value function and a path flown against the obstacle-seeking adversary:
seeking = next(a for a in sp.adversaries(planner) if a.name == "obstacle-seeking")
path = planner.rollout(start, seeking)
fig, ax = plot_value(planner, trajectories=[path.states])
_ = ax.set_title("time to goal against |d| ≤ 0.3; a path under the obstacle-seeking push")

# %%
# Learning the current
# --------------------
# The true current is a vortex of strength 0.2, unknown to the robot. The
# :class:`~safeplan.AnytimeController` starts from the prior game, learns the current from its
# own residuals after each run, and adds games against the learned sets. Under the default
# guarantee (``"prior"``) safety rests on the prior bound alone: a learned game's input is used
# only where the prior game still certifies what follows.
current = sp.VortexField(center=[0.5, 0.5], strength=0.2)
controller = sp.AnytimeController(world, dynamics, goal, conservative_bound=0.5,
                                  max_samples=8000, seed=0)
for episode in range(4):
    controller.advance(samples=2000 if episode == 0 else None)
    controller.select(start)
    run = controller.drive(start, current)
    print(f"episode {episode + 1}: game {controller.active_game.kind:6s} flown "
          f"{run.time_to_goal:.3f} s, guaranteed {run.certified_time:.3f} s "
          f"({run.guarantee}), collided: {run.collided}")
_ = controller.advance()

# %%
# The guaranteed time stays the prior's under ``"prior"``; what the data buy shows in the
# learned game's own times, which ``guarantee="confidence"`` would claim (at level ``1 − α``).
# Here the prior game and the newest learned game, on one colour scale:
prior = next(g for g in controller.games if g.kind == "prior" and g.converged())
learned = [g for g in controller.games if g.kind == "boxes" and g.converged()][-1]
fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), layout="constrained")
for i, (ax, game) in enumerate(zip(axes, (prior, learned))):
    plot_value(game.planner, ax=ax, vmin=0.0, vmax=3.0, resolution=101, colorbar=i == 1)
    ax.set_title(f"{game.kind} game: {game.planner.time_to_goal(start):.2f} s from the start")
controller.close()

# %%
# Where each game certifies, on one plot (a single integrator faster than the current is
# certified almost everywhere; the unicycle example shows basins that differ):
_ = plot_kernels([prior.planner, learned.planner], labels=["prior", "learned"], resolution=101)
