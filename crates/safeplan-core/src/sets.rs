//! Geometric sets: obstacles, goal regions and control sets, plus the disturbance sets the game is
//! played against. Plain data (serde) so that planners can be saved and restored exactly.

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, ensure_len, Error, Result};

/// A closed convex region of `R^dim`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Region {
    /// Axis-aligned box `lower ≤ x ≤ upper`.
    Box {
        /// Lower corner.
        lower: Vec<f64>,
        /// Upper corner.
        upper: Vec<f64>,
    },
    /// Euclidean ball `|x − center| ≤ radius`.
    Ball {
        /// Centre.
        center: Vec<f64>,
        /// Radius (≥ 0).
        radius: f64,
    },
    /// Convex polygon in the plane, vertices in either orientation.
    Polygon {
        /// Vertices `[x, y]`.
        vertices: Vec<[f64; 2]>,
    },
    /// Convex polyhedron in 3-D: the convex hull of the given points.
    Polyhedron {
        /// Points whose convex hull is the region.
        vertices: Vec<[f64; 3]>,
    },
}

impl Region {
    /// A validated box.
    ///
    /// # Errors
    /// Lengths differ, values are not finite, or `lower > upper` somewhere.
    pub fn new_box(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self> {
        ensure_finite("box lower", &lower)?;
        ensure_len("box upper", &upper, lower.len())?;
        ensure_finite("box upper", &upper)?;
        if lower.is_empty() {
            return Err(Error::dims("box lower", "at least one coordinate", "none"));
        }
        if let Some(i) = (0..lower.len()).find(|&i| lower[i] > upper[i]) {
            return Err(Error::invalid(
                "box",
                format!("lower must not exceed upper, got lower[{i}] = {} > upper[{i}] = {}", lower[i], upper[i]),
            ));
        }
        Ok(Region::Box { lower, upper })
    }

    /// A validated ball.
    ///
    /// # Errors
    /// Non-finite values or a negative radius.
    pub fn new_ball(center: Vec<f64>, radius: f64) -> Result<Self> {
        ensure_finite("ball center", &center)?;
        if center.is_empty() {
            return Err(Error::dims("ball center", "at least one coordinate", "none"));
        }
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(Error::invalid("ball radius", format!("must be finite and ≥ 0, got {radius}")));
        }
        Ok(Region::Ball { center, radius })
    }

    /// A validated convex polygon.
    ///
    /// # Errors
    /// Fewer than three vertices, non-finite values, repeated vertices, zero area, or a
    /// non-convex vertex order (non-convex obstacles must be given as several convex parts).
    pub fn new_polygon(vertices: Vec<[f64; 2]>) -> Result<Self> {
        if vertices.len() < 3 {
            return Err(Error::dims("polygon vertices", "shape (k, 2) with k ≥ 3", format!("k = {}", vertices.len())));
        }
        let flat: Vec<f64> = vertices.iter().flatten().copied().collect();
        ensure_finite("polygon vertices", &flat)?;
        let k = vertices.len();
        let mut sign = 0.0f64;
        let mut area2 = 0.0;
        for i in 0..k {
            let (a, b, c) = (vertices[i], vertices[(i + 1) % k], vertices[(i + 2) % k]);
            if a == b {
                return Err(Error::invalid("polygon vertices", format!("vertex {i} is repeated")));
            }
            area2 += a[0] * b[1] - b[0] * a[1];
            let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
            if cross != 0.0 {
                if sign != 0.0 && cross.signum() != sign {
                    return Err(Error::invalid(
                        "polygon vertices",
                        "the polygon is not convex; give a non-convex obstacle as several convex polygons",
                    ));
                }
                sign = cross.signum();
            }
        }
        if area2.abs() <= f64::EPSILON {
            return Err(Error::invalid("polygon vertices", "the polygon has zero area"));
        }
        Ok(Region::Polygon { vertices })
    }

