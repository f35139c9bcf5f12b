"""The planner against independent ground truth, and its contract.

The benchmarks are those of docs/design.md, "Benchmarks with ground truth".

Benchmarks B1 (free space) and B2 (the default world) on [0, 1]^2: goal Ball((0.8, 0.8), 0.1),
SingleIntegrator(2, 1.0), disturbance bound r = 0.3, so T*(x) = D(x) / (1 - r) with D the
(geodesic) distance to the goal disk (``groundtruth.b1_time``, ``groundtruth.b2_time``).
Times are evaluated on 1500 seeded uniform points, held out from the samples, at least 0.02
from the obstacles and 0.05 from the goal circle.

Every tolerance below comes from a measurement with the same seeds and points; the measured
value is given next to it. Solved planners are shared through a module-level cache, so each
(world, scheme, n, seed) is solved once.
"""

import _thread
import math
import os
import pickle
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from scipy.spatial import cKDTree

import safeplan as sp
from checks import raises_documented
from groundtruth import (
    b1_time,
    b2_time,
    box_distance,
    clearance_mask,
    goal_boundary_mask,
    segments_hit_box,
)

CENTER = np.array([0.8, 0.8])
RADIUS = 0.1
R = 0.3
B2_BOX = (np.array([0.4, -0.1]), np.array([0.6, 0.7]))


def b1_world():
    return sp.World(lower=[0, 0], upper=[1, 1])


def b2_world():
    return sp.World(lower=[0, 0], upper=[1, 1],
                    obstacles=[sp.Box(lower=B2_BOX[0], upper=B2_BOX[1])])


WORLDS = {"B1": b1_world, "B2": b2_world}


def goal():
    return sp.Ball(center=CENTER, radius=RADIUS)


def new_planner(world="B2", seed=0, disturbance_bound=R, **options):
    world = WORLDS[world]() if isinstance(world, str) else world
    return sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0), goal(),
                      disturbance_bound=disturbance_bound, seed=seed, **options)


_SOLVED = {}
_CALLBACK_GAPS = {}


def solved(world, scheme, n, seed=0):
    """A planner solved to n samples in a single epoch (``initial_samples=n``), cached.

    The seconds between the progress callbacks of the solve are kept in ``_CALLBACK_GAPS``.
    """
    key = (world, scheme, n, seed)
    if key not in _SOLVED:
        planner = new_planner(world, seed, scheme=scheme, initial_samples=n)
        stamps = [time.perf_counter()]
        report = planner.solve(max_samples=n, callback=lambda r: stamps.append(time.perf_counter()))
        assert (report.status, report.samples, report.epochs) == ("converged", n, 1)
        _SOLVED[key] = planner
        _CALLBACK_GAPS[key] = np.diff(stamps)
    return _SOLVED[key]


def held_out(world):
    """The evaluation points of a benchmark and their true times."""
    pts = np.random.default_rng(2024).uniform(0, 1, (1500, 2))
    keep = goal_boundary_mask(pts)
    if world == "B2":
        keep &= clearance_mask(pts, 0.02)
    pts = pts[keep]
    truth = b1_time(pts, CENTER, RADIUS, R) if world == "B1" else b2_time(pts, R)
    return pts, truth


def errors(planner, world):
    """Times at the held-out points, their truth, and masks: outside the goal, finite time."""
    pts, truth = held_out(world)
    t = planner.time_to_goal(pts)
    outside = truth > 0
    finite = np.isfinite(t)
    return t, truth, outside, finite


# --- accuracy against ground truth ----------------------------------------------------------


def test_held_out_points_are_not_samples():
    planner = solved("B2", "nearest", 8000)
    pts, _ = held_out("B2")
    dist, _ = cKDTree(planner.samples).query(pts)
    assert dist.min() > 0  # measured 9.6e-5


@pytest.mark.parametrize(("world", "sizes", "seeds"), [
    ("B2", (2000, 8000, 32000), (0,)),
    ("B1", (2000, 8000), (0, 1)),
])
def test_igame_error_falls_with_samples(world, sizes, seeds):
    for seed in seeds:
        mean_abs = []
        for n in sizes:
            t, truth, outside, finite = errors(solved(world, "igame", n, seed), world)
            assert finite.all()  # B1 and B2 are reachable everywhere: measured 0 infinite
            err = t - truth
            mean_abs.append(np.abs(err).mean())
            # The paper's scheme is optimistic (T too small) at every measured point outside
            # the goal: fraction with T < T* measured 1.000 at every n and seed.
            assert np.mean(t[outside] < truth[outside]) >= 0.99
            assert err.mean() < 0
        # Measured mean |dT|, B2 seed 0: 0.420 -> 0.342 -> 0.261 (ratios 0.82, 0.76);
        # B1 seeds 0, 1: 0.418 -> 0.336 and 0.415 -> 0.330 (ratios 0.80, 0.80). The mean
        # signed error equals minus the mean |dT| at every n: never pessimistic.
        for coarse, fine in zip(mean_abs, mean_abs[1:]):
            assert fine <= 0.9 * coarse


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize(("world", "mean_tol", "max_tol", "rel_tol", "min_tol", "below_tol"), [
    # Measured with the steering margins (the single integrator's default; they only raise the
    # nearest sample's time), seeds 0 / 1: mean |dT| 0.0414 / 0.0426, max |dT| 0.096 / 0.097,
    # mean relative error +6.5 % / +6.6 %, min dT 0.0 / 0.0 ms, fraction below T* 0 / 0. (When
    # the margins could lower it: 0.0295 / 0.0297, but claims failed near obstacles; without
    # margins 0.0090 / 0.0100, min dT -18.7 / -19.4 ms, 15 % / 9.8 % of the points below T*.)
    ("B1", 0.05, 0.1, 0.08, -1e-3, 0.002),
    # Measured, seeds 0 / 1: mean |dT| 0.0549 / 0.0560, max |dT| 0.158 / 0.165, mean relative
    # error +7.5 % / +7.6 %, min dT 0.0 / 0.0 ms, fraction below T* 0 / 0. (Before: 0.0419 /
    # 0.0409; without the margins 0.0238 / 0.0230, min dT -10.3 / -10.8 ms, 6.9 % / 7.1 % below.)
    ("B2", 0.065, 0.19, 0.09, -1e-3, 0.002),
])
def test_nearest_accuracy_at_8000_samples(world, seed, mean_tol, max_tol, rel_tol, min_tol,
                                          below_tol):
    t, truth, outside, finite = errors(solved(world, "nearest", 8000, seed), world)
    # Truly reachable points claimed unreachable: measured 0 of 1425 (B1) and 1176 (B2).
    assert np.mean(~finite) <= 0.005
    err = t[finite] - truth[finite]
    assert np.abs(err).mean() <= mean_tol
    assert np.abs(err).max() <= max_tol
    rel = err[truth[finite] > 0] / truth[finite][truth[finite] > 0]
    assert 0 < rel.mean() <= rel_tol  # pessimistic on average
    # With the steering margins the values are upper bounds: no point below T* (without them a
    # minority came out below by about a dispersion over (1 - r), the nearest sample's rounding).
    assert err.min() >= min_tol
    assert np.mean(t[outside] < truth[outside]) <= below_tol


