"""The same problem posed in other units of length gives the same plan, scaled."""

import numpy as np
import pytest

import safeplan as sp


def _problem(scale: float, kind: str):
    world = sp.World(lower=[0, 0], upper=[scale, scale],
                     obstacles=[sp.Box(lower=[0.4 * scale, -0.1 * scale],
                                       upper=[0.6 * scale, 0.7 * scale])])
    goal = sp.Ball(center=[0.8 * scale, 0.8 * scale], radius=0.1 * scale)
    if kind == "single":
        dyn = sp.SingleIntegrator(dim=2, max_speed=scale)
    elif kind == "unicycle":
        dyn = sp.Unicycle(speed=scale, max_turn_rate=2.0)
    else:
        dyn = sp.DoubleIntegrator(dim=2, max_accel=scale, max_speed=scale)
    return world, dyn, goal


@pytest.mark.parametrize("kind,n", [("single", 3000), ("unicycle", 3000), ("double", 3000)])
def test_millimetres_and_kilometres_give_the_same_plan(kind: str, n: int) -> None:
    # Positions (and velocities) scale with the unit; headings and times do not.
    results = {}
    for scale in (1.0, 1000.0, 0.001):
        world, dyn, goal = _problem(scale, kind)
        p = sp.Planner(world, dyn, goal, disturbance_bound=0.1 * scale, seed=0,
                       initial_samples=n)
        p.solve(max_samples=n)
        rng = np.random.default_rng(3)
        x = rng.uniform(0.0, 1.0, (400, p.state_dim))
        if kind == "unicycle":
            x[:, 2] = rng.uniform(-np.pi, np.pi, 400)
        elif kind == "double":
            x[:, 2:] = rng.uniform(-1.0, 1.0, (400, 2))
        x[:, :2] *= scale
        if kind == "double":
            x[:, 2:] *= scale
        results[scale] = (p.step_secs, p.time_to_goal(x))
    h1, t1 = results[1.0]
    for scale in (1000.0, 0.001):
        h, t = results[scale]
        assert h == pytest.approx(h1, rel=1e-9)
        assert np.array_equal(np.isfinite(t), np.isfinite(t1))
        finite = np.isfinite(t1)
        assert finite.mean() > 0.05
        np.testing.assert_allclose(t[finite], t1[finite], rtol=1e-6)