    /// A validated convex polyhedron (the hull of at least four non-coplanar points).
    ///
    /// # Errors
    /// Fewer than four points or non-finite values.
    pub fn new_polyhedron(vertices: Vec<[f64; 3]>) -> Result<Self> {
        if vertices.len() < 4 {
            return Err(Error::dims("polyhedron vertices", "shape (k, 3) with k ≥ 4", format!("k = {}", vertices.len())));
        }
        let flat: Vec<f64> = vertices.iter().flatten().copied().collect();
        ensure_finite("polyhedron vertices", &flat)?;
        if !spans_volume(&vertices) {
            return Err(Error::invalid("polyhedron vertices", "the points are coplanar: they do not span a solid"));
        }
        Ok(Region::Polyhedron { vertices })
    }

    /// The largest magnitude of a number describing the region (a coordinate of a corner,
    /// centre or vertex, or the radius).
    pub fn magnitude(&self) -> f64 {
        let top = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0f64, |m, x| m.max(x.abs()));
        match self {
            Region::Box { lower, upper } => top(&mut lower.iter().chain(upper).copied()),
            Region::Ball { center, radius } => top(&mut center.iter().copied().chain([*radius])),
            Region::Polygon { vertices } => top(&mut vertices.iter().flatten().copied()),
            Region::Polyhedron { vertices } => top(&mut vertices.iter().flatten().copied()),
        }
    }

    /// Dimension of the ambient space.
    pub fn dim(&self) -> usize {
        match self {
            Region::Box { lower, .. } => lower.len(),
            Region::Ball { center, .. } => center.len(),
            Region::Polygon { .. } => 2,
            Region::Polyhedron { .. } => 3,
        }
    }

    /// Whether the closed region contains `p` (Box and Ball; polytopes are answered by
    /// [`crate::world::World`] through parry).
    pub fn contains_simple(&self, p: &[f64]) -> Option<bool> {
        match self {
            Region::Box { lower, upper } => Some(p.iter().zip(lower.iter().zip(upper)).all(|(x, (l, u))| *x >= *l && *x <= *u)),
            Region::Ball { center, radius } => Some(dist(p, center) <= *radius),
            _ => None,
        }
    }

    /// Short name for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Region::Box { .. } => "box",
            Region::Ball { .. } => "ball",
            Region::Polygon { .. } => "polygon",
            Region::Polyhedron { .. } => "polyhedron",
        }
    }
}

/// Whether 3-D points span a solid: the largest tetrahedron from greedy farthest choices has
/// a volume above round-off relative to the points' extent.
fn spans_volume(v: &[[f64; 3]]) -> bool {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let cross = |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let p0 = v[0];
    let pick = |f: &dyn Fn([f64; 3]) -> f64| v.iter().copied().max_by(|a, b| f(*a).total_cmp(&f(*b))).expect("non-empty");
    let p1 = pick(&|p| dot(sub(p, p0), sub(p, p0)));
    let e1 = sub(p1, p0);
    let scale = dot(e1, e1).sqrt();
    if scale == 0.0 {
        return false;
    }
    let p2 = pick(&|p| norm(&cross(e1, sub(p, p0))));
    let nrm = cross(e1, sub(p2, p0));
    let p3 = pick(&|p| dot(nrm, sub(p, p0)).abs());
    dot(nrm, sub(p3, p0)).abs() > 1e-12 * scale.powi(3)
}

/// Euclidean distance.
pub fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// Euclidean norm.
pub fn norm(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Radical inverse of `k` in base `b`: the van der Corput / Halton coordinate.
pub fn radical_inverse(mut k: u64, b: u64) -> f64 {
    let inv = 1.0 / b as f64;
    let mut f = inv;
    let mut r = 0.0;
    while k > 0 {
        r += f * (k % b) as f64;
        k /= b;
        f *= inv;
    }
    r
}

/// The set of admissible controls `U`, with a nested sequence of its extreme points.
///
/// Time-optimal controls are extreme (bang-bang), so the planner's growing input set `U_n`
/// takes the first `n` points of [`ControlSet::input`]: for a box the vertices, the centre, then
/// Halton points; for a ball evenly spread boundary points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ControlSet {
    /// `|u − center| ≤ radius`.
    Ball {
        /// Centre.
        center: Vec<f64>,
        /// Radius (> 0).
        radius: f64,
    },
    /// `lower ≤ u ≤ upper`.
    Box {
        /// Lower corner.
        lower: Vec<f64>,
        /// Upper corner.
        upper: Vec<f64>,
    },
}