@pytest.mark.parametrize("scheme", ["nearest", "igame"])
def test_no_finite_time_in_obstacles_or_outside_the_workspace(scheme):
    planner = solved("B2", scheme, 8000)
    rng = np.random.default_rng(12)
    inside = np.column_stack([rng.uniform(0.4, 0.6, 500), rng.uniform(0.0, 0.7, 500)])
    edges = np.array([[0.4, 0.3], [0.6, 0.3], [0.5, 0.7], [0.4, 0.7], [0.6, 0.0]])
    outside = np.vstack([rng.uniform(1.0001, 2, (200, 2)), -rng.uniform(1e-6, 1, (200, 2)),
                         np.column_stack([rng.uniform(0, 1, 200), rng.uniform(1.0001, 1.5, 200)])])
    states = np.vstack([inside, edges, outside])
    assert np.isposinf(planner.time_to_goal(states)).all()
    assert (planner.value(states) == 1.0).all()
    assert not planner.in_kernel(states).any()


# --- safety of the feedback -----------------------------------------------------------------


def _kernel_states(planner):
    """Free kernel states outside the goal: uniform, and within 1.5 steps of the box's corners."""
    rng = np.random.default_rng(13)
    uniform = rng.uniform(0, 1, (1500, 2))
    corners = np.array([[0.4, 0.7], [0.6, 0.7]])[rng.integers(0, 2, 3000)]
    reach = 1.5 * planner.step_secs
    near = corners + rng.uniform(-reach, reach, (3000, 2))
    x = np.vstack([uniform, near])
    world = planner.world
    x = x[world.is_free(x) & ~planner.goal.contains(x)]
    return x[planner.in_kernel(x)]


def _step_collides(planner, x, u, d):
    """Whether x -> x + h (u + d) collides before it enters the goal (where the run ends)."""
    world, target, h = planner.world, planner.goal, planner.step_secs
    ends = x + h * (u + d)
    s = world.first_entry(target, x, ends)
    ends = np.where(np.isnan(s)[:, None], ends, x + np.nan_to_num(s)[:, None] * (ends - x))
    return ~world.motion_free(x, ends)


@pytest.mark.parametrize("scheme", ["nearest", "igame"])
def test_control_is_safe_against_the_extreme_disturbances(scheme):
    planner = solved("B2", scheme, 8000)
    x = _kernel_states(planner)
    assert len(x) > 2500  # measured 3316 for both schemes
    u = planner.control(x)
    angles = np.arange(8) * np.pi / 4
    directions = [np.zeros(2)] + [R * np.array([np.cos(a), np.sin(a)]) for a in angles]
    for d in directions:
        # Measured: 0 collisions of 3316 states x 9 disturbances, for both schemes.
        assert not _step_collides(planner, x, u, d).any()


def _through_the_corners(planner, x, u):
    """For each state, a disturbance |d| <= r whose step passes just inside a box corner, if any.

    The step x -> x + h (u + d) passes through a point c when d = t (c - x) / h - u for some
    t >= 1; the smallest such |d| is at t = max(1, w.u / |w|^2), w = (c - x) / h.
    """
    h = planner.step_secs
    witness = np.full(x.shape, np.nan)
    for c in ([0.4 + 1e-4, 0.7 - 1e-4], [0.6 - 1e-4, 0.7 - 1e-4]):
        w = (np.asarray(c) - x) / h
        t = np.maximum(1.0, np.einsum("ij,ij->i", w, u) / np.einsum("ij,ij->i", w, w))
        d = t[:, None] * w - u
        found = (np.linalg.norm(d, axis=1) <= R) & np.isnan(witness[:, 0])
        witness[found] = d[found]
    return witness


@pytest.mark.parametrize("scheme", ["nearest", "igame"])
def test_control_is_safe_against_every_disturbance_in_the_bound(scheme):
    # Regression: checking only the motions to the 8 octagon vertices missed a box corner lying
    # between two neighbouring vertex motions (2 of 3316 states, nearest; 13, igame). The
    # planner now checks the convex hull those motions sweep.
    planner = solved("B2", scheme, 8000)
    x = _kernel_states(planner)
    u = planner.control(x)
    collided = np.zeros(len(x), dtype=bool)
    witness = _through_the_corners(planner, x, u)
    has = ~np.isnan(witness[:, 0])
    collided[has] = _step_collides(planner, x[has], u[has], witness[has])
    for k in range(32):
        a = 2 * np.pi * (k + 0.5) / 32  # on the circle |d| = 0.3, between the octagon's vertices
        collided |= _step_collides(planner, x, u, R * np.array([np.cos(a), np.sin(a)]))
    rng = np.random.default_rng(14)
    for _ in range(8):
        r = R * np.sqrt(rng.uniform(0, 1, len(x)))
        a = rng.uniform(0, 2 * np.pi, len(x))
        collided |= _step_collides(planner, x, u, np.column_stack([r * np.cos(a), r * np.sin(a)]))
    assert not collided.any(), (
        f"{collided.sum()} of {len(x)} states collide for some |d| <= {R}: "
        f"x = {x[collided][:3].tolist()}, u = {u[collided][:3].tolist()}, "
        f"d = {witness[collided][:3].tolist()}, h = {planner.step_secs}")


# --- a thin wall ----------------------------------------------------------------------------

WALL = (np.array([0.49, 0.0]), np.array([0.51, 0.85]))
WALL_TOP = (np.array([0.49, 0.85]), np.array([0.51, 0.85]))


