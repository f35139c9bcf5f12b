"""
Your own robot: control-affine dynamics from NumPy functions
============================================================

A boat whose forward speed depends on where it is (slow water near the banks) and whose
rudder sets its turn rate: ``ẋ = f(x) + G(x) u + E d`` with ``f`` the speed along the heading
and ``G`` the rudder. No built-in model has that form; :func:`safeplan.control_affine` turns the
two vectorised functions into dynamics the planner steps natively, after checking the table it
builds against them. Planned against the same disturbance bound, the boat is compared with the
built-in unicycle of constant speed.
"""

import matplotlib.pyplot as plt
import numpy as np

import safeplan as sp
from safeplan.plotting import plot_value


def speed(y):
    """Fast in mid-stream, half as fast at the banks y = 0 and y = 1."""
    return 0.5 + 0.5 * np.sin(np.pi * y)


def f(X):
    v = speed(X[:, 1])
    return np.stack([v * np.cos(X[:, 2]), v * np.sin(X[:, 2]), np.zeros(len(X))], axis=1)


def G(X):
    out = np.zeros((len(X), 3, 1))
    out[:, 2, 0] = 1.0  # the rudder turns the heading
    return out


boat = sp.control_affine(f, G, E=np.eye(3)[:, :2], control_set=sp.Box([-2.0], [2.0]),
                         state_lower=[0, 0, -np.pi], state_upper=[1, 1, np.pi],
                         nodes=[2, 33, 129], angles=[2])
print(boat, boat.constants)

# %%
# The same world and goal for both; the boat's speed varies, the unicycle's is 1 everywhere.
world = sp.World(lower=[0, 0], upper=[1, 1],
                 obstacles=[sp.Box(lower=[0.4, 0.0], upper=[0.6, 0.55])])
goal = sp.Ball(center=[0.8, 0.8], radius=0.12)
planners = {}
for name, dyn in (("boat", boat), ("unicycle", sp.Unicycle(speed=1.0, max_turn_rate=2.0))):
    planners[name] = sp.Planner(world, dyn, goal, disturbance_bound=0.1, seed=0)
    planners[name].solve(max_samples=6000)

fig, axes = plt.subplots(1, 2, figsize=(11, 5.2), layout="constrained")
for i, (ax, (name, p)) in enumerate(zip(axes, planners.items())):
    plot_value(p, ax=ax, fixed=[np.pi / 2], vmin=0.0, vmax=3.0, resolution=101,
               colorbar=i == 1, legend=i == 0)
    ax.set_title(f"{name}: time to goal heading up (θ = π/2)")

# %%
# The certificate holds for the table the planner used: certified starts flown against the
# constant fields at the vertices of the disturbance set reach the goal.
starts = sp.sample_starts(planners["boat"], 20, seed=1)
for a in np.linspace(0, 2 * np.pi, 8, endpoint=False):
    field = sp.UniformField([0.099 * np.cos(a), 0.099 * np.sin(a)])
    runs = sp.monte_carlo(planners["boat"], starts, field)
    assert runs.reached.all() and not runs.collided.any()
print("20 certified starts x 8 constant fields: all reached")