impl ControlSet {
    /// From a validated ball or box region.
    ///
    /// # Errors
    /// Polytopes (not supported as control sets) and balls of zero radius.
    pub fn from_region(region: &Region) -> Result<Self> {
        match region {
            Region::Ball { center, radius } => {
                if *radius <= 0.0 {
                    return Err(Error::invalid("control_set", "a control ball needs a positive radius"));
                }
                Ok(ControlSet::Ball { center: center.clone(), radius: *radius })
            }
            Region::Box { lower, upper } => Ok(ControlSet::Box { lower: lower.clone(), upper: upper.clone() }),
            other => Err(Error::invalid("control_set", format!("must be a Ball or a Box, got a {}", other.kind()))),
        }
    }

    /// Clips `u` into the set: the nearest point of a ball (`u` pulled radially towards the
    /// centre), each coordinate clamped into a box. A no-op for `u` in the set.
    pub fn clip(&self, u: &mut [f64]) {
        match self {
            ControlSet::Ball { center, radius } => {
                let r = norm(&u.iter().zip(center).map(|(a, c)| a - c).collect::<Vec<_>>());
                if r > *radius {
                    let s = radius / r;
                    u.iter_mut().zip(center).for_each(|(a, c)| *a = c + (*a - c) * s);
                }
            }
            ControlSet::Box { lower, upper } => u.iter_mut().zip(lower.iter().zip(upper)).for_each(|(a, (l, h))| *a = a.max(*l).min(*h)),
        }
    }

    /// Dimension of a control.
    pub fn dim(&self) -> usize {
        match self {
            ControlSet::Ball { center, .. } => center.len(),
            ControlSet::Box { lower, .. } => lower.len(),
        }
    }

    /// Largest `|u|` over the set.
    pub fn max_norm(&self) -> f64 {
        match self {
            ControlSet::Ball { center, radius } => norm(center) + radius,
            ControlSet::Box { lower, upper } => lower.iter().zip(upper).map(|(l, u)| l.abs().max(u.abs()).powi(2)).sum::<f64>().sqrt(),
        }
    }

    /// The `k`-th input of the nested sequence (k = 0, 1, ...), written into `out`.
    pub fn input(&self, k: usize, out: &mut [f64]) {
        match self {
            ControlSet::Ball { center, radius } => {
                let m = center.len();
                let dir = sphere_point(m, k);
                for i in 0..m {
                    out[i] = center[i] + radius * dir[i];
                }
            }
            ControlSet::Box { lower, upper } => {
                let m = lower.len();
                let corners = 1usize << m.min(20);
                let t: Vec<f64> = if k < corners {
                    (0..m).map(|i| ((k >> i) & 1) as f64).collect()
                } else if k == corners {
                    vec![0.5; m]
                } else {
                    // Then Halton points of the box: interior inputs matter in discrete time
                    // (a unicycle needs ω = 0 to drive straight).
                    let j = (k - corners + 1) as u64;
                    (0..m).map(|i| radical_inverse(j, PRIMES[i % PRIMES.len()])).collect()
                };
                for i in 0..m {
                    out[i] = lower[i] + t[i] * (upper[i] - lower[i]);
                }
            }
        }
    }
}

/// The first primes, the Halton bases.
pub const PRIMES: [u64; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];

