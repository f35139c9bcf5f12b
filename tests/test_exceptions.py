"""The exception tree: every class is a SafeplanError and the built-in a caller expects."""

import numpy as np
import pytest

import safeplan as sp
from safeplan import exceptions


@pytest.mark.parametrize(("name", "builtins"), [
    ("DimensionError", (ValueError,)),
    ("InvalidParameterError", (ValueError,)),
    ("InvalidProblemError", (ValueError,)),
    ("NotFittedError", (ValueError, AttributeError)),
    ("SingularDataError", (ValueError,)),
    ("ScenarioError", (ValueError,)),
    ("PlannerBusyError", (RuntimeError,)),
])
def test_bases(name, builtins):
    cls = getattr(exceptions, name)
    assert issubclass(cls, sp.SafeplanError)
    assert all(issubclass(cls, b) for b in builtins)
    assert getattr(sp, name) is cls
    assert cls.__doc__


def test_all_lists_every_exception():
    assert set(exceptions.__all__) <= set(sp.__all__)


def test_dimension_error_from_native_code(default_world, default_goal):
    planner = sp.Planner(default_world, sp.SingleIntegrator(dim=2, max_speed=1.0), default_goal,
                         disturbance_bound=0.3, seed=0)
    with pytest.raises(sp.DimensionError, match=r"\(10, 3\)"):
        planner.time_to_goal(np.zeros((10, 3)))


def test_goal_in_obstacle_is_an_invalid_problem(default_world):
    goal = sp.Ball(center=[0.5, 0.3], radius=0.05)
    with pytest.raises(sp.InvalidProblemError):  # at construction or, at the latest, at solve
        planner = sp.Planner(default_world, sp.SingleIntegrator(dim=2, max_speed=1.0), goal,
                             disturbance_bound=0.3, seed=0)
        planner.solve(max_samples=100, time_limit_secs=5.0)
