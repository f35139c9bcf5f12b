"""World and shapes: construction, point and segment queries, and bad input.

Independent references are plain NumPy formulas (box and ball distances, the
ball's entry fraction) and the Liang-Barsky clipper of ``groundtruth``; dense
sampling of segments checks the exact swept test on the other shapes.
"""

import pickle

import numpy as np
import pytest

import safeplan as sp
from checks import raises_documented
from groundtruth import box_distance, segments_hit_box

B2_BOX = (np.array([0.4, -0.1]), np.array([0.6, 0.7]))


def b2_world(robot_radius=0.0):
    return sp.World(lower=[0, 0], upper=[1, 1],
                    obstacles=[sp.Box(lower=B2_BOX[0], upper=B2_BOX[1])],
                    robot_radius=robot_radius)


def mixed_world():
    """A box, a ball and a triangle: one obstacle of each planar kind."""
    return sp.World(lower=[0, 0], upper=[1, 1], obstacles=[
        sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7]),
        sp.Ball(center=[0.2, 0.8], radius=0.08),
        sp.Polygon(vertices=[[0.7, 0.1], [0.9, 0.15], [0.8, 0.35]]),
    ])


def signed_box_distance(points, lower, upper):
    """Signed distance to a box: outside the Euclidean gap, inside minus the depth."""
    outside = box_distance(points, lower, upper)
    depth = np.minimum(points - lower, upper - points).min(axis=1)
    return np.where(outside > 0, outside, -np.maximum(depth, 0.0))


def ball_entry(starts, ends, center, radius):
    """First fraction of each segment inside a closed disk (NaN if none), in closed form."""
    d = ends - starts
    f = starts - center
    a = np.einsum("ij,ij->i", d, d)
    b = 2 * np.einsum("ij,ij->i", f, d)
    c = np.einsum("ij,ij->i", f, f) - radius**2
    disc = b * b - 4 * a * c
    out = np.full(len(starts), np.nan)
    ok = disc >= 0
    root = (-b[ok] - np.sqrt(disc[ok])) / (2 * a[ok])
    root_hi = (-b[ok] + np.sqrt(disc[ok])) / (2 * a[ok])
    hit = (root_hi >= 0) & (root <= 1)
    vals = np.where(hit, np.maximum(root, 0.0), np.nan)
    out[ok] = vals
    out[c <= 0] = 0.0
    return out


# --- construction and attributes ------------------------------------------------------------


def test_world_attributes_and_repr():
    world = mixed_world()
    assert world.dim == 2
    assert world.robot_radius == 0.0
    np.testing.assert_array_equal(world.lower, [0, 0])
    np.testing.assert_array_equal(world.upper, [1, 1])
    kinds = [type(o).__name__ for o in world.obstacles]
    assert kinds == ["Box", "Ball", "Polygon"]
    assert world.obstacles[0] == sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])
    assert repr(world) == (
        "World(lower=[0.0, 0.0], upper=[1.0, 1.0], obstacles=[Box(lower=[0.4, -0.1], "
        f"upper=[0.6, 0.7]), {world.obstacles[1]!r}, {world.obstacles[2]!r}], robot_radius=0.0)"
    )
    assert sp.World(lower=[0, 0], upper=[1, 1]).obstacles == []


def test_shapes_attributes():
    box = sp.Box(lower=[0, 1], upper=[2, 3])
    np.testing.assert_array_equal(box.lower, [0, 1])
    np.testing.assert_array_equal(box.upper, [2, 3])
    ball = sp.Ball(center=[0.5, 0.5], radius=0.25)
    np.testing.assert_array_equal(ball.center, [0.5, 0.5])
    assert ball.radius == 0.25
    tri = sp.Polygon(vertices=[[0, 0], [1, 0], [0, 1]])
    assert tri.vertices.shape == (3, 2)
    tet = sp.Polyhedron(vertices=np.eye(4, 3))
    assert tet.vertices.shape == (4, 3)
    assert box != sp.Box(lower=[0, 1], upper=[2, 4])
    assert ball != box


@pytest.mark.parametrize("obj", [
    sp.Box(lower=[0, 1], upper=[2, 3]),
    sp.Ball(center=[0.5, 0.5], radius=0.25),
    sp.Polygon(vertices=[[0, 0], [1, 0], [0, 1]]),
    sp.Polyhedron(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]),
])
def test_shapes_pickle(obj):
    assert pickle.loads(pickle.dumps(obj)) == obj