/// The `k`-th point of a nested, evenly spread sequence on the unit sphere `S^{m−1}`.
fn sphere_point(m: usize, k: usize) -> Vec<f64> {
    match m {
        1 => vec![if k % 2 == 0 { 1.0 } else { -1.0 }],
        2 => {
            // Angles 0, π, π/2, 3π/2, π/4, ...: van der Corput in base 2 is nested and even.
            let a = std::f64::consts::TAU * radical_inverse(k as u64, 2);
            vec![a.cos(), a.sin()]
        }
        _ => {
            // ±e_i first, then Halton points mapped to the sphere through the Gaussian-free
            // cylindrical projection (3-D) or normalised Halton cubes (higher dimensions).
            if k < 2 * m {
                let mut v = vec![0.0; m];
                v[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
                return v;
            }
            let j = (k - 2 * m + 1) as u64;
            let mut v: Vec<f64> = (0..m).map(|i| 2.0 * radical_inverse(j, PRIMES[i % PRIMES.len()]) - 1.0).collect();
            let n = norm(&v).max(1e-12);
            v.iter_mut().for_each(|x| *x /= n);
            v
        }
    }
}

/// The cell of a regular grid of `points` nodes over `[lower, upper]` holding `p` on one axis,
/// and `p`'s fraction across it: the one clamping rule of the grid interpolants (positions
/// outside the grid take the value at its edge).
pub fn grid_cell(p: f64, lower: f64, upper: f64, points: usize) -> (usize, f64) {
    let cells = (points - 1) as f64;
    let t = ((p - lower) / (upper - lower) * cells).clamp(0.0, cells);
    let i = (t.floor() as usize).min(points - 2);
    (i, t - i as f64)
}

/// The prior ball `|d| ≤ radius` a [`GridBoxField`] is intersected with, and the directions of the
/// polygon that stands for the ball in the plane's robust max (as for [`DisturbanceSet::Ball`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BallClip {
    /// The prior bound R.
    pub radius: f64,
    /// Sides of the polygon circumscribing the ball (2-D disturbances; at least 3).
    pub directions: usize,
}

/// A per-state box of disturbances on a regular grid over the position coordinates: the form in
/// which the estimator's confidence boxes reach the planner. Bilinear (multilinear) inside the
/// grid and clamped outside it, optionally intersected with a prior ball ([`BallClip`]): then
/// `D(x) = [low(x), high(x)] ∩ {|d| ≤ R}` at every position, never looser than the prior.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridBoxField {
    /// Lower corner of the grid (position coordinates).
    pub lower: Vec<f64>,
    /// Upper corner of the grid.
    pub upper: Vec<f64>,
    /// Grid points per axis.
    pub shape: Vec<usize>,
    /// Lower bounds, C order over the grid, `P` values per node.
    pub low: Vec<f64>,
    /// Upper bounds, same layout.
    pub high: Vec<f64>,
    /// Disturbance dimension P.
    pub dim: usize,
    /// The prior ball the boxes are intersected with (`None`: the boxes alone).
    pub ball: Option<BallClip>,
}

