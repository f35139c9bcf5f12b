//! Nyström acceleration of the interval variance at many query points.
//!
//! The variance of the interval centre needs the weights `l(x) = P k(x) + η/c` (and, for the
//! corrected centre, `w(x) = P̃(k̃(x) + l(x)/γ̃) + η̃/c̃`): one `n × n` by `n × m` product per
//! kernel, `4 n² m` flops in all, five times a whole fixed-hyper-parameter fit at `m = n`.
//!
//! Wide kernels have a small numerical rank `r` on the training inputs (`r ≈ 65` at `σ = 1.15`
//! on the unit square). A pivoted Cholesky factorisation `Ω ≈ F Fᵀ`, stopped once every residual
//! diagonal entry is below [`PIVOT_TOL`], gives `k(x) = F g(x) + ρ(x)` with `g(x) = F_J⁻¹ k_J(x)`
//! from the `r` pivots `J`. Then `l(x) = (P F) g(x) + η/c + P ρ(x)` and
//! `w(x) = P̃ [F̃ | PF/γ̃] [g̃; g] + (P̃η/(cγ̃) + η̃/c̃) + P̃ρ̃ + P̃Pρ/γ̃`. The remainders are checked
//! after the fact, per query, from the exact kernel columns (which the predictions need anyway):
//! `‖P ρ‖₂ ≤ γ ‖ρ‖₂` and `‖P̃/γ̃‖₂ ≤ 1`, and the weights have a 2-norm of at least `1/√n` (they
//! sum to one), so a chunk of queries takes the fast weights only if
//! `√n (γ ‖ρ‖₂ + γ̃ ‖ρ̃‖₂) ≤` [`MAX_RELATIVE_ERROR`] at each of them; otherwise (far from the data,
//! large `γ`) the exact products. The cost is `2 n² r` once per call and `6 n r` per query and
//! kernel, instead of `2 n²`. Predictions and bias never use it (they are exact and cheap).

use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Mat, MatRef};

use super::fit::{Lssvm, Unpacked};
use super::kernel::{self, KernelKind};

/// Residual diagonal at which the pivoted Cholesky factorisation stops (the kernels are 1 on
/// the diagonal; round-off in the residual is about `r · 1e-16`).
const PIVOT_TOL: f64 = 1e-13;
/// Largest accepted bound on the relative error of the weights.
const MAX_RELATIVE_ERROR: f64 = 1e-6;

/// A pivoted Cholesky factorisation `Ω ≈ F Fᵀ` of a kernel matrix on the training inputs.
pub(crate) struct Nystrom {
    kind: KernelKind,
    sigma2: f64,
    /// The pivots `J`, in order.
    pivots: Vec<usize>,
    /// `F`, `n × r`.
    f: Mat<f64>,
    /// `F_J`, the rows of `F` at the pivots: `r × r`, lower triangular.
    fj: Mat<f64>,
}

impl Nystrom {
    /// Factorises `Ω` of `kind` at `σ²` on the row-major `n × p` inputs `x`; `None` when the
    /// residual is still above [`PIVOT_TOL`] after `max_rank` pivots.
    pub fn new(x: &[f64], n: usize, p: usize, kind: KernelKind, sigma2: f64, max_rank: usize) -> Option<Nystrom> {
        let max_rank = max_rank.min(n);
        let mut diag = vec![kind.eval_sq(0.0, sigma2, p); n];
        let mut f = Mat::<f64>::zeros(n, max_rank);
        let mut pivots = Vec::new();
        loop {
            let (best, &d) = diag.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
            if d <= PIVOT_TOL {
                break;
            }
            let j = pivots.len();
            if j == max_rank || !d.is_finite() {
                return None;
            }
            let xb = &x[best * p..(best + 1) * p];
            let mut col: Vec<f64> = (0..n).map(|i| kind.eval_sq(kernel::sq_dist(&x[i * p..(i + 1) * p], xb), sigma2, p)).collect();
            if j > 0 {
                let fb: Vec<f64> = (0..j).map(|t| f[(best, t)]).collect();
                let upd = f.as_ref().subcols(0, j) * faer::ColRef::from_slice(&fb);
                for (c, u) in col.iter_mut().zip(upd.iter()) {
                    *c -= u;
                }
            }
            let s = d.sqrt();
            for (i, c) in col.iter().enumerate() {
                f[(i, j)] = c / s;
            }
            // The residual at earlier pivots is zero: keep F_J exactly triangular.
            for &q in &pivots {
                f[(q, j)] = 0.0;
            }
            f[(best, j)] = s;
            for (i, di) in diag.iter_mut().enumerate() {
                *di -= f[(i, j)] * f[(i, j)];
            }
            diag[best] = 0.0;
            pivots.push(best);
        }
        let r = pivots.len();
        let f = f.subcols(0, r).to_owned();
        let fj = Mat::from_fn(r, r, |a, b| f[(pivots[a], b)]);
        Some(Nystrom { kind, sigma2, pivots, f, fj })
    }

    /// Rank `r`.
    pub fn rank(&self) -> usize {
        self.pivots.len()
    }