def test_world_pickle():
    world = mixed_world()
    back = pickle.loads(pickle.dumps(world))
    assert repr(back) == repr(world)
    assert back.obstacles == world.obstacles
    pts = np.random.default_rng(0).uniform(0, 1, (500, 2))
    np.testing.assert_array_equal(back.clearance(pts), world.clearance(pts))


# --- point queries --------------------------------------------------------------------------


def test_is_free_and_clearance_against_box_formula():
    world = b2_world()
    pts = np.random.default_rng(1).uniform(-0.2, 1.2, (4000, 2))
    expected_clear = signed_box_distance(pts, *B2_BOX)
    # parry's projection against the closed-form signed distance: equal to rounding (measured
    # max difference 0 to 1e-16).
    np.testing.assert_allclose(world.clearance(pts), expected_clear, atol=1e-12)
    in_bounds = np.all((pts >= 0) & (pts <= 1), axis=1)
    np.testing.assert_array_equal(world.is_free(pts), in_bounds & (box_distance(pts, *B2_BOX) > 0))


def test_clearance_is_signed():
    world = mixed_world()
    pts = np.array([[0.5, 0.3],     # box centre line: 0.1 deep
                    [0.3, 0.3],     # 0.1 left of the box
                    [0.22, 0.8],    # 0.02 from the ball's centre: 0.06 deep
                    [0.2, 0.95],    # 0.07 above the ball
                    [0.8, 0.2]])    # inside the triangle
    clear = world.clearance(pts)
    np.testing.assert_allclose(clear[:4], [-0.1, 0.1, -0.06, 0.07], atol=1e-12)
    assert clear[4] < 0
    assert not world.is_free(pts[[0, 2, 4]]).any()
    assert world.is_free(pts[[1, 3]]).all()


def test_clearance_at_the_centre_of_a_ball_obstacle():
    # Fails: parry's projection of a ball's own centre is undefined (NaN), the NaN is dropped by
    # the min over obstacles, and the clearance comes out +inf (or the next obstacle's distance).
    # motion_free then trusts that clearance and calls a motion out of the obstacle free.
    world = sp.World(lower=[0, 0], upper=[1, 1], obstacles=[sp.Ball(center=[0.5, 0.5], radius=0.1)])
    assert not world.is_free([[0.5, 0.5]]).any()
    assert world.clearance([[0.5, 0.5]])[0] == pytest.approx(-0.1)
    assert not world.motion_free([[0.5, 0.5]], [[0.5, 0.52]]).any()


def test_clearance_without_obstacles_is_infinite():
    world = sp.World(lower=[0, 0], upper=[1, 1])
    assert np.isposinf(world.clearance([[0.5, 0.5]])).all()
    assert world.is_free([[0.5, 0.5], [0.0, 1.0]]).all()
    assert not world.is_free([[1.01, 0.5], [0.5, -1e-9]]).any()


def test_ball_clearance_against_the_formula():
    world = mixed_world()
    rng = np.random.default_rng(2)
    pts = np.column_stack([rng.uniform(0.0, 0.35, 2000), rng.uniform(0.6, 1.0, 2000)])
    # Near the ball the ball is the nearest obstacle (the box is >= 0.05 further).
    near_ball = np.linalg.norm(pts - [0.2, 0.8], axis=1) < 0.15
    expected = np.linalg.norm(pts - [0.2, 0.8], axis=1) - 0.08
    np.testing.assert_allclose(world.clearance(pts)[near_ball], expected[near_ball], atol=1e-12)


