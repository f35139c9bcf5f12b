"""Shared fixtures.

safeplan is imported inside the fixtures, not at module level, so that the
pure-NumPy tests (the ground truth) run without the compiled extension.
"""

import pytest


@pytest.fixture
def default_world():
    """The default world (benchmark B2 of docs/design.md)."""
    import safeplan as sp

    return sp.World(lower=[0, 0], upper=[1, 1],
                    obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])],
                    robot_radius=0.0)


@pytest.fixture
def default_goal():
    """The goal disk of the default world."""
    import safeplan as sp

    return sp.Ball(center=[0.8, 0.8], radius=0.1)
