"""Checks of the benchmark ground truth (tests/groundtruth.py) itself."""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

import groundtruth as gt

C = gt.B2_CENTER
RHO = gt.B2_RADIUS


def test_b2_start_time_matches_design_value():
    assert gt.b2_time(gt.B2_START)[0] == pytest.approx(gt.B2_START_TIME, abs=1e-4)


def test_b2_start_time_by_hand():
    # Around the box's top-left corner, then straight to the centre: the segment
    # from (0.4, 0.7) to (0.8, 0.8) only touches the box at that corner.
    path = np.hypot(0.3, 0.6) + np.hypot(0.4, 0.1)
    assert gt.b2_time([0.1, 0.1])[0] == pytest.approx((path - RHO) / 0.7, abs=1e-8)


def test_b2_equals_free_space_where_the_centre_is_visible():
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(0.0, 1.0, 500), rng.uniform(0.72, 1.0, 500)])
    pts = np.vstack([pts, np.column_stack([rng.uniform(0.62, 1.0, 500), rng.uniform(0, 1, 500)])])
    np.testing.assert_allclose(gt.b2_time(pts), gt.b1_time(pts, C, RHO, 0.3), rtol=0, atol=1e-8)


def test_b2_no_passage_below_the_box():
    # The box reaches below the workspace: from just right of its foot, the way
    # to a point just left of it goes over the top (length about 1.4), not 0.2.
    d = gt.geodesic_distance([[0.38, 0.0]], [0.62, 0.0], gt.B2_BOXES)[0]
    assert d == pytest.approx(2 * np.hypot(0.02, 0.7) + 0.2, abs=1e-8)


def test_b2_inf_in_obstacle_and_outside_workspace():
    t = gt.b2_time([[0.5, 0.3], [0.4, 0.7], [1.2, 0.5], [0.5, -0.05]])
    assert np.all(np.isinf(t))


