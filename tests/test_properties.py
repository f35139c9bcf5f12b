"""Property tests (hypothesis) of the laws the algorithms rest on.

- the LS-SVM solve reproduces its equations: ``(Ω + I/γ) α + b 1 = y`` and ``1ᵀ α = 0``;
- the smoother's rows sum to one and reproduce the prediction, ``l(x)ᵀ y = d̂(x)``;
- the interpolated learned disturbance sets contain, in every cell, each corner node's set;
- collision queries (``is_free``, ``clearance``, ``motion_free``) agree with brute force on
  random worlds of boxes, discs and convex polygons;
- pickling round-trips exactly (shapes, worlds, dynamics, fields, disturbance boxes, fits and
  solved planners answer every query bit for bit as before).

The Bellman operator's monotonicity is a Rust property test (``crates/safeplan-core/tests/
properties.rs``), since the operator on arbitrary values is not exposed to Python.

The number of examples comes from the hypothesis profile (``tests/conftest.py``): ``ci`` by
default (derandomized, a few seconds per test), ``long`` for a longer run::

    python -m pytest tests/test_properties.py tests/test_fuzz.py --hypothesis-profile=long
"""

from __future__ import annotations

import functools
import pickle

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

import safeplan as sp
from safeplan._core import Lssvm

# --- the LS-SVM --------------------------------------------------------------------------------


@st.composite
def regression_data(draw):
    """Distinct inputs (at least 0.05 apart), outputs, and fixed hyperparameters."""
    n = draw(st.integers(5, 40))
    p = draw(st.integers(1, 3))
    q = draw(st.integers(1, 2))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    x = rng.uniform(-1.0, 1.0, size=(n, p))
    dist = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1) + np.eye(n)
    assume(dist.min() > 0.05)
    y = np.sin(2.0 * x).sum(axis=1, keepdims=True) + 0.1 * rng.standard_normal((n, q))
    gamma = 10.0 ** draw(st.floats(-2.0, 4.0))
    sigma = 10.0 ** draw(st.floats(-0.7, 0.5))
    return x, y, gamma, sigma


def _fit(x, y, gamma, sigma):
    # Homoscedastic: the noise model's own tuning is not under test here.
    return Lssvm.fit(x, y, regularization=gamma, bandwidth=sigma, heteroscedastic=False)


@given(regression_data())
def test_the_lssvm_solve_reproduces_its_equations(data):
    x, y, gamma, sigma = data
    fit = _fit(x, y, gamma, sigma)
    alpha = fit.dual_coef()
    b = np.asarray(fit.intercept())
    n = len(x)
    omega = np.exp(-np.sum((x[:, None, :] - x[None, :, :]) ** 2, axis=-1) / sigma**2)
    z = omega + np.eye(n) / gamma
    residual = z @ alpha + b - y
    # A backward-stable solve leaves a residual of round-off times |Z| |α| (measured: below
    # 1e-12 of that scale; the tolerance is 1e-8 of it).
    scale = np.linalg.norm(z, 2) * np.abs(alpha).max() + np.abs(y).max()
    assert np.abs(residual).max() <= 1e-8 * scale
    assert np.abs(alpha.sum(axis=0)).max() <= 1e-8 * (np.abs(alpha).sum() + 1.0)
    # The fitted values are the model at the data: Ω α + b.
    np.testing.assert_allclose(fit.fitted_values(), omega @ alpha + b, rtol=0, atol=1e-9 * scale)


