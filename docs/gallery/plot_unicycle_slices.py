"""
A unicycle: slices of a 3-D value function
==========================================

A unicycle moves at constant speed and turns at a bounded rate; its state is ``(x, y, θ)``.
Its time to goal depends on the heading, so :func:`~safeplan.plotting.plot_value` draws slices
at a held heading, here side by side on one colour scale (``vmin``/``vmax``), and
:func:`~safeplan.plotting.plot_kernels` compares the capture basins of two disturbance bounds
on one slice.
"""

import matplotlib.pyplot as plt
import numpy as np

import safeplan as sp
from safeplan.plotting import plot_kernels, plot_value

world = sp.World(lower=[0, 0], upper=[1, 1],
                 obstacles=[sp.Box(lower=[0.4, 0.0], upper=[0.6, 0.55])])
goal = sp.Ball(center=[0.8, 0.8], radius=0.12)
unicycle = sp.Unicycle(speed=0.5, max_turn_rate=3.0)
planner = sp.Planner(world, unicycle, goal, disturbance_bound=0.05, seed=0)
planner.solve(max_samples=8000)

fig, axes = plt.subplots(1, 3, figsize=(15, 5.2), layout="constrained")
for i, (ax, heading) in enumerate(zip(axes, (0.0, np.pi / 2, np.pi))):
    plot_value(planner, ax=ax, fixed=[heading], vmin=0.0, vmax=4.0, resolution=101,
               colorbar=i == 2, legend=i == 1)

# %%
# A larger bound shrinks the basin: the robot needs room to turn away from the wall against
# a stronger push.
stronger = planner.derive(disturbance_bound=0.1)
stronger.solve(max_samples=8000)
fig, ax, shares = plot_kernels([planner, stronger], labels=["|d| ≤ 0.05", "|d| ≤ 0.1"],
                               fixed=[np.pi / 2], resolution=101)
print("share of the free slice certified:", [round(s, 3) for s in shares])