    /// `g(x) = F_J⁻¹ k_J(x)` at the row-major `m × p` queries (`r × m`), and the 2-norm of each
    /// query's remainder `k(x) − F g(x)`, from the exact kernel columns `kq` (`n × m`).
    pub fn features(&self, x: &[f64], p: usize, xq: &[f64], m: usize, kq: MatRef<'_, f64>) -> (Mat<f64>, Vec<f64>) {
        let pivots: Vec<f64> = self.pivots.iter().flat_map(|&i| x[i * p..(i + 1) * p].iter().copied()).collect();
        let mut g = kernel::cross_gram(&pivots, self.rank(), xq, m, p, self.kind, self.sigma2);
        solve_lower_triangular_in_place(self.fj.as_ref(), g.as_mut(), faer::get_global_parallelism());
        let fg = &self.f * &g;
        let err = (0..m).map(|j| (0..kq.nrows()).map(|i| (kq[(i, j)] - fg[(i, j)]).powi(2)).sum::<f64>().sqrt()).collect();
        (g, err)
    }
}

/// The weights `w(x) = C [g̃(x); g(x)] + w₀` of the interval centre's variance.
pub(crate) struct LowRank {
    /// The main kernel's factorisation.
    main: Nystrom,
    /// The pilot kernel's factorisation (corrected centre only).
    pilot: Option<Nystrom>,
    /// `C`, `n × (r̃ + r)` (`n × r` without the pilot).
    coef: Mat<f64>,
    /// `w₀`, length `n`.
    offset: Vec<f64>,
    /// `(γ, γ̃)`: the error amplifications of the two remainders.
    gammas: (f64, f64),
}

impl LowRank {
    /// Prepares the fast weights of `main` (its smoother unpacked in `pm`; and of the corrected
    /// centre with `pilot` and its unpacked factor) for `m` queries; `None` when the fast path
    /// would not pay or could not meet [`MAX_RELATIVE_ERROR`].
    pub fn new(main: &Lssvm, pm: &Unpacked<'_>, pilot: Option<(&Lssvm, &Unpacked<'_>)>, x: &[f64], p: usize, m: usize) -> Option<LowRank> {
        let n = main.n;
        // The set-up costs 2n²r per kernel, the exact products 2n²m.
        let max_rank = (n / 4).min(m / 4);
        // Even a remainder at the pivot tolerance would fail the check of `weights`.
        let gamma = pilot.map_or(main.gamma, |(q, _)| q.gamma.max(main.gamma));
        if max_rank < 8 || gamma * n as f64 * PIVOT_TOL > MAX_RELATIVE_ERROR {
            return None;
        }
        // The pilot's fourth-order kernel has the larger rank: when it fails, the main kernel's
        // factorisation and its n²r product are not spent.
        let np = match pilot {
            Some((q, _)) => Some(Nystrom::new(x, n, p, q.kernel, q.sigma2, max_rank)?),
            None => None,
        };
        let nm = Nystrom::new(x, n, p, main.kernel, main.sigma2, max_rank)?;
        let s = pm.smoother();
        let a = pm.apply(nm.f.as_ref());
        let (Some((pilot, pu)), Some(np)) = (pilot, np) else {
            return Some(LowRank { main: nm, pilot: None, coef: a, offset: s.eta_over_c.clone(), gammas: (main.gamma, 0.0) });
        };
        let sp = pu.smoother();
        let (rp, r) = (np.rank(), nm.rank());
        // P̃ [F̃ | PF/γ̃ | η/(cγ̃)], then w₀ = P̃η/(cγ̃) + η̃/c̃.
        let ig = 1.0 / pilot.gamma;
        let rhs = Mat::from_fn(n, rp + r + 1, |i, j| {
            if j < rp {
                np.f[(i, j)]
            } else if j < rp + r {
                a[(i, j - rp)] * ig
            } else {
                s.eta_over_c[i] * ig
            }
        });
        drop(a);
        let prod = pu.apply(rhs.as_ref());
        let coef = prod.subcols(0, rp + r).to_owned();
        let offset = (0..n).map(|i| prod[(i, rp + r)] + sp.eta_over_c[i]).collect();
        Some(LowRank { main: nm, pilot: Some(np), coef, offset, gammas: (main.gamma, pilot.gamma) })
    }

    /// The weights at the queries (`n × m`, column `j` is `w(xq_j)`) from the exact kernel
    /// columns `kq` (main) and `kp` (pilot), or `None` when a query's remainder is too large
    /// (then the exact products must be used).
    pub fn weights(&self, x: &[f64], p: usize, xq: &[f64], kq: MatRef<'_, f64>, kp: MatRef<'_, f64>) -> Option<Mat<f64>> {
        let m = kq.ncols();
        let scale = (kq.nrows() as f64).sqrt();
        let (g, err) = self.main.features(x, p, xq, m, kq);
        let mut bound: Vec<f64> = err.iter().map(|e| scale * self.gammas.0 * e).collect();
        let feats = match &self.pilot {
            None => g,
            Some(np) => {
                let (gp, errp) = np.features(x, p, xq, m, kp);
                for (b, e) in bound.iter_mut().zip(&errp) {
                    *b += scale * self.gammas.1 * e;
                }
                let rp = np.rank();
                Mat::from_fn(rp + g.nrows(), m, |i, j| if i < rp { gp[(i, j)] } else { g[(i - rp, j)] })
            }
        };
        if !bound.iter().all(|&b| b <= MAX_RELATIVE_ERROR) {
            return None;
        }
        let mut w = &self.coef * &feats;
        super::smoother::add_columnwise(&mut w, &self.offset);
        Some(w)
    }
}