@given(regression_data(), st.integers(0, 2**32 - 1))
def test_smoother_rows_sum_to_one_and_reproduce_the_prediction(data, seed):
    x, y, gamma, sigma = data
    fit = _fit(x, y, gamma, sigma)
    points = np.random.default_rng(seed).uniform(-1.5, 1.5, size=(20, x.shape[1]))
    points = np.vstack([points, x[:3]])
    for j in range(y.shape[1]):
        rows = fit.smoother_rows(points, j)
        assert rows.shape == (len(points), len(x))
        scale = np.abs(rows).sum(axis=1).max()
        np.testing.assert_allclose(rows.sum(axis=1), 1.0, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(rows @ y[:, j], fit.predict(points)[:, j], rtol=0,
                                   atol=1e-9 * scale * np.abs(y).max())


# --- learned disturbance sets -------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def _estimator():
    rng = np.random.default_rng(5)
    X = rng.uniform(0.0, 1.0, size=(80, 2))
    Y = 0.3 * np.column_stack([np.sin(3 * X[:, 1]), np.cos(2 * X[:, 0])])
    return sp.Estimator().fit(X, Y + 0.01 * rng.standard_normal(Y.shape))


@given(
    nx=st.integers(2, 7), ny=st.integers(2, 7),
    lower=st.tuples(st.floats(-0.5, 0.4), st.floats(-0.5, 0.4)),
    size=st.tuples(st.floats(0.2, 1.5), st.floats(0.2, 1.5)),
    prior=st.floats(0.35, 2.0), seed=st.integers(0, 2**32 - 1),
)
def test_interpolated_learned_sets_contain_each_corner_nodes_set(nx, ny, lower, size, prior, seed):
    est = _estimator()
    lo = np.array(lower)
    hi = lo + np.array(size)
    field = est.disturbance_field(lo, hi, (nx, ny), prior_bound=prior)
    gx, gy = np.linspace(lo[0], hi[0], nx), np.linspace(lo[1], hi[1], ny)
    nodes = np.array([[a, b] for a in gx for b in gy])
    node_lo, node_hi, _ = est.disturbance_boxes(nodes, prior_bound=prior)
    node_lo = node_lo.reshape(nx, ny, 2)
    node_hi = node_hi.reshape(nx, ny, 2)
    rng = np.random.default_rng(seed)
    for _ in range(10):
        p = lo + rng.uniform(0, 1, size=2) * (hi - lo)
        i = min(int(np.searchsorted(gx, p[0], side="right")) - 1, nx - 2)
        j = min(int(np.searchsorted(gy, p[1], side="right")) - 1, ny - 2)
        low, high = field.bounds(p)
        for a in (i, i + 1):
            for b in (j, j + 1):
                # Two code paths to the same node's set: rounding measured up to 3.6e-12.
                assert np.all(low <= node_lo[a, b] + 1e-9), (p, a, b)
                assert np.all(high >= node_hi[a, b] - 1e-9), (p, a, b)


# --- collision queries against brute force --------------------------------------------------------


@st.composite
def worlds(draw):
    """A unit world with 1 to 4 random boxes, discs and convex polygons, and its brute force."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    radius = draw(st.sampled_from([0.0, 0.0, 0.01, 0.04]))
    obstacles, sdfs = [], []
    for kind in draw(st.lists(st.sampled_from(["box", "ball", "polygon"]), min_size=1,
                              max_size=4)):
        if kind == "box":
            a = rng.uniform(-0.1, 0.9, size=2)
            b = a + rng.uniform(0.02, 0.4, size=2)
            obstacles.append(sp.Box(lower=a, upper=b))
            sdfs.append(functools.partial(_box_sdf, a, b))
        elif kind == "ball":
            c = rng.uniform(0.0, 1.0, size=2)
            r = rng.uniform(0.02, 0.25)
            obstacles.append(sp.Ball(center=c, radius=r))
            sdfs.append(functools.partial(_ball_sdf, c, r))
        else:
            pts = rng.uniform(0.0, 0.3, size=(7, 2)) + rng.uniform(-0.1, 0.8, size=2)
            hull = pts[ConvexHull(pts).vertices]  # counter-clockwise
            obstacles.append(sp.Polygon(vertices=hull))
            sdfs.append(functools.partial(_polygon_sdf, hull))
    world = sp.World(lower=[0, 0], upper=[1, 1], obstacles=obstacles, robot_radius=radius)
    return world, sdfs, radius, rng


def _box_sdf(a, b, p):
    c, h = (a + b) / 2, (b - a) / 2
    q = np.abs(p - c) - h
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


def _ball_sdf(c, r, p):
    return np.linalg.norm(p - c, axis=-1) - r


def _polygon_sdf(v, p):
    w = np.roll(v, -1, axis=0)
    e = w - v  # edges, counter-clockwise
    rel = p[:, None, :] - v[None, :, :]
    t = np.clip(np.einsum("mkd,kd->mk", rel, e) / np.einsum("kd,kd->k", e, e), 0.0, 1.0)
    dist = np.linalg.norm(rel - t[..., None] * e[None], axis=-1).min(axis=1)
    cross = e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0]
    inside = np.all(cross >= 0.0, axis=1)
    return np.where(inside, -dist, dist)


def _brute_clearance(sdfs, radius, p):
    return np.min([f(p) for f in sdfs], axis=0) - radius


@given(worlds())
def test_point_queries_agree_with_brute_force(w):
    world, sdfs, radius, rng = w
    p = rng.uniform(-0.1, 1.1, size=(400, 2))
    brute = _brute_clearance(sdfs, radius, p)
    np.testing.assert_allclose(world.clearance(p), brute, rtol=0, atol=1e-9)
    in_box = np.all((p >= 0.0) & (p <= 1.0), axis=1)
    clear = np.abs(brute) > 1e-9  # away from the surfaces, where round-off decides
    np.testing.assert_array_equal(world.is_free(p)[clear], (in_box & (brute > 0))[clear])


@given(worlds())
def test_motion_queries_agree_with_brute_force(w):
    world, sdfs, radius, rng = w
    starts = rng.uniform(0.0, 1.0, size=(60, 2))
    ends = np.clip(starts + rng.uniform(-0.4, 0.4, size=(60, 2)), 0.0, 1.0)
    free = world.motion_free(starts, ends)
    k = 801
    s = np.linspace(0.0, 1.0, k)
    paths = starts[:, None, :] + s[None, :, None] * (ends - starts)[:, None, :]
    lowest = _brute_clearance(sdfs, radius, paths.reshape(-1, 2)).reshape(len(starts), k).min(1)
    # Clearance is 1-Lipschitz: between two probes it is at least their minimum minus half the
    # probe spacing. Either way decided by a margin of 1e-9, the exact test must agree.
    slack = np.linalg.norm(ends - starts, axis=1) / (k - 1) / 2
    surely_free = lowest - slack > 1e-9
    surely_hit = lowest < -1e-9
    assert np.all(free[surely_free]), starts[surely_free & ~free]
    assert not np.any(free[surely_hit]), starts[surely_hit & free]


# --- pickling round-trips exactly ---------------------------------------------------------------

finite = st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False)


def _same(a, b):
    assert type(a) is type(b)
    assert repr(a) == repr(b)


@given(worlds(), st.integers(0, 2**32 - 1))
def test_worlds_and_shapes_pickle_exactly(w, seed):
    world, _, _, _ = w
    back = pickle.loads(pickle.dumps(world))
    _same(world, back)
    p = np.random.default_rng(seed).uniform(-0.1, 1.1, size=(100, 2))
    np.testing.assert_array_equal(back.clearance(p), world.clearance(p))
    for shape in world.obstacles:
        copy = pickle.loads(pickle.dumps(shape))
        _same(shape, copy)
        np.testing.assert_array_equal(copy.contains(p), shape.contains(p))


@st.composite
def dynamics(draw):
    kind = draw(st.sampled_from(["single", "double", "unicycle", "linear"]))
    speed = draw(st.floats(0.1, 10.0))
    if kind == "single":
        return sp.SingleIntegrator(dim=draw(st.sampled_from([2, 3])), max_speed=speed)
    if kind == "double":
        return sp.DoubleIntegrator(dim=2, max_accel=speed, max_speed=draw(st.floats(0.1, 5.0)))
    if kind == "unicycle":
        return sp.Unicycle(speed=speed, max_turn_rate=draw(st.floats(0.1, 8.0)))
    a = np.array(draw(st.lists(finite, min_size=4, max_size=4))).reshape(2, 2)
    offset = draw(st.lists(finite, min_size=2, max_size=2))
    return sp.LinearDynamics(A=a, B=np.eye(2), offset=offset,
                             control_set=sp.Ball(center=[0, 0], radius=speed))


@given(dynamics(), st.integers(0, 2**32 - 1))
def test_dynamics_pickle_exactly(dyn, seed):
    back = pickle.loads(pickle.dumps(dyn))
    _same(dyn, back)
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, size=(10, dyn.state_dim))
    u = rng.uniform(-1, 1, size=(10, dyn.control_dim))
    np.testing.assert_array_equal(back.rate(x, u), dyn.rate(x, u))


@st.composite
def fields(draw):
    kind = draw(st.sampled_from(["uniform", "vortex", "grid", "boxes"]))
    if kind == "uniform":
        return sp.UniformField(value=draw(st.lists(finite, min_size=2, max_size=2)))
    if kind == "vortex":
        return sp.VortexField(center=draw(st.lists(finite, min_size=2, max_size=2)),
                              strength=draw(st.floats(0.0, 3.0)),
                              core_radius=draw(st.floats(0.01, 1.0)))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    shape = (draw(st.integers(2, 5)), draw(st.integers(2, 5)))
    if kind == "grid":
        return sp.GridField(lower=[0, 0], upper=[1, 1], values=rng.uniform(-1, 1, shape + (2,)))
    low = rng.uniform(-0.5, 0.0, shape + (2,))
    return sp.DisturbanceBoxes([0, 0], [1, 1], low, low + rng.uniform(0, 0.5, shape + (2,)),
                               prior_bound=draw(st.sampled_from([None, 1.0])))


@given(fields(), st.integers(0, 2**32 - 1))
def test_fields_pickle_exactly(field, seed):
    back = pickle.loads(pickle.dumps(field))
    _same(field, back)
    p = np.random.default_rng(seed).uniform(-0.2, 1.2, size=(20, 2))
    if isinstance(field, sp.DisturbanceBoxes):
        for x in p:
            for a, b in zip(back.bounds(x), field.bounds(x)):
                np.testing.assert_array_equal(a, b)
    else:
        np.testing.assert_array_equal(back(p), field(p))


@functools.lru_cache(maxsize=1)
def _solved_planner():
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    planner = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0),
                         sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=0.3)
    planner.solve(max_samples=1500)
    return planner


@given(regression_data(), st.integers(0, 2**32 - 1))
def test_fits_pickle_exactly(data, seed):
    x, y, gamma, sigma = data
    fit = _fit(x, y, gamma, sigma)
    back = pickle.loads(pickle.dumps(fit))
    points = np.random.default_rng(seed).uniform(-1.5, 1.5, size=(20, x.shape[1]))
    np.testing.assert_array_equal(back.predict(points), fit.predict(points))
    np.testing.assert_array_equal(back.standard_error(points), fit.standard_error(points))


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=max(2, settings().max_examples // 10))
def test_solved_planners_pickle_exactly(seed):
    # Each load re-checks the stored times against the lookahead: a tenth of the examples.
    planner = _solved_planner()
    copy = pickle.loads(pickle.dumps(planner))
    states = np.random.default_rng(seed).uniform(0.0, 1.0, size=(50, 2))
    np.testing.assert_array_equal(copy.time_to_goal(states), planner.time_to_goal(states))
    np.testing.assert_array_equal(copy.control(states), planner.control(states))
    assert pickle.dumps(copy) == pickle.dumps(planner)