def test_contains_against_formulas():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.5, 1.5, (3000, 2))
    box = sp.Box(lower=[0, 0.2], upper=[1, 0.8])
    in_box = (pts[:, 0] >= 0) & (pts[:, 0] <= 1) & (pts[:, 1] >= 0.2) & (pts[:, 1] <= 0.8)
    np.testing.assert_array_equal(box.contains(pts), in_box)
    ball = sp.Ball(center=[0.5, 0.5], radius=0.4)
    np.testing.assert_array_equal(ball.contains(pts), np.linalg.norm(pts - 0.5, axis=1) <= 0.4)
    tri = sp.Polygon(vertices=[[0, 0], [1, 0], [0, 1]])
    inside = (pts[:, 0] >= 0) & (pts[:, 1] >= 0) & (pts.sum(axis=1) <= 1)
    margin = np.minimum(np.minimum(pts[:, 0], pts[:, 1]), 1 - pts.sum(axis=1))
    clear_cut = np.abs(margin) > 1e-9
    np.testing.assert_array_equal(tri.contains(pts)[clear_cut], inside[clear_cut])
    pts3 = rng.uniform(-0.5, 1.5, (3000, 3))
    tet = sp.Polyhedron(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    inside3 = np.all(pts3 >= 0, axis=1) & (pts3.sum(axis=1) <= 1)
    np.testing.assert_array_equal(tet.contains(pts3), inside3)
    # Closed sets: boundary points are inside.
    assert box.contains([[0, 0.2], [1, 0.8]]).all()
    assert ball.contains([[0.9, 0.5]]).all()


# --- segment queries ------------------------------------------------------------------------


def _free_segments(world, rng, count, length=None):
    p = rng.uniform(0, 1, (count, 2))
    if length is None:
        q = rng.uniform(0, 1, (count, 2))
    else:
        a = rng.uniform(0, 2 * np.pi, count)
        q = p + length * np.column_stack([np.cos(a), np.sin(a)])
    keep = world.is_free(p) & world.is_free(q)
    return p[keep], q[keep]


def _dense_free(world, p, q, samples=2001):
    t = np.linspace(0.0, 1.0, samples)
    pts = p[:, None, :] + t[None, :, None] * (q - p)[:, None, :]
    return world.is_free(pts.reshape(-1, 2)).reshape(len(p), samples).all(axis=1)


@pytest.mark.parametrize("world_fn", [b2_world, mixed_world, lambda: b2_world(0.03)],
                         ids=["b2", "mixed", "b2-radius"])
def test_motion_free_never_frees_what_dense_sampling_finds_colliding(world_fn):
    world = world_fn()
    rng = np.random.default_rng(4)
    p, q = _free_segments(world, rng, 1500)
    p2, q2 = _free_segments(world, rng, 1500, length=0.15)
    p, q = np.vstack([p, p2]), np.vstack([q, q2])
    exact = world.motion_free(p, q)
    dense = _dense_free(world, p, q)
    assert not np.any(exact & ~dense)
    # The other way round (exact collides, dense sampling misses it) needs a corner clip thinner
    # than the sample spacing: measured 0 of 2024 / 1801 / 1829 segments (b2, mixed, b2-radius).
    assert np.mean(~exact & dense) <= 0.005
    # The sample does contain colliding motions: measured 470 / 546 / 435.
    assert (~exact).sum() > 200


def test_motion_free_agrees_with_liang_barsky():
    world = b2_world()
    rng = np.random.default_rng(5)
    p, q = _free_segments(world, rng, 3000)
    hits = np.diagonal(segments_hit_box(p, q, *B2_BOX))
    np.testing.assert_array_equal(world.motion_free(p, q), ~hits)


def test_motion_leaving_the_workspace_is_not_free():
    world = sp.World(lower=[0, 0], upper=[1, 1])
    assert not world.motion_free([[0.5, 0.5]], [[1.2, 0.5]]).any()
    assert world.motion_free([[0.0, 0.0]], [[1.0, 1.0]]).all()


def test_thin_wall_blocks_every_crossing():
    wall = sp.Box(lower=[0.49, 0.0], upper=[0.51, 1.0])
    world = sp.World(lower=[0, 0], upper=[1, 1], obstacles=[wall])
    rng = np.random.default_rng(6)
    m = 2000
    starts = np.column_stack([rng.uniform(0.3, 0.489, m), rng.uniform(0, 1, m)])
    ends = np.column_stack([rng.uniform(0.511, 0.7, m), rng.uniform(0, 1, m)])
    assert not world.motion_free(starts, ends).any()
    assert not world.motion_free(ends, starts).any()
    # Short hops that stay on one side are free.
    side = starts + np.column_stack([np.zeros(m), rng.uniform(-0.01, 0.01, m)])
    side = np.clip(side, 0, 1)
    assert world.motion_free(starts, side).all()


def test_robot_radius_inflates_obstacles():
    box = sp.Box(lower=[0.4, 0.4], upper=[0.6, 0.6])
    point = sp.World(lower=[0, 0], upper=[1, 1], obstacles=[box])
    disc = sp.World(lower=[0, 0], upper=[1, 1], obstacles=[box], robot_radius=0.05)
    pts = np.array([[0.64, 0.5], [0.66, 0.5], [0.5, 0.36], [0.5, 0.34]])
    np.testing.assert_array_equal(point.is_free(pts), [True, True, True, True])
    np.testing.assert_array_equal(disc.is_free(pts), [False, True, False, True])
    np.testing.assert_allclose(disc.clearance(pts), point.clearance(pts) - 0.05, atol=1e-12)
    # A motion passing 0.03 above the box: free for the point, not for the disc.
    starts, ends = np.array([[0.2, 0.63], [0.2, 0.66]]), np.array([[0.8, 0.63], [0.8, 0.66]])
    np.testing.assert_array_equal(point.motion_free(starts, ends), [True, True])
    np.testing.assert_array_equal(disc.motion_free(starts, ends), [False, True])
    # Ball obstacle: the clearance is the distance to the centre minus both radii.
    ball = sp.World(lower=[0, 0], upper=[1, 1], obstacles=[sp.Ball(center=[0.5, 0.5], radius=0.1)],
                    robot_radius=0.05)
    q = np.random.default_rng(7).uniform(0, 1, (500, 2))
    want = np.linalg.norm(q - 0.5, axis=1) - 0.15
    np.testing.assert_allclose(ball.clearance(q), want, atol=1e-12)


def test_first_entry_into_a_ball():
    world = sp.World(lower=[0, 0], upper=[1, 1])
    goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
    np.testing.assert_allclose(
        world.first_entry(goal, [[0.5, 0.8], [0.8, 0.8]], [[0.9, 0.8], [0.9, 0.8]]), [0.5, 0.0])
    assert np.isnan(world.first_entry(goal, [[0.1, 0.1]], [[0.2, 0.1]])).all()
    rng = np.random.default_rng(8)
    starts, ends = rng.uniform(0, 1, (3000, 2)), rng.uniform(0, 1, (3000, 2))
    got = world.first_entry(goal, starts, ends)
    want = ball_entry(starts, ends, np.array([0.8, 0.8]), 0.1)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    hit = ~np.isnan(want)
    assert hit.sum() > 200  # measured 404 of 3000
    np.testing.assert_allclose(got[hit], want[hit], atol=1e-9)


def box_entry(starts, ends, lower, upper):
    """First fraction of each segment inside a closed box (NaN if none): Liang-Barsky."""
    d = ends - starts
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lower - starts) / d, (upper - starts) / d
    inside = (starts >= lower) & (starts <= upper)
    enter = np.where(d == 0, np.where(inside, 0.0, np.inf), np.minimum(t1, t2))
    leave = np.where(d == 0, np.where(inside, 1.0, -np.inf), np.maximum(t1, t2))
    t_in = np.maximum(enter.max(axis=1), 0.0)
    t_out = np.minimum(leave.min(axis=1), 1.0)
    return np.where(t_in <= t_out, t_in, np.nan)