impl GridBoxField {
    /// A validated field.
    ///
    /// # Errors
    /// Shapes that do not match, non-finite values, `low > high`, or an axis with fewer than
    /// two grid points.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>, shape: Vec<usize>, low: Vec<f64>, high: Vec<f64>, dim: usize) -> Result<Self> {
        Region::new_box(lower.clone(), upper.clone())?;
        if shape.len() != lower.len() || shape.iter().any(|&s| s < 2) {
            return Err(Error::dims("grid shape", format!("{} axes with ≥ 2 points each", lower.len()), format!("{shape:?}")));
        }
        let nodes: usize = shape.iter().product();
        ensure_len("grid low values", &low, nodes * dim)?;
        ensure_len("grid high values", &high, nodes * dim)?;
        ensure_finite("grid low values", &low)?;
        ensure_finite("grid high values", &high)?;
        if low.iter().zip(&high).any(|(l, h)| l > h) {
            return Err(Error::invalid("grid box field", "low must not exceed high"));
        }
        Ok(GridBoxField { lower, upper, shape, low, high, dim, ball: None })
    }

    /// The box at position `p`, written into `lo` and `hi`.
    pub fn bounds(&self, p: &[f64], lo: &mut [f64], hi: &mut [f64]) {
        let k = self.lower.len();
        let mut base = vec![0usize; k];
        let mut frac = vec![0.0; k];
        for a in 0..k {
            (base[a], frac[a]) = grid_cell(p[a], self.lower[a], self.upper[a], self.shape[a]);
        }
        lo[..self.dim].iter_mut().for_each(|v| *v = 0.0);
        hi[..self.dim].iter_mut().for_each(|v| *v = 0.0);
        for corner in 0..(1usize << k) {
            let mut w = 1.0;
            let mut idx = 0;
            for a in 0..k {
                let bit = (corner >> a) & 1;
                w *= if bit == 1 { frac[a] } else { 1.0 - frac[a] };
                idx = idx * self.shape[a] + base[a] + bit;
            }
            if w == 0.0 {
                continue;
            }
            for j in 0..self.dim {
                lo[j] += w * self.low[idx * self.dim + j];
                hi[j] += w * self.high[idx * self.dim + j];
            }
        }
    }

    /// The field intersected with the prior ball `|d| ≤ radius`, whose polygon in the plane has
    /// `directions` sides.
    ///
    /// # Errors
    /// A radius that is not finite and ≥ 0, fewer than 3 directions, or a node box that misses
    /// the ball (then the intersection is empty there: the data contradict the prior).
    pub fn with_ball(mut self, radius: f64, directions: usize) -> Result<Self> {
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(Error::invalid("prior_bound", format!("must be finite and ≥ 0, got {radius}")));
        }
        if directions < 3 {
            return Err(Error::invalid("disturbance_directions", format!("must be at least 3, got {directions}")));
        }
        let nodes = self.low.len() / self.dim.max(1);
        for n in 0..nodes {
            let (lo, hi) = (&self.low[n * self.dim..(n + 1) * self.dim], &self.high[n * self.dim..(n + 1) * self.dim]);
            if nearest_to_origin_norm(lo, hi) > radius * (1.0 + 1e-12) + 1e-15 {
                return Err(Error::invalid(
                    "grid box field",
                    format!("the box at node {n} misses the prior ball |d| ≤ {radius}: the data contradict the prior"),
                ));
            }
        }
        self.ball = Some(BallClip { radius, directions });
        Ok(self)
    }

    /// `sup |d|` over the field: the largest corner norm of the node boxes (a multilinear
    /// interpolation's corners are convex combinations of theirs), at most the prior radius when
    /// the field is intersected with a ball.
    pub fn sup_norm(&self) -> f64 {
        let nodes = self.low.len() / self.dim.max(1);
        let corners = (0..nodes)
            .map(|n| {
                (0..self.dim).map(|j| self.low[n * self.dim + j].abs().max(self.high[n * self.dim + j].abs()).powi(2)).sum::<f64>().sqrt()
            })
            .fold(0.0, f64::max);
        match self.ball {
            Some(b) => corners.min(b.radius),
            None => corners,
        }
    }

    /// `sup` of `|d|` over the polytope the planner plays against (see
    /// [`GridBoxField::extreme_points`]): the corner bound, or, with a ball, at most the radius
    /// of the ball's circumscribing polygon (2-D) or cube (other dimensions).
    pub fn polytope_sup_norm(&self) -> f64 {
        let nodes = self.low.len() / self.dim.max(1);
        let corners = (0..nodes)
            .map(|n| {
                (0..self.dim).map(|j| self.low[n * self.dim + j].abs().max(self.high[n * self.dim + j].abs()).powi(2)).sum::<f64>().sqrt()
            })
            .fold(0.0, f64::max);
        match self.ball {
            Some(b) if self.dim == 2 => corners.min(b.radius / (std::f64::consts::PI / b.directions as f64).cos()),
            Some(b) => corners.min(b.radius * (self.dim as f64).sqrt()),
            None => corners,
        }
    }

    /// Number of points [`GridBoxField::extreme_points`] writes.
    pub fn count(&self) -> usize {
        match self.ball {
            // A box clipped by the polygon's half-planes: at most one vertex more per side.
            Some(b) if self.dim == 2 => 4 + b.directions + 1,
            _ => (1usize << self.dim) + 1,
        }
    }

    /// Whether `d` lies in the set at `position` (with a relative slack of `1e-9`).
    pub fn contains(&self, position: &[f64], d: &[f64]) -> bool {
        let mut lo = vec![0.0; self.dim];
        let mut hi = vec![0.0; self.dim];
        self.bounds(position, &mut lo, &mut hi);
        let tol = 1e-9 * (1.0 + self.sup_norm());
        let in_box = (0..self.dim).all(|i| d[i] >= lo[i] - tol && d[i] <= hi[i] + tol);
        in_box && self.ball.is_none_or(|b| norm(d) <= b.radius + tol)
    }

    /// Moves `d`, a point of the box at `position`, into the set: along the segment to the box's
    /// point nearest the origin until `|d| ≤ R` (a point of the box ∩ ball). Unchanged without
    /// a ball or inside it.
    pub fn clip_into(&self, position: &[f64], d: &mut [f64]) {
        let Some(b) = self.ball else { return };
        let r = b.radius;
        if norm(d) <= r {
            return;
        }
        let mut lo = vec![0.0; self.dim];
        let mut hi = vec![0.0; self.dim];
        self.bounds(position, &mut lo, &mut hi);
        let c: Vec<f64> = (0..self.dim).map(|i| 0.0f64.clamp(lo[i], hi[i])).collect();
        // |c + t (d − c)| = r for t in [0, 1]: the larger root of a quadratic (|c| ≤ r < |d|).
        let e: Vec<f64> = (0..self.dim).map(|i| d[i] - c[i]).collect();
        let (qa, qb, qc) = (
            e.iter().map(|v| v * v).sum::<f64>(),
            2.0 * c.iter().zip(&e).map(|(a, b)| a * b).sum::<f64>(),
            c.iter().map(|v| v * v).sum::<f64>() - r * r,
        );
        let t = if qa > 0.0 { ((-qb + (qb * qb - 4.0 * qa * qc).max(0.0).sqrt()) / (2.0 * qa)).clamp(0.0, 1.0) } else { 0.0 };
        for i in 0..self.dim {
            d[i] = c[i] + t * e[i];
        }
    }

    /// The extreme points of a convex polytope containing `D(position)`, then its centre, written
    /// into `out` ([`GridBoxField::count`] points of `dim` values each).
    ///
    /// Without a ball: the `2^P` box vertices. With a ball and `P = 2`: the vertices of the ball's
    /// circumscribing polygon (the prior game's) clipped by the box (the last repeated to the
    /// fixed count), so the robust max runs over the intersection, not its bounding box, and
    /// where the box holds the whole ball the points are the prior game's; in other dimensions,
    /// the vertices of the box clipped to the ball's bounding cube (the prior's there). The
    /// centre (last) is a point of the set: the vertices' mean.
    pub fn extreme_points(&self, position: &[f64], out: &mut Vec<f64>) {
        let p = self.dim;
        let mut lo = vec![0.0; p];
        let mut hi = vec![0.0; p];
        self.bounds(position, &mut lo, &mut hi);
        out.clear();
        match self.ball {
            Some(b) if p == 2 => {
                let poly = clip_ball_polygon_by_box([lo[0], lo[1]], [hi[0], hi[1]], b.radius, b.directions);
                let k = self.count() - 1;
                debug_assert!(!poly.is_empty() && poly.len() <= k);
                let mut mean = [0.0; 2];
                for v in &poly {
                    mean[0] += v[0] / poly.len() as f64;
                    mean[1] += v[1] / poly.len() as f64;
                }
                for j in 0..k {
                    let v = poly[j.min(poly.len() - 1)];
                    out.extend_from_slice(&v);
                }
                out.extend_from_slice(&mean);
            }
            ball => {
                if let Some(b) = ball {
                    for i in 0..p {
                        // The cube [-R, R]^P contains the ball; an empty clip (box beyond the
                        // cube) collapses to the cube's face.
                        hi[i] = hi[i].min(b.radius).max(-b.radius);
                        lo[i] = lo[i].max(-b.radius).min(hi[i]);
                    }
                }
                for c in 0..(1usize << p) {
                    for i in 0..p {
                        out.push(if (c >> i) & 1 == 1 { hi[i] } else { lo[i] });
                    }
                }
                for i in 0..p {
                    out.push(0.5 * (lo[i] + hi[i]));
                }
            }
        }
    }
}

