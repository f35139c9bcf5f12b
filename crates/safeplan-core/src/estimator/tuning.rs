//! Hyper-parameter choice by closed-form leave-one-out (LOO).
//!
//! For the LS-SVM the LOO residual is `r_i = α_i / P_ii` with `P` the top-left block of the
//! inverse of the bordered KKT matrix. Writing `P = Q (QᵀΩQ + I/γ)⁻¹ Qᵀ` with `Q` an orthonormal
//! basis of `1⊥` (a Householder reflector) and `QᵀΩQ = VΛVᵀ`, every `γ` costs `O(n²)` once the
//! eigendecomposition for a bandwidth is known, with no cancellation at large `γ`:
//! `P_ii = Σ_k W_ik² / (λ_k + 1/γ)`, `α = W (Λ + I/γ)⁻¹ WᵀY`, `W = QV`. Where the kernel matrix
//! has a small numerical rank (wide kernels, from 256 samples on) a pivoted Cholesky factor and
//! its thin SVD give the leading eigenpairs in `O(n r²)` ([`Spectral::lowrank`]), the others
//! counted as zero; accurate to `1e-3` relative at the top of the `γ` axis, `1e-11` at `γ = 100`.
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

/// The spectral form of one bandwidth: `W` (`n × t`), `W∘W`, `λ ≥ 0`, and `WᵀY`; `t = n − 1`
/// (every eigenvector of `QᵀΩQ`), or `t = r` for a low-rank form whose other eigenvalues are
/// taken as zero ([`Spectral::lowrank`], `tail`).
pub(crate) struct Spectral {
    w: Mat<f64>,
    w2: Mat<f64>,
    lambda: Vec<f64>,
    wty: Mat<f64>,
    tail: Option<Tail>,
}

/// What the eigenvectors left out of a low-rank [`Spectral`] contribute, their eigenvalues taken
/// as zero: `γ` times these.
struct Tail {
    /// `Σ_{k > r} W_ik² = 1 − 1/n − Σ_{k ≤ r} W_ik²` (`QQᵀ = I − 11ᵀ/n`).
    diag: Vec<f64>,
    /// `Σ_{k > r} w_k w_kᵀ Y = (Y − Ȳ) − W Wᵀ Y` (`n × k`).
    resid: Mat<f64>,
}

/// Relative accuracy of the low-rank spectral form at the top of the `γ` axis: eigenvalues below
/// the pivoted Cholesky tolerance `τ` count as zero, which moves `1/(λ + 1/γ)` by at most `γτ`
/// relative, so `τ = LOO_LOWRANK_EPS / γ_max`; at `γ = 100` the error is then `1e-11`.
const LOO_LOWRANK_EPS: f64 = 1e-3;
/// Below this many samples every bandwidth takes the exact eigendecomposition (cheap there).
const LOO_LOWRANK_MIN_N: usize = 256;
/// Smallest usable pivoted Cholesky tolerance (round-off in the residual diagonal).
const LOO_LOWRANK_MIN_TOL: f64 = 1e-14;

impl Spectral {
    /// The spectral form of `QᵀΩQ` for one kernel and bandwidth, accurate for `γ ≤ gamma_max`:
    /// low-rank where the kernel matrix has a small numerical rank ([`Spectral::lowrank`]),
    /// otherwise exact.
    ///
    /// # Errors
    /// [`Error::Singular`] if the eigensolver does not converge.
    pub fn new(d2: &[f64], n: usize, dim: usize, kernel: KernelKind, sigma2: f64, y: MatRef<'_, f64>, gamma_max: f64) -> Result<Spectral> {
        match Spectral::lowrank(d2, n, dim, kernel, sigma2, y, gamma_max)? {
            Some(sp) => Ok(sp),
            None => Spectral::exact(d2, n, dim, kernel, sigma2, y),
        }
    }

