"""Reprs speak Python: constructor-like text with Python literals, never Rust's Debug output."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import safeplan as sp

#: Tokens of Rust's Debug output that Python never writes.
RUST = re.compile(r"\btrue\b|\bfalse\b|[{}]|Some\(|\bNaN\b|Vec<|::")

NAMESPACE = {name: getattr(sp, name) for name in sp.__all__}


def _python(text: str) -> str:
    assert not RUST.search(text), f"Rust Debug output in a repr: {text}"
    return text


@pytest.mark.parametrize(
    ("obj", "text"),
    [
        (sp.Ball(center=[0.8, 0.8], radius=0.1), "Ball(center=[0.8, 0.8], radius=0.1)"),
        (sp.Box(lower=[0, -0.1], upper=[0.6, 1]), "Box(lower=[0.0, -0.1], upper=[0.6, 1.0])"),
        (
            sp.Polygon(vertices=[[0.1, 0.1], [0.2, 0.1], [0.15, 0.2]]),
            "Polygon(vertices=[[0.1, 0.1], [0.2, 0.1], [0.15, 0.2]])",
        ),
        (
            sp.Polyhedron(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]),
            "Polyhedron(vertices=[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], "
            "[0.0, 0.0, 1.0]])",
        ),
        (
            sp.World(lower=[0, 0], upper=[1, 1], obstacles=[sp.Ball(center=[0.5, 0.5], radius=0.1)],
                     robot_radius=0.05),
            "World(lower=[0.0, 0.0], upper=[1.0, 1.0], "
            "obstacles=[Ball(center=[0.5, 0.5], radius=0.1)], robot_radius=0.05)",
        ),
        (sp.SingleIntegrator(dim=2, max_speed=1), "SingleIntegrator(dim=2, max_speed=1.0)"),
        (sp.Unicycle(speed=1, max_turn_rate=2), "Unicycle(speed=1.0, max_turn_rate=2.0)"),
        (
            sp.DoubleIntegrator(dim=2, max_accel=1, max_speed=0.5),
            "DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.5)",
        ),
        (
            sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2), offset=[0.9, 0.0],
                              control_set=sp.Ball(center=[0, 0], radius=1.0)),
            "LinearDynamics(A=[[0.0, 0.0], [0.0, 0.0]], B=[[1.0, 0.0], [0.0, 1.0]], "
            "offset=[0.9, 0.0], control_set=Ball(center=[0.0, 0.0], radius=1.0), "
            "E=[[1.0, 0.0], [0.0, 1.0]])",
        ),
        (sp.UniformField([0.1, 0.0]), "UniformField(value=[0.1, 0.0])"),
        (
            sp.VortexField(center=[0.5, 0.5], strength=0.2),
            "VortexField(center=[0.5, 0.5], strength=0.2, core_radius=0.1)",
        ),
        (
            sp.GridField([0, 0], [1, 1], np.zeros((3, 2, 2))),
            "GridField(lower=[0.0, 0.0], upper=[1.0, 1.0], values=<array of shape (3, 2, 2)>)",
        ),
        (
            sp.DisturbanceBoxes([0, 0], [1, 1], np.full((2, 3, 2), -0.1), np.full((2, 3, 2), 0.2)),
            "DisturbanceBoxes(lower=[0.0, 0.0], upper=[1.0, 1.0], shape=[2, 3], dim=2, "
            "sup_norm=0.2828)",
        ),
    ],
    ids=lambda v: type(v).__name__ if not isinstance(v, str) else "",
)
def test_repr_is_the_constructor_call(obj, text):
    assert _python(repr(obj)) == text


@pytest.mark.parametrize(
    "obj",
    [
        sp.Ball(center=[0.8, 0.8], radius=0.1),
        sp.Box(lower=[0, -0.1], upper=[0.6, 1]),
        sp.Polygon(vertices=[[0.1, 0.1], [0.2, 0.1], [0.15, 0.2]]),
        sp.World(lower=[0, 0], upper=[1, 1], obstacles=[sp.Box([0.4, -0.1], [0.6, 0.7])]),
        sp.DoubleIntegrator(dim=3, max_accel=2.5, max_speed=0.5),
        sp.LinearDynamics(A=[[0, 1], [-1, 0]], B=[[0], [1]], control_set=sp.Box([-1], [1]),
                          E=[[0], [1]]),
        sp.VortexField(center=[0.5, 0.25], strength=0.2, core_radius=0.05),
    ],
    ids=lambda v: type(v).__name__,
)
def test_repr_evaluates_to_an_equal_object(obj):
    back = eval(repr(obj), NAMESPACE)  # noqa: S307 - the repr of a trusted object
    assert type(back) is type(obj)
    assert repr(back) == repr(obj)
    if hasattr(obj, "__eq__") and type(obj).__eq__ is not object.__eq__:
        assert back == obj


awkward = st.floats(allow_nan=False, allow_infinity=False, width=64) | st.sampled_from(
    [1e-7, 1e-5, 1e-4, 0.1, 1 / 3, 1e15, 1e16, 123456789012345678.0, 5e-324, -0.0, 2.0**53]
)


@given(awkward)
def test_floats_are_written_as_python_writes_them(x):
    assert repr(sp.Ball(center=[x, 0.5], radius=1.0)) == f"Ball(center=[{x!r}, 0.5], radius=1.0)"


def test_solve_report_and_planner_reprs(default_world):
    goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
    planner = sp.Planner(default_world, sp.SingleIntegrator(dim=2, max_speed=1.0), goal,
                         disturbance_bound=0.3, seed=3)
    assert _python(repr(planner)) == (
        "Planner(dynamics=SingleIntegrator(dim=2, max_speed=1.0), scheme='nearest', "
        "disturbance_bound=0.3, seed=3, samples=0)"
    )
    report = planner.solve(max_samples=1000)
    text = _python(repr(report))
    assert text.startswith(
        f"SolveReport(status='converged', samples=1000, epochs=1, sweeps={report.sweeps}, "
        "residual=0.0, seconds="
    )
    assert f"graph_bytes={report.graph_bytes})" in text
    seconds = float(re.search(r"seconds=([^,]+),", text).group(1))
    assert math.isclose(seconds, report.seconds, rel_tol=1e-3)
    assert "samples=1000)" in _python(repr(planner))

    run = planner.rollout([0.1, 0.1], sp.UniformField([0.0, 0.0]))
    text = _python(repr(run))
    assert text.startswith(
        f"Rollout(reached={run.reached!r}, collided={run.collided!r}, exited={run.exited!r}, "
    )
    assert run.reached and "reached=True" in text and "collided=False" in text
    assert text.endswith(f"states={run.states.shape!r})")
    shown = float(re.search(r"time_to_goal=([^,]+),", text).group(1))
    assert math.isclose(shown, run.time_to_goal, rel_tol=1e-3)


def test_boxes_planner_repr_names_the_set(default_world):
    boxes = sp.DisturbanceBoxes([0, 0], [1, 1], -0.1 * np.ones((2, 2, 2)), 0.1 * np.ones((2, 2, 2)))
    planner = sp.Planner(default_world, sp.SingleIntegrator(), sp.Ball([0.8, 0.8], 0.1),
                         disturbance=boxes)
    assert _python(repr(planner)) == (
        "Planner(dynamics=SingleIntegrator(dim=2, max_speed=1.0), scheme='nearest', "
        "disturbance=DisturbanceBoxes(shape=[2, 2], dim=2, sup_norm=0.1414), seed=0, samples=0)"
    )