/// Norm of the point of the box `[lo, hi]` nearest the origin.
fn nearest_to_origin_norm(lo: &[f64], hi: &[f64]) -> f64 {
    lo.iter().zip(hi).map(|(l, h)| 0.0f64.clamp(*l, *h).powi(2)).sum::<f64>().sqrt()
}

/// The regular polygon with `k` sides circumscribing the ball of radius `r` (the prior game's
/// polygon, the same points as [`DisturbanceSet::extreme_points`] gives for the ball) clipped by
/// those sides of the box `[lo, hi]` that cut into the ball (Sutherland–Hodgman), as a vertex
/// list. It contains box ∩ ball, lies in the prior's polygon, and *is* the prior's polygon where
/// the box contains the ball; a box that misses the polygon gives the box's point nearest the
/// origin.
pub fn clip_ball_polygon_by_box(lo: [f64; 2], hi: [f64; 2], r: f64, k: usize) -> Vec<[f64; 2]> {
    let rr = r / (std::f64::consts::PI / k as f64).cos();
    let mut poly: Vec<[f64; 2]> = (0..k)
        .map(|j| {
            let a = std::f64::consts::TAU * j as f64 / k as f64;
            [rr * a.cos(), rr * a.sin()]
        })
        .collect();
    let mut next = Vec::with_capacity(k + 4);
    // Half-planes s · d[axis] ≤ s · bound, kept only where they cut into the ball.
    let sides = [(0, 1.0, hi[0]), (1, 1.0, hi[1]), (0, -1.0, lo[0]), (1, -1.0, lo[1])];
    for (axis, sign, bound) in sides {
        if sign * bound >= r {
            continue;
        }
        let side = |v: &[f64; 2]| sign * (v[axis] - bound);
        next.clear();
        for i in 0..poly.len() {
            let (cur, nxt) = (poly[i], poly[(i + 1) % poly.len()]);
            let (sc, sn) = (side(&cur), side(&nxt));
            if sc <= 0.0 {
                next.push(cur);
            }
            if (sc < 0.0 && sn > 0.0) || (sc > 0.0 && sn < 0.0) {
                let t = sc / (sc - sn);
                let mut v = [cur[0] + t * (nxt[0] - cur[0]), cur[1] + t * (nxt[1] - cur[1])];
                v[axis] = bound;
                next.push(v);
            }
        }
        std::mem::swap(&mut poly, &mut next);
        if poly.is_empty() {
            break;
        }
    }
    if poly.is_empty() {
        poly.push([0.0f64.clamp(lo[0], hi[0]), 0.0f64.clamp(lo[1], hi[1])]);
    }
    poly
}

