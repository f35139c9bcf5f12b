"""The default scheme against ground truth on B2 and B3, closed loop, solvers and other dynamics.

Benchmarks of docs/design.md ("Benchmarks with ground truth") on [0, 1]^2 with the goal
Ball((0.8, 0.8), 0.1) and r = 0.3:
B2, the default world (box [0.4, 0.6] x [-0.1, 0.7], ``SingleIntegrator(2, 1.0)``), truth
``groundtruth.b2_time``; B3, the Zermelo current ``x' = u + w + d`` with w = (0.9, 0), |u| <= 1,
in free space (``LinearDynamics``), truth ``groundtruth.b3_time``: only an upstream cone reaches
the goal, so B3 tests the kernel as a safety certificate.

The B2 and B3 planners use the default settings (scheme "nearest", solver "auto", Halton
samples), solved in a single epoch of n = 20000 samples. Held-out points: 3000 seeded uniform
draws, at least 0.05 from the goal circle (and 0.02 from the box in B2, 0.02 from the true kernel
boundary in B3). The higher-dimensional dynamics run in the default world with r = 0.1.

Every tolerance comes from a measurement with the same seeds and points; the measured value is
given next to it. Solved planners are cached at module level, so each is solved once.
"""

import math
import pickle

import numpy as np
import pytest

import safeplan as sp
from checks import held_steps
from groundtruth import b2_time, b3_time, clearance_mask, goal_boundary_mask

CENTER = np.array([0.8, 0.8])
RADIUS = 0.1
R = 0.3
CURRENT = np.array([0.9, 0.0])
B2_BOX = (np.array([0.4, -0.1]), np.array([0.6, 0.7]))
N = 20_000


def goal():
    return sp.Ball(center=CENTER, radius=RADIUS)


def b2_world():
    return sp.World(lower=[0, 0], upper=[1, 1],
                    obstacles=[sp.Box(lower=B2_BOX[0], upper=B2_BOX[1])])


def b3_world():
    return sp.World(lower=[0, 0], upper=[1, 1])


def b3_dynamics():
    return sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2), offset=CURRENT,
                             control_set=sp.Ball(center=[0, 0], radius=1.0))


BENCHMARKS = {
    "B2": (b2_world, lambda: sp.SingleIntegrator(dim=2, max_speed=1.0)),
    "B3": (b3_world, b3_dynamics),
}


def true_time(bench, points, r=R):
    """The game value T*_r; with r = 0, the minimum time without disturbance."""
    if bench == "B2":
        return b2_time(points, r)
    return b3_time(points, CENTER, RADIUS, CURRENT, r)


_SOLVED = {}


def solved(bench, n=N, seed=0, initial=None, **options):
    """A planner of a benchmark with the given options solved to n samples, cached.

    One epoch (``initial_samples=n``) unless ``initial`` is given.
    """
    key = (bench, n, seed, initial, tuple(sorted(options.items())))
    if key not in _SOLVED:
        world, dynamics = BENCHMARKS[bench]
        planner = sp.Planner(world(), dynamics(), goal(), disturbance_bound=R, seed=seed,
                             initial_samples=initial or n, **options)
        report = planner.solve(max_samples=n)
        assert (report.status, report.samples) == ("converged", n)
        _SOLVED[key] = planner
    return _SOLVED[key]


def near_b3_kernel_boundary(points, distance=0.02):
    """Points within ``distance`` of the boundary of B3's true capture basin.

    The basin, the union over t >= 0 of the disks B(c - t w, rho + (1 - r) t), is convex with a
    C1 boundary (two tangent rays and an arc of the goal circle) whose curvature radius is at
    least rho = 0.1 > distance. So a point is within ``distance`` of the boundary exactly when
    the circle of that radius around it has points on both sides; 64 points on the circle
    resolve it to 2.4e-5.
    """
    inside = np.isfinite(true_time("B3", points))
    near = np.zeros(len(points), dtype=bool)
    for a in np.linspace(0, 2 * np.pi, 64, endpoint=False):
        moved = points + distance * np.array([np.cos(a), np.sin(a)])
        near |= np.isfinite(true_time("B3", moved)) != inside
    return near