def wall_planner(scheme, center, n=4000):
    key = ("wall", scheme, tuple(center), n)
    if key not in _SOLVED:
        world = sp.World(lower=[0, 0], upper=[1, 1],
                         obstacles=[sp.Box(lower=WALL[0], upper=WALL[1])])
        planner = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0),
                             sp.Ball(center=center, radius=RADIUS), disturbance_bound=R,
                             seed=0, scheme=scheme, initial_samples=n)
        assert planner.solve(max_samples=n).status == "converged"
        _SOLVED[key] = planner
    return _SOLVED[key]


def left_states():
    """States left of the wall, below its top, at least 0.02 from it."""
    rng = np.random.default_rng(15)
    x = np.column_stack([rng.uniform(0, 0.49, 3000), rng.uniform(0, 0.85, 3000)])
    return x[box_distance(x, *WALL) >= 0.02]


def around_the_wall(x, center):
    """T* lower bound (exact here) for states left of the wall: over its top end."""
    path = (np.linalg.norm(x - WALL_TOP[0], axis=1) + 0.02
            + np.linalg.norm(WALL_TOP[1] - center) - RADIUS)
    return path / (1 - R)


def test_nearest_never_jumps_the_wall():
    center = np.array([0.8, 0.2])
    x = left_states()
    t = wall_planner("nearest", center).time_to_goal(x)
    bound = around_the_wall(x, center)
    assert np.isfinite(t).all()  # measured: all 2884 finite
    # A jump would give about the straight-line time, down to 0.18 x the bound here.
    # Measured min T - bound = +0.184 s.
    assert (t >= bound - 0.01).all()


@pytest.mark.parametrize("center", [
    (0.9, 0.2),
    # Regression: the goal dilation M h + zeta = 0.233 reached across the wall (its left face
    # is 0.21 from this goal's disk), so samples left of the wall counted as arrived; the
    # dilation now only applies where the goal is in sight.
    (0.8, 0.2),
], ids=["dilation-short-of-the-wall", "dilation-across-the-wall"])
def test_igame_never_jumps_the_wall(center):
    center = np.array(center)
    x = left_states()
    bound = around_the_wall(x, center)
    straight = (np.linalg.norm(x - center, axis=1) - RADIUS) / (1 - R)
    deep = straight <= 0.5 * bound  # where a jump would at least halve the time
    assert deep.sum() > 500  # measured 1243 (goal 0.9, 0.2) and 1580 (goal 0.8, 0.2)
    t = wall_planner("igame", center).time_to_goal(x[deep])
    # iGame is optimistic by 40-50 % here (goal (0.9, 0.2): measured min T / bound 0.537,
    # mean 0.587); with the wall jumped, T / bound is about its free-space value, measured
    # mean 0.168.
    assert (t / bound[deep]).min() >= 0.35


def _rollouts(planner, starts, steps, center):
    """Euler with the control held for h / 2 and d = 0; crossings of the wall below its top."""
    x = starts.copy()
    alive = np.ones(len(x), dtype=bool)
    crossed = np.zeros(len(x), dtype=bool)
    dt = planner.step_secs / 2
    for _ in range(steps):
        idx = np.flatnonzero(alive)
        if len(idx) == 0:
            break
        ends = x[idx] + dt * planner.control(x[idx])
        hit = np.diagonal(segments_hit_box(x[idx], ends, *WALL))
        crossed[idx[hit]] = True
        x[idx] = ends
        arrived = np.linalg.norm(ends - center, axis=1) <= RADIUS
        alive[idx[hit | arrived]] = False
    return crossed, alive


_ROLLOUTS = {}


def wall_rollouts(scheme):
    if scheme not in _ROLLOUTS:
        center = np.array([0.8, 0.2])
        planner = wall_planner(scheme, center)
        x = left_states()
        # iGame's queries are 3x slower and its closed loop stalls: fewer starts, fewer steps.
        starts, steps = (x[:300], 200) if scheme == "nearest" else (x[:30], 60)
        _ROLLOUTS[scheme] = _rollouts(planner, starts, steps, center)
    return _ROLLOUTS[scheme]


@pytest.mark.parametrize("scheme", ["nearest", "igame"])
def test_wall_rollouts_never_cross_the_wall(scheme):
    crossed, _ = wall_rollouts(scheme)
    assert not crossed.any()  # measured 0 of 300 (nearest) and 0 of 30 (igame)


def test_wall_rollouts_reach_the_goal():
    # Regression: with theta = 1 and 16 inputs, 8 of 300 closed-loop runs fell into a 2-cycle
    # just left of the wall's top end (large steps made the value jump between neighbouring
    # states). Measured with the defaults (theta = 0.5, 32 inputs): 0 of 300.
    _, alive = wall_rollouts("nearest")
    assert not alive.any(), f"{alive.sum()} of {len(alive)} rollouts never reach the goal"


# --- determinism ----------------------------------------------------------------------------

_HASH_SCRIPT = """
import hashlib, numpy as np, safeplan as sp
world = sp.World(lower=[0, 0], upper=[1, 1],
                 obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
q = np.random.default_rng(0).uniform(0, 1, (400, 2))
for scheme in ("nearest", "igame"):
    p = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0),
                   sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=0.3, seed=3,
                   scheme=scheme)
    p.solve(max_samples=2500)
    h = hashlib.sha256()
    for a in (p.samples, p.sample_times, p.time_to_goal(q), p.control(q)):
        h.update(a.tobytes())
    print(scheme, h.hexdigest())
"""


def test_same_seed_same_result_other_seed_other_result():
    a = new_planner(seed=5)
    b = new_planner(seed=5)
    c = new_planner(seed=6)
    for p in (a, b, c):
        p.solve(max_samples=2000)
    q = np.random.default_rng(16).uniform(0, 1, (500, 2))
    np.testing.assert_array_equal(a.samples, b.samples)
    assert np.array_equal(a.time_to_goal(q), b.time_to_goal(q))
    np.testing.assert_array_equal(a.control(q), b.control(q))
    assert not np.array_equal(a.samples, c.samples)
    assert not np.array_equal(a.time_to_goal(q), c.time_to_goal(q))


def test_result_does_not_depend_on_the_thread_count():
    outputs = []
    for threads in ("1", "2"):
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        run = subprocess.run([sys.executable, "-c", _HASH_SCRIPT], env=env, capture_output=True,
                             text=True, timeout=120, check=True)
        outputs.append(run.stdout)
    assert outputs[0].count("\n") == 2
    assert outputs[0] == outputs[1]