def test_first_entry_into_a_box():
    world = sp.World(lower=[0, 0], upper=[1, 1])
    lower, upper = np.array([0.6, 0.6]), np.array([0.9, 0.9])
    goal = sp.Box(lower=lower, upper=upper)
    starts = np.array([[0.0, 0.75], [0.75, 0.0], [0.7, 0.7], [0.0, 0.0]])
    ends = np.array([[1.0, 0.75], [0.75, 0.5], [0.8, 0.8], [0.3, 0.0]])
    np.testing.assert_allclose(world.first_entry(goal, starts, ends), [0.6, np.nan, 0.0, np.nan])
    rng = np.random.default_rng(10)
    starts, ends = rng.uniform(0, 1, (3000, 2)), rng.uniform(0, 1, (3000, 2))
    got = world.first_entry(goal, starts, ends)
    want = box_entry(starts, ends, lower, upper)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    hit = ~np.isnan(want)
    assert hit.sum() > 400  # measured 898 of 3000
    # Measured max difference 1.1e-16 against Liang-Barsky.
    np.testing.assert_allclose(got[hit], want[hit], atol=1e-9)


def test_first_entry_into_a_polygon():
    world = sp.World(lower=[0, 0], upper=[1, 1])
    tri = sp.Polygon(vertices=[[0.5, 0.5], [0.9, 0.5], [0.5, 0.9]])
    starts = [[0.1, 0.6], [0.6, 0.6], [0.1, 0.1]]
    ends = [[0.9, 0.6], [0.7, 0.6], [0.2, 0.1]]
    got = world.first_entry(tri, starts, ends)
    np.testing.assert_allclose(got, [0.5, 0.0, np.nan], atol=1e-12)


