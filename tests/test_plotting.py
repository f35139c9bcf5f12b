"""Figures: what is drawn, on what axes."""

import numpy as np
import pytest
from matplotlib.figure import Figure

import safeplan as sp
from safeplan.plotting import plot_kernels, plot_value, plot_world


def test_plot_world_draws_bounds_obstacles_goal(default_world, default_goal):
    fig = Figure()
    ax = fig.add_subplot()
    out_fig, out_ax = plot_world(default_world, default_goal, ax=ax)
    assert out_fig is fig and out_ax is ax
    assert len(ax.patches) == 3  # workspace, box, goal
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"


def test_plot_world_draws_every_obstacle_kind(default_goal):
    world = sp.World(lower=[0, 0], upper=[1, 1], robot_radius=0.0, obstacles=[
        sp.Box(lower=[0.4, 0.0], upper=[0.6, 0.3]),
        sp.Ball(center=[0.2, 0.8], radius=0.05),
        sp.Polygon(vertices=[[0.1, 0.1], [0.2, 0.1], [0.15, 0.2]]),
    ])
    _, ax = plot_world(world, default_goal, ax=Figure().add_subplot())
    assert len(ax.patches) == 5


def _legend_labels(ax):
    return [t.get_text() for t in ax.get_legend().texts]


def test_plot_value_draws_map_colorbar_and_trajectory(default_world, default_goal):
    planner = sp.Planner(default_world, sp.SingleIntegrator(dim=2, max_speed=1.0), default_goal,
                         disturbance_bound=0.3, seed=0)
    planner.solve(max_samples=2000, time_limit_secs=30.0)
    path = np.array([[0.1, 0.1], [0.4, 0.72], [0.75, 0.75]])
    fig = Figure()
    _, ax = plot_value(planner, ax=fig.add_subplot(), resolution=41, trajectories=[path])
    values = ax.collections[0].get_array()
    assert values.shape == (41, 41)
    assert np.ma.count_masked(values) > 0  # the obstacle has no finite time
    assert fig.axes[1].get_ylabel() == "time to goal [s]"
    assert {"obstacle", "goal", "closed loop", "start", "end"} <= set(_legend_labels(ax))


def test_plot_value_shows_the_region_outside_the_capture_basin(default_goal):
    # A current of 0.9 against a net control authority of 0.7: the states
    # downstream of the goal (x > 0.9) cannot reach it.
    world = sp.World(lower=[0, 0], upper=[1, 1], obstacles=[], robot_radius=0.0)
    dynamics = sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2), offset=[0.9, 0.0],
                                 control_set=sp.Ball(center=[0, 0], radius=1.0))
    planner = sp.Planner(world, dynamics, default_goal, disturbance_bound=0.3, seed=0)
    planner.solve(max_samples=2000, time_limit_secs=30.0)
    _, ax = plot_value(planner, ax=Figure().add_subplot(), resolution=41)
    labels = _legend_labels(ax)
    assert "outside capture basin" in labels and "capture basin boundary" in labels


def test_plot_value_rejects_bad_trajectory(default_world, default_goal):
    planner = sp.Planner(default_world, sp.SingleIntegrator(dim=2, max_speed=1.0), default_goal,
                         disturbance_bound=0.3, seed=0)
    planner.solve(max_samples=500, time_limit_secs=10.0)
    with pytest.raises(ValueError, match="trajectory"):
        plot_value(planner, ax=Figure().add_subplot(), resolution=11, trajectories=[[1.0, 2.0]])