def _grid_geodesic(n):
    """Dijkstra on a 16-connected grid: every grid path is feasible, so the
    result bounds the geodesic from above, by at most 2.7 % plus O(spacing)."""
    pts = gt.grid_points(n)
    idx = np.arange(n * n).reshape(n, n)  # idx[row = y, col = x]
    free = gt.clearance_mask(pts, min_clear=1e-12).reshape(n, n)
    offsets = [(1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, 2), (2, -1), (1, -2)]
    rows, cols, lens = [], [], []
    for dx, dy in offsets:
        for i0 in range(n):
            i1 = i0 + dy
            if not 0 <= i1 < n:
                continue
            j0 = np.arange(max(0, -dx), min(n, n - dx))
            a, b = idx[i0, j0], idx[i1, j0 + dx]
            ok = free[i0, j0] & free[i1, j0 + dx]
            for s in np.linspace(0.0, 1.0, 21)[1:-1]:
                mid = pts[a] + s * (pts[b] - pts[a])
                ok &= gt.clearance_mask(mid, min_clear=1e-12)
            rows.append(a[ok])
            cols.append(b[ok])
            lens.append(np.linalg.norm(pts[b[ok]] - pts[a[ok]], axis=1))
    graph = coo_matrix((np.concatenate(lens), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(n * n, n * n))
    source = int(np.argmin(np.linalg.norm(pts - C, axis=1)))
    assert np.allclose(pts[source], C)
    return pts, dijkstra(graph.tocsr(), directed=False, indices=source)


def test_b2_geodesic_against_grid_dijkstra():
    pts, grid = _grid_geodesic(101)
    keep = gt.clearance_mask(pts, 0.02)
    exact = gt.geodesic_distance(pts[keep], C, gt.B2_BOXES)
    grid = grid[keep]
    assert np.all(np.isfinite(exact)) and np.all(np.isfinite(grid))
    assert np.all(exact <= grid + 1e-9)
    assert np.all(grid <= 1.03 * exact + 0.03)


def test_b1_simple_points():
    pts = [[0.8, 0.8], [0.9, 0.8], [0.8, 0.3], [0.2, 0.0]]
    expected = [0.0, 0.0, 0.4 / 0.7, (1.0 - 0.1) / 0.7]
    np.testing.assert_allclose(gt.b1_time(pts, C, RHO, 0.3), expected, atol=1e-12)


def test_b3_reduces_to_b1_without_current():
    pts = gt.grid_points(41)
    for r in (0.0, 0.3, 0.6):
        np.testing.assert_allclose(gt.b3_time(pts, C, RHO, [0.0, 0.0], r),
                                   gt.b1_time(pts, C, RHO, r), rtol=1e-10, atol=1e-12)


def _b3_brute_force(points, center, radius, w, r, headings=20000):
    """Min over fixed headings of the first time the straight motion meets the disk."""
    theta = np.linspace(0.0, 2 * np.pi, headings, endpoint=False)
    vel = np.asarray(w)[None, :] + (1 - r) * np.column_stack([np.cos(theta), np.sin(theta)])
    out = []
    for x in np.atleast_2d(points):
        delta = np.asarray(center) - x
        c = delta @ delta - radius**2
        if c <= 0:
            out.append(0.0)
            continue
        vv = np.einsum("ij,ij->i", vel, vel)
        dv = vel @ delta
        disc = dv**2 - vv * c
        ok = (disc >= 0) & (dv > 0)
        t = (dv[ok] - np.sqrt(disc[ok])) / vv[ok]
        out.append(t.min() if t.size else np.inf)
    return np.array(out)


@pytest.mark.parametrize("w", [(0.9, 0.0), (0.5, 0.2), (0.0, -0.7)])
def test_b3_against_brute_force_over_headings(w):
    rng = np.random.default_rng(2)
    pts = rng.uniform(0.0, 1.0, (300, 2))
    exact = gt.b3_time(pts, C, RHO, w, 0.3)
    brute = _b3_brute_force(pts, C, RHO, w, 0.3)
    both = np.isfinite(exact) & np.isfinite(brute)
    # The heading grid can only miss the cone by a sliver at its boundary.
    assert np.mean(np.isfinite(exact) != np.isfinite(brute)) < 0.01
    # Near the cone boundary T grows large and is sensitive to the heading step:
    # measured worst case 6e-4 relative with 20000 headings.
    np.testing.assert_allclose(brute[both], exact[both], rtol=2e-3, atol=1e-6)
    assert np.all(brute[both] >= exact[both] - 1e-9)


def test_b3_downstream_unreachable_upstream_reachable():
    w, r = (0.9, 0.0), 0.3
    downstream = [[0.95, 0.8], [1.0, 0.5], [1.0, 1.0], [0.92, 0.8]]
    assert np.all(np.isinf(gt.b3_time(downstream, C, RHO, w, r)))
    upstream = [[0.1, 0.8], [0.3, 0.6], [0.0, 0.9]]
    assert np.all(np.isfinite(gt.b3_time(upstream, C, RHO, w, r)))
    assert gt.b3_time([[0.1, 0.8]], C, RHO, w, r)[0] == pytest.approx(0.6 / 1.6)
    assert gt.b3_time([[0.85, 0.8]], C, RHO, w, r)[0] == 0.0


def test_b3_degenerate_current_speed():
    # |w| = 1 - r: A = 0 and T = C / (2B) upstream.
    t = gt.b3_time([[0.1, 0.8], [1.0, 0.8]], C, RHO, (0.7, 0.0), 0.3)
    assert t[0] == pytest.approx(0.6 / 1.4)
    assert np.isinf(t[1])


def test_segments_hit_box_against_sampling():
    rng = np.random.default_rng(3)
    starts, ends = rng.uniform(-0.2, 1.2, (200, 2)), rng.uniform(-0.2, 1.2, (200, 2))
    lo, hi = np.array([0.4, -0.1]), np.array([0.6, 0.7])
    exact = np.diag(gt.segments_hit_box(starts, ends, lo, hi))
    s = np.linspace(0.0, 1.0, 4001)[None, :, None]
    samples = starts[:, None, :] + s * (ends - starts)[:, None, :]

    def sampled(pad):
        return np.all((samples >= lo - pad) & (samples <= hi + pad), axis=2).any(axis=1)

    assert np.all(exact[sampled(0.0)])
    assert np.all(sampled(1e-3)[exact])
    assert 20 < exact.sum() < 180


def test_segments_hit_box_closed_and_parallel():
    lo, hi = [0.0, 0.0], [1.0, 1.0]
    starts = np.array([[-1.0, 1.0], [-1.0, 1.0 + 1e-12], [0.5, 2.0], [2.0, 2.0]])
    ends = np.array([[2.0, 1.0], [2.0, 1.0 + 1e-12], [0.5, 1.0], [1.0 + 1e-12, 2.0]])
    hit = np.diag(gt.segments_hit_box(starts, ends, lo, hi))
    np.testing.assert_array_equal(hit, [True, False, True, False])


def test_masks():
    pts = [[0.39, 0.3], [0.37, 0.3], [0.5, 0.71], [0.5, 0.75], [0.8, 0.8], [0.8, 0.92],
           [0.8, 0.96]]
    np.testing.assert_array_equal(gt.clearance_mask(pts), [0, 1, 0, 1, 1, 1, 1])
    np.testing.assert_array_equal(gt.goal_boundary_mask(pts), [1, 1, 1, 1, 1, 0, 1])
