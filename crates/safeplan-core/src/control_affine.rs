//! Control-affine dynamics of the user's own, `ẋ = f(x) + G(x) u + E d`, given as tables: `f` and
//! `G` sampled on a regular grid over the state box and interpolated multilinearly, `E` constant.
//!
//! Why tables: the planner steps hundreds of millions of motions per solve on all cores, with no
//! interpreter to call back into; a table is evaluated once, in one batch, by the front end, and
//! then stepped natively, saved and sent across processes like the built-in models. The model
//! planned is the interpolant; the front end measures its distance to the user's functions on
//! random states and refuses a table that is too coarse.
//!
//! Every constant the planner needs is exact for the interpolant, because a multilinear
//! interpolant is a convex combination of node values: `sup |f + G u + E d|` is the largest over
//! the nodes, and its Lipschitz constant along an axis is the largest difference quotient of
//! neighbouring nodes.

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, ensure_len, Error, Result};
use crate::sets::ControlSet;

/// Most state coordinates a table may have (the planner's stack buffers hold six).
pub const MAX_TABLE_DIM: usize = 6;
/// Most grid nodes of a table.
pub const MAX_TABLE_NODES: usize = 4_000_000;

/// `ẋ = f(x) + G(x) u + E d` with `f`, `G` tabulated on a grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControlAffine {
    /// State dimension `n`.
    pub n: usize,
    /// Control dimension `m`.
    pub m: usize,
    /// Disturbance dimension `p`.
    pub p: usize,
    /// The first `position_dim` coordinates are the position (2 or 3).
    pub position_dim: usize,
    /// Lower corner of the table's box, one value per state coordinate.
    pub lower: Vec<f64>,
    /// Upper corner of the table's box.
    pub upper: Vec<f64>,
    /// Grid nodes per axis, at least 2 each.
    pub nodes: Vec<usize>,
    /// `f` at the nodes, node-major (the last axis varies fastest, NumPy's C order).
    pub f: Vec<f64>,
    /// `G` at the nodes, `n × m` row-major per node.
    pub g: Vec<f64>,
    /// `E`, row-major `n × p`; where `E` depends on the state ([`ControlAffine::e_nodes`]), its
    /// value at the box's centre.
    pub e: Vec<f64>,
    /// `E` at the nodes, `n × p` row-major per node, where it depends on the state.
    pub e_nodes: Option<Vec<f64>>,
    /// The control set.
    pub control_set: ControlSet,
    /// Which coordinates are angles (period `2π`, table box `[−π, π]`).
    pub angles: Vec<bool>,
    /// Declared bound on `|f + G u|` over the box and the controls, if any (at least the
    /// table's own, checked at construction).
    pub declared_speed: Option<f64>,
    /// Declared Lipschitz constant of `f + G u` in `x`, if any (at least the table's own).
    pub declared_lipschitz: Option<f64>,
}

