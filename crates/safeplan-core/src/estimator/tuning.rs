//! Hyper-parameter choice by closed-form leave-one-out (LOO).
//!
//! For the LS-SVM the LOO residual is `r_i = α_i / P_ii` with `P` the top-left block of the
//! inverse of the bordered KKT matrix. Writing `P = Q (QᵀΩQ + I/γ)⁻¹ Qᵀ` with `Q` an orthonormal
//! basis of `1⊥` (a Householder reflector) and `QᵀΩQ = VΛVᵀ`, every `γ` costs `O(n²)` once the
//! eigendecomposition for a bandwidth is known, with no cancellation at large `γ`:
//! `P_ii = Σ_k W_ik² / (λ_k + 1/γ)`, `α = W (Λ + I/γ)⁻¹ WᵀY`, `W = QV`.
//!
//! Search: for each `σ²` on a coarse log grid (half a decade apart) the best `γ` on a fine log grid
//! (a quarter decade) is refined by golden-section search; the profile over `σ²` is then refined
//! by a pattern search around its best grid point (two candidates a round, halving the step).
//! The grid and each round's candidates are evaluated in parallel.

use faer::{Mat, MatRef, Side};
use rayon::prelude::*;

use super::kernel::{self, KernelKind};
use crate::error::{Error, Result};

/// Spacing of the `log10 σ²` grid.
const SIGMA2_STEP: f64 = 0.5;
/// Spacing of the `log10 γ` grid.
const GAMMA_STEP: f64 = 0.25;
/// Rounds of the pattern search on `log10 σ²`: candidates at `±0.25, ±0.125, …` decades around
/// the best so far (≈ 0.016 decade at the end), two per round, evaluated in parallel.
const SIGMA2_ROUNDS: usize = 5;
/// Golden-section iterations on `log10 γ` (bracket half a decade → ≈ 0.002 decade).
const GAMMA_ITERS: usize = 12;
/// Inverse golden ratio.
const INV_PHI: f64 = 0.618_033_988_749_894_9;

/// How LOO residuals are scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Cost {
    /// Mean squared LOO residual (the regression fits and the pilot).
    Mse,
    /// Mean absolute LOO residual (the variance model: squared residuals are heavy-tailed, as
    /// in LS-SVMlab's `varest`).
    Mae,
}

/// One search axis, in `log10` units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Axis {
    /// The value is given.
    Fixed(f64),
    /// Search `[lo, hi]`.
    Range(f64, f64),
}

/// The data the hyper-parameters are tuned on.
pub(crate) struct Target<'a> {
    /// Column-major `n × k`.
    pub y: &'a [f64],
    /// Number of columns.
    pub k: usize,
    /// Weight of each column's cost (0 leaves a column out of the score).
    pub weights: Vec<f64>,
    /// The score.
    pub cost: Cost,
}

/// The chosen hyper-parameters and their LOO score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Choice {
    /// Regularisation `γ`.
    pub gamma: f64,
    /// Squared bandwidth `σ²`.
    pub sigma2: f64,
    /// Weighted LOO score (NaN when nothing was searched).
    pub score: f64,
}

/// The spectral form of one bandwidth: `W` (`n × (n − 1)`), `W∘W`, `λ ≥ 0`, and `WᵀY`.
pub(crate) struct Spectral {
    w: Mat<f64>,
    w2: Mat<f64>,
    lambda: Vec<f64>,
    wty: Mat<f64>,
}