def test_three_d_world_with_a_polyhedron():
    tet = sp.Polyhedron(vertices=[[0.4, 0.4, 0.4], [0.6, 0.4, 0.4], [0.4, 0.6, 0.4],
                                  [0.4, 0.4, 0.6]])
    world = sp.World(lower=[0, 0, 0], upper=[1, 1, 1],
                     obstacles=[tet, sp.Box(lower=[0.0, 0.0, 0.9], upper=[0.2, 0.2, 1.0])])
    assert world.dim == 3
    pts = np.array([[0.45, 0.45, 0.45], [0.1, 0.1, 0.1], [0.1, 0.1, 0.95], [0.5, 0.5, 0.5]])
    np.testing.assert_array_equal(world.is_free(pts), [False, True, False, True])
    clear = world.clearance(pts)
    # (0.45, 0.45, 0.45): nearest face x + y + z = 1.4, depth 0.05 / sqrt(3).
    assert clear[0] == pytest.approx(-0.05 / np.sqrt(3), abs=1e-12)
    # (0.1, 0.1, 0.1): nearest point is the vertex (0.4, 0.4, 0.4).
    assert clear[1] == pytest.approx(0.3 * np.sqrt(3), abs=1e-12)
    # (0.5, 0.5, 0.5): distance to the slanted face, 0.1 / sqrt(3).
    assert clear[3] == pytest.approx(0.1 / np.sqrt(3), abs=1e-12)
    starts = np.array([[0.45, 0.45, 0.1], [0.9, 0.9, 0.1]])
    ends = np.array([[0.45, 0.45, 0.9], [0.9, 0.9, 0.9]])
    np.testing.assert_array_equal(world.motion_free(starts, ends), [False, True])
    goal = sp.Ball(center=[0.8, 0.8, 0.8], radius=0.1)
    np.testing.assert_allclose(world.first_entry(goal, [[0.5, 0.8, 0.8]], [[0.9, 0.8, 0.8]]), [0.5])
    # Dense sampling of random 3-D motions never finds a collision the exact test misses.
    rng = np.random.default_rng(9)
    p, q = rng.uniform(0, 1, (800, 3)), rng.uniform(0, 1, (800, 3))
    keep = world.is_free(p) & world.is_free(q)
    p, q = p[keep], q[keep]
    t = np.linspace(0, 1, 1001)
    dense = world.is_free((p[:, None] + t[None, :, None] * (q - p)[:, None]).reshape(-1, 3))
    dense = dense.reshape(len(p), -1).all(axis=1)
    exact = world.motion_free(p, q)
    assert not np.any(exact & ~dense)
    assert (~exact).sum() > 15  # measured 38 colliding motions of 793


def test_empty_queries():
    world = b2_world()
    assert world.is_free(np.zeros((0, 2))).shape == (0,)
    assert world.clearance(np.zeros((0, 2))).shape == (0,)
    assert world.motion_free(np.zeros((0, 2)), np.zeros((0, 2))).shape == (0,)


# --- bad input ------------------------------------------------------------------------------

NAN, INF = float("nan"), float("inf")

