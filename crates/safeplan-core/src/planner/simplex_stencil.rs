//! Barycentric stencils in any dimension: the simplex of a point's nearest samples that contains
//! it, found as the Delaunay simplex of those samples by a small linear program.
//!
//! Among the convex combinations `Σ w_j y_j = p` (`w ≥ 0`, `Σ w_j = 1`) of the candidates `y_j`,
//! the one minimising `Σ w_j |y_j − p|²` is supported on the Delaunay simplex of the candidates
//! that contains `p` (the lifting of the points to the paraboloid `|y|²`: the lower hull's facet
//! above `p`). So the optimum of this linear program is a simplex stencil, exact for functions
//! linear in the state, the same triangle a 2-D Delaunay triangulation gives whenever its vertices
//! are among the candidates. The program has `d + 1` equality rows and one column per candidate;
//! it is solved by the two-phase simplex method on a dense tableau with Bland's rule (the
//! right-hand side is zero in `d` of the rows, so pivots are degenerate and the rule is what
//! guarantees termination). Hand-written because it runs once per branch of the game, millions of
//! times an epoch, on a few dozen columns, with no allocation; a general LP library costs more in
//! set-up than the solve.

/// Pivot tolerance on the tableau (entries are scaled to the unit ball).
const EPS: f64 = 1e-10;
/// Pivots after which a program is abandoned (Bland's rule terminates well before).
const MAX_PIVOTS: usize = 500;

/// Reusable buffers of the linear program.
#[derive(Default, Debug, Clone)]
pub struct SimplexStencil {
    tableau: Vec<f64>,
    basis: Vec<usize>,
    cost: Vec<f64>,
    reduced: Vec<f64>,
}

impl SimplexStencil {
    /// The stencil of the origin among `k` candidates given relative to it (`rel`, row-major
    /// `k × d`: `y_j − p`): `(candidate, weight)` pairs with positive weights summing to one
    /// written to `out`, at most `d + 1` of them. False when the origin is outside the
    /// candidates' convex hull, or the candidates do not span `d` dimensions around it.
    pub fn solve(&mut self, rel: &[f64], d: usize, out: &mut Vec<(usize, f64)>) -> bool {
        out.clear();
        let k = rel.len() / d;
        if k == 0 {
            return false;
        }
        let scale = rel.chunks_exact(d).map(|y| y.iter().map(|v| v * v).sum::<f64>()).fold(0.0, f64::max).sqrt();
        if scale == 0.0 {
            return false;
        }
        if let Some(j) = rel.chunks_exact(d).position(|y| y.iter().all(|&v| v.abs() <= EPS * scale)) {
            // The point is a candidate.
            out.push((j, 1.0));
            return true;
        }
        let m = d + 1;
        let cols = k + m;
        let width = cols + 1;
        self.tableau.clear();
        self.tableau.resize(m * width, 0.0);
        for i in 0..m {
            let row = &mut self.tableau[i * width..(i + 1) * width];
            for j in 0..k {
                row[j] = if i < d { rel[j * d + i] / scale } else { 1.0 };
            }
            row[k + i] = 1.0;
            row[cols] = if i < d { 0.0 } else { 1.0 };
        }
        self.basis.clear();
        self.basis.extend(k..k + m);
        // Phase 1: minimise the artificial variables.
        self.cost.clear();
        self.cost.resize(cols, 0.0);
        self.cost[k..].iter_mut().for_each(|c| *c = 1.0);
        if !self.optimise(m, cols, cols) {
            return false;
        }
        let infeasibility: f64 = (0..m).filter(|&i| self.basis[i] >= k).map(|i| self.tableau[i * width + cols]).sum();
        if infeasibility > 1e-9 {
            return false;
        }
        // Artificials left in the basis at level zero: pivot them out, or the rows are dependent
        // (the candidates are flat around the point).
        for i in 0..m {
            if self.basis[i] >= k {
                match (0..k).find(|&j| self.tableau[i * width + j].abs() > 1e-7) {
                    Some(j) => self.pivot(i, j, m, width),
                    None => return false,
                }
            }
        }
        // Phase 2: the lifted cost, artificials barred.
        for j in 0..k {
            self.cost[j] = rel[j * d..(j + 1) * d].iter().map(|v| (v / scale) * (v / scale)).sum();
        }
        if !self.optimise(m, cols, k) {
            return false;
        }
        let mut total = 0.0;
        for i in 0..m {
            let w = self.tableau[i * width + cols];
            if w > EPS {
                out.push((self.basis[i], w));
                total += w;
            }
        }
        if out.is_empty() {
            return false;
        }
        out.iter_mut().for_each(|c| c.1 /= total);
        out.sort_unstable_by_key(|c| c.0);
        true
    }