impl ControlAffine {
    /// Checks the shapes and values and builds the table.
    ///
    /// # Errors
    /// Shapes that do not agree, non-finite values, a box with `lower ≥ upper`, fewer than two
    /// nodes on an axis, an angle whose box is not `[−π, π]`, or a declared constant below the
    /// table's own.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        position_dim: usize,
        lower: Vec<f64>,
        upper: Vec<f64>,
        nodes: Vec<usize>,
        f: Vec<f64>,
        g: Vec<f64>,
        m: usize,
        e: Vec<f64>,
        e_nodes: Option<Vec<f64>>,
        p: usize,
        control_set: ControlSet,
        angles: Vec<bool>,
        declared_speed: Option<f64>,
        declared_lipschitz: Option<f64>,
    ) -> Result<Self> {
        let n = lower.len();
        if !(1..=MAX_TABLE_DIM).contains(&n) {
            return Err(Error::invalid("state_lower", format!("must have 1 to {MAX_TABLE_DIM} coordinates, got {n}")));
        }
        if position_dim != 2 && position_dim != 3 || position_dim > n {
            return Err(Error::invalid("position_dim", format!("must be 2 or 3 and at most the state dimension {n}, got {position_dim}")));
        }
        ensure_len("state_upper", &upper, n)?;
        if nodes.len() != n || angles.len() != n {
            return Err(Error::dims(
                "nodes",
                format!("{n} values (one per state coordinate)"),
                format!("{} nodes, {} angle flags", nodes.len(), angles.len()),
            ));
        }
        ensure_finite("state_lower", &lower)?;
        ensure_finite("state_upper", &upper)?;
        if angles[..position_dim].iter().any(|a| *a) {
            return Err(Error::invalid("angles", "position coordinates cannot be angles"));
        }
        for i in 0..n {
            if lower[i] >= upper[i] {
                return Err(Error::invalid(
                    "state_lower",
                    format!("must be below state_upper on every axis, got {} ≥ {} on axis {i}", lower[i], upper[i]),
                ));
            }
            if nodes[i] < 2 {
                return Err(Error::invalid("nodes", format!("must be at least 2 per axis, got {} on axis {i}", nodes[i])));
            }
            let pi = std::f64::consts::PI;
            if angles[i] && ((lower[i] + pi).abs() > 1e-9 || (upper[i] - pi).abs() > 1e-9) {
                return Err(Error::invalid(
                    "angles",
                    format!("an angle's box must be [−π, π], got [{}, {}] on axis {i}", lower[i], upper[i]),
                ));
            }
        }
        let total = nodes.iter().try_fold(1usize, |acc, &k| acc.checked_mul(k)).filter(|&t| t <= MAX_TABLE_NODES);
        let Some(total) = total else {
            return Err(Error::invalid("nodes", format!("at most {MAX_TABLE_NODES} nodes in all")));
        };
        if m == 0 || m > MAX_TABLE_DIM || control_set.dim() != m {
            return Err(Error::dims("control_set", format!("{m} coordinates (the columns of G)"), format!("{}", control_set.dim())));
        }
        if p == 0 {
            return Err(Error::dims("E", format!("shape ({n}, p) with p ≥ 1"), "p = 0"));
        }
        ensure_len("f", &f, total * n)?;
        ensure_len("G", &g, total * n * m)?;
        ensure_len("E", &e, n * p)?;
        ensure_finite("f", &f)?;
        ensure_finite("G", &g)?;
        ensure_finite("E", &e)?;
        if let Some(table) = &e_nodes {
            ensure_len("E", table, total * n * p)?;
            ensure_finite("E", table)?;
        }
        let table = ControlAffine {
            n,
            m,
            p,
            position_dim,
            lower,
            upper,
            nodes,
            f,
            g,
            e,
            e_nodes,
            control_set,
            angles,
            declared_speed: None,
            declared_lipschitz: None,
        };
        let mut table = table;
        if table.e_nodes.is_some() {
            let centre: Vec<f64> = (0..n).map(|i| 0.5 * (table.lower[i] + table.upper[i])).collect();
            let mut e = vec![0.0; n * p];
            table.disturbance_matrix_at(&centre, &mut e);
            table.e = e;
        }
        for (name, declared, own) in
            [("max_speed", declared_speed, table.table_speed()), ("lipschitz", declared_lipschitz, table.table_lipschitz())]
        {
            if let Some(v) = declared {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(Error::invalid(name, format!("must be finite and ≥ 0, got {v}")));
                }
                if v < own * (1.0 - 1e-9) {
                    return Err(Error::invalid(
                        name,
                        format!("{v} is below the tabulated dynamics' own {own:.6}: the declared constant is wrong"),
                    ));
                }
            }
        }
        Ok(ControlAffine { declared_speed, declared_lipschitz, ..table })
    }

    /// Number of grid nodes.
    fn node_count(&self) -> usize {
        self.nodes.iter().product()
    }

    /// Node strides of the grid (the last axis varies fastest).
    fn strides(&self) -> [usize; MAX_TABLE_DIM] {
        let mut stride = [0usize; MAX_TABLE_DIM];
        let mut s = 1;
        for i in (0..self.n).rev() {
            stride[i] = s;
            s *= self.nodes[i];
        }
        stride
    }

    /// The corners of the grid cell of `x` (clamped to the box; angles wrapped first) with
    /// their multilinear weights, `(weight, node)` for the first `2^n` entries.
    fn corners(&self, x: &[f64]) -> [(f64, usize); 1 << MAX_TABLE_DIM] {
        let n = self.n;
        let stride = self.strides();
        let mut cell = [0usize; MAX_TABLE_DIM];
        let mut weight = [0.0f64; MAX_TABLE_DIM];
        for i in 0..n {
            let v = if self.angles[i] { crate::dynamics::wrap_angle(x[i]) } else { x[i] };
            let k = self.nodes[i];
            let t = ((v - self.lower[i]) / (self.upper[i] - self.lower[i]) * (k - 1) as f64).clamp(0.0, (k - 1) as f64);
            cell[i] = (t.floor() as usize).min(k - 2);
            weight[i] = t - cell[i] as f64;
        }
        let mut out = [(0.0, 0usize); 1 << MAX_TABLE_DIM];
        for (corner, slot) in out.iter_mut().enumerate().take(1 << n) {
            let (mut w, mut index) = (1.0, 0);
            for i in 0..n {
                let up = (corner >> i) & 1 == 1;
                w *= if up { weight[i] } else { 1.0 - weight[i] };
                index += (cell[i] + usize::from(up)) * stride[i];
            }
            *slot = (w, index);
        }
        out
    }

    /// A node-major table of `width` values per node blended over `corners`, into `out`.
    fn blend(&self, corners: &[(f64, usize)], table: &[f64], width: usize, out: &mut [f64]) {
        out[..width].fill(0.0);
        for &(w, index) in &corners[..1 << self.n] {
            if w != 0.0 {
                out[..width].iter_mut().zip(&table[index * width..(index + 1) * width]).for_each(|(a, b)| *a += w * b);
            }
        }
    }

    /// `f(x)` and `G(x)` by multilinear interpolation (clamped to the box), into `f` and `g`.
    pub fn interpolate(&self, x: &[f64], f: &mut [f64], g: &mut [f64]) {
        let corners = self.corners(x);
        self.blend(&corners, &self.f, self.n, f);
        self.blend(&corners, &self.g, self.n * self.m, g);
    }

    /// The known rate `f(x) + G(x) u`.
    pub fn known_rate(&self, x: &[f64], u: &[f64], out: &mut [f64]) {
        self.known_rate_at(&self.corners(x), u, out);
    }

    /// `f + G u` blended over the corners of a cell.
    fn known_rate_at(&self, corners: &[(f64, usize)], u: &[f64], out: &mut [f64]) {
        let (n, m) = (self.n, self.m);
        let mut g = [0.0f64; MAX_TABLE_DIM * MAX_TABLE_DIM];
        self.blend(corners, &self.f, n, out);
        self.blend(corners, &self.g, n * m, &mut g);
        for i in 0..n {
            out[i] += (0..m).map(|j| g[i * m + j] * u[j]).sum::<f64>();
        }
    }

    /// `E(x)`, row-major `n × p`, into `out`: the constant `E`, or its table interpolated.
    pub fn disturbance_matrix_at(&self, x: &[f64], out: &mut [f64]) {
        let width = self.n * self.p;
        match &self.e_nodes {
            None => out[..width].copy_from_slice(&self.e),
            Some(table) => self.blend(&self.corners(x), table, width, out),
        }
    }

    /// The full rate `f(x) + G(x) u + E(x) d` (one cell lookup for all three).
    pub fn rate(&self, x: &[f64], u: &[f64], d: &[f64], out: &mut [f64]) {
        let (n, p) = (self.n, self.p);
        let corners = self.corners(x);
        self.known_rate_at(&corners, u, out);
        let mut e_buf = [0.0f64; MAX_TABLE_DIM * MAX_TABLE_DIM];
        let e: &[f64] = match &self.e_nodes {
            Some(table) => {
                self.blend(&corners, table, n * p, &mut e_buf);
                &e_buf[..n * p]
            }
            None => &self.e,
        };
        for i in 0..n {
            out[i] += (0..p).map(|j| e[i * p + j] * d[j]).sum::<f64>();
        }
    }

    /// One step of length `tau` of the interpolant, `u` and `d` held, by the midpoint rule: its
    /// local error is of order `ℓ² M τ³` with the planner's pieces short (`ℓ τ ≤ 0.1`), and
    /// it costs half the classical Runge–Kutta scheme (measured against the built-in unicycle's
    /// exact arcs in the tests below).
    pub fn midpoint(&self, x: &[f64], u: &[f64], d: &[f64], tau: f64, out: &mut [f64]) {
        let n = self.n;
        let mut k = [0.0f64; MAX_TABLE_DIM];
        let mut y = [0.0f64; MAX_TABLE_DIM];
        self.rate(x, u, d, &mut k[..n]);
        for i in 0..n {
            y[i] = x[i] + 0.5 * tau * k[i];
        }
        self.rate(&y[..n], u, d, &mut k[..n]);
        for i in 0..n {
            out[i] = x[i] + tau * k[i];
            if self.angles[i] {
                out[i] = crate::dynamics::wrap_angle(out[i]);
            }
        }
    }

    /// Largest `|f + G u|` over the nodes and the control set, restricted to the coordinates
    /// `rows`: a bound over the whole box, since the interpolant is a convex combination of its
    /// nodes. Exact for a box of controls (the largest over its vertices); for a ball, the norm
    /// at its centre plus its radius times the Frobenius norm of `G`'s rows (above the largest
    /// singular value).
    fn node_speed(&self, rows: std::ops::Range<usize>) -> f64 {
        let (n, m) = (self.n, self.m);
        let vertices: Vec<Vec<f64>> = match &self.control_set {
            ControlSet::Box { lower, upper } => {
                (0..1usize << m).map(|c| (0..m).map(|j| if (c >> j) & 1 == 1 { upper[j] } else { lower[j] }).collect()).collect()
            }
            ControlSet::Ball { center, .. } => vec![center.clone()],
        };
        let radius = match &self.control_set {
            ControlSet::Ball { radius, .. } => *radius,
            ControlSet::Box { .. } => 0.0,
        };
        let mut best: f64 = 0.0;
        for node in 0..self.node_count() {
            let f = &self.f[node * n..(node + 1) * n];
            let g = &self.g[node * n * m..(node + 1) * n * m];
            let fro: f64 = rows.clone().flat_map(|i| g[i * m..(i + 1) * m].iter()).map(|v| v * v).sum::<f64>().sqrt();
            for u in &vertices {
                let v: f64 = rows.clone().map(|i| (f[i] + (0..m).map(|j| g[i * m + j] * u[j]).sum::<f64>()).powi(2)).sum::<f64>().sqrt();
                best = best.max(v + radius * fro);
            }
        }
        best
    }

    /// `sup |f + G u|` over the box and the controls, from the table.
    pub fn table_speed(&self) -> f64 {
        self.node_speed(0..self.n)
    }

    /// The root sum of squares over the axes of the largest difference quotient
    /// `change(node, next) / spacing` between neighbouring nodes along each axis.
    fn axis_quotients(&self, change: impl Fn(usize, usize) -> f64) -> f64 {
        let stride = self.strides();
        let mut sum = 0.0;
        for axis in 0..self.n {
            let spacing = (self.upper[axis] - self.lower[axis]) / (self.nodes[axis] - 1) as f64;
            let mut worst: f64 = 0.0;
            for node in 0..self.node_count() {
                if (node / stride[axis]) % self.nodes[axis] == self.nodes[axis] - 1 {
                    continue;
                }
                worst = worst.max(change(node, node + stride[axis]) / spacing);
            }
            sum += worst * worst;
        }
        sum.sqrt()
    }

    /// Lipschitz constant of `f + G u` in `x` over the box and the controls, from the table:
    /// the root sum of squares of the axes' largest difference quotients.
    pub fn table_lipschitz(&self) -> f64 {
        let (n, m) = (self.n, self.m);
        let umax = self.control_set.max_norm();
        self.axis_quotients(|node, next| {
            let df: f64 = (0..n).map(|i| (self.f[next * n + i] - self.f[node * n + i]).powi(2)).sum::<f64>().sqrt();
            let dg: f64 = (0..n * m).map(|k| (self.g[next * n * m + k] - self.g[node * n * m + k]).powi(2)).sum::<f64>().sqrt();
            df + dg * umax
        })
    }

    /// `sup ‖E(x)‖` (Frobenius) of the rows `rows` over the box: the largest over the nodes.
    fn e_norm(&self, rows: std::ops::Range<usize>) -> f64 {
        let p = self.p;
        let width = self.n * p;
        let norm_of = |e: &[f64]| rows.clone().flat_map(|i| e[i * p..(i + 1) * p].iter()).map(|v| v * v).sum::<f64>().sqrt();
        match &self.e_nodes {
            None => norm_of(&self.e),
            Some(table) => table.chunks_exact(width).map(norm_of).fold(0.0, f64::max),
        }
    }

    /// Lipschitz constant of `E(x)` in `x` (Frobenius), from its table: 0 for a constant `E`.
    pub fn e_lipschitz(&self) -> f64 {
        let Some(table) = &self.e_nodes else {
            return 0.0;
        };
        let width = self.n * self.p;
        self.axis_quotients(|node, next| {
            (0..width).map(|k| (table[next * width + k] - table[node * width + k]).powi(2)).sum::<f64>().sqrt()
        })
    }

    /// `sup |f + G u + E d|` over the box, the controls and `|d| ≤ disturbance_sup` (the
    /// declared speed if larger).
    pub fn speed_bound(&self, disturbance_sup: f64) -> f64 {
        let own = self.declared_speed.unwrap_or(0.0).max(self.table_speed());
        own + self.e_norm(0..self.n) * disturbance_sup
    }

    /// `sup` of the position's speed over the box, the controls and `|d| ≤ disturbance_sup`.
    pub fn position_speed_bound(&self, disturbance_sup: f64) -> f64 {
        let pd = self.position_dim;
        self.node_speed(0..pd) + self.e_norm(0..pd) * disturbance_sup
    }

    /// The position's speed under full control without disturbance (the time scale of the
    /// planner's step).
    pub fn nominal_speed(&self) -> f64 {
        self.node_speed(0..self.position_dim)
    }

    /// The Lipschitz constant used by the planner (the declared one if larger).
    pub fn lipschitz(&self) -> f64 {
        self.declared_lipschitz.unwrap_or(0.0).max(self.table_lipschitz())
    }

    /// Metric weights: positions 1, another coordinate the ratio of the position's speed to
    /// that coordinate's largest rate under full control (as for the built-in models), 1 for a
    /// coordinate that never moves.
    pub fn metric_weights(&self) -> Vec<f64> {
        let position = self.nominal_speed();
        (0..self.n)
            .map(|i| {
                if i < self.position_dim {
                    return 1.0;
                }
                let rate = self.node_speed(i..i + 1);
                if rate > 0.0 && position > 0.0 {
                    position / rate
                } else {
                    1.0
                }
            })
            .collect()
    }

    /// Pieces of a step of length `h`: a piece bends by at most `ℓ M τ² / 8` from its chord;
    /// about a tenth of `1/ℓ` per piece keeps that small.
    pub fn substeps(&self, h: f64) -> usize {
        ((self.lipschitz() * h / 0.1).ceil() as usize).clamp(2, crate::dynamics::MAX_SUBSTEPS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unicycle `(v cos θ, v sin θ, ω)` on a table with `k` nodes along θ.
    fn unicycle_table(k: usize) -> ControlAffine {
        let pi = std::f64::consts::PI;
        let nodes = vec![2, 2, k];
        let mut f = Vec::new();
        let mut g = Vec::new();
        for _ in 0..2 {
            for _ in 0..2 {
                for t in 0..k {
                    let th = -pi + 2.0 * pi * t as f64 / (k - 1) as f64;
                    f.extend([th.cos(), th.sin(), 0.0]);
                    g.extend([0.0, 0.0, 1.0]);
                }
            }
        }
        let e = vec![1.0, 0.0, 0.0, 1.0, 0.0, 0.0];
        let control = ControlSet::Box { lower: vec![-2.0], upper: vec![2.0] };
        ControlAffine::new(
            2,
            vec![0.0, 0.0, -pi],
            vec![1.0, 1.0, pi],
            nodes,
            f,
            g,
            1,
            e,
            None,
            2,
            control,
            vec![false, false, true],
            None,
            None,
        )
        .unwrap()
    }

    #[test]
    fn interpolation_is_exact_at_nodes_and_close_between() {
        let t = unicycle_table(129);
        let (mut f, mut g) = ([0.0; 3], [0.0; 3]);
        for th in [-3.0, -1.0, 0.3, 2.9, 3.1] {
            t.interpolate(&[0.4, 0.7, th], &mut f, &mut g);
            let h = 2.0 * std::f64::consts::PI / 128.0;
            assert!((f[0] - f64::cos(th)).abs() <= h * h / 8.0 + 1e-12, "θ = {th}");
            assert!((f[1] - f64::sin(th)).abs() <= h * h / 8.0 + 1e-12);
            assert_eq!(g, [0.0, 0.0, 1.0]);
        }
        // An angle outside [−π, π) is wrapped first.
        let mut f2 = [0.0; 3];
        t.interpolate(&[0.4, 0.7, 0.3 + std::f64::consts::TAU], &mut f2, &mut g);
        t.interpolate(&[0.4, 0.7, 0.3], &mut f, &mut g);
        assert!((f[0] - f2[0]).abs() < 1e-12);
    }

    #[test]
    fn constants_are_those_of_the_interpolant() {
        let t = unicycle_table(65);
        assert!((t.table_speed() - 5f64.sqrt()).abs() < 1e-9, "{}", t.table_speed());
        assert!((t.nominal_speed() - 1.0).abs() < 1e-9);
        // |d/dθ (cos, sin)| ≤ 1: the difference quotients of the nodes stay just below it.
        let l = t.table_lipschitz();
        assert!(l <= 1.0 + 1e-12 && l > 0.99, "{l}");
        let w = t.metric_weights();
        assert!((w[2] - 0.5).abs() < 1e-9, "{w:?}");
    }

    #[test]
    fn a_declared_constant_below_the_tables_is_an_error() {
        let t = unicycle_table(33);
        let rebuild = |speed, lip| {
            ControlAffine::new(
                2,
                t.lower.clone(),
                t.upper.clone(),
                t.nodes.clone(),
                t.f.clone(),
                t.g.clone(),
                1,
                t.e.clone(),
                None,
                2,
                t.control_set.clone(),
                t.angles.clone(),
                speed,
                lip,
            )
        };
        assert!(rebuild(Some(1.0), None).unwrap_err().to_string().contains("max_speed"));
        assert!(rebuild(None, Some(0.5)).unwrap_err().to_string().contains("lipschitz"));
        let ok = rebuild(Some(3.0), Some(2.0)).unwrap();
        assert_eq!(ok.speed_bound(0.0), 3.0);
        assert_eq!(ok.lipschitz(), 2.0);
    }

    #[test]
    fn a_step_follows_the_arc_of_the_built_in_unicycle() {
        let t = unicycle_table(257);
        let (x, u, d) = ([0.5, 0.5, 0.3], [1.5], [0.05, -0.02]);
        let h = 0.2;
        let pieces = 8;
        let mut cur = x.to_vec();
        let mut next = vec![0.0; 3];
        for _ in 0..pieces {
            t.midpoint(&cur, &u, &d, h / pieces as f64, &mut next);
            std::mem::swap(&mut cur, &mut next);
        }
        let builtin = crate::dynamics::Dynamics::unicycle(1.0, 2.0).unwrap().stepper(h);
        let mut path = Vec::new();
        builtin.step(&x, &u, &d, &mut path);
        let end = &path[path.len() - 3..];
        for i in 0..3 {
            assert!((cur[i] - end[i]).abs() < 2e-4, "{cur:?} against {end:?}");
        }
    }
}