BAD_INPUT = [
    # (id, call, exception class, message fragment)
    ("world-lower-nan", lambda: sp.World(lower=[0, NAN], upper=[1, 1]),
     sp.InvalidParameterError, "lower must be finite, got NaN"),
    ("world-upper-inf", lambda: sp.World(lower=[0, 0], upper=[1, INF]),
     sp.InvalidParameterError, "upper must be finite, got inf"),
    ("world-lengths", lambda: sp.World(lower=[0, 0, 0], upper=[1, 1]),
     sp.DimensionError, r"upper must have shape \(3,\), got \(2,\)"),
    ("world-4d", lambda: sp.World(lower=[0] * 4, upper=[1] * 4),
     sp.DimensionError, "length 2 or 3, got length 4"),
    ("world-matrix-lower", lambda: sp.World(lower=[[0, 0]], upper=[1, 1]),
     sp.DimensionError, r"got \(1, 2\)"),
    ("world-inverted", lambda: sp.World(lower=[1, 0], upper=[0, 1]),
     sp.InvalidParameterError, "lower must not exceed upper"),
    ("world-flat", lambda: sp.World(lower=[0, 0], upper=[0, 1]),
     sp.InvalidParameterError, "zero extent along axis 0"),
    ("world-negative-radius", lambda: sp.World(lower=[0, 0], upper=[1, 1], robot_radius=-0.1),
     sp.InvalidParameterError, "robot_radius: must be finite and ≥ 0, got -0.1"),
    ("world-nan-radius", lambda: sp.World(lower=[0, 0], upper=[1, 1], robot_radius=NAN),
     sp.InvalidParameterError, "robot_radius: must be finite and ≥ 0, got NaN"),
    ("world-covered", lambda: sp.World(lower=[0, 0], upper=[1, 1],
                                       obstacles=[sp.Box(lower=[-1, -1], upper=[2, 2])]),
     sp.InvalidProblemError, "free space is empty"),
    ("world-covered-by-radius", lambda: sp.World(lower=[0, 0], upper=[1, 1],
                                                 obstacles=[sp.Box(lower=[0, 0], upper=[0.5, 1])],
                                                 robot_radius=0.6),
     sp.InvalidProblemError, "free space is empty"),
    ("world-obstacle-type", lambda: sp.World(lower=[0, 0], upper=[1, 1], obstacles=["box"]),
     sp.InvalidParameterError, "obstacles.0. must be a Box, Ball, Polygon or Polyhedron, got str"),
    ("world-obstacle-dim", lambda: sp.World(lower=[0, 0], upper=[1, 1],
                                            obstacles=[sp.Box(lower=[0, 0, 0], upper=[1, 1, 1])]),
     sp.DimensionError, "must have 2-D coordinates, got a 3-D box"),
    ("world-3d-polygon", lambda: sp.World(
        lower=[0] * 3, upper=[1] * 3, obstacles=[sp.Polygon(vertices=[[0, 0], [1, 0], [0, 1]])]),
     sp.DimensionError, "must have 3-D coordinates, got a 2-D polygon"),
    ("box-nan", lambda: sp.Box(lower=[NAN, 0], upper=[1, 1]),
     sp.InvalidParameterError, "lower must be finite, got NaN"),
    ("box-inf", lambda: sp.Box(lower=[0, 0], upper=[INF, 1]),
     sp.InvalidParameterError, "upper must be finite, got inf"),
    ("box-lengths", lambda: sp.Box(lower=[0, 0, 0], upper=[1, 1]),
     sp.DimensionError, r"upper must have shape \(3,\), got \(2,\)"),
    ("box-inverted", lambda: sp.Box(lower=[0, 1], upper=[1, 0.5]),
     sp.InvalidParameterError, r"lower\[1\] = 1 > upper\[1\] = 0.5"),
    ("box-empty", lambda: sp.Box(lower=[], upper=[]),
     sp.DimensionError, "at least one coordinate"),
    ("ball-negative", lambda: sp.Ball(center=[0, 0], radius=-1.0),
     sp.InvalidParameterError, "radius: must be finite and ≥ 0, got -1"),
    ("ball-nan-radius", lambda: sp.Ball(center=[0, 0], radius=NAN),
     sp.InvalidParameterError, "got NaN"),
    ("ball-inf-center", lambda: sp.Ball(center=[0, INF], radius=1.0),
     sp.InvalidParameterError, "center must be finite, got inf"),
    ("ball-matrix-center", lambda: sp.Ball(center=[[0, 0]], radius=1.0),
     sp.DimensionError, r"center must have shape \(k,\), got \(1, 2\)"),
    ("polygon-3-columns", lambda: sp.Polygon(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]]),
     sp.DimensionError, r"vertices must have shape \(m, 2\), got \(3, 3\)"),
    ("polygon-2-vertices", lambda: sp.Polygon(vertices=[[0, 0], [1, 0]]),
     sp.DimensionError, "k ≥ 3, got k = 2"),
    ("polygon-nan", lambda: sp.Polygon(vertices=[[0, 0], [1, 0], [NAN, 1]]),
     sp.InvalidParameterError, "vertices must be finite, got NaN"),
    ("polygon-non-convex", lambda: sp.Polygon(vertices=[[0, 0], [2, 1], [0, 2], [0.5, 1]]),
     sp.InvalidParameterError, "not convex"),
    ("polygon-collinear", lambda: sp.Polygon(vertices=[[0, 0], [1, 0], [2, 0]]),
     sp.InvalidParameterError, "zero area"),
    ("polygon-repeated", lambda: sp.Polygon(vertices=[[0, 0], [1, 0], [1, 0], [0, 1]]),
     sp.InvalidParameterError, "repeated"),
    ("polyhedron-2-columns", lambda: sp.Polyhedron(vertices=[[0, 0], [1, 0], [0, 1], [1, 1]]),
     sp.DimensionError, r"vertices must have shape \(m, 3\), got \(4, 2\)"),
    ("polyhedron-3-vertices", lambda: sp.Polyhedron(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]]),
     sp.DimensionError, "k ≥ 4, got k = 3"),
    ("polyhedron-inf",
     lambda: sp.Polyhedron(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, INF]]),
     sp.InvalidParameterError, "vertices must be finite, got inf"),
    ("points-not-numbers", lambda: b2_world().is_free("ab"),
     sp.InvalidParameterError, "points must be an array of numbers"),
    ("points-nan", lambda: b2_world().is_free([[NAN, 0.5]]),
     sp.InvalidParameterError, "points must be finite, got NaN"),
    ("points-inf", lambda: b2_world().clearance([[INF, 0.5]]),
     sp.InvalidParameterError, "points must be finite, got inf"),
    ("points-shape", lambda: b2_world().is_free(np.zeros((3, 3))),
     sp.DimensionError, r"points must have shape \(m, 2\), got \(3, 3\)"),
    ("points-1d", lambda: b2_world().clearance([0.5, 0.5]),
     sp.DimensionError, r"got \(2,\)"),
    ("motion-rows", lambda: b2_world().motion_free(np.zeros((3, 2)), np.zeros((2, 2))),
     sp.DimensionError, r"ends must have shape \(3, 2\) like starts, got \(2, 2\)"),
    ("motion-columns", lambda: b2_world().motion_free(np.zeros((3, 2)), np.zeros((3, 3))),
     sp.DimensionError, r"ends must have shape \(m, 2\), got \(3, 3\)"),
    ("motion-nan", lambda: b2_world().motion_free([[NAN, 0]], [[0, 0]]),
     sp.InvalidParameterError, "starts must be finite"),
    ("entry-region-type", lambda: b2_world().first_entry("goal", [[0, 0]], [[1, 1]]),
     sp.InvalidParameterError, "region must be a Box, Ball, Polygon or Polyhedron, got str"),
    ("entry-nan", lambda: b2_world().first_entry(sp.Ball(center=[0.8, 0.8], radius=0.1),
                                                 [[NAN, 0]], [[0, 0]]),
     sp.InvalidParameterError, "starts must be finite"),
    ("contains-shape", lambda: sp.Ball(center=[0, 0], radius=1).contains(np.zeros((2, 3))),
     sp.DimensionError, r"got \(2, 3\)"),
    ("contains-nan", lambda: sp.Box(lower=[0, 0], upper=[1, 1]).contains([[NAN, 0]]),
     sp.InvalidParameterError, "points must be finite"),
    ("world-ragged", lambda: sp.World(lower=[[0, 0], [1]], upper=[1, 1]),
     sp.InvalidParameterError, "lower must be an array of numbers"),
    # Complex input was once read as its real part.
    ("world-complex", lambda: sp.World(lower=np.array([0, 0], complex), upper=[1, 1]),
     sp.InvalidParameterError, "lower must hold real numbers, got complex values"),
    ("world-complex-list", lambda: sp.World(lower=[0, 0], upper=[1, 1 + 2j]),
     sp.InvalidParameterError, "upper must hold real numbers"),
    ("box-complex", lambda: sp.Box(lower=[0, 0], upper=np.array([1, 1], np.complex64)),
     sp.InvalidParameterError, "upper must hold real numbers"),
    ("clearance-complex", lambda: sp.World(lower=[0, 0], upper=[1, 1]).clearance([[0.5j, 0.5]]),
     sp.InvalidParameterError, "must hold real numbers"),
    # NumPy's complex scalars once converted to their real part with a mere warning.
    ("radius-complex-scalar", lambda: sp.Ball(center=[0, 0], radius=np.complex128(0.1)),
     sp.InvalidParameterError, r"expected a real number, got the complex np.complex128\(0.1\+0j\)"),
    ("radius-complex64", lambda: sp.Ball(center=[0, 0], radius=np.complex64(0.1)),
     sp.InvalidParameterError, "complex"),
    ("radius-python-complex", lambda: sp.Ball(center=[0, 0], radius=0.1 + 0j),
     sp.InvalidParameterError, "complex"),
    ("robot-radius-complex", lambda: sp.World(lower=[0, 0], upper=[1, 1],
                                              robot_radius=np.complex128(0.01)),
     sp.InvalidParameterError, "complex"),
    ("speed-complex", lambda: sp.SingleIntegrator(max_speed=np.complex128(1)),
     sp.InvalidParameterError, "complex"),
    # Magnitudes where squared distances overflow, or positions lose their precision: at 1e300
    # the planner once counted points as in the goal that Ball.contains reported outside.
    ("world-huge", lambda: sp.World(lower=[0, 0], upper=[1e300, 1e300]),
     sp.InvalidParameterError, r"within ±1e150, got 1e300"),
    ("world-far-away", lambda: sp.World(lower=[1e151, 0], upper=[2e151, 1]),
     sp.InvalidParameterError, "within ±1e150"),
    ("world-unresolved", lambda: sp.World(lower=[1e12, 0], upper=[1e12 + 1e-3, 1]),
     sp.InvalidParameterError, "lose their precision"),
    ("obstacle-huge", lambda: sp.World(lower=[0, 0], upper=[1, 1],
                                       obstacles=[sp.Ball(center=[0.5, 0.5], radius=1e200)]),
     sp.InvalidParameterError, "obstacle 0"),
    ("robot-huge", lambda: sp.World(lower=[0, 0], upper=[1, 1], robot_radius=1e160),
     sp.InvalidParameterError, "robot_radius"),
    ("goal-huge", lambda: sp.Planner(sp.World(lower=[0, 0], upper=[1, 1]), sp.SingleIntegrator(),
                                     sp.Ball(center=[0.5, 0.5], radius=1e300)),
     sp.InvalidParameterError, "goal"),
]


