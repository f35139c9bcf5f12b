"""Worlds and true fields shared by the learning-loop test files."""

import numpy as np

import safeplan as sp


def wall_with_gap():
    """A wall across the square with a gap of 0.12 at mid-height, the goal behind it."""
    world = sp.World(lower=[0, 0], upper=[1, 1], obstacles=[
        sp.Box(lower=[0.45, -0.1], upper=[0.55, 0.44]),
        sp.Box(lower=[0.45, 0.56], upper=[0.55, 1.1]),
    ])
    return world, sp.SingleIntegrator(dim=2, max_speed=1.0), sp.Ball(center=[0.85, 0.5],
                                                                     radius=0.08)


def jet_through_the_gap():
    """0.03 to the right everywhere, but 0.45 across the route in front of the gap."""
    g = np.linspace(0, 1, 21)
    x, y = np.meshgrid(g, g, indexing="ij")
    values = np.zeros((21, 21, 2))
    values[..., 0] = 0.03
    jet = (x >= 0.3) & (x <= 0.5) & (y >= 0.3) & (y <= 0.7)
    values[jet, 0] = 0.0
    values[jet, 1] = 0.45
    return sp.GridField([0, 0], [1, 1], values)


def wall_triangle_disc():
    """World b of ``benches/soundness.py``: a wall from the top edge, a triangle on the bottom
    edge and a disc between them, robot radius 0.02, the goal right of the triangle's tip."""
    world = sp.World(lower=[0, 0], upper=[1, 1], robot_radius=0.02, obstacles=[
        sp.Box(lower=[0.2, 0.3], upper=[0.3, 1.0]),
        sp.Polygon(vertices=[[0.5, 0.0], [0.7, 0.0], [0.6, 0.5]]),
        sp.Ball(center=[0.55, 0.75], radius=0.08),
    ])
    return world, sp.Ball(center=[0.85, 0.3], radius=0.08)


def box_triangle_disc():
    """World a of ``benches/soundness.py``: a box on the lower edge, a triangle in the middle and
    a disc upper left, robot radius 0.01, the goal in the upper right corner."""
    world = sp.World(lower=[0, 0], upper=[1, 1], robot_radius=0.01, obstacles=[
        sp.Box(lower=[0.35, 0.0], upper=[0.5, 0.45]),
        sp.Polygon(vertices=[[0.55, 0.6], [0.75, 0.55], [0.65, 0.75]]),
        sp.Ball(center=[0.25, 0.7], radius=0.1),
    ])
    return world, sp.Ball(center=[0.85, 0.85], radius=0.08)


def block_between_two_routes():
    """A block in the middle of the square, so that a start on the left reaches the goal on the
    right over the top or under the bottom, the two routes about equally long."""
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.3, 0.3], upper=[0.7, 0.7])])
    return world, sp.SingleIntegrator(dim=2, max_speed=1.0), sp.Ball(center=[0.9, 0.5],
                                                                     radius=0.08)


def current_along_the_lower_route():
    """0.45 to the right below y = 0.45, fading to 0 at y = 0.55, none above."""
    g = np.linspace(0, 1, 41)
    y = np.meshgrid(g, g, indexing="ij")[1]
    values = np.zeros((41, 41, 2))
    values[..., 0] = 0.45 * np.clip((0.55 - y) / 0.1, 0.0, 1.0)
    return sp.GridField([0, 0], [1, 1], values)
