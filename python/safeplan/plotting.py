"""Figures of worlds, value functions and trajectories (matplotlib).

The functions draw into a given ``Axes`` or a new figure and return
``(figure, axes)``; they never call ``plt.show``. Without a display (on Linux,
no ``DISPLAY`` or ``WAYLAND_DISPLAY``) and no backend chosen by the user,
pyplot is started on the non-interactive Agg backend.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle
from matplotlib.patches import Polygon as PolygonPatch

from ._core import Ball, Box, Polygon

__all__ = ["plot_campaign", "plot_kernels", "plot_value", "plot_world"]

#: Colour of the region outside the capture basin (time to goal infinite).
OUTSIDE_COLOR = "0.8"
OBSTACLE_COLOR = "0.25"
GOAL_COLOR = "tab:green"
TRAJECTORY_COLOR = "tab:red"


def _pyplot():
    """Import pyplot, on the Agg backend when there is no display to draw on."""
    if "matplotlib.pyplot" not in sys.modules and not os.environ.get("MPLBACKEND"):
        headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
        if sys.platform.startswith("linux") and headless:
            matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _figure_axes(ax):
    if ax is None:
        fig, ax = _pyplot().subplots(figsize=(6.4, 5.2), layout="constrained")
        return fig, ax
    return ax.figure, ax


def _patch(shape, **style):
    """A matplotlib patch for a Box, Ball or Polygon (first two coordinates)."""
    if isinstance(shape, Box):
        lo, hi = np.asarray(shape.lower)[:2], np.asarray(shape.upper)[:2]
        return Rectangle(tuple(lo), *(hi - lo), **style)
    if isinstance(shape, Ball):
        return Circle(tuple(np.asarray(shape.center)[:2]), float(shape.radius), **style)
    if isinstance(shape, Polygon):
        return PolygonPatch(np.asarray(shape.vertices)[:, :2], closed=True, **style)
    raise TypeError(f"cannot draw a {type(shape).__name__}; expected Box, Ball or Polygon")


def _frame(ax, lo, hi) -> None:
    """Limits a little beyond the workspace ``[lo, hi]``, equal scales, labelled axes."""
    margin = 0.03 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot_world(world, goal, ax=None):
    """Draw the workspace bounds, the obstacles and the goal.

    Parameters
    ----------
    world : World
        Its ``lower`` and ``upper`` bounds (first two coordinates) and its
        ``obstacles`` (``Box``, ``Ball`` or ``Polygon``) are drawn.
    goal : Ball or Box
        Goal region, drawn on its first two coordinates.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is made when ``None``.

    Returns
    -------
    fig : matplotlib.figure.Figure
    ax : matplotlib.axes.Axes

    Raises
    ------
    TypeError
        If an obstacle or the goal is of a type that cannot be drawn in 2-D.
    """
    fig, ax = _figure_axes(ax)
    lo, hi = np.asarray(world.lower, dtype=float)[:2], np.asarray(world.upper, dtype=float)[:2]
    bounds = Rectangle(tuple(lo), *(hi - lo), fill=False, edgecolor="black", lw=1.5, zorder=3)
    ax.add_patch(bounds)
    for i, obstacle in enumerate(world.obstacles):
        patch = _patch(obstacle, facecolor=OBSTACLE_COLOR, edgecolor="black", lw=0.8,
                       label="obstacle" if i == 0 else None, zorder=3)
        ax.add_patch(patch)
        patch.set_clip_path(bounds)  # obstacles may reach beyond the workspace
    ax.add_patch(_patch(goal, facecolor=GOAL_COLOR, edgecolor="black", alpha=0.75, lw=1.0,
                        label="goal", zorder=4))
    _frame(ax, lo, hi)
    return fig, ax


def _plot_trajectories(ax, trajectories: Sequence[Any]) -> None:
    for i, traj in enumerate(trajectories):
        path = np.asarray(traj, dtype=float)
        if path.ndim != 2 or path.shape[1] < 2 or len(path) == 0:
            raise ValueError(f"a trajectory must have shape (k, >=2), got {path.shape}")
        first = i == 0
        ax.plot(path[:, 0], path[:, 1], color=TRAJECTORY_COLOR, lw=1.8, zorder=5,
                label="closed loop" if first else None)
        ax.plot(*path[0, :2], "o", color=TRAJECTORY_COLOR, mec="black", ms=7, zorder=6,
                label="start" if first else None)
        ax.plot(*path[-1, :2], "X", color=TRAJECTORY_COLOR, mec="black", ms=8, zorder=6,
                label="end" if first else None)


def _coordinate_names(planner: Any) -> list[str]:
    """Names of the state's coordinates: positions, then heading or velocities."""
    dim = int(planner.world.dim)
    names = ["x", "y", "z"][:dim]
    kind = type(planner.dynamics).__name__
    if kind == "Unicycle":
        names.append("θ")
    elif kind == "DoubleIntegrator":
        names += [f"v_{n}" for n in ["x", "y", "z"][:dim]]
    n = int(planner.state_dim)
    return names + [f"x{i + 1}" for i in range(len(names), n)]