def test_largest_accepted_world_answers_like_its_shapes():
    # At the documented limit the planner's goal and the shapes' answers agree.
    s = 1e150
    world = sp.World(lower=[0, 0], upper=[s, s])
    goal = sp.Ball(center=[0.8 * s, 0.8 * s], radius=0.1 * s)
    planner = sp.Planner(world, sp.SingleIntegrator(max_speed=s), goal, seed=0)
    planner.solve(max_samples=1000)
    rng = np.random.default_rng(5)
    points = rng.uniform(0, s, (2000, 2))
    inside = goal.contains(points)
    times = planner.time_to_goal(points)
    assert inside.any() and not inside.all()
    assert np.all((times == 0) == inside)
    # Points far outside the state box are outside, not in the goal.
    far = np.array([[1e300, 1e300], [-1e300, 0.5 * s], [0.8 * s, 1e300]])
    assert np.all(np.isinf(planner.time_to_goal(far)))
    assert not goal.contains(far).any()


@pytest.mark.parametrize(("call", "cls", "fragment"), [b[1:] for b in BAD_INPUT],
                         ids=[b[0] for b in BAD_INPUT])
def test_bad_input_raises_the_documented_class(call, cls, fragment):
    raises_documented(call, cls, fragment)


# --- regressions: inputs that were once accepted silently or panicked ------------------------