impl Spectral {
    /// Decomposes `QᵀΩQ` for one kernel and bandwidth.
    ///
    /// # Errors
    /// [`Error::Singular`] if the eigensolver does not converge.
    pub fn new(d2: &[f64], n: usize, dim: usize, kernel: KernelKind, sigma2: f64, y: MatRef<'_, f64>) -> Result<Spectral> {
        debug_assert!(n >= 2);
        let omega = kernel::gram(d2, n, kernel, sigma2, dim, 0.0);
        // Householder reflector H = I − τ v vᵀ mapping e₀ to 1/√n; its columns 1.. span 1⊥.
        let rn = 1.0 / (n as f64).sqrt();
        let v: Vec<f64> = (0..n).map(|i| if i == 0 { 1.0 - rn } else { -rn }).collect();
        let tau = 2.0 / (2.0 - 2.0 * rn);
        let ov: Vec<f64> = (0..n).map(|i| (0..n).map(|j| omega[(i, j)] * v[j]).sum()).collect();
        let vov: f64 = v.iter().zip(&ov).map(|(a, b)| a * b).sum();
        // (HΩH)_ij = Ω_ij − τ(v_i (Ωv)_j + (Ωv)_i v_j) + τ² (vᵀΩv) v_i v_j, rows/columns 1..n.
        let a = Mat::from_fn(n - 1, n - 1, |i, j| {
            let (i, j) = (i + 1, j + 1);
            omega[(i, j)] - tau * (v[i] * ov[j] + ov[i] * v[j]) + tau * tau * vov * v[i] * v[j]
        });
        drop(omega);
        let evd = a.self_adjoint_eigen(Side::Lower).map_err(|_| {
            Error::Singular(format!("the eigendecomposition of the {kernel:?} kernel matrix (σ = {:e}) did not converge", sigma2.sqrt()))
        })?;
        let vm = evd.U();
        let lambda: Vec<f64> = (0..n - 1).map(|k| evd.S()[k].max(0.0)).collect();
        // W = H[:, 1..] V = [0; V] − τ v (v[1..]ᵀ V).
        let s: Vec<f64> = (0..n - 1).map(|k| (0..n - 1).map(|i| v[i + 1] * vm[(i, k)]).sum()).collect();
        let w = Mat::from_fn(n, n - 1, |i, k| {
            let top = if i == 0 { 0.0 } else { vm[(i - 1, k)] };
            top - tau * v[i] * s[k]
        });
        let w2 = Mat::from_fn(n, n - 1, |i, k| w[(i, k)] * w[(i, k)]);
        let wty = w.transpose() * y;
        Ok(Spectral { w, w2, lambda, wty })
    }

    /// LOO residuals `α_i / P_ii` at regularisation `γ` (`n × k`).
    #[cfg(test)]
    pub fn loo(&self, gamma: f64) -> Mat<f64> {
        let cols: Vec<usize> = (0..self.wty.ncols()).collect();
        self.loo_columns(gamma, &cols)
    }

    /// The columns `cols` of [`Spectral::loo`] (`n × cols.len()`). Sequential products: each
    /// is `O(n²)`, far too small to gain from threads (the search runs bandwidths in parallel).
    fn loo_columns(&self, gamma: f64, cols: &[usize]) -> Mat<f64> {
        let inv = 1.0 / gamma;
        let s: Vec<f64> = self.lambda.iter().map(|l| 1.0 / (l + inv)).collect();
        let n = self.w.nrows();
        let mut pdiag = Mat::<f64>::zeros(n, 1);
        let seq = faer::Par::Seq;
        faer::linalg::matmul::matmul(
            pdiag.as_mut(),
            faer::Accum::Replace,
            self.w2.as_ref(),
            MatRef::from_column_major_slice(&s, s.len(), 1),
            1.0,
            seq,
        );
        let scaled = Mat::from_fn(self.wty.nrows(), cols.len(), |k, j| self.wty[(k, cols[j])] * s[k]);
        let mut alpha = Mat::<f64>::zeros(n, cols.len());
        faer::linalg::matmul::matmul(alpha.as_mut(), faer::Accum::Replace, self.w.as_ref(), scaled.as_ref(), 1.0, seq);
        for j in 0..alpha.ncols() {
            for i in 0..n {
                alpha[(i, j)] /= pdiag[(i, 0)];
            }
        }
        alpha
    }

