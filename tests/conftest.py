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


# Hypothesis profiles. "ci" (the default) is derandomized with few examples, so the property
# and fuzz tests are reproducible and take a few seconds each; "long" explores much further:
#   python -m pytest tests/test_properties.py tests/test_fuzz.py --hypothesis-profile=long
from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile(
    "ci", max_examples=25, derandomize=True, deadline=None, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "long", max_examples=1000, deadline=None, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile("ci")