def held_out(bench):
    """The evaluation points of a benchmark and their true times T*_r."""
    pts = np.random.default_rng(2024).uniform(0, 1, (3000, 2))
    keep = goal_boundary_mask(pts)
    if bench == "B2":
        keep &= clearance_mask(pts, 0.02)
    else:
        keep &= ~near_b3_kernel_boundary(pts)
    pts = pts[keep]
    return pts, true_time(bench, pts)


# --- accuracy and safety of the kernel at n = 20000 -----------------------------------------


def test_default_scheme_is_nearest():
    assert sp.Planner(b2_world(), sp.SingleIntegrator(), goal()).scheme == "nearest"


def test_b2_accuracy_of_the_default_scheme():
    planner = solved("B2")
    pts, truth = held_out("B2")
    assert len(pts) > 2000  # measured 2312 points kept
    assert np.isfinite(truth).all()  # B2 is reachable from every free point
    t = planner.time_to_goal(pts)
    finite = np.isfinite(t)
    # Truly reachable points claimed unreachable: measured 0 of 2312.
    assert np.mean(~finite) <= 0.02
    err = t[finite] - truth[finite]
    # Measured with the steering margins (the default here): mean |dT| 0.0371 s, max |dT|
    # 0.105 s, mean dT +0.0371 s, least dT +0.0000: an upper bound at every point. (Without
    # them 0.0175 / 0.070 / +0.0171 s, with some points below T*.)
    assert np.abs(err).mean() <= 0.05
    assert np.abs(err).max() <= 0.15
    assert err.min() >= -1e-3


def test_b3_kernel_is_a_safety_certificate():
    planner = solved("B3")
    pts, truth = held_out("B3")
    reachable = np.isfinite(truth)
    # Measured 2735 points kept, 1774 reachable and 961 unreachable in truth. (The truth
    # ignores the workspace's edges; the straight optimal paths stay inside it.)
    assert reachable.sum() > 1000 and (~reachable).sum() > 500
    t = planner.time_to_goal(pts)
    claimed = np.isfinite(t)
    # False positives (unreachable in truth, claimed reachable), the safety metric:
    # measured 0 of 961.
    assert np.mean(claimed[~reachable]) <= 0.02
    # False negatives: measured 0 of 1774.
    assert np.mean(~claimed[reachable]) <= 0.05
    both = claimed & reachable
    err = t[both] - truth[both]
    # Measured mean |dT| 0.0055 s, max |dT| 0.058 s.
    assert np.abs(err).mean() <= 0.03
    assert np.abs(err).max() <= 0.1


def test_b3_kernel_boundary_helper():
    # The perturbation test against the distance to the cone's tangent rays, computed directly:
    # the upper ray leaves the goal circle at angle pi/2 + phi from the current's upstream
    # direction, |sin phi| = (1 - r) / |w|, and runs upstream at angle phi to -w.
    phi = math.asin((1 - R) / np.linalg.norm(CURRENT))
    normal = np.array([math.sin(phi), math.cos(phi)])  # outward normal of the upper ray
    foot = CENTER + RADIUS * normal
    along = np.array([-math.cos(phi), math.sin(phi)])
    s = np.linspace(0.1, 0.5, 9)
    offsets = np.array([-0.03, -0.019, 0.019, 0.03])
    pts = (foot + s[:, None, None] * along + offsets[None, :, None] * normal).reshape(-1, 2)
    near = near_b3_kernel_boundary(pts).reshape(len(s), len(offsets))
    assert (near == (np.abs(offsets) < 0.02)).all()


# --- closed loop on B2 and B3 ---------------------------------------------------------------

_CLOSED_LOOP = {}