    /// The low-rank spectral form: `Ω ≈ F Fᵀ` by pivoted Cholesky to a residual of
    /// `LOO_LOWRANK_EPS / gamma_max` (rank at most `n/2`), the thin SVD `F − 1(1ᵀF)/n = U S Vᵀ`
    /// gives the eigenpairs `(S², U)` of `QQᵀ F Fᵀ QQᵀ` (`U ⊥ 1`), the rest count as zero.
    /// `O(n r²)` instead of the `O(n³)` eigendecomposition; `None` when it does not apply.
    ///
    /// # Errors
    /// [`Error::Singular`] if the SVD does not converge.
    pub fn lowrank(
        d2: &[f64],
        n: usize,
        dim: usize,
        kernel: KernelKind,
        sigma2: f64,
        y: MatRef<'_, f64>,
        gamma_max: f64,
    ) -> Result<Option<Spectral>> {
        let tol = LOO_LOWRANK_EPS / gamma_max;
        if n < LOO_LOWRANK_MIN_N || tol.is_nan() || tol < LOO_LOWRANK_MIN_TOL {
            return Ok(None);
        }
        let column = |j: usize, col: &mut [f64]| kernel::kernel_values(col, kernel, sigma2, dim, |i| d2[j * n + i]);
        let Some((_, mut f, _)) = super::lowrank::pivoted_cholesky(n, kernel.eval_sq(0.0, sigma2, dim), column, tol, n / 2) else {
            return Ok(None);
        };
        let r = f.ncols();
        for j in 0..r {
            let mean = f.col(j).iter().sum::<f64>() / n as f64;
            for i in 0..n {
                f[(i, j)] -= mean;
            }
        }
        let svd = f.thin_svd().map_err(|_| {
            Error::Singular(format!("the SVD of the {kernel:?} kernel's low-rank factor (σ = {:e}) did not converge", sigma2.sqrt()))
        })?;
        let w = svd.U().to_owned();
        let lambda: Vec<f64> = (0..r).map(|t| svd.S()[t] * svd.S()[t]).collect();
        let w2 = Mat::from_fn(n, r, |i, t| w[(i, t)] * w[(i, t)]);
        let wty = w.transpose() * y;
        let diag: Vec<f64> = (0..n).map(|i| (1.0 - 1.0 / n as f64 - (0..r).map(|t| w2[(i, t)]).sum::<f64>()).max(0.0)).collect();
        let mut resid = &w * &wty * faer::Scale(-1.0);
        for j in 0..y.ncols() {
            let mean = y.col(j).iter().sum::<f64>() / n as f64;
            for i in 0..n {
                resid[(i, j)] += y[(i, j)] - mean;
            }
        }
        Ok(Some(Spectral { w, w2, lambda, wty, tail: Some(Tail { diag, resid }) }))
    }