def plot_value(planner, ax=None, resolution=151, trajectories=(), show_kernel=True, fixed=None,
               *, cmap="viridis", vmin=None, vmax=None, colorbar=True, legend=True):
    """Draw a planner's time to goal on a slice through the state space, with the world.

    The slice spans the first two coordinates (``x``, ``y``); every other coordinate is held
    at ``fixed`` and named in the title (``"z = 0.5"``, ``"θ = 0"``, ``"v_x = 0, v_y = 0"``).
    In a 2-D world the obstacles and the goal are drawn as shapes; in a 3-D world their cross
    sections at the slice are painted from the grid.

    Parameters
    ----------
    planner : Planner
        A planner; ``planner.time_to_goal`` is evaluated on a grid over the
        first two coordinates of ``planner.world``.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is made when ``None``.
    resolution : int, default 151
        Grid points per axis.
    trajectories : sequence of array_like, shape (k, >=2)
        Paths to draw (their first two coordinates), with start and end markers.
    show_kernel : bool, default True
        Draw the boundary of the capture basin: the free states with an infinite
        time to goal are grey, and this line separates them from the rest.
    fixed : array_like, shape (state_dim - 2,), optional
        Values of the state coordinates beyond the first two (a 3-D world's ``z``, then
        heading or velocities); by default the middle of the workspace for positions and
        zero for the others.
    cmap : str or matplotlib.colors.Colormap, default "viridis"
        Colour map of the times.
    vmin, vmax : float, optional
        Limits of the colour scale, seconds (default 0 and the largest finite time shown):
        give the same to compare planners side by side.
    colorbar, legend : bool, default True
        Draw the colour bar and the legend (side by side, draw them once).

    Returns
    -------
    fig : matplotlib.figure.Figure
    ax : matplotlib.axes.Axes

    Raises
    ------
    ValueError
        ``resolution`` below 2, ``fixed`` of the wrong shape or a trajectory that is not
        ``(k, >=2)``.
    """
    world = planner.world
    dim = int(world.dim)
    xs, ys, gx, states, extra, lo, hi = _slice_grid(planner, resolution, fixed)
    times = np.asarray(planner.time_to_goal(states), dtype=float).reshape(gx.shape)
    finite = np.isfinite(times)
    # Obstacles are drawn over the map; only free states can be outside the basin.
    free = np.asarray(world.is_free(states[:, :dim]), dtype=bool).reshape(gx.shape)
    outside = free & ~finite

    fig, ax = _figure_axes(ax)
    colours = matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap
    colours = colours.with_extremes(bad=OUTSIDE_COLOR)
    top = float(times[finite].max()) if finite.any() and times[finite].max() > 0 else 1.0
    mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(times), cmap=colours,
                         vmin=0.0 if vmin is None else float(vmin),
                         vmax=top if vmax is None else float(vmax),
                         shading="nearest", rasterized=True)
    if colorbar:
        fig.colorbar(mesh, ax=ax, label="time to goal [s]")
    handles = []
    if outside.any():
        handles.append(Patch(facecolor=OUTSIDE_COLOR, edgecolor="0.5",
                             label="outside capture basin"))
        if show_kernel and not outside.all():
            # Around the obstacles too, not along their edges.
            ax.contour(xs, ys, (outside | ~free).astype(float), levels=[0.5], colors="black",
                       linewidths=1.2, linestyles="dashed")
            handles.append(Line2D([], [], color="black", lw=1.2, ls="--",
                                  label="capture basin boundary"))

    handles += _draw_world(ax, planner, xs, ys, free, states, lo, hi)
    _plot_trajectories(ax, trajectories)
    if legend:
        own, _ = ax.get_legend_handles_labels()
        ax.legend(handles=own + handles, loc="upper center", bbox_to_anchor=(0.5, -0.12),
                  ncols=3, fontsize="small", frameon=False)
    held = _held(planner, extra)
    n = len(np.asarray(planner.samples))
    ax.set_title(f"Time to goal, n = {n} samples" + (f"\n{held}" if held else ""))
    return fig, ax