def kernel_starts(planner, count, seed, box_lower, box_upper):
    """``count`` seeded uniform states in the computed kernel, free and outside the goal."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(box_lower, box_upper, (50 * count, len(box_lower)))
    x = x[planner.world.is_free(x[:, :2]) & ~planner.goal.contains(x[:, :2])]
    x = x[planner.in_kernel(x)]
    assert len(x) >= count
    return x[:count]


def closed_loop(bench):
    """40 kernel starts; times of the zero-disturbance and of the adversarial rollouts."""
    if bench not in _CLOSED_LOOP:
        planner = solved(bench)
        starts = kernel_starts(planner, 40, 31, [0, 0], [1, 1])
        runs = {mode: [planner.rollout(s, mode) for s in starts] for mode in (None, "adversarial")}
        _CLOSED_LOOP[bench] = (planner, starts, runs)
    return _CLOSED_LOOP[bench]


def _assert_all_reach(runs):
    assert not any(run.collided for run in runs)
    assert not any(run.exited for run in runs)
    assert all(run.reached for run in runs)


@pytest.mark.parametrize("bench", ["B2", "B3"])
def test_closed_loop_without_disturbance(bench):
    planner, starts, runs = closed_loop(bench)
    _assert_all_reach(runs[None])  # measured 40 of 40 reach, no collision or exit
    t = np.array([run.time_to_goal for run in runs[None]])
    fastest = true_time(bench, starts, r=0.0)  # minimum time with d = 0 (B3: r = 0, same w)
    # The robust feedback is planned for r = 0.3, yet without disturbance it drives at nearly
    # the unconstrained minimum time. Measured mean T / mean T*_0: 1.017 (B2), 1.016 (B3);
    # per start 1.0005-1.032 (B2), 1.0002-1.084 (B3).
    assert abs(t.mean() / fastest.mean() - 1) <= 0.10
    assert (t >= fastest - 1e-9).all()  # nothing beats the minimum time
    # The guarantees: the planner's time to goal bounds the run (measured max T - T_plan
    # -0.011 s, B2; -0.0023 s, B3), and so does the game value (measured max T / T*_r 0.72,
    # B2; 0.85, B3).
    assert (t <= planner.time_to_goal(starts)).all()
    assert (t <= true_time(bench, starts)).all()


@pytest.mark.parametrize("bench", ["B2", "B3"])
def test_closed_loop_against_the_adversary(bench):
    planner, starts, runs = closed_loop(bench)
    _assert_all_reach(runs["adversarial"])  # measured 40 of 40 reach, no collision or exit
    t = np.array([run.time_to_goal for run in runs["adversarial"]])
    value = true_time(bench, starts)
    # Measured mean T / mean T*_r: 1.011 (B2), 0.959 (B3). The adversary pushes against the
    # planner's own gradient of T, not the game's optimal disturbance, so at some starts the
    # run is faster than T*_r (per start T / T*_r 0.907-1.025, B2; 0.656-1.015, B3).
    assert abs(t.mean() / value.mean() - 1) <= 0.10
    # Not a bound: the sampled value is approximate, and the runs can take slightly longer than
    # the planner's T (measured max T - T_plan +0.012 s, B2; +0.0039 s, B3) or than T*_r.
    assert (t / value).max() <= 1.10


# --- Knuth's algorithm and sweeps reach the same fixed point --------------------------------


@pytest.mark.parametrize("bench", ["B2", "B3"])
@pytest.mark.parametrize(("scheme", "solvers"), [
    ("nearest", ("knuth", "sweeps")),
    ("igame", ("knuth", "sweeps")),
    ("barycentric", ("auto", "sweeps")),
    # The guarded rule is the max over its candidates: Knuth's pass solves it exactly.
    ("guarded", ("knuth", "sweeps")),
    # Vetoed by any guard, and (the default) by the nearest alone: two passes of Knuth's (the
    # basin, then the values in it) against the basin's pass followed by sweeps.
    ("guarded-any", ("knuth", "sweeps")),
])
def test_solvers_agree(bench, scheme, solvers):
    # Five epochs (500 growing to 2000 samples), so the later epochs' solves are compared too;
    # B3 has unreachable samples (measured finite fraction 0.63 nearest, 0.99 igame, 0.51
    # barycentric, 0.54 nearest guarded by 3).
    options = {}
    if scheme == "guarded":
        scheme, options = "nearest", {"nearest_candidates": 3}
    elif scheme == "guarded-any":
        scheme, options = "nearest", {"nearest_candidates": 3, "guard_veto": "any"}
    first, second = (solved(bench, 2000, seed=1, initial=500, scheme=scheme, solver=s, **options)
                     for s in solvers)
    a, b = first.sample_times, second.sample_times
    np.testing.assert_array_equal(first.samples, second.samples)
    np.testing.assert_array_equal(np.isinf(a), np.isinf(b))
    finite = np.isfinite(a)
    # Measured max |difference| 0 for every case.
    np.testing.assert_allclose(a[finite], b[finite], rtol=0, atol=1e-9)
    ra, rb = first.report, second.report
    assert ra.epochs == rb.epochs == 5
    assert ra.residual == rb.residual == 0.0
    # The solver option is in effect: Knuth counts one pass per epoch, sweeps many (measured
    # 63-80 nearest, 24-36 igame); barycentric's "auto" is sweeps.
    if solvers[0] == "knuth":
        # One pass per epoch; two for the nearest guard's veto (the basin, then the values).
        vetoed = (options.get("guard_veto", "nearest") == "nearest"
                  and options.get("nearest_candidates", 1) > 1)
        assert ra.sweeps == ra.epochs * (2 if vetoed else 1)
    assert rb.sweeps > 2 * rb.epochs


def test_the_nearest_veto_lies_between_the_unguarded_and_the_any_veto():
    # B3 (free space, so the nearest sample is always visible and leads the guards): the same
    # graph solved with the veto of any guard and of the nearest alone, and the unguarded rule.
    # Vetoed by the nearest, a sample is reachable only inside the unguarded rule's basin
    # (minus the samples whose guards wait on one another in a cycle: a max over values that
    # include one's own has no finite solution); its value is at least the unguarded one (a max
    # over more samples) and at most the any veto's (a max over fewer).
    vetoed = solved("B3", 4000, nearest_candidates=3)
    assert vetoed.guard_veto == "nearest"
    anyone = solved("B3", 4000, nearest_candidates=3, guard_veto="any")
    alone = solved("B3", 4000, nearest_candidates=1)
    v, a, u = vetoed.sample_times, anyone.sample_times, alone.sample_times
    assert np.all(np.isfinite(u) | np.isinf(v))
    # Measured: 19 of the 4000 samples lost in cycles.
    assert np.count_nonzero(np.isfinite(u) & np.isinf(v)) <= 40
    assert np.all(v <= a)
    both = np.isfinite(v)
    assert np.all(v[both] >= u[both])
    # Measured at 4000 samples: finite shares 0.651 (nearest's veto), 0.655 (unguarded) and
    # 0.567 (any veto); mean value over the any veto's basin 0.3681, 0.3305 and 0.3694 s.
    finite_a = np.isfinite(a)
    assert np.isfinite(v).mean() > finite_a.mean() + 0.05
    assert v[finite_a].mean() < a[finite_a].mean()


def test_the_guard_veto_option_is_checked():
    with pytest.raises(sp.InvalidParameterError, match="guard_veto: expected 'any' or 'nearest'"):
        sp.Planner(b3_world(), b3_dynamics(), goal(), disturbance_bound=R, guard_veto="all")


# --- higher-dimensional dynamics ------------------------------------------------------------

HIGHER = {
    # state (x, y, theta), theta in [-pi, pi); n = 16000: 200 of 200 starts reach (at n = 8000,
    # 198 of 200: 2 leave the workspace)
    "unicycle": (lambda: sp.Unicycle(speed=1.0, max_turn_rate=2.0),
                 [0, 0, -np.pi], [1, 1, np.pi], 16_000),
    # state (p, v), |v_i| <= max_speed; n = 8000, the default guard of 2 nearest samples
    # vetoed by the nearest
    "double-integrator": (lambda: sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0),
                          [0, 0, -1, -1], [1, 1, 1, 1], 8000),
}
_HIGHER_RUNS = {}


def higher_runs(name):
    """Planner (default world, r = 0.1), 20 seeded kernel starts and their rollouts."""
    if name not in _HIGHER_RUNS:
        dynamics, lower, upper, n = HIGHER[name]
        planner = sp.Planner(b2_world(), dynamics(), goal(), disturbance_bound=0.1, seed=0,
                             initial_samples=n)
        report = planner.solve(max_samples=n)
        assert (report.status, report.samples) == ("converged", n)
        starts = kernel_starts(planner, 20, 41, lower, upper)
        runs = {mode: [planner.rollout(s, mode) for s in starts] for mode in (None, "adversarial")}
        _HIGHER_RUNS[name] = (planner, starts, runs)
    return _HIGHER_RUNS[name]


@pytest.mark.parametrize(("name", "measured_bytes"), [
    # Measured solve 3.7 s, dispersion 0.133, h = 0.261 s in the raw metric; in the metric
    # weighted by the dynamics (heading by speed / turn rate) dispersion 0.099, h = 0.213 s,
    # 46.4 MB with the guard of 3. With the cell probes (3-D default) 28.8 MB against 34.9 MB
    # without them on this machine: a probed branch holds 7 motions' guards, but the samples
    # outside the first pass's basin (most of them here) keep none. With the three step levels
    # (3-D default) 72.0 MB: three times the branches, more of them alive.
    ("unicycle", 72.0e6),
    # Measured solve 1.9-2.3 s, dispersion 0.305, h = 0.453 s, 22.7 MB with 32 inputs; 29.1 MB
    # with the 41 of the double integrator's input set (32 accelerations, the centre and a
    # half-radius ring of 8) guarded by 5, 22.2 MB guarded by 3.
    ("double-integrator", 22.2e6),
])
def test_higher_dimensional_solve(name, measured_bytes):
    planner, _, _ = higher_runs(name)
    report = planner.report
    assert report.residual == 0.0
    # The successor graph dominates the memory; a quarter above the measurement.
    assert 0 < report.graph_bytes <= 1.25 * measured_bytes


def test_unicycle_closed_loop():
    planner, starts, runs = higher_runs("unicycle")
    # Measured 20 of 20 reach, no collision or exit, with and without the adversary (mean time
    # 0.405 s and 0.423 s; planned 0.428 s); over 200 starts 200 of 200 both ways.
    _assert_all_reach(runs[None])
    _assert_all_reach(runs["adversarial"])


def test_double_integrator_closed_loop():
    planner, _, runs = higher_runs("double-integrator")
    # The default guard beyond 2-D: a successor is worth the larger value of its 2 nearest
    # visible samples, unreachable if the nearest is.
    assert (planner.nearest_candidates, planner.guard_veto) == (2, "nearest")
    # Measured 20 of 20 reach, no collision or exit, with and without the adversary; over 200
    # starts 200 both ways. (One of them, 0.0002 below the top wall moving up at 0.021, exited
    # while the box check of a step's first piece skipped the bulge at its start: braking, its
    # arc peaks above the wall between the piece's ends.)
    _assert_all_reach(runs[None])
    _assert_all_reach(runs["adversarial"])


@pytest.mark.parametrize("start", [[0.0629, 0.4896, 0.5594, -0.8121],
                                   [0.1226, 0.2581, -0.1885, 0.9384]])
def test_rollout_holds_the_certified_input_between_certified_states(start):
    # The feedback runs every h/2, the certificate covers a step h from the state where an
    # input was chosen; a state in between can find no input certified (T = inf) although the
    # step's end is, or certify one only for more than the held input's budget (its time less
    # the time since). The rollout then holds the last certified input for the rest of its
    # step instead of the stateless feedback's. Measured over 400 kernel starts (seed 44):
    # with the budget rule 226 of them have such a hold where the stateless input differs
    # (with the T = inf rule alone 2 of 400 had one). These two are among them.
    planner, _, _ = higher_runs("double-integrator")
    assert planner.in_kernel(start)
    held = planner.rollout(start, None)
    assert held.reached and not held.collided and not held.exited
    steps = held_steps(planner, held)
    assert steps
    for k, certified, _ in steps:
        np.testing.assert_array_equal(held.controls[k], certified)
    assert any(not np.allclose(certified, stateless) for _, certified, stateless in steps)


def test_guarded_planner_pickles_with_its_guard():
    planner, starts, _ = higher_runs("double-integrator")
    copy = pickle.loads(pickle.dumps(planner))
    assert (copy.nearest_candidates, copy.guard_veto) == (2, "nearest")
    np.testing.assert_array_equal(copy.sample_times, planner.sample_times)
    np.testing.assert_array_equal(copy.time_to_goal(starts), planner.time_to_goal(starts))
    np.testing.assert_array_equal(copy.control(starts), planner.control(starts))


def test_double_integrator_state_that_cannot_brake_is_not_certified_even_unguarded():
    # Before the rule for successors that cannot stop, the nearest sample alone certified this
    # start (19 of 20 starts reached, 196 of 200): (0.2301, 0.7872, -0.1566, 0.6491) braking at
    # the full 1 - r = 0.9 against the push (0, r) stops only above the top wall, so it is truly
    # outside the kernel. Its successors' nearest samples, a little farther from the wall and
    # slower, were certified and the min over the inputs picked that error. Now the branch is
    # lost whatever the guard.
    bad = np.array([0.2301, 0.7872, -0.1566, 0.6491])
    r = 0.1
    assert bad[1] + bad[3] ** 2 / (2 * (1.0 - r)) > 1.0  # the independent truth: it cannot stop
    dynamics, lower, upper, n = HIGHER["double-integrator"]
    planner = sp.Planner(b2_world(), dynamics(), goal(), disturbance_bound=r, seed=0,
                         initial_samples=n, nearest_candidates=1)
    planner.solve(max_samples=n)
    assert planner.nearest_candidates == 1
    assert not planner.in_kernel(bad[None])[0]
    run = planner.rollout(bad, sp.UniformField([0.0, 0.99 * r]), allow_uncertified=True)
    assert not run.reached and not run.certified
    guarded, _, _ = higher_runs("double-integrator")
    assert not guarded.in_kernel(bad[None])[0]


def _double_integrator_steps(planner, x, u, d):
    """Exact motion of each state over one step h under the control u and a constant d.

    Returns whether a velocity component exceeds max_speed = 1 before the motion enters the
    goal (or within h if it never does), and whether it enters the goal within h. The
    velocity is linear in time and starts inside the box, so it leaves the box before the
    entry exactly when it is outside at the entry. Entry times are found on a grid of
    h / 200 = 2.3 ms, late by at most that; with |u + d| <= 1.1 the velocity at the grid's
    entry is off by at most 0.0025, hence the tolerance 0.003.
    """
    t = np.linspace(0, planner.step_secs, 201)
    acc = u + d
    pos = (x[:, None, :2] + t[None, :, None] * x[:, None, 2:]
           + 0.5 * t[None, :, None] ** 2 * acc[:, None, :])
    entered = np.linalg.norm(pos - CENTER, axis=2) <= RADIUS
    hit = entered.any(axis=1)
    until = np.where(hit, t[entered.argmax(axis=1)], t[-1])
    too_fast = (np.abs(x[:, 2:] + until[:, None] * acc) > 1.003).any(axis=1)
    return too_fast, hit


_SPEED_CHECK = {}


def _double_integrator_speed_check():
    """Kernel states of the double integrator whose feedback step is too fast for some d."""
    if not _SPEED_CHECK:
        planner, _, _ = higher_runs("double-integrator")
        _, lower, upper, _ = HIGHER["double-integrator"]
        x = np.random.default_rng(44).uniform(lower, upper, (6000, 4))
        x = x[planner.world.is_free(x[:, :2]) & ~planner.goal.contains(x[:, :2])]
        x = x[planner.in_kernel(x)]
        u = planner.control(x)
        too_fast = np.zeros(len(x), dtype=bool)
        hits = np.zeros(len(x), dtype=bool)
        for a in [None, *(np.arange(8) * np.pi / 4)]:
            d = np.zeros(2) if a is None else 0.1 * np.array([np.cos(a), np.sin(a)])
            fast, hit = _double_integrator_steps(planner, x, u, d)
            too_fast |= fast
            hits |= fast & hit
        _SPEED_CHECK["result"] = (x, too_fast, hits)
    return _SPEED_CHECK["result"]


def test_double_integrator_steps_that_miss_the_goal_keep_the_speed_bound():
    # d = 0 and 8 directions on the circle |d| = r, from 2535 kernel states.
    _, too_fast, hits = _double_integrator_speed_check()
    assert not (too_fast & ~hits).any()  # measured 0 of 2535


def test_double_integrator_steps_into_the_goal_keep_the_speed_bound():
    # Regression: the goal-hitting branch returned a hit before checking the state box, so
    # from 29 of 2535 kernel states (1.1 %) the feedback's step exceeded |v_i| <= 1 by up to
    # 0.077 before entering the goal, for some |d| = r. The hit state is now checked.
    x, too_fast, _ = _double_integrator_speed_check()
    assert not too_fast.any(), f"{too_fast.sum()} of {len(x)}: x = {x[too_fast][:3].tolist()}"


# --- "barycentric" beyond 2-D: the simplex of the nearest samples --------------------------


@pytest.mark.parametrize("name", ["unicycle", "double-integrator"])
def test_barycentric_in_higher_dimensions_reaches_from_its_kernel(name):
    # The stencil is the Delaunay simplex of the successor's 8 d nearest samples (a linear
    # program; the Rust tests check it against a 2-D Delaunay triangulation). Measured: the
    # unicycle at n = 8000 solves in 5.3 s (kernel 0.118 of the free states; nearest at
    # 16000: 0.158), the double integrator at n = 4000 in 4.1 s (kernel 0.186; nearest at
    # 8000: 0.442, any unreachable vertex making a successor unreachable is conservative);
    # 20 of 20 kernel starts reach both ways in each.
    dynamics, lower, upper, _ = HIGHER[name]
    n = 8000 if name == "unicycle" else 4000
    planner = sp.Planner(b2_world(), dynamics(), goal(), disturbance_bound=0.1, seed=0,
                         initial_samples=n, scheme="barycentric")
    report = planner.solve(max_samples=n)
    assert report.status == "converged"
    assert report.residual <= 1e-9
    assert report.sweeps > 1  # Knuth's upper bound, then sweeps down
    starts = kernel_starts(planner, 20, 41, lower, upper)
    _assert_all_reach([planner.rollout(s, None) for s in starts])
    _assert_all_reach([planner.rollout(s, "adversarial") for s in starts])


def test_barycentric_is_not_solved_by_knuth():
    with pytest.raises(sp.InvalidParameterError, match="Knuth's algorithm needs a min rule"):
        sp.Planner(b2_world(), sp.SingleIntegrator(), goal(), disturbance_bound=R,
                   scheme="barycentric", solver="knuth")