def test_plot_value_slices_a_3d_world():
    # plot_value once failed on 3-D worlds (it asked a 3-D world about 2-D points).
    world = sp.World(lower=[0, 0, 0], upper=[1, 1, 1], obstacles=[
        sp.Box(lower=[0.4, 0.0, 0.0], upper=[0.6, 0.7, 0.6])])
    goal = sp.Ball(center=[0.8, 0.8, 0.5], radius=0.15)
    planner = sp.Planner(world, sp.SingleIntegrator(dim=3), goal, disturbance_bound=0.2, seed=0)
    planner.solve(max_samples=3000)
    _, ax = plot_value(planner, ax=Figure().add_subplot(), resolution=41)
    assert ax.get_title().endswith("z = 0.5")
    assert {"obstacle", "goal"} <= set(_legend_labels(ax))
    # Above the box (z = 0.8) the slice cuts no obstacle; inside it no state is certified.
    _, high = plot_value(planner, ax=Figure().add_subplot(), resolution=41, fixed=[0.8])
    assert high.get_title().endswith("z = 0.8") and "obstacle" not in _legend_labels(high)
    times = planner.time_to_goal([[0.5, 0.35, 0.5], [0.5, 0.35, 0.8]])
    assert world.is_free([[0.5, 0.35, 0.8]])[0] and not world.is_free([[0.5, 0.35, 0.5]])[0]
    assert np.isinf(times[0])


def test_plot_value_names_the_held_coordinates_and_takes_a_colour_scale(default_world,
                                                                         default_goal):
    unicycle = sp.Planner(default_world, sp.Unicycle(speed=1.0, max_turn_rate=3.0), default_goal,
                          disturbance_bound=0.1, seed=0)
    unicycle.solve(max_samples=3000)
    _, ax = plot_value(unicycle, ax=Figure().add_subplot(), resolution=21, fixed=[1.5],
                       cmap="magma", vmin=0.5, vmax=3.0)
    assert ax.get_title().endswith("θ = 1.5")
    mesh = ax.collections[0]
    assert mesh.norm.vmin == 0.5 and mesh.norm.vmax == 3.0 and mesh.cmap.name.startswith("magma")
    with pytest.raises(ValueError, match=r"fixed must have shape \(1,\)"):
        plot_value(unicycle, ax=Figure().add_subplot(), resolution=11, fixed=[0.0, 1.0])
    # Side by side: the colour bar and the legend only where asked for.
    fig, ax = plot_value(unicycle, ax=Figure().add_subplot(), resolution=11, colorbar=False,
                         legend=False)
    assert len(fig.axes) == 1 and ax.get_legend() is None


def test_plot_kernels_compares_basins_on_one_slice(default_world, default_goal):
    """Two unicycle games at two bounds: the shares are those of ``in_kernel`` on the free
    states of the slice, the tighter bound's basin is the larger, and both are in the legend."""
    car = sp.Unicycle(speed=1.0, max_turn_rate=2.0)
    games = []
    for r in (0.1, 0.2):
        planner = sp.Planner(default_world, car, default_goal, disturbance_bound=r, seed=0)
        planner.solve(max_samples=3000)
        games.append(planner)
    fig, ax, shares = plot_kernels(games, labels=["R = 0.1", "R = 0.2"], fixed=[0.0],
                                   ax=Figure().add_subplot(), resolution=41)
    g = np.linspace(0, 1, 41)
    gx, gy = np.meshgrid(g, g)
    states = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    free = default_world.is_free(states[:, :2])
    for planner, share in zip(games, shares):
        assert share == pytest.approx(planner.in_kernel(states[free]).mean())
    assert shares[0] > shares[1] > 0
    labels = _legend_labels(ax)
    assert any(label.startswith("R = 0.1") for label in labels)
    assert "θ = 0" in ax.get_title()


def test_plot_kernels_rejects_mismatched_input(default_world, default_goal):
    a = sp.Planner(default_world, sp.SingleIntegrator(), default_goal, disturbance_bound=0.3)
    b = sp.Planner(default_world, sp.Unicycle(), default_goal, disturbance_bound=0.1)
    with pytest.raises(ValueError, match="at least one"):
        plot_kernels([])
    with pytest.raises(ValueError, match="share the world"):
        plot_kernels([a, b])
    with pytest.raises(ValueError, match="one entry per planner"):
        plot_kernels([a], labels=["x", "y"])