def test_knuth_and_sweeps_reach_the_same_fixed_point():
    for scheme in ("nearest", "igame"):
        knuth = new_planner(scheme=scheme)
        sweeps = new_planner(scheme=scheme, solver="sweeps")
        knuth.solve(max_samples=1500)
        report = sweeps.solve(max_samples=1500)
        assert report.sweeps > report.epochs  # measured 23 (nearest) and 10 (igame) sweeps
        assert report.residual == 0
        np.testing.assert_array_equal(knuth.sample_times, sweeps.sample_times)


# --- the anytime contract -------------------------------------------------------------------


def epoch_sizes(max_samples, initial=1000, growth=1.5):
    """The epoch sizes the settings prescribe: initial * growth^k rounded, capped at the budget."""
    sizes, n = [], float(initial)
    while not sizes or sizes[-1] < max_samples:
        while sizes and math.floor(n + 0.5) <= sizes[-1]:
            n *= growth
        sizes.append(min(math.floor(n + 0.5), max_samples))
    return sizes


def test_two_solves_equal_one():
    n = 4000
    q, _ = held_out("B2")
    for scheme in ("nearest", "igame"):
        split = new_planner(scheme=scheme)
        first = split.solve(max_samples=n // 2)
        second = split.solve(max_samples=n)
        whole = new_planner(scheme=scheme)
        once = whole.solve(max_samples=n)
        assert first.samples == n // 2 and second.samples == once.samples == n
        assert first.epochs == len(epoch_sizes(n // 2)) == 3  # 1000, 1500, 2000
        assert second.epochs == 6  # then 2250, 3375, 4000
        assert once.epochs == len(epoch_sizes(n)) == 5  # 1000, 1500, 2250, 3375, 4000
        np.testing.assert_array_equal(split.samples, whole.samples)
        np.testing.assert_array_equal(split.sample_times, whole.sample_times)
        assert np.array_equal(split.time_to_goal(q), whole.time_to_goal(q))
        np.testing.assert_array_equal(split.control(q), whole.control(q))


def test_report_fields():
    planner = new_planner()
    report = planner.solve(max_samples=3000)
    assert report.status == "converged"
    assert report.samples == 3000
    assert report.epochs == len(epoch_sizes(3000)) == 4  # 1000, 1500, 2250, 3000
    # One Knuth pass per epoch (steering margins need no basin pass: their rule is never below
    # the nearest rule's).
    assert report.sweeps == report.epochs
    assert report.residual == 0
    assert report.seconds > 0
    assert report.graph_bytes > 0
    assert planner.samples.shape == (3000, 2)
    assert planner.sample_times.shape == (3000,)
    assert planner.report.samples == 3000
    # A budget already met returns at once with the same solution.
    again = planner.solve(max_samples=2000)
    assert (again.status, again.samples, again.epochs) == ("converged", 3000, 4)
    assert "SolveReport(status='converged', samples=3000" in repr(report)


def test_parameters_of_the_solution():
    planner = solved("B2", "nearest", 8000)
    h, zeta = planner.step_secs, planner.dispersion
    assert h == pytest.approx(zeta ** (2 / 3))  # the default theta = 0.5: h = zeta^(1/1.5)
    assert planner.kappa == h  # nearest: kappa = h
    # The dispersion bound is an upper bound: no free probe point is further from the samples.
    probes = np.random.default_rng(18).uniform(0, 1, (20000, 2))
    probes = probes[planner.world.is_free(probes)]
    dist, _ = cKDTree(planner.samples).query(probes)
    assert dist.max() <= zeta  # measured 0.0156 against zeta = 0.0175
    igame = solved("B2", "igame", 8000)
    assert igame.kappa == pytest.approx(max(igame.step_secs - igame.dispersion,
                                            0.1 * igame.step_secs))
    assert planner.scheme == "nearest" and igame.scheme == "igame"
    assert new_planner().scheme == "nearest"  # the default


def test_zero_time_limit_gives_time_limit_and_no_solution():
    planner = new_planner()
    report = planner.solve(max_samples=2000, time_limit_secs=0.0)
    assert report.status == "time_limit"
    assert report.samples == 0 and report.epochs == 0
    assert math.isinf(report.residual)
    assert planner.step_secs is None
    assert planner.samples.shape == (0, 2)
    for query in (planner.time_to_goal, planner.value, planner.in_kernel, planner.control):
        with pytest.raises(sp.NotFittedError, match="call solve"):
            query([[0.1, 0.1]])
    later = planner.solve(max_samples=2000)
    assert (later.status, later.samples) == ("converged", 2000)
    reference = new_planner()
    reference.solve(max_samples=2000)
    np.testing.assert_array_equal(planner.sample_times, reference.sample_times)


@pytest.mark.parametrize("limit", [1.8e19, 1e20, 1e300, sys.float_info.max])
def test_a_time_limit_beyond_the_clock_is_no_limit(limit):
    # These budgets overflow a Duration or an Instant; they once panicked in the binding.
    planner = new_planner()
    report = planner.solve(max_samples=1500, time_limit_secs=limit)
    assert (report.status, report.samples) == ("converged", 1500)
    reference = new_planner()
    reference.solve(max_samples=1500)
    np.testing.assert_array_equal(planner.sample_times, reference.sample_times)


def test_the_stored_report_says_what_the_last_solve_said():
    planner = new_planner()
    assert planner.report.status == "time_limit"  # nothing solved yet
    planner.solve(max_samples=1000)
    assert planner.report.status == "converged"
    report = planner.solve(max_samples=100_000, time_limit_secs=0.05)
    assert report.status == "time_limit"
    assert planner.report.status == "time_limit"
    assert pickle.loads(pickle.dumps(planner)).report.status == "time_limit"


def test_time_limit_only_runs_until_the_limit():
    planner = new_planner()
    report = planner.solve(time_limit_secs=0.3)
    assert report.status == "time_limit"
    assert report.samples > 0  # measured 2250 to 3375 samples in 0.3 s


def test_unreachable_status():
    # r = 0.95 against |u| <= 1: no sample outside the goal is guaranteed at 1000 samples
    # (measured: the 39 finite sample times are the 39 goal samples).
    planner = sp.Planner(b2_world(), sp.SingleIntegrator(dim=2, max_speed=1.0), goal(),
                         disturbance_bound=0.95)
    report = planner.solve(max_samples=1000)
    assert report.status == "unreachable"
    assert set(planner.sample_times[np.isfinite(planner.sample_times)]) == {0.0}


def test_callback_receives_reports():
    seen = []
    planner = new_planner()
    report = planner.solve(max_samples=4000, callback=seen.append)
    assert len(seen) >= 1  # measured 2 to 4 calls (one per 0.2 s, and the last)
    assert all(isinstance(r, sp.SolveReport) for r in seen)
    assert seen[-1].status == "converged"
    assert (seen[-1].samples, seen[-1].epochs) == (report.samples, report.epochs)
    assert [r.samples for r in seen] == sorted(r.samples for r in seen)


def test_callback_exception_propagates_and_keeps_the_work():
    def boom(report):
        raise RuntimeError("stop here")

    planner = new_planner()
    with pytest.raises(RuntimeError, match="stop here"):
        planner.solve(max_samples=4000, callback=boom)
    assert planner.solve(max_samples=4000).samples == 4000
    reference = new_planner()
    reference.solve(max_samples=4000)
    np.testing.assert_array_equal(planner.sample_times, reference.sample_times)


def test_until_stops_at_the_first_epoch_that_meets_it():
    """``until`` is asked after every completed epoch short of the budget; a true answer ends
    the call with that epoch's samples, and a later call continues to the same answer."""
    sizes = []
    reference = new_planner()
    reference.solve(max_samples=16000, until=lambda r: sizes.append(r.samples) or False)
    assert len(sizes) >= 3 and sizes == sorted(sizes) and sizes[-1] < 16000
    planner = new_planner()
    report = planner.solve(max_samples=16000, until=lambda r: r.samples >= sizes[1])
    assert report.samples == sizes[1] and report.status == "time_limit"
    assert planner.solve(max_samples=16000).samples == 16000
    np.testing.assert_array_equal(planner.sample_times, reference.sample_times)
    # The use it is for: stop once a start is certified (it may query the planner).
    start = np.array([0.3, 0.1])
    planner = new_planner()
    planner.solve(max_samples=16000, until=lambda r: bool(planner.in_kernel(start)))
    assert planner.in_kernel(start)


def test_until_must_be_callable_and_its_exception_propagates():
    planner = new_planner()
    with pytest.raises(sp.InvalidParameterError, match="until"):
        planner.solve(max_samples=2000, until=3)

    def boom(report):
        raise RuntimeError("from until")

    with pytest.raises(RuntimeError, match="from until"):
        planner.solve(max_samples=8000, until=boom)
    assert planner.solve(max_samples=8000).samples == 8000


def _interrupt_solve(planner, delay, **budget):
    """Solve, send Ctrl-C after ``delay`` seconds; the seconds from the signal to the exception."""
    fired = []

    def interrupt():
        fired.append(time.perf_counter())
        _thread.interrupt_main()

    timer = threading.Timer(delay, interrupt)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            planner.solve(**budget)
        caught = time.perf_counter()
    finally:
        timer.cancel()
        timer.join()
    assert fired
    return caught - fired[0]


def test_ctrl_c_interrupts_solve_and_keeps_the_planner_usable():
    planner = new_planner()
    latency = _interrupt_solve(planner, 0.5, max_samples=200_000)
    # Measured 0.003-0.14 s on an idle machine, up to 0.31 s while a compiler ran.
    assert latency < 0.5
    before = planner.report.samples
    resumed = planner.solve(max_samples=max(before, 1000))
    assert resumed.status == "converged"
    assert resumed.samples >= before
    assert math.isfinite(planner.time_to_goal([0.1, 0.1]))
    # The interrupted run continues to what one uninterrupted run gives.
    reference = new_planner()
    reference.solve(max_samples=resumed.samples)
    np.testing.assert_array_equal(planner.samples, reference.samples)
    np.testing.assert_array_equal(planner.sample_times, reference.sample_times)


@pytest.mark.parametrize(("scheme", "n"), [("nearest", 8000), ("igame", 32000)])
def test_solve_returns_to_python_between_short_pieces_of_work(scheme, n):
    # solve calls the callback (when 0.2 s have passed) and checks for Ctrl-C after every
    # piece of work, documented as about 50 ms, so callbacks come at most ~0.25 s apart and
    # that bounds the Ctrl-C latency. Measured largest gap: nearest, 8000: 0.31 s.
    # Regression for igame at 32000: fixed-size chunks of graph building and of Knuth's
    # set-up took up to 1.4 s; chunks are now sized by time or by candidates (measured largest
    # gap 0.27 s when run alone).
    solved("B2", scheme, n)
    gaps = _CALLBACK_GAPS[("B2", scheme, n, 0)]
    assert len(gaps) >= 1
    assert gaps.max() < 0.6, f"gaps between callbacks: {np.round(gaps, 2).tolist()}"


# --- pickling -------------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", ["nearest", "igame"])
def test_pickle_round_trip_of_a_solved_planner(scheme):
    planner = solved("B2", scheme, 8000)
    back = pickle.loads(pickle.dumps(planner))
    pts, _ = held_out("B2")
    assert np.array_equal(back.time_to_goal(pts), planner.time_to_goal(pts))
    np.testing.assert_array_equal(back.control(pts), planner.control(pts))
    np.testing.assert_array_equal(back.samples, planner.samples)
    assert (back.scheme, back.seed, back.step_secs) == (scheme, 0, planner.step_secs)
    assert back.report.samples == 8000


def test_pickle_round_trip_of_an_unsolved_planner():
    back = pickle.loads(pickle.dumps(new_planner(seed=7)))
    assert back.report.samples == 0
    with pytest.raises(sp.NotFittedError):
        back.time_to_goal([[0.1, 0.1]])
    back.solve(max_samples=2000)
    reference = new_planner(seed=7)
    reference.solve(max_samples=2000)
    np.testing.assert_array_equal(back.sample_times, reference.sample_times)


def _flips(data, count, seed):
    """``count`` copies of ``data``, each with one random byte changed (seeded)."""
    rng = np.random.default_rng(seed)
    for i, mask in zip(rng.integers(0, len(data), count), rng.integers(1, 256, count)):
        yield int(i), data[:i] + bytes([data[i] ^ int(mask)]) + data[i + 1:]


def test_every_byte_flip_of_a_saved_planner_is_refused():
    # Once all 200 of 200 random flips loaded silently (values overwritten, kernels grown).
    planner = solved("B2", "nearest", 8000)
    loader, (data,) = planner.__reduce__()
    assert np.array_equal(loader(data).sample_times, planner.sample_times)
    accepted = []
    for i, bad in _flips(data, 200, seed=13):
        try:
            loader(bad)
        except sp.InvalidParameterError as err:
            assert "could not restore saved state" in str(err)
        else:
            accepted.append(i)
    assert accepted == []


@pytest.mark.parametrize("first_budget", [
    {"max_samples": 1500},                   # between epochs
    {"max_samples": 3000, "time_limit_secs": 0.1},  # possibly in the middle of an epoch
])
def test_solving_after_unpickling_continues_to_the_same_result(first_budget):
    planner = new_planner()
    planner.solve(**first_budget)
    back = pickle.loads(pickle.dumps(planner))
    back.solve(max_samples=3000)
    reference = new_planner()
    reference.solve(max_samples=3000)
    q = np.random.default_rng(19).uniform(0, 1, (500, 2))
    np.testing.assert_array_equal(back.samples, reference.samples)
    assert np.array_equal(back.time_to_goal(q), reference.time_to_goal(q))


# --- bad input ------------------------------------------------------------------------------

NAN, INF = float("nan"), float("inf")


def _solved_small():
    return solved("B2", "nearest", 1000)


def _planner(**kwargs):
    return lambda: new_planner(**kwargs)


def _problem(world=None, dynamics=None, target=None, r=R):
    return lambda: sp.Planner(world or b2_world(), dynamics or sp.SingleIntegrator(),
                              target or goal(), disturbance_bound=r)


BAD_INPUT = [
    ("states-nan", lambda: _solved_small().time_to_goal([[NAN, 0.1]]),
     sp.InvalidParameterError, "states must be finite, got NaN"),
    ("states-inf", lambda: _solved_small().control([[0.1, INF]]),
     sp.InvalidParameterError, "states must be finite, got inf"),
    ("states-shape", lambda: _solved_small().time_to_goal(np.zeros((10, 3))),
     sp.DimensionError, r"\(10, 3\)"),
    ("states-shape-control", lambda: _solved_small().control(np.zeros((10, 3))),
     sp.DimensionError, r"states must have shape \(m, 2\) or \(2,\), got \(10, 3\)"),
    ("states-shape-1d", lambda: _solved_small().value(np.zeros(3)),
     sp.DimensionError, r"got \(3,\)"),
    ("states-3d-array", lambda: _solved_small().in_kernel(np.zeros((2, 2, 2))),
     sp.DimensionError, r"got \(2, 2, 2\)"),
    ("states-text", lambda: _solved_small().time_to_goal("abc"),
     sp.InvalidParameterError, "states must be an array of numbers"),
    ("negative-bound", _planner(disturbance_bound=-0.1),
     sp.InvalidParameterError, "disturbance_bound: must be finite and ≥ 0, got -0.1"),
    ("nan-bound", _planner(disturbance_bound=NAN),
     sp.InvalidParameterError, "disturbance_bound: must be finite and ≥ 0, got NaN"),
    ("bound-at-authority", _planner(disturbance_bound=1.0),
     sp.InvalidProblemError, "at least the control authority 1 .* cannot be guaranteed"),
    ("bound-above-authority", _planner(disturbance_bound=1.5),
     sp.InvalidProblemError, "disturbance bound 1.5 is at least the control authority"),
    ("goal-in-obstacle", _problem(target=sp.Ball(center=[0.5, 0.3], radius=0.05)),
     sp.InvalidProblemError, "has no free point"),
    ("goal-outside", _problem(target=sp.Ball(center=[1.5, 0.3], radius=0.05)),
     sp.InvalidProblemError, "lies outside the workspace"),
    ("goal-box-outside", _problem(target=sp.Box(lower=[1.5, 0.3], upper=[1.6, 0.4])),
     sp.InvalidProblemError, "lies outside the workspace"),
    ("goal-zero-radius", _problem(target=sp.Ball(center=[0.8, 0.8], radius=0.0)),
     sp.InvalidParameterError, "goal radius: must be positive, got 0"),
    ("goal-3d", _problem(target=sp.Ball(center=[0.8, 0.8, 0.8], radius=0.1)),
     sp.DimensionError, "goal must have 2 position coordinates, got a 3-D ball"),
    ("goal-type", _problem(target="goal"),
     sp.InvalidParameterError, "goal must be a Box, Ball, Polygon or Polyhedron, got str"),
    ("dynamics-3d", _problem(dynamics=sp.SingleIntegrator(dim=3)),
     sp.DimensionError, "dynamics must have positions of the world's dimension 2"),
    ("dynamics-type", lambda: sp.Planner(b2_world(), "fast", goal(), disturbance_bound=R),
     sp.InvalidParameterError, "dynamics must be a SingleIntegrator"),
    ("unknown-option", _planner(foo=1),
     sp.InvalidParameterError, 'unknown option "foo"; known options: scheme'),
    ("scheme-name", _planner(scheme="x"),
     sp.InvalidParameterError, "invalid scheme: expected 'igame'.* got \"x\""),
    ("scheme-type", _planner(scheme=3),
     sp.InvalidParameterError, "option scheme"),
    ("solver-name", _planner(solver="x"),
     sp.InvalidParameterError, "solver: expected 'auto', 'knuth' or 'sweeps'"),
    ("sampler-name", _planner(sampler="x"),
     sp.InvalidParameterError, "sampler: expected 'halton' or 'uniform'"),
    ("theta-negative", _planner(theta=-1),
     sp.InvalidParameterError, "theta: must be finite and > 0, got -1"),
    ("theta-nan", _planner(theta=NAN),
     sp.InvalidParameterError, "theta: must be finite and > 0, got NaN"),
    ("growth-one", _planner(epoch_growth=1.0),
     sp.InvalidParameterError, "epoch_growth: must be finite and ≥ 1.001, got 1"),
    # Growth by less than a sample per epoch once hung the search for the next epoch size.
    ("growth-tiny", _planner(epoch_growth=1 + 1e-15),
     sp.InvalidParameterError, "epoch_growth: must be finite and ≥ 1.001, got 1.000000000000001"),
    # A probe grid of 2**62 points was one piece of work that never ended.
    ("max-probes-huge", _planner(max_probes=2**62),
     sp.InvalidParameterError, "max_probes ≤ 100000000"),
    ("initial-samples-3", _planner(initial_samples=3),
     sp.InvalidParameterError, "initial_samples: must be at least 10, got 3"),
    ("initial-samples-float", _planner(initial_samples=2.5),
     sp.InvalidParameterError, "option initial_samples"),
    ("min-inputs-1", _planner(min_inputs=1),
     sp.InvalidParameterError, "need 2 ≤ min_inputs ≤ max_inputs ≤ 4096, got 1 and 32"),
    ("directions-2", _planner(disturbance_directions=2),
     sp.InvalidParameterError, r"disturbance_directions: must be in \[3, 256\], got 2"),
    ("guard-0", _planner(nearest_candidates=0),
     sp.InvalidParameterError, r"nearest_candidates: must be in \[1, 64\], got 0"),
    ("guard-float", _planner(nearest_candidates=2.5),
     sp.InvalidParameterError, "option nearest_candidates"),
    ("guard-igame", _planner(scheme="igame", nearest_candidates=3),
     sp.InvalidParameterError, "nearest_candidates: guards the 'nearest' scheme only"),
    ("guard-patching", _planner(nearest_candidates=3, rebuild_growth=2.0),
     sp.InvalidParameterError, "patching .* use nearest_candidates = 1"),
    ("max-sweeps-0", _planner(max_sweeps=0),
     sp.InvalidParameterError, "max_sweeps: must be positive"),
    ("solve-no-budget", lambda: new_planner().solve(),
     sp.InvalidParameterError, "give max_samples, time_limit_secs or both"),
    ("solve-zero-samples", lambda: new_planner().solve(max_samples=0),
     sp.InvalidParameterError, "max_samples must be positive"),
    ("solve-negative-time", lambda: new_planner().solve(time_limit_secs=-1),
     sp.InvalidParameterError, "time_limit_secs must be finite and ≥ 0, got -1"),
    ("solve-nan-time", lambda: new_planner().solve(max_samples=10, time_limit_secs=NAN),
     sp.InvalidParameterError, "time_limit_secs must be finite and ≥ 0, got NaN"),
    ("solve-inf-time", lambda: new_planner().solve(time_limit_secs=INF),
     sp.InvalidParameterError, "got inf"),
    ("callback-not-callable", lambda: new_planner().solve(max_samples=100, callback=3),
     sp.InvalidParameterError, "callback must be callable"),
    ("unpickle-garbage", lambda: sp._core._planner_from_bytes(b"garbage"),
     sp.InvalidParameterError, "could not restore saved state"),
    ("unpickle-other-format", lambda: sp._core._planner_from_bytes(_other_format_bytes()),
     sp.InvalidParameterError, "saved by another version of safeplan"),
    ("unpickle-damaged", lambda: sp._core._planner_from_bytes(_damaged_bytes()),
     sp.InvalidParameterError, "checksum does not match"),
    ("unpickle-truncated", lambda: sp._core._planner_from_bytes(_damaged_bytes()[:-9]),
     sp.InvalidParameterError, "could not restore saved state"),
    ("complex-states", lambda: _solved_planner().time_to_goal([[0.1 + 1e-3j, 0.1]]),
     sp.InvalidParameterError, "states must hold real numbers, got complex values"),
    ("complex-start", lambda: _solved_planner().rollout(np.array([0.1, 0.1], complex)),
     sp.InvalidParameterError, "must hold real numbers"),
    ("complex-bound", lambda: new_planner(disturbance_bound=np.complex128(0.1)),
     sp.InvalidParameterError, "got the complex"),
    ("complex-time-limit", lambda: _solved_planner().solve(max_samples=10,
                                                            time_limit_secs=np.complex128(1)),
     sp.InvalidParameterError, "got the complex"),
    ("complex-period", lambda: _solved_planner().rollout([0.1, 0.1],
                                                         control_period_secs=np.complex128(0.01)),
     sp.InvalidParameterError, "got the complex"),
]


def _solved_planner():
    return solved("B2", "nearest", 2000)


def _damaged_bytes():
    """A saved planner with one byte of its payload changed."""
    _, (data,) = new_planner().__reduce__()
    return data[:20] + bytes([data[20] ^ 0x01]) + data[21:]


def _other_format_bytes():
    """A saved planner whose format version byte is changed (as an older release's would be)."""
    _, (data,) = new_planner().__reduce__()
    assert data[:7] == b"spplan\x00"
    return data[:7] + bytes([data[7] ^ 0xFF]) + data[8:]


@pytest.mark.parametrize(("call", "cls", "fragment"), [b[1:] for b in BAD_INPUT],
                         ids=[b[0] for b in BAD_INPUT])
def test_bad_input_raises_the_documented_class(call, cls, fragment):
    raises_documented(call, cls, fragment)


def test_rejected_solve_leaves_the_planner_usable():
    planner = new_planner()
    for bad in ({}, {"max_samples": 0}, {"time_limit_secs": -1.0},
                {"max_samples": 10, "callback": "no"}):
        with pytest.raises(sp.InvalidParameterError):
            planner.solve(**bad)
    assert planner.solve(max_samples=1000).status == "converged"


def test_single_state_and_empty_queries():
    planner = _solved_small()
    t = planner.time_to_goal([0.1, 0.1])
    assert isinstance(t, float) and math.isfinite(t)
    assert isinstance(planner.in_kernel([0.1, 0.1]), bool)
    assert planner.value([0.1, 0.1]) == pytest.approx(1 - math.exp(-t))
    assert planner.control([0.1, 0.1]).shape == (2,)
    assert planner.time_to_goal(np.zeros((0, 2))).shape == (0,)
    assert planner.control(np.zeros((0, 2))).shape == (0, 2)
    # Any float array layout is read: float32, strided.
    x = np.random.default_rng(20).uniform(0, 1, (50, 4))[:, ::2]
    np.testing.assert_array_equal(planner.time_to_goal(x),
                                  planner.time_to_goal(np.ascontiguousarray(x)))
    np.testing.assert_array_equal(planner.time_to_goal(x.astype(np.float32)),
                                  planner.time_to_goal(x.astype(np.float32).astype(np.float64)))


# --- other dynamics -------------------------------------------------------------------------


@pytest.mark.parametrize(("dynamics", "in_goal", "start", "speed_limit", "control_norm"), [
    (sp.Unicycle(speed=1.0, max_turn_rate=2.0), [0.8, 0.8, 0.0], [0.3, 0.9, 0.0], 1.0 + 0.1, 2.0),
    # (The double integrator's kernel at 3000 samples with the default guard of 3: 0.47 of the
    # samples, 0.19 guarded by 5; (0.1, 0.1) at rest is outside it.)
    (sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0), [0.8, 0.8, 0.0, 0.0],
     [0.2, 0.8, 0.3, 0.0], math.sqrt(2), 1.0),
], ids=["unicycle", "double-integrator"])
def test_higher_dimensional_dynamics(dynamics, in_goal, start, speed_limit, control_norm):
    planner = sp.Planner(b2_world(), dynamics, goal(), disturbance_bound=0.1, seed=0)
    report = planner.solve(max_samples=3000)
    n = dynamics.state_dim
    assert (report.status, report.samples) == ("converged", 3000)
    assert planner.samples.shape == (3000, n)
    assert planner.time_to_goal(in_goal) == 0.0
    assert math.isfinite(planner.time_to_goal(start))  # measured 0.46 s and 0.82 s
    states = planner.samples[:200]
    u = planner.control(states)
    assert u.shape == (200, dynamics.control_dim)
    assert planner.control(in_goal).shape == (dynamics.control_dim,)
    assert (np.linalg.norm(u, axis=1) <= control_norm + 1e-12).all()
    # Finite times respect the speed limit of the position: |p'| <= 1 + r for the unicycle,
    # |v| <= sqrt(2) in the double integrator's state box. Measured min T * limit / distance:
    # 1.08 (unicycle) and 1.20 (double integrator).
    t = planner.sample_times
    finite = np.isfinite(t) & (t > 0)
    # Measured 0.17 (unicycle) and 0.19 (double integrator); the unicycle's default guard of 3
    # (the nearest rule's default for 3-D states) left 0.0997 at these 3000 samples, and its
    # cell probes (the 3-D default) leave 0.051.
    assert finite.mean() > 0.04
    dist = np.linalg.norm(planner.samples[finite, :2] - CENTER, axis=1) - RADIUS
    assert (t[finite] * speed_limit >= dist).all()
    if isinstance(dynamics, sp.Unicycle):
        # The heading is periodic: theta and theta + 2 pi are the same state.
        x = np.column_stack([np.full(13, 0.3), np.full(13, 0.9), np.linspace(-3, 3, 13)])
        shifted = x + [0, 0, 2 * np.pi]
        np.testing.assert_allclose(planner.time_to_goal(shifted), planner.time_to_goal(x),
                                   rtol=1e-12)



def test_a_disturbance_stronger_than_the_controls_is_reported_unreachable():
    # Linear dynamics have no closed-form authority check at construction: with |B u| <= 0.1
    # against |d| <= 0.3 the solve itself must say that nothing outside the goal is guaranteed.
    weak = sp.LinearDynamics(A=np.zeros((2, 2)), B=0.1 * np.eye(2), offset=[0.0, 0.0],
                             control_set=sp.Ball(center=[0, 0], radius=1.0))
    world = sp.World(lower=[0, 0], upper=[1, 1])
    planner = sp.Planner(world, weak, sp.Ball(center=[0.5, 0.5], radius=0.1),
                         disturbance_bound=0.3, seed=0)
    assert planner.solve(max_samples=2000).status == "unreachable"
    assert np.isposinf(planner.time_to_goal([[0.2, 0.2], [0.5, 0.65]])).all()
    assert planner.time_to_goal([0.5, 0.5]) == 0.0


def test_solve_logs_epochs_and_shows_progress(caplog, capsys):
    import logging

    planner = new_planner()
    with caplog.at_level(logging.INFO, logger="safeplan"):
        report = planner.solve(max_samples=1500, progress=True)
    epochs = [r for r in caplog.records
              if r.name == "safeplan" and r.getMessage().startswith("epoch")]
    assert len(epochs) == report.epochs == 2
    assert "1500 samples" in epochs[-1].getMessage() and "converged" in epochs[-1].getMessage()
    # The bar (tqdm writes to stderr) ends at the samples solved.
    assert "1500" in capsys.readouterr().err
    # Silent by default: no bar, and no record when the logger is above INFO.
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="safeplan"):
        new_planner(seed=1).solve(max_samples=500)
    assert not caplog.records and "samples" not in capsys.readouterr().err


def test_why_uncertified_names_the_reason():
    car = sp.Planner(b2_world(), sp.Unicycle(speed=1.0, max_turn_rate=2.0), goal(),
                     disturbance_bound=0.1, seed=0)
    with pytest.raises(sp.NotFittedError):
        car.why_uncertified([0.2, 0.2, 0.0])
    car.solve(max_samples=4000)
    start = sp.sample_starts(car, 1, seed=0)[0]
    assert car.why_uncertified(start) is None
    assert "not free" in car.why_uncertified([0.5, 0.3, 0.0])
    # Facing the wall 0.02 away: every turn rate's motion hits it, but for a few of the shortest
    # holds, which end where the robot can no longer turn away.
    reason = car.why_uncertified([0.38, 0.3, 0.0])
    assert reason.startswith("no input is certified")
    held = len(car.inputs) * car.step_levels
    assert car.step_levels == 3
    assert (f"of {held} inputs ({len(car.inputs)} held for each of 3 step lengths), "
            f"{held - 3} have a motion that collides") in reason
    # States the one-step check refuses exist (about 0.6 % of the free states here), and they
    # are not in the kernel.
    rng = np.random.default_rng(0)
    states = np.column_stack([rng.uniform(0, 1, (3000, 2)), rng.uniform(-np.pi, np.pi, 3000)])
    states = states[b2_world().is_free(states[:, :2])]
    refused = [x for x in states if "check one step further" in (car.why_uncertified(x) or "")]
    assert refused and not car.in_kernel(np.array(refused)).any()
    with pytest.raises(sp.DimensionError):
        car.why_uncertified([0.2, 0.2])
    with pytest.raises(sp.InvalidParameterError):
        car.why_uncertified([0.2, np.nan, 0.0])
