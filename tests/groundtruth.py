"""Independent ground truth for the benchmarks of docs/design.md, "Benchmarks with ground truth".

Pure NumPy/SciPy, no safeplan import, so the truth cannot share a bug with the
code under test. All problems live on the workspace ``[0, 1]^2`` with a disk
goal; ``r`` is the disturbance bound and the controls satisfy ``|u| <= 1``, so
the robust speed towards the goal is ``1 - r``.

Conventions: states in collision or outside the workspace get ``T = inf``
(they are outside the free space, hence outside the capture basin), states in
the closed goal disk get ``T = 0``.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

#: Workspace of every benchmark: lower and upper corners.
LOWER = np.array([0.0, 0.0])
UPPER = np.array([1.0, 1.0])

#: The default world (B2): one box touching the bottom edge, extended below it.
B2_BOXES = (np.array([[0.4, -0.1], [0.6, 0.7]]),)
B2_CENTER = np.array([0.8, 0.8])
B2_RADIUS = 0.1
B2_START = np.array([0.1, 0.1])
#: T* at the start of B2 for r = 0.3, as stated in docs/design.md.
B2_START_TIME = 1.40447

#: Corners of the obstacles are pushed out by this much, so that a path around
#: a corner does not touch the closed obstacle.
CORNER_OUTSET = 1e-9


def _as_points(points) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim == 1:
        pts = pts[None, :]
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (m, 2), got {np.shape(points)}")
    return pts


def b1_time(points, center, radius, r) -> np.ndarray:
    """Minimum time to a disk in free space (B1): ``(|x - c| - rho)^+ / (1 - r)``.

    Parameters
    ----------
    points : array_like, shape (m, 2)
        States.
    center : array_like, shape (2,)
        Goal centre ``c``.
    radius : float
        Goal radius ``rho``.
    r : float
        Disturbance bound, ``0 <= r < 1``.

    Returns
    -------
    ndarray, shape (m,)
        Times in seconds (no obstacles, so never infinite).
    """
    pts = _as_points(points)
    dist = np.linalg.norm(pts - np.asarray(center, dtype=np.float64), axis=1)
    return np.maximum(dist - radius, 0.0) / (1.0 - r)


def segments_hit_box(starts, ends, lower, upper) -> np.ndarray:
    """Whether segments meet a closed axis-aligned box (Liang-Barsky clipping).

    Parameters
    ----------
    starts : ndarray, shape (m, 2)
        Segment start points.
    ends : ndarray, shape (k, 2)
        Segment end points; every start is paired with every end.
    lower, upper : array_like, shape (2,)
        Box corners.

    Returns
    -------
    ndarray of bool, shape (m, k)
        ``True`` where segment ``starts[i] -> ends[j]`` has a point in the box,
        touching included.
    """
    p = np.asarray(starts, dtype=np.float64)[:, None, :]
    d = np.asarray(ends, dtype=np.float64)[None, :, :] - p
    lo = np.asarray(lower, dtype=np.float64)
    hi = np.asarray(upper, dtype=np.float64)
    t_in = np.zeros(d.shape[:2])
    t_out = np.ones(d.shape[:2])
    for axis in range(2):
        pa, da = p[..., axis], d[..., axis]
        parallel = da == 0.0
        safe = np.where(parallel, 1.0, da)
        t1 = (lo[axis] - pa) / safe
        t2 = (hi[axis] - pa) / safe
        # A segment parallel to the slab is either inside it throughout or never.
        inside = (pa >= lo[axis]) & (pa <= hi[axis])
        enter = np.where(parallel, np.where(inside, 0.0, np.inf), np.minimum(t1, t2))
        leave = np.where(parallel, np.where(inside, 1.0, -np.inf), np.maximum(t1, t2))
        t_in, t_out = np.maximum(t_in, enter), np.minimum(t_out, leave)
    return t_in <= t_out


def box_distance(points, lower, upper) -> np.ndarray:
    """Euclidean distance from points to a closed box (0 inside it)."""
    pts = _as_points(points)
    gap = np.maximum(np.maximum(np.asarray(lower) - pts, pts - np.asarray(upper)), 0.0)
    return np.linalg.norm(gap, axis=1)


def _visible(starts, ends, boxes) -> np.ndarray:
    visible = np.ones((len(starts), len(ends)), dtype=bool)
    for box in boxes:
        visible &= ~segments_hit_box(starts, ends, box[0], box[1])
    return visible


def geodesic_distance(points, target, boxes, lower=LOWER, upper=UPPER) -> np.ndarray:
    """Shortest obstacle-avoiding path length from points to a target point.

    A visibility graph over the obstacle corners that lie in the workspace,
    pushed out by :data:`CORNER_OUTSET`, solved by Dijkstra from the target.
    The workspace is convex, so paths between its points stay inside it; corners
    outside it are left out, which closes any passage beyond the workspace edge.

    Parameters
    ----------
    points : array_like, shape (m, 2)
        Query points.
    target : array_like, shape (2,)
        Target point, in the free space.
    boxes : sequence of ndarray, shape (2, 2)
        Closed obstacle boxes as ``[lower, upper]`` rows.
    lower, upper : array_like, shape (2,)
        Workspace corners.

    Returns
    -------
    ndarray, shape (m,)
        Path lengths; ``inf`` for points in an obstacle, outside the workspace,
        or with no path.
    """
    pts = _as_points(points)
    lo, hi = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    corner_list = [
        [box[i, 0] + sx * CORNER_OUTSET, box[j, 1] + sy * CORNER_OUTSET]
        for box in boxes
        for (i, sx) in ((0, -1.0), (1, 1.0))
        for (j, sy) in ((0, -1.0), (1, 1.0))
    ]
    corners = np.array(corner_list, dtype=np.float64).reshape(-1, 2)
    in_space = np.all((corners >= lo) & (corners <= hi), axis=1)
    if boxes:
        in_space &= np.min([box_distance(corners, b[0], b[1]) for b in boxes], axis=0) > 0
    nodes = np.vstack([np.asarray(target, dtype=np.float64)[None, :], corners[in_space]])

    # Dijkstra from the target (node 0) over the node-to-node visibility graph.
    lengths = np.linalg.norm(nodes[:, None, :] - nodes[None, :, :], axis=2)
    adjacency = np.where(_visible(nodes, nodes, boxes), lengths, 0.0)
    np.fill_diagonal(adjacency, 0.0)
    to_target = dijkstra(csr_matrix(adjacency), directed=False, indices=0)

    # Each query point: best visible node plus that node's distance to the target.
    via = np.linalg.norm(pts[:, None, :] - nodes[None, :, :], axis=2) + to_target[None, :]
    dist = np.where(_visible(pts, nodes, boxes), via, np.inf).min(axis=1)
    outside = ~np.all((pts >= lo) & (pts <= hi), axis=1)
    for box in boxes:
        outside |= box_distance(pts, box[0], box[1]) == 0.0
    dist[outside] = np.inf
    return dist


def b2_time(points, r=0.3) -> np.ndarray:
    """Minimum time to the goal in the default world (B2).

    ``T*(x) = (D_geo(x, c) - rho)^+ / (1 - r)`` with the box
    ``[0.4, 0.6] x [-0.1, 0.7]``, goal centre (0.8, 0.8) and radius 0.1. The
    shortest path to a convex goal ends on a straight segment aimed at its
    centre, so the geodesic distance to the disk is ``D_geo(x, c) - rho``.

    Parameters
    ----------
    points : array_like, shape (m, 2)
        States.
    r : float, default 0.3
        Disturbance bound.

    Returns
    -------
    ndarray, shape (m,)
        Times in seconds; ``inf`` in the obstacle and outside the workspace.
    """
    dist = geodesic_distance(points, B2_CENTER, B2_BOXES)
    return np.maximum(dist - B2_RADIUS, 0.0) / (1.0 - r)


def b3_time(points, center, radius, w, r) -> np.ndarray:
    """Minimum time to a disk against a constant current (B3, Zermelo).

    Dynamics ``x' = u + w + d`` with ``|u| <= 1`` and ``|d| <= r``; with
    ``a = 1 - r``, ``D = c - x``, ``A = |w|^2 - a^2``, ``B = D.w + a rho`` and
    ``C = |D|^2 - rho^2``, the time is the least ``t >= 0`` with
    ``A t^2 - 2 B t + C <= 0`` (docs/design.md, "Benchmarks with ground truth").
    With ``|w| > a`` only an upstream cone reaches the goal, and ``T = inf`` outside it.

    Parameters
    ----------
    points : array_like, shape (m, 2)
        States.
    center : array_like, shape (2,)
        Goal centre ``c``.
    radius : float
        Goal radius ``rho``.
    w : array_like, shape (2,)
        Current (constant drift).
    r : float
        Disturbance bound, ``0 <= r < 1``.

    Returns
    -------
    ndarray, shape (m,)
        Times in seconds, ``0`` in the goal, ``inf`` where it cannot be reached.
    """
    pts = _as_points(points)
    w = np.asarray(w, dtype=np.float64)
    a = 1.0 - r
    delta = np.asarray(center, dtype=np.float64) - pts
    big_a = float(w @ w) - a * a
    big_b = delta @ w + a * radius
    big_c = np.einsum("ij,ij->i", delta, delta) - radius * radius
    # The smaller root (B - sqrt(B^2 - AC)) / A, written as C / (B + sqrt(B^2 - AC)):
    # no cancellation for |w| close to 1 - r, and it is C / (2B) when A = 0.
    disc = big_b * big_b - big_a * big_c
    ok = (disc >= 0) & ((big_a < 0) | (big_b > 0)) & (big_c > 0)
    t = np.full(len(pts), np.inf)
    t[ok] = big_c[ok] / (big_b[ok] + np.sqrt(disc[ok]))
    t[big_c <= 0] = 0.0
    return t


def clearance_mask(points, min_clear=0.02, boxes=B2_BOXES) -> np.ndarray:
    """Points at least ``min_clear`` from every obstacle box (default: B2's)."""
    pts = _as_points(points)
    keep = np.ones(len(pts), dtype=bool)
    for box in boxes:
        keep &= box_distance(pts, box[0], box[1]) >= min_clear
    return keep


def goal_boundary_mask(points, center=B2_CENTER, radius=B2_RADIUS, min_dist=0.05) -> np.ndarray:
    """Points at least ``min_dist`` from the goal circle, inside or outside it."""
    pts = _as_points(points)
    dist = np.linalg.norm(pts - np.asarray(center, dtype=np.float64), axis=1)
    return np.abs(dist - radius) >= min_dist


def grid_points(n=201, lower=LOWER, upper=UPPER) -> np.ndarray:
    """The ``n x n`` evaluation grid over the workspace, shape ``(n * n, 2)``."""
    xs = np.linspace(lower[0], upper[0], n)
    ys = np.linspace(lower[1], upper[1], n)
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    return np.column_stack([gx.ravel(), gy.ravel()])