    /// Simplex iterations with Bland's rule over the columns `0..enter_limit`; false if the
    /// pivot budget runs out.
    fn optimise(&mut self, m: usize, cols: usize, enter_limit: usize) -> bool {
        let width = cols + 1;
        for _ in 0..MAX_PIVOTS {
            // Reduced costs r_j = c_j − c_Bᵀ B⁻¹ a_j (the tableau holds B⁻¹ A).
            self.reduced.clear();
            self.reduced.extend_from_slice(&self.cost[..enter_limit]);
            for i in 0..m {
                let cb = self.cost[self.basis[i]];
                if cb != 0.0 {
                    let row = &self.tableau[i * width..i * width + enter_limit];
                    self.reduced.iter_mut().zip(row).for_each(|(r, a)| *r -= cb * a);
                }
            }
            let Some(enter) = (0..enter_limit).find(|&j| self.reduced[j] < -EPS && !self.basis.contains(&j)) else {
                return true;
            };
            // Ratio test; ties by the smallest basic index (Bland).
            let mut leave: Option<(usize, f64)> = None;
            for i in 0..m {
                let a = self.tableau[i * width + enter];
                if a > EPS {
                    let ratio = self.tableau[i * width + cols] / a;
                    leave = match leave {
                        Some((l, best)) if ratio > best + 1e-12 || (ratio >= best - 1e-12 && self.basis[i] > self.basis[l]) => {
                            Some((l, best))
                        }
                        _ => Some((i, ratio)),
                    };
                }
            }
            match leave {
                // Unbounded cannot happen (the weights are bounded by Σ w = 1).
                None => return false,
                Some((i, _)) => self.pivot(i, enter, m, width),
            }
        }
        false
    }

