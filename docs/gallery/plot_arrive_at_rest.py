"""
A double integrator asked to arrive at rest
===========================================

A goal can bound the coordinates beyond the position: here a planar double integrator (state
``(x, y, v_x, v_y)``, ``|a| ≤ 1``) must reach the disc with ``|v_x|, |v_y| ≤ 0.1``, not just
pass through it. Stopping costs time: the same start is certified at a larger time, and the
paths brake before the goal instead of crossing it at full speed.
"""

import matplotlib.pyplot as plt
import numpy as np

import safeplan as sp
from safeplan.plotting import plot_world

world = sp.World(lower=[0, 0], upper=[1, 1],
                 obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.5])])
goal = sp.Ball(center=[0.8, 0.8], radius=0.12)
dynamics = sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.6)
start = np.array([0.15, 0.2, 0.0, 0.0])
fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
for ax, bounds in zip(axes, (None, 0.1)):
    options = {} if bounds is None else {"goal_lower": [-bounds] * 2, "goal_upper": [bounds] * 2}
    planner = sp.Planner(world, dynamics, goal, disturbance_bound=0.1, seed=0, **options)
    planner.solve(max_samples=6000)
    seeking = next(a for a in sp.adversaries(planner) if a.name == "obstacle-seeking")
    run = planner.rollout(start, seeking, sensor_period_secs=0.02, dt_secs=0.01)
    plot_world(world, goal, ax=ax)
    speed = np.linalg.norm(run.states[:, 2:], axis=1)
    points = ax.scatter(run.states[:, 0], run.states[:, 1], c=speed, cmap="plasma", vmin=0,
                        vmax=0.85, s=6)
    name = "through the goal" if bounds is None else "at rest, |v_i| ≤ 0.1"
    ax.set_title(f"{name}: certified {planner.time_to_goal(start):.2f} s, "
                 f"arrives at |v| = {speed[-1]:.2f}")
fig.colorbar(points, ax=axes, label="speed |v| [m/s]")
