"""Certified starts that once failed against a member of the adversary suite.

Each case is a start that ``benches/soundness.py`` found certified and then flown into a
collision or out of the workspace, with the planner it was found with. The ground truth is the
closed loop itself (RK4 with an exact swept collision check): from a certified start every
member of ``sp.adversaries`` must reach the goal. Each case also says whether the start should
still be certified: a start from which some admissible disturbance defeats every input must not
be, and a fix by shrinking the capture basin around a start that can be saved shows up.
"""

import numpy as np
import pytest

import safeplan as sp
from scenes import box_triangle_disc, wall_triangle_disc

CASES = [
    # A unicycle start certified at 0.63 s whose robust input, under a constant field along an
    # edge of the disturbance octagon (between two vertices the robust max looks at), ends 0.065
    # from the triangle's lower corner heading at it, where no input is certified: it collided.
    # The certificate checked one step further (edge midpoints included) no longer claims it.
    pytest.param(lambda: sp.Unicycle(speed=1.0, max_turn_rate=3.0), 0.15, 32_000,
                 [0.7266, 0.2893, 1.5774], False, box_triangle_disc, id="unicycle-edge-field"),
    # A unicycle start 0.007 outside the goal, certified to hit it in 0.03 s: the chords of its
    # arcs grazed the goal, while the arcs under three disturbance directions miss it (by 0.001,
    # integrated exactly) and the run leaves the workspace. No input saves it.
    pytest.param(lambda: sp.Unicycle(speed=1.0, max_turn_rate=3.0), 0.15, 16_000,
                 [0.7874, 0.3597, -1.8823], False, wall_triangle_disc,
                 id="unicycle-grazing-the-goal"),
    # A double-integrator start that left the workspace under a constant vertex field (through
    # the same chord rule at the goal).
    pytest.param(lambda: sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.6), 0.12, 12_000,
                 [0.9268, 0.6223, -0.4997, 0.1727], True, wall_triangle_disc,
                 id="double-integrator-vertex-field"),
]


@pytest.mark.parametrize(("make", "bound", "n", "start", "still_certified", "scene"), CASES)
def test_a_start_that_failed_reaches_under_every_adversary(make, bound, n, start,
                                                           still_certified, scene):
    world, goal = scene()
    planner = sp.Planner(world, make(), goal, disturbance_bound=bound, seed=0, initial_samples=n)
    planner.solve(max_samples=n)
    start = np.asarray(start)
    certified = planner.time_to_goal(start)
    assert np.isfinite(certified) == still_certified, certified
    if not still_certified:
        return
    for adversary in sp.adversaries(planner):
        run = planner.rollout(start, adversary)
        assert run.reached, (adversary.name, run.collided, run.exited)


def test_a_slow_unicycle_keeps_every_certificate():
    # Without cell probes (``cell_radius=0``) 13 of these 1 300 runs failed: the capture basin
    # is a sliver between the wall and the workspace's edge, thinner than the sample spacing,
    # and a chain of certificates broke there. With the default probes none does.
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.5])])
    planner = sp.Planner(world, sp.Unicycle(speed=0.5, max_turn_rate=3.0),
                         sp.Ball(center=[0.8, 0.8], radius=0.15), disturbance_bound=0.03, seed=0)
    planner.solve(max_samples=6000)
    starts = sp.sample_starts(planner, 50, seed=3)
    failed = []
    for adversary in sp.adversaries(planner):
        runs = sp.monte_carlo(planner, starts, adversary)
        failed += [(adversary.name, i) for i in np.flatnonzero(~runs.reached)]
    assert not failed, failed