def _slice_grid(planner, resolution, fixed):
    """The grid of a slice over the first two coordinates, the others held at ``fixed``:
    axes ``xs``, ``ys``, the mesh's ``x``, the states (row-major), the held values and the
    slice's corners."""
    resolution = int(resolution)
    if resolution < 2:
        raise ValueError(f"resolution must be at least 2, got {resolution}")
    world = planner.world
    dim = int(world.dim)
    state_dim = int(planner.state_dim)
    lower = np.asarray(world.lower, dtype=float)
    upper = np.asarray(world.upper, dtype=float)
    if fixed is None:
        extra = np.zeros(state_dim - 2)
        extra[: dim - 2] = 0.5 * (lower[2:] + upper[2:])
    else:
        extra = np.asarray(fixed, dtype=float).reshape(-1)
    if extra.shape != (state_dim - 2,):
        raise ValueError(f"fixed must have shape ({state_dim - 2},), got {extra.shape}")
    lo, hi = lower[:2], upper[:2]
    xs = np.linspace(lo[0], hi[0], resolution)
    ys = np.linspace(lo[1], hi[1], resolution)
    gx, gy = np.meshgrid(xs, ys)
    states = np.column_stack([gx.ravel(), gy.ravel(), np.tile(extra, (gx.size, 1))])
    return xs, ys, gx, states, extra, lo, hi


def _held(planner, extra) -> str:
    """The held coordinates of a slice, named (``"θ = 0"``)."""
    names = _coordinate_names(planner)[2:]
    return ", ".join(f"{name} = {value:.3g}" for name, value in zip(names, extra))