    /// Scores `(log10 γ, log10 σ²)` by the weighted mean LOO loss (non-finite scores become `+∞`).
    fn eval(&self, lg: f64, ls: f64, target: &Target<'_>) -> Eval {
        let gamma = 10f64.powf(lg);
        // Columns of weight zero are carried along, not scored: their residuals are not needed.
        let cols: Vec<usize> = (0..target.k).filter(|&j| target.weights[j] != 0.0).collect();
        let r = self.loo_columns(gamma, &cols);
        let n = r.nrows();
        let losses: Vec<f64> = (0..n)
            .map(|i| {
                cols.iter()
                    .enumerate()
                    .map(|(c, &j)| {
                        let v = r[(i, c)];
                        target.weights[j]
                            * match target.cost {
                                Cost::Mse => v * v,
                                Cost::Mae => v.abs(),
                            }
                    })
                    .sum()
            })
            .collect();
        let mean = losses.iter().sum::<f64>() / n as f64;
        Eval { lg, ls, score: if mean.is_finite() { mean } else { f64::INFINITY } }
    }

    /// Searches `log10 γ` on `axis` at bandwidth `log10 σ² = ls`, appending every evaluation to
    /// `log`.
    fn search_gamma(&self, ls: f64, axis: Axis, target: &Target<'_>, log: &mut Vec<Eval>) {
        match axis {
            Axis::Fixed(lg) => log.push(self.eval(lg, ls, target)),
            Axis::Range(lo, hi) => {
                let start = log.len();
                for g in log_grid(lo, hi, GAMMA_STEP) {
                    log.push(self.eval(g, ls, target));
                }
                let best = log[start + argmin_by_score(&log[start..])];
                golden(
                    |lg| {
                        let e = self.eval(lg, ls, target);
                        log.push(e);
                        e.score
                    },
                    (best.lg - GAMMA_STEP).max(lo),
                    (best.lg + GAMMA_STEP).min(hi),
                    GAMMA_ITERS,
                    (best.lg, best.score),
                );
            }
        }
    }
}

/// One evaluated candidate of the search.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Eval {
    /// `log10 γ`.
    lg: f64,
    /// `log10 σ²`.
    ls: f64,
    /// Weighted mean LOO loss.
    score: f64,
}

/// Index of the candidate with the smallest score (the first among ties).
fn argmin_by_score(v: &[Eval]) -> usize {
    let scores: Vec<f64> = v.iter().map(|e| e.score).collect();
    argmin(&scores)
}

/// Chooses `(γ, σ²)` minimising the LOO score of `target` with kernel `kernel`.
///
/// `log_gamma` and `log_sigma2` are `log10` axes of `γ` and `σ²`.
///
/// # Errors
/// [`Error::Singular`] if an eigensolver fails, or if no candidate gives a finite score.
pub(crate) fn tune(
    d2: &[f64],
    n: usize,
    dim: usize,
    kernel: KernelKind,
    target: &Target<'_>,
    log_gamma: Axis,
    log_sigma2: Axis,
) -> Result<Choice> {
    if let (Axis::Fixed(g), Axis::Fixed(s)) = (log_gamma, log_sigma2) {
        return Ok(Choice { gamma: 10f64.powf(g), sigma2: 10f64.powf(s), score: f64::NAN });
    }
    let y = MatRef::from_column_major_slice(target.y, n, target.k);
    // All evaluations at one bandwidth, and the best score among them.
    let profile = |ls: f64| -> Result<(f64, Vec<Eval>)> {
        let sp = Spectral::new(d2, n, dim, kernel, 10f64.powf(ls), y)?;
        let mut log = Vec::new();
        sp.search_gamma(ls, log_gamma, target, &mut log);
        let best = log[argmin_by_score(&log)].score;
        Ok((best, log))
    };
    let mut log: Vec<Eval> = Vec::new();
    match log_sigma2 {
        Axis::Fixed(ls) => log.extend(profile(ls)?.1),
        Axis::Range(lo, hi) => {
            let grid = log_grid(lo, hi, SIGMA2_STEP);
            let results: Vec<(f64, Vec<Eval>)> = grid.par_iter().map(|&ls| profile(ls)).collect::<Result<_>>()?;
            let scores: Vec<f64> = results.iter().map(|r| r.0).collect();
            let best = argmin(&scores);
            for r in results {
                log.extend(r.1);
            }
            // Pattern search around the best grid point, both candidates of a round evaluated
            // side by side (an eigendecomposition each).
            let (mut centre, mut centre_score) = (grid[best], scores[best]);
            let mut half = SIGMA2_STEP / 2.0;
            for _ in 0..SIGMA2_ROUNDS {
                let candidates: Vec<f64> = [centre - half, centre + half].into_iter().filter(|&c| c >= lo && c <= hi).collect();
                let results: Vec<(f64, Vec<Eval>)> = candidates.par_iter().map(|&ls| profile(ls)).collect::<Result<_>>()?;
                for (&c, (score, evals)) in candidates.iter().zip(results) {
                    if score < centre_score {
                        (centre, centre_score) = (c, score);
                    }
                    log.extend(evals);
                }
                half /= 2.0;
            }
        }
    }
    let best = log[argmin_by_score(&log)];
    if !best.score.is_finite() {
        return Err(Error::Singular("leave-one-out tuning found no (γ, σ) with a finite error: the data are degenerate".into()));
    }
    Ok(Choice { gamma: 10f64.powf(best.lg), sigma2: 10f64.powf(best.ls), score: best.score })
}