    fn pivot(&mut self, row: usize, col: usize, m: usize, width: usize) {
        let p = self.tableau[row * width + col];
        self.tableau[row * width..(row + 1) * width].iter_mut().for_each(|v| *v /= p);
        for i in 0..m {
            if i != row {
                let f = self.tableau[i * width + col];
                if f != 0.0 {
                    for j in 0..width {
                        let v = self.tableau[row * width + j];
                        self.tableau[i * width + j] -= f * v;
                    }
                }
            }
        }
        self.basis[row] = col;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::interpolation::Stencils;

    fn lcg(s: &mut u64) -> f64 {
        *s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*s >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The `k` nearest of `pts` to `p` (brute force), relative to `p`.
    fn nearest(pts: &[f64], d: usize, p: &[f64], k: usize) -> (Vec<usize>, Vec<f64>) {
        let mut idx: Vec<usize> = (0..pts.len() / d).collect();
        let dist = |i: usize| (0..d).map(|a| (pts[i * d + a] - p[a]).powi(2)).sum::<f64>();
        idx.sort_by(|&a, &b| dist(a).total_cmp(&dist(b)));
        idx.truncate(k);
        let rel = idx.iter().flat_map(|&i| (0..d).map(move |a| pts[i * d + a] - p[a])).collect();
        (idx, rel)
    }

    #[test]
    fn stencils_contain_the_point_and_reproduce_linear_functions() {
        let mut s = 11u64;
        let mut lp = SimplexStencil::default();
        let mut out = Vec::new();
        for d in [2usize, 3, 4] {
            let pts: Vec<f64> = (0..3000 * d).map(|_| lcg(&mut s)).collect();
            let coef: Vec<f64> = (0..=d).map(|a| 0.5 - a as f64 * 0.7).collect();
            let f = |x: &[f64]| coef[d] + (0..d).map(|a| coef[a] * x[a]).sum::<f64>();
            let mut found = 0;
            for _ in 0..200 {
                let p: Vec<f64> = (0..d).map(|_| 0.2 + 0.6 * lcg(&mut s)).collect();
                let (idx, rel) = nearest(&pts, d, &p, 8 * d);
                if !lp.solve(&rel, d, &mut out) {
                    continue;
                }
                found += 1;
                assert!(out.len() <= d + 1);
                assert!(out.iter().all(|c| c.1 > 0.0 && c.1 <= 1.0 + 1e-12));
                assert!((out.iter().map(|c| c.1).sum::<f64>() - 1.0).abs() < 1e-12);
                let v: f64 = out.iter().map(|&(j, w)| w * f(&pts[idx[j] * d..(idx[j] + 1) * d])).sum();
                assert!((v - f(&p)).abs() < 1e-9, "d = {d}: {v} vs {}", f(&p));
            }
            // Interior points of a dense set lie in the hull of their 8 d nearest.
            assert!(found >= 198, "d = {d}: {found} of 200");
        }
    }

    #[test]
    fn in_2d_the_stencil_is_the_delaunay_triangle() {
        let mut s = 5u64;
        let pts: Vec<f64> = (0..4000).map(|_| lcg(&mut s)).collect();
        let delaunay = Stencils::new(&pts).unwrap();
        let mut lp = SimplexStencil::default();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let (mut same, mut compared) = (0, 0);
        for _ in 0..300 {
            let p = [0.1 + 0.8 * lcg(&mut s), 0.1 + 0.8 * lcg(&mut s)];
            assert!(delaunay.stencil(&p, &mut a));
            let (idx, rel) = nearest(&pts, 2, &p, 16);
            assert!(lp.solve(&rel, 2, &mut b));
            let mut from_lp: Vec<(u32, f64)> = b.iter().map(|&(j, w)| (idx[j] as u32, w)).collect();
            from_lp.sort_by_key(|c| c.0);
            a.sort_by_key(|c| c.0);
            if !a.iter().all(|c| idx.contains(&(c.0 as usize))) {
                // A Delaunay vertex beyond the 16 nearest: the LP's simplex is another one
                // (checked to have a larger lifted cost when this test was written).
                continue;
            }
            compared += 1;
            if a.len() == from_lp.len() && a.iter().zip(&from_lp).all(|(x, y)| x.0 == y.0 && (x.1 - y.1).abs() < 1e-9) {
                same += 1;
            }
        }
        // Measured 296 of 300 with all three vertices among the 16 nearest.
        assert!(compared >= 290, "{compared}");
        assert_eq!(same, compared);
    }

    #[test]
    fn outside_the_hull_or_flat_candidates_give_no_stencil() {
        let mut lp = SimplexStencil::default();
        let mut out = Vec::new();
        // All candidates on one side of the point.
        assert!(!lp.solve(&[1.0, 0.0, 1.0, 1.0, 2.0, -1.0], 2, &mut out));
        // Candidates on a line through the point: the point is a combination, but not of a
        // simplex spanning the plane.
        assert!(!lp.solve(&[-1.0, 0.0, 1.0, 0.0, 2.0, 0.0], 2, &mut out));
        // The point is a candidate.
        assert!(lp.solve(&[1.0, 0.0, 0.0, 0.0, -1.0, 0.5], 2, &mut out));
        assert_eq!(out, vec![(1, 1.0)]);
    }
}