def plot_kernels(planners, labels=None, ax=None, resolution=151, fixed=None, colors=None):
    """Draw the capture basins of several planners of one problem on one slice, to compare them.

    Each basin's boundary is drawn in its own colour over the world, and the legend gives the
    share of the slice's free states each certifies (a finite time to goal).

    Parameters
    ----------
    planners : sequence of Planner
        Planners of the same world and state dimension (e.g. a prior and a learned game, or
        two schemes), each solved.
    labels : sequence of str, optional
        One per planner (default ``"planner 1"``, ...).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is made when ``None``.
    resolution : int, default 151
        Grid points per axis.
    fixed : array_like, shape (state_dim - 2,), optional
        The held coordinates of the slice, as in :func:`plot_value`.
    colors : sequence of colours, optional
        One per planner (default matplotlib's cycle).

    Returns
    -------
    fig : matplotlib.figure.Figure
    ax : matplotlib.axes.Axes
    shares : list of float
        The share of the slice's free grid states each planner certifies.

    Raises
    ------
    ValueError
        No planner, planners of different worlds or state dimensions, ``labels`` or
        ``colors`` of another length, or a bad ``resolution`` or ``fixed``.
    """
    planners = list(planners)
    if not planners:
        raise ValueError("give at least one planner")
    first = planners[0]
    for other in planners[1:]:
        if int(other.state_dim) != int(first.state_dim) or repr(other.world) != repr(first.world):
            raise ValueError("the planners must share the world and the state dimension")
    labels = [f"planner {i + 1}" for i in range(len(planners))] if labels is None else list(labels)
    colors = (
        [f"C{i}" for i in range(len(planners))] if colors is None else list(colors)
    )
    if len(labels) != len(planners) or len(colors) != len(planners):
        raise ValueError("labels and colors need one entry per planner")
    world = first.world
    dim = int(world.dim)
    xs, ys, gx, states, extra, lo, hi = _slice_grid(first, resolution, fixed)
    free = np.asarray(world.is_free(states[:, :dim]), dtype=bool).reshape(gx.shape)
    fig, ax = _figure_axes(ax)
    handles, shares = [], []
    for planner, label, colour in zip(planners, labels, colors):
        inside = np.asarray(planner.in_kernel(states), dtype=bool).reshape(gx.shape) & free
        share = float(inside.sum() / max(free.sum(), 1))
        shares.append(share)
        if inside.any() and not inside[free].all():
            ax.contour(xs, ys, inside.astype(float), levels=[0.5], colors=[colour], linewidths=1.6)
        ax.contourf(xs, ys, inside.astype(float), levels=[0.5, 1.5], colors=[colour], alpha=0.12)
        handles.append(Line2D([], [], color=colour, lw=1.6, label=f"{label}: {100 * share:.0f} %"))
    handles += _draw_world(ax, first, xs, ys, free, states, lo, hi)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncols=2,
              fontsize="small", frameon=False, title="capture basin (share of the free slice)")
    held = _held(first, extra)
    ax.set_title("Capture basins" + (f"\n{held}" if held else ""))
    return fig, ax, shares


def _draw_world(ax, planner, xs, ys, free, states, lo, hi) -> list[Any]:
    """The world under a slice: its shapes in 2-D, the cross sections of a 3-D world painted
    from the grid (``free`` and ``states`` of the slice); returns extra legend entries."""
    dim = int(planner.world.dim)
    if dim == 2:
        plot_world(planner.world, planner.goal, ax=ax)
        return []
    goal = np.asarray(planner.goal.contains(states[:, :dim]), dtype=bool).reshape(free.shape)
    return _plot_slice_of_world(ax, xs, ys, ~free, goal, lo, hi)


def _plot_slice_of_world(ax, xs, ys, occupied, goal, lo, hi) -> list[Any]:
    """A 3-D world's obstacles and goal where the slice cuts them, painted from the grid;
    returns their legend entries."""
    from matplotlib.colors import ListedColormap

    handles = []
    for mask, colour, label in ((occupied, OBSTACLE_COLOR, "obstacle"),
                                (goal, GOAL_COLOR, "goal")):
        if mask.any():
            ax.pcolormesh(xs, ys, np.ma.masked_where(~mask, mask.astype(float)),
                          cmap=ListedColormap([colour]), shading="nearest", rasterized=True,
                          zorder=3)
            handles.append(Patch(facecolor=colour, edgecolor="black", label=label))
    ax.add_patch(Rectangle(tuple(lo), *(hi - lo), fill=False, edgecolor="black", lw=1.5,
                           zorder=3))
    _frame(ax, lo, hi)
    return handles