/// The disturbance set `D(x)` the game is played against.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum DisturbanceSet {
    /// `|d| ≤ radius` everywhere (the paper's scalar bound).
    Ball {
        /// The bound r.
        radius: f64,
        /// Directions used for the robust max in 2-D (a circumscribed polygon).
        directions: usize,
    },
    /// A state-dependent box `D(x) = [lo(x), hi(x)]`.
    Grid(GridBoxField),
}

impl DisturbanceSet {
    /// Number of extreme points returned by [`DisturbanceSet::extreme_points`] for dimension `p`.
    pub fn count(&self, p: usize) -> usize {
        match self {
            DisturbanceSet::Ball { radius, directions } => {
                if *radius == 0.0 {
                    1
                } else if p == 2 {
                    directions + 1
                } else {
                    (1usize << p) + 1
                }
            }
            DisturbanceSet::Grid(g) => g.count(),
        }
    }

    /// The set's own bound `sup_x max_{d ∈ D(x)} |d|`: the radius of a ball, the largest
    /// corner norm of a grid of boxes (at most the prior radius of a field intersected with a
    /// ball). What is compared with the control authority and reported
    /// as the disturbance bound (unlike [`DisturbanceSet::sup_norm`], which bounds the polytope
    /// the game actually plays against).
    pub fn bound(&self) -> f64 {
        match self {
            DisturbanceSet::Ball { radius, .. } => *radius,
            DisturbanceSet::Grid(g) => g.sup_norm(),
        }
    }

    /// `sup_x max_{d ∈ D(x)} |d|` over the polytope played against (for a ball, its
    /// circumscribing polygon or box).
    pub fn sup_norm(&self, p: usize) -> f64 {
        match self {
            DisturbanceSet::Ball { radius, directions } => {
                if p == 2 {
                    radius / (std::f64::consts::PI / *directions as f64).cos()
                } else {
                    radius * (p as f64).sqrt()
                }
            }
            DisturbanceSet::Grid(g) => g.polytope_sup_norm(),
        }
    }