/// Points `lo, lo + step, …` up to and including `hi` (at least `lo` and `hi`).
fn log_grid(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if hi <= lo {
        return vec![lo];
    }
    let k = ((hi - lo) / step).ceil() as usize;
    (0..=k).map(|i| lo + (hi - lo) * i as f64 / k as f64).collect()
}

/// Index of the smallest value (the first among ties; `+∞`/NaN never win over finite values).
fn argmin(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, &x) in v.iter().enumerate() {
        if x < v[best] || (v[best].is_nan() && !x.is_nan()) {
            best = i;
        }
    }
    best
}

/// Golden-section minimisation of `f` on `[a, b]`; returns the best point seen, which is never
/// worse than `start` (a point already evaluated).
fn golden(mut f: impl FnMut(f64) -> f64, mut a: f64, mut b: f64, iters: usize, start: (f64, f64)) -> (f64, f64) {
    let mut best = start;
    if b <= a {
        return best;
    }
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let mut fc = f(c);
    let mut fd = f(d);
    for _ in 0..iters {
        for (x, fx) in [(c, fc), (d, fd)] {
            if fx < best.1 {
                best = (x, fx);
            }
        }
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - INV_PHI * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INV_PHI * (b - a);
            fd = f(d);
        }
    }
    for (x, fx) in [(c, fc), (d, fd)] {
        if fx < best.1 {
            best = (x, fx);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::super::fit::Lssvm;
    use super::*;

    #[test]
    fn estimator_spectral_loo_equals_cholesky_loo() {
        let n = 30;
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() * 2.0).collect();
        let y: Vec<f64> = x.iter().map(|t| t.cos() + 0.1 * t).collect();
        let d2 = kernel::pairwise_sq_dists(&x, n, 1);
        for kind in [KernelKind::Rbf, KernelKind::Rbf4] {
            for &(gamma, sigma2) in &[(10.0, 0.5), (1e4, 2.0), (0.1, 0.05)] {
                let sp = Spectral::new(&d2, n, 1, kind, sigma2, MatRef::from_column_major_slice(&y, n, 1)).unwrap();
                let r = sp.loo(gamma);
                let sys = super::super::fit::System { d2: &d2, n, dim: 1, kernel: kind, gamma, sigma2 };
                let m = Lssvm::fit(&sys, &y, 1, Some(super::super::fit::Form::Inverse)).unwrap();
                let r2 = m.loo_residuals().unwrap();
                for i in 0..n {
                    assert!(
                        (r[(i, 0)] - r2[i]).abs() < 1e-7 * (1.0 + r2[i].abs()),
                        "{kind:?} γ={gamma} σ²={sigma2} i={i}: {} vs {}",
                        r[(i, 0)],
                        r2[i]
                    );
                }
            }
        }
    }

    #[test]
    fn estimator_golden_section_finds_a_parabola_minimum() {
        let (x, fx) = golden(|t| (t - 0.3) * (t - 0.3), -1.0, 1.0, 40, (1.0, 0.49));
        assert!((x - 0.3).abs() < 1e-6 && fx < 1e-12);
        assert_eq!(log_grid(0.0, 1.0, 0.25).len(), 5);
        assert_eq!(argmin(&[f64::NAN, 3.0, 1.0, 1.0]), 2);
    }
}