    /// The exact spectral form: the eigendecomposition of `QᵀΩQ`.
    ///
    /// # Errors
    /// [`Error::Singular`] if the eigensolver does not converge.
    pub fn exact(d2: &[f64], n: usize, dim: usize, kernel: KernelKind, sigma2: f64, y: MatRef<'_, f64>) -> Result<Spectral> {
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
        Ok(Spectral { w, w2, lambda, wty, tail: None })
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
        if let Some(tail) = &self.tail {
            // The eigenvectors left out, at eigenvalue zero: weight γ.
            for i in 0..n {
                pdiag[(i, 0)] += gamma * tail.diag[i];
            }
            for (c, &j) in cols.iter().enumerate() {
                for i in 0..n {
                    alpha[(i, c)] += gamma * tail.resid[(i, j)];
                }
            }
        }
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

/// Relative margin of the LOO score within which candidates count as ties.
const TIE_MARGIN: f64 = 0.01;

/// The widest bandwidth whose score is within [`TIE_MARGIN`] of the best (its best `γ`).
///
/// Where the data cannot tell bandwidths apart (a constant or linear field, exact residuals,
/// a heavily regularised fit), the smallest score among ties is rounding noise, and took
/// bandwidths from 0.01 to 1.9 on the same constant field; the smoothest model the data allow
/// is the one they confirm.
fn smoothest_near_best(log: &[Eval], zero: f64) -> Eval {
    let best = log[argmin_by_score(log)];
    if !best.score.is_finite() {
        return best;
    }
    let limit = (best.score * (1.0 + TIE_MARGIN)).max(zero);
    log.iter().filter(|e| e.score <= limit).copied().max_by(|a, b| a.ls.total_cmp(&b.ls).then(b.score.total_cmp(&a.score))).unwrap_or(best)
}

/// A score that is rounding noise: a LOO residual of `1e-6` of the targets' size, in the
/// score's units (the weighted mean of `y²` or of `|y|` scaled to match).
fn numerical_zero(target: &Target<'_>, n: usize) -> f64 {
    let (rel, power) = match target.cost {
        Cost::Mse => (1e-12, 2),
        Cost::Mae => (1e-6, 1),
    };
    let size: f64 = (0..target.k)
        .map(|j| target.weights[j] * target.y[j * n..(j + 1) * n].iter().map(|v| v.abs().powi(power)).sum::<f64>() / n as f64)
        .sum();
    rel * size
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
    stop: Stop<'_>,
) -> Result<Choice> {
    if let (Axis::Fixed(g), Axis::Fixed(s)) = (log_gamma, log_sigma2) {
        return Ok(Choice { gamma: 10f64.powf(g), sigma2: 10f64.powf(s), score: f64::NAN });
    }
    let y = MatRef::from_column_major_slice(target.y, n, target.k);
    let gamma_max = 10f64.powf(match log_gamma {
        Axis::Fixed(g) => g,
        Axis::Range(_, hi) => hi,
    });
    // All evaluations at one bandwidth, and the best score among them.
    let profile = |ls: f64| -> Result<(f64, Vec<Eval>)> {
        check(stop)?;
        let sp = Spectral::new(d2, n, dim, kernel, 10f64.powf(ls), y, gamma_max)?;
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
    let best = smoothest_near_best(&log, numerical_zero(target, n));
    if !best.score.is_finite() {
        return Err(Error::Singular("leave-one-out tuning found no (γ, σ) with a finite error: the data are degenerate".into()));
    }
    Ok(Choice { gamma: 10f64.powf(best.lg), sigma2: 10f64.powf(best.ls), score: best.score })
}

/// A cancellation check, polled between the pieces of a fit (each at most one `n × n`
/// eigendecomposition or factorisation): `true` stops the work with [`Error::Interrupted`].
pub type Stop<'a> = &'a (dyn Fn() -> bool + Sync);

/// [`Error::Interrupted`] once `stop()` says so.
pub(crate) fn check(stop: Stop<'_>) -> Result<()> {
    if stop() {
        Err(Error::Interrupted)
    } else {
        Ok(())
    }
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
                let sp = Spectral::exact(&d2, n, 1, kind, sigma2, MatRef::from_column_major_slice(&y, n, 1)).unwrap();
                let r = sp.loo(gamma);
                let sys = super::super::fit::System { d2: &d2, n, dim: 1, kernel: kind, gamma, sigma2 };
                let m = Lssvm::fit(&sys, &y, 1, Some(super::super::smoother::Form::Inverse)).unwrap();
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
    fn estimator_lowrank_spectral_loo_equals_the_exact_one() {
        // Wide kernels on 400 points in 2-D: the low-rank form (rank below n/2) gives the exact
        // form's LOO residuals over the γ axis, to about γ·τ (τ = 1e-13 here; measured 1e-11 at
        // γ = 100, 8.5e-4 at γ = 1e10).
        let n = 400;
        // A Kronecker (R2) sequence: well spread over the unit square.
        let x: Vec<f64> =
            (0..n).flat_map(|i| [(0.5 + i as f64 * 0.754_877_666).fract(), (0.5 + i as f64 * 0.569_840_291).fract()]).collect();
        let y: Vec<f64> =
            (0..n).map(|i| (3.0 * x[2 * i]).sin() * (2.0 * x[2 * i + 1]).cos() + 0.05 * ((i * 31) % 17) as f64 / 17.0).collect();
        let d2 = kernel::pairwise_sq_dists(&x, n, 2);
        let ym = MatRef::from_column_major_slice(&y, n, 1);
        let gamma_max = 1e10;
        // A narrow kernel needs more than n/2 pivots: the exact form is used.
        assert!(Spectral::lowrank(&d2, n, 2, KernelKind::Rbf, 0.01, ym, gamma_max).unwrap().is_none());
        for (kind, sigma2) in [(KernelKind::Rbf, 0.3), (KernelKind::Rbf4, 1.0), (KernelKind::Rbf, 0.2)] {
            let low = Spectral::lowrank(&d2, n, 2, kind, sigma2, ym, gamma_max).unwrap().expect("low rank applies");
            let exact = Spectral::exact(&d2, n, 2, kind, sigma2, ym).unwrap();
            let rank = low.lambda.len();
            assert!(rank < n / 2, "rank {rank}");
            for (gamma, limit) in [(1e-2, 1e-9), (1.0, 1e-9), (1e2, 1e-8), (1e5, 1e-6), (1e8, 1e-4), (1e10, 1e-2)] {
                let (a, b) = (low.loo(gamma), exact.loo(gamma));
                let scale = (0..n).map(|i| b[(i, 0)].abs()).fold(0.0, f64::max);
                let worst = (0..n).map(|i| (a[(i, 0)] - b[(i, 0)]).abs()).fold(0.0, f64::max) / scale;
                println!("{kind:?} σ² = {sigma2}, rank {rank}, γ = {gamma:e}: worst relative difference {worst:.1e}");
                assert!(worst < limit, "{kind:?} σ² = {sigma2}, γ = {gamma:e}: {worst:e}");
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