def test_first_entry_rejects_ends_of_another_length():
    # Before 43ec61b first_entry zipped the rows silently and returned 2 values.
    world = b2_world()
    goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
    with pytest.raises(sp.DimensionError, match=r"\(3, 2\)"):
        world.first_entry(goal, np.zeros((3, 2)), np.zeros((2, 2)))


def test_first_entry_rejects_a_region_of_another_dimension():
    # Before 43ec61b a 3-D region in a 2-D world panicked in Rust (pyo3 PanicException).
    world = b2_world()
    tet = sp.Polyhedron(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(sp.DimensionError, match="region must be 2-D like the world, got 3-D"):
        world.first_entry(tet, [[0.5, 0.8]], [[0.9, 0.8]])


def test_first_entry_rejects_a_planar_region_in_a_3d_world():
    # Before 43ec61b a 2-D ball in a 3-D world was read on the first two coordinates.
    world = sp.World(lower=[0, 0, 0], upper=[1, 1, 1])
    with pytest.raises(sp.DimensionError, match="region must be 3-D like the world, got 2-D"):
        world.first_entry(sp.Ball(center=[0.8, 0.8], radius=0.1),
                          [[0.5, 0.8, 0.8]], [[0.9, 0.8, 0.8]])


def test_coplanar_polyhedron_is_rejected():
    # Before 43ec61b four coplanar points made a flat "polyhedron".
    with pytest.raises(sp.InvalidParameterError, match="coplanar"):
        sp.Polyhedron(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