    /// The extreme points of a convex polytope containing `D(x)`, and its centre, written into
    /// `out` (`count(p)` points of `p` values each).
    ///
    /// For a ball in the plane the polytope is the regular polygon circumscribing it, so the
    /// branch end points of the game cover every disturbance of the ball; in other dimensions it
    /// is the bounding cube. The centre comes last.
    pub fn extreme_points(&self, position: &[f64], p: usize, out: &mut Vec<f64>) {
        out.clear();
        match self {
            DisturbanceSet::Ball { radius, directions } => {
                if *radius > 0.0 {
                    if p == 2 {
                        let k = *directions;
                        let rr = radius / (std::f64::consts::PI / k as f64).cos();
                        for j in 0..k {
                            let a = std::f64::consts::TAU * j as f64 / k as f64;
                            out.push(rr * a.cos());
                            out.push(rr * a.sin());
                        }
                    } else {
                        for c in 0..(1usize << p) {
                            for i in 0..p {
                                out.push(if (c >> i) & 1 == 1 { *radius } else { -radius });
                            }
                        }
                    }
                }
                out.extend(std::iter::repeat_n(0.0, p));
            }
            DisturbanceSet::Grid(g) => {
                debug_assert_eq!(g.dim, p);
                g.extreme_points(position, out);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_rejects_non_convex() {
        let ok = Region::new_polygon(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        assert!(ok.is_ok());
        let dart = Region::new_polygon(vec![[0.0, 0.0], [2.0, 1.0], [0.0, 2.0], [0.5, 1.0]]);
        assert!(matches!(dart, Err(Error::InvalidParameter { .. })));
    }

    #[test]
    fn inverted_box_is_an_error() {
        assert!(Region::new_box(vec![0.0, 1.0], vec![1.0, 0.5]).is_err());
        assert!(Region::new_box(vec![0.0, f64::NAN], vec![1.0, 1.0]).is_err());
    }

    #[test]
    fn ball_inputs_are_nested_and_on_the_boundary() {
        let u = ControlSet::Ball { center: vec![0.0, 0.0], radius: 2.0 };
        let mut out = [0.0; 2];
        for k in 0..32 {
            u.input(k, &mut out);
            assert!((norm(&out) - 2.0).abs() < 1e-12);
        }
        u.input(1, &mut out);
        assert!((out[0] + 2.0).abs() < 1e-12);
    }

    #[test]
    fn circumscribed_polygon_covers_the_disturbance_ball() {
        // Every direction's support value of the polygon is at least that of the ball.
        let d = DisturbanceSet::Ball { radius: 0.3, directions: 8 };
        let mut pts = Vec::new();
        d.extreme_points(&[0.0, 0.0], 2, &mut pts);
        assert_eq!(pts.len() / 2, d.count(2));
        for k in 0..360 {
            let a = (k as f64).to_radians();
            let s = pts.chunks(2).map(|q| q[0] * a.cos() + q[1] * a.sin()).fold(f64::MIN, f64::max);
            assert!(s >= 0.3 - 1e-12, "support {s} at {k} degrees");
        }
    }

    #[test]
    fn grid_field_interpolates_and_clamps() {
        let g = GridBoxField::new(
            vec![0.0, 0.0],
            vec![1.0, 1.0],
            vec![2, 2],
            vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0],
            vec![1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0],
            2,
        )
        .unwrap();
        let (mut lo, mut hi) = ([0.0; 2], [0.0; 2]);
        g.bounds(&[0.5, 0.5], &mut lo, &mut hi);
        assert!((lo[0] - 0.5).abs() < 1e-12 && (hi[0] - 1.5).abs() < 1e-12);
        g.bounds(&[5.0, -3.0], &mut lo, &mut hi);
        assert!((lo[0] - 1.0).abs() < 1e-12);
        assert!((g.sup_norm() - 8f64.sqrt()).abs() < 1e-12);
    }
}