def plot_campaign(summary, task="rollouts"):
    """Draw a campaign's summary (:func:`safeplan.app.campaign.summarize`) in two panels.

    Rollouts: per adversary, the share of runs that failed (collided, exited or did not reach
    the goal) and the largest ratio of flown to certified time, one bar per configuration
    (scenario and options). Learning: per episode, the mean flown and guaranteed times of each
    configuration, episodes with a collision or a failed claim marked.

    Parameters
    ----------
    summary : sequence of dict
        The rows of ``CampaignResult.summary`` (or of ``summary.csv``, read back).
    task : {"rollouts", "learning"}, default "rollouts"

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        An unknown ``task``, or an empty summary.
    """
    rows = list(summary)
    if task not in ("rollouts", "learning"):
        raise ValueError(f"task must be 'rollouts' or 'learning', got {task!r}")
    if not rows:
        raise ValueError("the summary is empty")
    inner = "adversary" if task == "rollouts" else "episode"
    skip = {inner, "runs", "errors", "reached", "collisions", "exits", "failures", "over_time",
            "max_time_ratio", "mean_time", "failed_claims", "mean_guaranteed_time"}
    config_keys = [k for k in rows[0] if k not in skip]

    def config(row):
        return ", ".join(f"{row[k]}" if k == "scenario" else f"{k}={row[k]}" for k in config_keys)

    configs = list(dict.fromkeys(config(r) for r in rows))
    inners = list(dict.fromkeys(r[inner] for r in rows))
    plt = _pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(12.0, 4.6), layout="constrained")
    if task == "rollouts":
        width = 0.8 / len(configs)
        x = np.arange(len(inners))
        for j, name in enumerate(configs):
            mine = {r[inner]: r for r in rows if config(r) == name}
            fail = [mine[a]["failures"] / max(1, mine[a]["runs"] - mine[a]["errors"])
                    if a in mine else np.nan for a in inners]
            ratio = [mine[a]["max_time_ratio"] if a in mine else np.nan for a in inners]
            left.bar(x + (j - (len(configs) - 1) / 2) * width, fail, width, label=name)
            right.bar(x + (j - (len(configs) - 1) / 2) * width, ratio, width, label=name)
        for ax in (left, right):
            ax.set_xticks(x, [str(a) for a in inners], rotation=60, ha="right", fontsize=8)
            ax.set_xlabel("adversary")
        right.axhline(1.0, color="0.3", lw=0.8, ls="--")
        flown = sum(r["runs"] - r["errors"] for r in rows)
        if not any(r["failures"] for r in rows):
            left.text(0.5, 0.5, f"no failure in {flown} runs", transform=left.transAxes,
                      ha="center", va="center", fontsize=12)
        left.set_ylabel("share of runs failed")
        left.set_ylim(0, max(0.05, float(np.nanmax([r["failures"] / max(1, r["runs"])
                                                    for r in rows])) * 1.15))
        right.set_ylabel("largest flown / certified time")
        left.set_title("failures (collision, exit or goal not reached)")
        right.set_title("time over the certificate")
    else:
        for name in configs:
            mine = sorted((r for r in rows if config(r) == name), key=lambda r: r[inner])
            ep = [r[inner] for r in mine]
            (line,) = left.plot(ep, [r["mean_time"] for r in mine], marker="o", label=name)
            right.plot(ep, [r["mean_guaranteed_time"] for r in mine], marker="o",
                       color=line.get_color(), label=name)
            bad = [r for r in mine if r["collisions"] or r["failed_claims"]]
            left.plot([r[inner] for r in bad], [r["mean_time"] for r in bad], "x", color="red",
                      ms=10, mew=2)
        left.set_ylabel("mean flown time [s]")
        right.set_ylabel("mean guaranteed time [s]")
        left.set_title("flown time (red x: a collision or a failed claim)")
        right.set_title("guaranteed time")
        for ax in (left, right):
            ax.set_xlabel("episode")
    left.legend(fontsize=8)
    return fig
