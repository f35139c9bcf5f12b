//! The LS-SVM solve: one Cholesky factorisation of `Z = Ω + I/γ`, two right-hand sides.
//!
//! With `ν = Z⁻¹Y`, `η = Z⁻¹1`, `c = 1ᵀη`: `b = 1ᵀν / c`, `α = ν − η b`, and
//! `d̂(x) = Σ_i α_i K(x, X_i) + b`. Several outputs (columns of `Y`) share the factorisation.
//! When the smoother is needed, `P = Z⁻¹ − ηηᵀ/c` (the top-left block of the inverse of the
//! bordered KKT matrix) is formed once from the factor.

use faer::linalg::matmul::triangular::BlockStructure;
use faer::linalg::solvers::DenseSolveCore;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::prelude::Solve;
use faer::{Mat, MatRef, Side};
use serde::{Deserialize, Serialize};

use super::kernel::{self, KernelKind};
use super::smoother::{Form, Smoother};
use crate::error::{Error, Result};

/// Smallest acceptable `min_i L_ii² / max_i L_ii²` of the Cholesky factor; below it the system
/// is treated as singular (its condition number is at least the inverse of this ratio). The
/// pivots of `Ω + I/γ` are at least `1/γ` and at most `1 + 1/γ`, so every `γ ≤ 1e12` passes.
const MIN_PIVOT_RATIO: f64 = 1e-12;

#[cfg(test)]
thread_local! {
    /// Tests: every fit on this thread takes the exact path.
    pub(crate) static EXACT_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Relative accuracy of the low-rank smoother: the pivoted Cholesky factorisation stops once
/// every residual diagonal entry of `Ω − F Fᵀ` is at most `LOWRANK_TOL / γ`. The residual `E` is
/// positive semi-definite, so it moves every eigenvalue of `Z` by at most `‖E‖₂`, a fraction
/// `γ ‖E‖₂` of the smallest eigenvalue `1/γ`; `‖E‖₂` is far below its bound `tr E ≤ n·tol` for a
/// kernel matrix (its eigenvalues decay), so `diag P` and the smoother rows move by about `1e-6`
/// relative: interval half-widths, leave-one-out residuals and noise variances within `4e-5` of
/// the exact path in the tests, far inside their statistical error (a few per cent). The
/// coefficients are refined to the exact system ([`Lssvm::solve_lowrank`]). Each decade of
/// tolerance costs about 10 % more rank (`r ≈ 280` at `σ = 0.2` on the unit square and
/// `γ = 100` here, `430` at `1e-10`), and the queries pay `4 n r` flops each.
pub(crate) const LOWRANK_TOL: f64 = 1e-6;
/// Smallest residual tolerance the pivoted Cholesky factorisation can meet reliably (round-off
/// in the residual diagonal is about `r · 1e-16`): above `γ = LOWRANK_TOL / LOWRANK_MIN_TOL` the
/// exact path is used.
const LOWRANK_MIN_TOL: f64 = 1e-14;

/// Largest accepted `γ tr(Ω − F Fᵀ)` of a low-rank factor: it bounds the contraction factor of
/// the refinement in [`Lssvm::solve_lowrank`] (in practice `‖Ω − F Fᵀ‖₂` is far below the trace).
const MAX_CONTRACTION: f64 = 0.1;
/// The refinement stops once no column's correction exceeds this, relative to the column.
const REFINE_TOL: f64 = 1e-15;
/// A refinement whose corrections stop shrinking (round-off) is accepted below this.
const REFINE_ACCEPT: f64 = 1e-9;
/// Steps of the refinement at most (at the largest contraction, 0.1, 15 reach round-off).
const MAX_REFINE_STEPS: usize = 30;

/// A fitted LS-SVM with `k` outputs sharing `(γ, σ²)` and one factorisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Lssvm {
    /// Kernel family.
    pub kernel: KernelKind,
    /// Regularisation `γ`.
    pub gamma: f64,
    /// Squared bandwidth `σ²`.
    pub sigma2: f64,
    /// Training size.
    pub n: usize,
    /// Number of outputs.
    pub k: usize,
    /// Support values `α`, column-major `n × k`.
    pub alpha: Vec<f64>,
    /// Bias terms `b`, one per output.
    pub b: Vec<f64>,
    /// Smoother data, when requested.
    pub smoother: Option<Smoother>,
}

/// One LS-SVM system `Z = Ω + I/γ` on the training inputs: everything a solve needs besides
/// its right-hand sides.
#[derive(Debug, Clone, Copy)]
pub(crate) struct System<'a> {
    /// Squared distances of the training inputs, `n × n`.
    pub d2: &'a [f64],
    /// Training size.
    pub n: usize,
    /// Input dimension.
    pub dim: usize,
    /// Kernel family.
    pub kernel: KernelKind,
    /// Regularisation `γ`.
    pub gamma: f64,
    /// Squared bandwidth `σ²`.
    pub sigma2: f64,
}

impl System<'_> {
    /// The lower triangle of `Z = Ω + I/γ` (the strict upper triangle is zero).
    pub fn z_lower(&self) -> Mat<f64> {
        kernel::gram_lower(self.d2, self.n, self.kernel, self.sigma2, self.dim, 1.0 / self.gamma)
    }

    /// `Ω ≈ F Fᵀ` for the low-rank fit ([`Lssvm::solve_lowrank`]): a pivoted Cholesky factor whose
    /// residual diagonal is at most `LOWRANK_TOL / γ`, of rank at most `n/2`; `None` when the exact
    /// path is to be used (no such factor, or a residual too large for the refinement).
    pub fn lowrank_factor(&self) -> Option<Mat<f64>> {
        #[cfg(test)]
        if EXACT_ONLY.with(std::cell::Cell::get) {
            return None;
        }
        let (n, gamma) = (self.n, self.gamma);
        let tol = LOWRANK_TOL / gamma;
        // Z's condition number is at most 1 + γ tr Ω: the exact path's limit applies.
        if n < 16 || tol < LOWRANK_MIN_TOL || gamma * n as f64 * MIN_PIVOT_RATIO > 1.0 {
            return None;
        }
        let column = |j: usize, col: &mut [f64]| kernel::kernel_values(col, self.kernel, self.sigma2, self.dim, |i| self.d2[j * n + i]);
        let (_, f, trace) = super::lowrank::pivoted_cholesky(n, self.kernel.eval_sq(0.0, self.sigma2, self.dim), column, tol, n / 2)?;
        // The refinement of Lssvm::solve_lowrank contracts by at most γ tr E per step.
        (gamma * trace <= MAX_CONTRACTION).then_some(f)
    }
}

impl Lssvm {
    /// Fits the LS-SVM of `sys` to `y` (column-major `n × k`); `smoother` also keeps the smoother
    /// data in that form.
    ///
    /// # Errors
    /// [`Error::Singular`] when `Ω + I/γ` is not numerically positive definite.
    pub fn fit(sys: &System<'_>, y: &[f64], k: usize, smoother: Option<Form>) -> Result<Lssvm> {
        Lssvm::solve(sys, sys.z_lower(), y, k, smoother)
    }

    /// [`Lssvm::fit`] from the system `Z = Ω + I/γ` itself (only its lower triangle is read).
    ///
    /// # Errors
    /// As [`Lssvm::fit`].
    pub fn solve(sys: &System<'_>, z: Mat<f64>, y: &[f64], k: usize, smoother: Option<Form>) -> Result<Lssvm> {
        let System { n, kernel, gamma, sigma2, .. } = *sys;
        debug_assert_eq!(y.len(), n * k);
        let llt = z.llt(Side::Lower);
        drop(z);
        let llt = llt.map_err(|e| {
            let at = match e {
                faer::linalg::solvers::LltError::NonPositivePivot { index } => index,
            };
            Error::Singular(format!(
                "the LS-SVM system Ω + I/γ ({kernel:?} kernel, γ = {gamma:e}, σ = {:e}) is not \
                 positive definite (pivot {at} of {n}): lower the regularization γ or change the \
                 bandwidth σ",
                sigma2.sqrt()
            ))
        })?;
        let l = llt.L();
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for i in 0..n {
            let d = l[(i, i)] * l[(i, i)];
            lo = lo.min(d);
            hi = hi.max(d);
        }
        if lo.is_nan() || lo <= MIN_PIVOT_RATIO * hi {
            return Err(Error::Singular(format!(
                "the LS-SVM system Ω + I/γ ({kernel:?} kernel, γ = {gamma:e}, σ = {:e}) is \
                 ill-conditioned (condition number above {:.1e}): lower the regularization γ",
                sigma2.sqrt(),
                hi / lo
            )));
        }
        // Right-hand sides [Y | 1] → [ν | η].
        let mut rhs = right_hand_sides(y, n, k);
        llt.solve_in_place(rhs.as_mut());
        let (alpha, b, c) = Lssvm::bordered(&rhs, n, k, gamma, sigma2)?;
        let eta_over_c = || (0..n).map(|i| rhs[(i, k)] / c).collect();
        let smoother = match smoother {
            // The low-rank form is not available from a dense factorisation.
            Some(Form::Inverse | Form::LowRank) => {
                // P = Z⁻¹ − ηηᵀ/c, packed straight from the lower triangle of the inverse.
                let zinv = llt.inverse();
                let mut packed = Vec::with_capacity(n * (n + 1) / 2);
                for j in 0..n {
                    let ej = rhs[(j, k)];
                    packed.extend((j..n).map(|i| zinv[(i, j)] - rhs[(i, k)] * ej / c));
                }
                Some(Smoother { form: Form::Inverse, packed, eta_over_c: eta_over_c(), gamma })
            }
            Some(Form::Factor) => Some(Smoother { form: Form::Factor, packed: Smoother::pack(llt.L()), eta_over_c: eta_over_c(), gamma }),
            None => None,
        };
        Ok(Lssvm { kernel, gamma, sigma2, n, k, alpha, b, smoother })
    }

    /// [`Lssvm::fit`] through the low-rank path when [`System::lowrank_factor`] finds a factor, else
    /// the exact solve. The low-rank path keeps its coefficients at the Nyström system's accuracy
    /// (no refinement, no `n × n` matrix): for the variance model, whose values enter only the
    /// interval widths, like the smoothers; `smoother` keeps [`Form::LowRank`] whatever is asked.
    ///
    /// # Errors
    /// As [`Lssvm::fit`].
    pub fn fit_auto(sys: &System<'_>, y: &[f64], k: usize, smoother: Option<Form>) -> Result<Lssvm> {
        if let Some(f) = sys.lowrank_factor() {
            if let Some(fit) = Lssvm::solve_lowrank(sys, f.as_ref(), None, y, k, smoother.is_some())? {
                return Ok(fit);
            }
        }
        Lssvm::fit(sys, y, k, smoother)
    }

    /// The LS-SVM through a low-rank factor `Ω ≈ F Fᵀ` (`F` `n × r`).
    ///
    /// * Coefficients: with `z` (the lower triangle of the exact `Z = Ω + I/γ`), those of the exact
    ///   system, by iterative refinement with the Nyström system `M = F Fᵀ + I/γ` as
    ///   preconditioner (`X ← X + M⁻¹(B − Z X)`). With `E = Ω − F Fᵀ` positive semi-definite,
    ///   each step contracts the error by at most `‖M⁻¹E‖ ≤ γ tr E` (required below
    ///   [`MAX_CONTRACTION`]): a few steps reach round-off, so `α`, `b`, predictions and fitted
    ///   values are those of the exact solve. Without `z`, those of `M`.
    /// * Smoother: that of `M` itself, by Woodbury: `M⁻¹ = γ (I − H Hᵀ)`, `H = √γ F R⁻ᵀ`,
    ///   `R Rᵀ = I + γ FᵀF` (`r × r`); the bias bordering adds `v = M⁻¹1/√(cγ)`:
    ///   `P = γ (I − H Hᵀ − v vᵀ)`, `L = I − P/γ = W Wᵀ` with `W = [H | v]` ([`Form::LowRank`],
    ///   `n (r + 1)` numbers; its rows sum to one exactly). It differs from the exact smoother by
    ///   about `LOWRANK_TOL` relative: interval widths, leave-one-out residuals and the noise model
    ///   carry that error, far below their statistical one.
    ///
    /// `O(n r²)` flops, and `O(n²)` per refinement step (one product with `Z`). `None` when the
    /// refinement does not converge (the caller then takes the exact path).
    ///
    /// # Errors
    /// [`Error::Singular`] when the bias equation is degenerate.
    pub fn solve_lowrank(
        sys: &System<'_>,
        f: MatRef<'_, f64>,
        z: Option<MatRef<'_, f64>>,
        y: &[f64],
        k: usize,
        smoother: bool,
    ) -> Result<Option<Lssvm>> {
        let System { n, kernel, gamma, sigma2, .. } = *sys;
        debug_assert_eq!(y.len(), n * k);
        let par = faer::get_global_parallelism();
        let r = f.ncols();
        let mut m = Mat::<f64>::identity(r, r);
        faer::linalg::matmul::triangular::matmul(
            m.as_mut(),
            BlockStructure::TriangularLower,
            faer::Accum::Add,
            f.transpose(),
            BlockStructure::Rectangular,
            f,
            BlockStructure::Rectangular,
            gamma,
            par,
        );
        let llt = m.llt(Side::Lower).map_err(|_| {
            Error::Singular(format!(
                "the low-rank LS-SVM system I + γFᵀF is not positive definite at γ = {gamma:e}, σ = {:e}",
                sigma2.sqrt()
            ))
        })?;
        // Hᵀ = R⁻¹ √γ Fᵀ (r × n).
        let mut ht = f.transpose() * faer::Scale(gamma.sqrt());
        solve_lower_triangular_in_place(llt.L(), ht.as_mut(), par);
        let h = ht.transpose();
        // M⁻¹ B = γ (B − H (Hᵀ B)).
        let precondition = |b: MatRef<'_, f64>| {
            let htb = &ht * b;
            let mut out = b.to_owned();
            faer::linalg::matmul::matmul(out.as_mut(), faer::Accum::Add, h, htb.as_ref(), -1.0, par);
            out * faer::Scale(gamma)
        };
        let rhs = right_hand_sides(y, n, k);
        let nystrom = precondition(rhs.as_ref());
        let coefficients = match z {
            Some(z) => match refine(z, &rhs, nystrom.clone(), precondition) {
                Some(x) => x,
                None => return Ok(None),
            },
            None => nystrom.clone(),
        };
        let (alpha, b, _) = Lssvm::bordered(&coefficients, n, k, gamma, sigma2)?;
        let smoother = if smoother {
            // The smoother of M: its own η = M⁻¹1 and c.
            let c: f64 = (0..n).map(|i| nystrom[(i, k)]).sum();
            if !(c.is_finite() && c > 0.0) {
                return Ok(None);
            }
            let v = 1.0 / (c * gamma).sqrt();
            let mut packed = Vec::with_capacity(n * (r + 1));
            for j in 0..r {
                packed.extend(h.col(j).iter().copied());
            }
            packed.extend((0..n).map(|i| nystrom[(i, k)] * v));
            Some(Smoother { form: Form::LowRank, packed, eta_over_c: (0..n).map(|i| nystrom[(i, k)] / c).collect(), gamma })
        } else {
            None
        };
        Ok(Some(Lssvm { kernel, gamma, sigma2, n, k, alpha, b, smoother }))
    }

    /// This fit's smoother in `form`, computed again from the training inputs' squared distances
    /// `d2` (`n × n`) and the fitted `γ`, `σ²`: what a saved estimator leaves out
    /// ([`super::FittedEstimator::to_bytes`]). `columns` is the number of right-hand sides the fit
    /// solved with, so that the solves run as they did. `None` when [`Form::LowRank`] finds no
    /// low-rank factor (inputs or hyperparameters not those fitted).
    ///
    /// # Errors
    /// [`Error::Singular`] when the system is not positive definite (likewise).
    pub fn rebuild_smoother(&self, d2: &[f64], dim: usize, form: Form, columns: usize) -> Result<Option<Smoother>> {
        let sys = System { d2, n: self.n, dim, kernel: self.kernel, gamma: self.gamma, sigma2: self.sigma2 };
        let zeros = vec![0.0; self.n * columns];
        let fit = match form {
            Form::LowRank => match sys.lowrank_factor() {
                Some(f) => Lssvm::solve_lowrank(&sys, f.as_ref(), None, &zeros, columns, true)?,
                None => None,
            },
            Form::Inverse | Form::Factor => Some(Lssvm::solve(&sys, sys.z_lower(), &zeros, columns, Some(form))?),
        };
        Ok(fit.and_then(|f| f.smoother))
    }

    /// `α`, `b` and `c = 1ᵀη` from `[ν | η] = Z⁻¹ [Y | 1]` (`n × (k + 1)`).
    fn bordered(rhs: &Mat<f64>, n: usize, k: usize, gamma: f64, sigma2: f64) -> Result<(Vec<f64>, Vec<f64>, f64)> {
        let c: f64 = (0..n).map(|i| rhs[(i, k)]).sum();
        if !(c.is_finite() && c > 0.0) {
            return Err(Error::Singular(format!(
                "the LS-SVM bias equation is degenerate (1ᵀZ⁻¹1 = {c:e}) at γ = {gamma:e}, σ = {:e}",
                sigma2.sqrt()
            )));
        }
        let mut alpha = vec![0.0; n * k];
        let mut b = vec![0.0; k];
        for j in 0..k {
            let bj = (0..n).map(|i| rhs[(i, j)]).sum::<f64>() / c;
            b[j] = bj;
            for i in 0..n {
                alpha[j * n + i] = rhs[(i, j)] - rhs[(i, k)] * bj;
            }
        }
        Ok((alpha, b, c))
    }

    /// Values at the training points, `Y − α/γ` (column-major `n × k`): exact by the KKT
    /// equations `Ωα + b1 + α/γ = Y`.
    pub fn fitted(&self, y: &[f64]) -> Vec<f64> {
        y.iter().zip(&self.alpha).map(|(yi, a)| yi - a / self.gamma).collect()
    }

    /// Predictions at the columns of a cross kernel matrix `kq` (`n × m`): column-major `m × k`.
    pub fn predict_from(&self, kq: MatRef<'_, f64>) -> Vec<f64> {
        let m = kq.ncols();
        let alpha = MatRef::from_column_major_slice(&self.alpha, self.n, self.k);
        let out = kq.transpose() * alpha;
        let mut v = vec![0.0; m * self.k];
        for j in 0..self.k {
            for i in 0..m {
                v[j * m + i] = out[(i, j)] + self.b[j];
            }
        }
        v
    }

    /// Closed-form leave-one-out residuals `α_i / P_ii` (column-major `n × k`), when the
    /// smoother is present.
    pub fn loo_residuals(&self) -> Option<Vec<f64>> {
        let s = self.smoother.as_ref()?;
        let n = self.n;
        let d = s.p_diagonal(n);
        Some((0..self.k * n).map(|t| self.alpha[t] / d[t % n]).collect())
    }
}

/// `[Y | 1]` from column-major `y` (`n × k`): the right-hand sides of `[ν | η] = Z⁻¹ [Y | 1]`.
/// The fit as a linear smoother: at any point `x`, `d̂(x) = l(x)ᵀ Y` with
/// `l(x) = P k(x) + Z⁻¹1/c`, `P = Z⁻¹ − Z⁻¹11ᵀZ⁻¹/c`, `c = 1ᵀZ⁻¹1`; its entries sum to one. On
/// the training points the smoother matrix is `L = I − P/γ`, so the residuals are
/// `(I − L)Y = α/γ`.
impl Lssvm {
    /// Smoother rows at query points: an `n × m` matrix whose column `j` is `l(xq_j)`.
    ///
    /// `x` is the row-major `n × p` training input, `xq` the row-major `m × p` queries.
    ///
    /// # Errors
    /// [`Error::NotFitted`] if the model was fitted without smoother data.
    pub(crate) fn smoother_rows(&self, x: &[f64], p: usize, xq: &[f64]) -> Result<Mat<f64>> {
        let model = self;
        let n = model.n;
        let m = xq.len() / p.max(1);
        let kq = kernel::cross_gram(x, n, xq, m, p, model.kernel, model.sigma2);
        let s = model.smoother.as_ref().ok_or(Error::NotFitted)?;
        Ok(s.unpack(n).rows(kq))
    }

    /// The training smoother matrix `L = I − P/γ` (`n × n`).
    ///
    /// # Errors
    /// [`Error::NotFitted`] if the model was fitted without smoother data.
    pub(crate) fn training_matrix(&self) -> Result<Mat<f64>> {
        let model = self;
        let s = model.smoother.as_ref().ok_or(Error::NotFitted)?;
        let pm = s.p_matrix(model.n);
        Ok(Mat::from_fn(model.n, model.n, |i, j| f64::from(u8::from(i == j)) - pm[(i, j)] / model.gamma))
    }

    /// `diag(LLᵀ − L − Lᵀ)_i = Σ_j P_ij²/γ² − 1`: minus one plus the squared norm of row `i` of
    /// `I − L`. In the homoscedastic case `E e_i² = σ² (1 + g_i)`.
    ///
    /// # Errors
    /// [`Error::NotFitted`] if the model was fitted without smoother data.
    pub(crate) fn residual_gain(&self) -> Result<Vec<f64>> {
        let model = self;
        let s = model.smoother.as_ref().ok_or(Error::NotFitted)?;
        let n = model.n;
        if s.form == Form::LowRank {
            // L = W Wᵀ: diag(L²) − 2 diag(L), row i of W times WᵀW times its transpose.
            let w = MatRef::from_column_major_slice(&s.packed, n, s.packed.len() / n);
            let wm = w * (w.transpose() * w);
            let mut out = vec![0.0; n];
            for j in 0..w.ncols() {
                for (i, acc) in out.iter_mut().enumerate() {
                    *acc += w[(i, j)] * (wm[(i, j)] - 2.0 * w[(i, j)]);
                }
            }
            return Ok(out);
        }
        let pm = if s.form == Form::Inverse { s.unpack(n).into_dense() } else { s.p_matrix(n) };
        // Column by column (contiguous): every row's sum still runs over j = 0, 1, … in order.
        let mut sq = vec![0.0; n];
        for j in 0..n {
            for (acc, v) in sq.iter_mut().zip(pm.col(j).iter()) {
                *acc += v * v;
            }
        }
        let g2 = model.gamma * model.gamma;
        Ok(sq.into_iter().map(|v| v / g2 - 1.0).collect())
    }
}

fn right_hand_sides(y: &[f64], n: usize, k: usize) -> Mat<f64> {
    Mat::from_fn(n, k + 1, |i, j| if j < k { y[j * n + i] } else { 1.0 })
}

/// Iterative refinement of `Z X = B` from `x` by `X ← X + M⁻¹(B − Z X)` (`precondition` applies
/// `M⁻¹`; `z` is the lower triangle of `Z`); `None` if it does not converge.
fn refine(z: MatRef<'_, f64>, b: &Mat<f64>, mut x: Mat<f64>, precondition: impl Fn(MatRef<'_, f64>) -> Mat<f64>) -> Option<Mat<f64>> {
    use faer::linalg::matmul::triangular::matmul;
    let par = faer::get_global_parallelism();
    let mut last = f64::INFINITY;
    for _ in 0..MAX_REFINE_STEPS {
        // B − Z X, with Z symmetric from its lower triangle.
        let mut res = b.clone();
        matmul(
            res.as_mut(),
            BlockStructure::Rectangular,
            faer::Accum::Add,
            z,
            BlockStructure::TriangularLower,
            x.as_ref(),
            BlockStructure::Rectangular,
            -1.0,
            par,
        );
        matmul(
            res.as_mut(),
            BlockStructure::Rectangular,
            faer::Accum::Add,
            z.transpose(),
            BlockStructure::StrictTriangularUpper,
            x.as_ref(),
            BlockStructure::Rectangular,
            -1.0,
            par,
        );
        let dx = precondition(res.as_ref());
        x += &dx;
        let step = (0..x.ncols())
            .map(|j| {
                let d = dx.col(j).norm_max();
                if d == 0.0 {
                    0.0
                } else {
                    d / x.col(j).norm_max()
                }
            })
            .fold(0.0, f64::max);
        if step.is_nan() {
            return None;
        }
        if step <= REFINE_TOL {
            return Some(x);
        }
        if step > 0.5 * last {
            // The corrections stopped shrinking: round-off.
            return (step <= REFINE_ACCEPT).then_some(x);
        }
        last = step;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data() -> (Vec<f64>, Vec<f64>, usize) {
        let n = 25;
        let x: Vec<f64> = (0..n).map(|i| -2.0 + 4.0 * i as f64 / (n - 1) as f64).collect();
        let y: Vec<f64> = x.iter().enumerate().map(|(i, &t)| t.sin() + 0.05 * ((i * 7919) % 13) as f64 / 13.0).collect();
        (x, y, n)
    }

    #[test]
    fn estimator_fit_satisfies_the_kkt_equations() {
        let (x, y, n) = data();
        let d2 = kernel::pairwise_sq_dists(&x, n, 1);
        let (gamma, sigma2) = (50.0, 0.8);
        let sys = System { d2: &d2, n, dim: 1, kernel: KernelKind::Rbf, gamma, sigma2 };
        let m = Lssvm::fit(&sys, &y, 1, Some(Form::Inverse)).unwrap();
        let sum: f64 = m.alpha.iter().sum();
        assert!(sum.abs() < 1e-10, "1ᵀα = {sum}");
        let omega = kernel::gram(&d2, n, KernelKind::Rbf, sigma2, 1, 0.0);
        for i in 0..n {
            let lhs: f64 = (0..n).map(|j| omega[(i, j)] * m.alpha[j]).sum::<f64>() + m.b[0] + m.alpha[i] / gamma;
            assert!((lhs - y[i]).abs() < 1e-9, "row {i}: {lhs} vs {}", y[i]);
        }
        let s = m.smoother.as_ref().unwrap();
        assert!((s.eta_over_c.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn estimator_packed_offsets_cover_the_triangle_once() {
        let n = 7;
        let mut seen = vec![0usize; n * (n + 1) / 2];
        for j in 0..n {
            for i in j..n {
                seen[Smoother::packed_offset(n, i, j)] += 1;
                assert_eq!(Smoother::packed_offset(n, i, j), Smoother::packed_offset(n, j, i));
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
    }

    #[test]
    fn estimator_huge_regularization_on_duplicates_is_singular() {
        // Duplicated inputs make Ω singular; with 1/γ below round-off Cholesky must refuse.
        let x = [0.0, 0.0, 1.0, 1.0, 2.0, 2.0];
        let y = [0.0, 0.1, 1.0, 0.9, 0.0, 0.1];
        let d2 = kernel::pairwise_sq_dists(&x, 6, 1);
        let sys = System { d2: &d2, n: 6, dim: 1, kernel: KernelKind::Rbf, gamma: 1e300, sigma2: 1.0 };
        let r = Lssvm::fit(&sys, &y, 1, None);
        assert!(matches!(r, Err(Error::Singular(_))), "{r:?}");
    }
}

#[cfg(test)]
mod smoother_tests {
    use super::super::kernel::{self, KernelKind};
    use super::*;

    fn model() -> (Lssvm, Vec<f64>, Vec<f64>, usize) {
        let n = 40;
        let x: Vec<f64> = (0..n)
            .flat_map(|i| {
                let t = i as f64 / n as f64;
                [t * 3.0 - 1.5, (t * 17.0).sin()]
            })
            .collect();
        let y: Vec<f64> = (0..n).flat_map(|i| [x[2 * i].sin() + 0.3 * x[2 * i + 1], (x[2 * i] * 2.0).cos()]).collect();
        // Two outputs, column-major.
        let ycm: Vec<f64> = (0..2).flat_map(|j| (0..n).map(move |i| (i, j))).map(|(i, j)| y[2 * i + j]).collect();
        let d2 = kernel::pairwise_sq_dists(&x, n, 2);
        let sys = System { d2: &d2, n, dim: 2, kernel: KernelKind::Rbf, gamma: 30.0, sigma2: 0.7 };
        let m = Lssvm::fit(&sys, &ycm, 2, Some(Form::Inverse)).unwrap();
        (m, x, ycm, n)
    }

    #[test]
    fn estimator_smoother_rows_sum_to_one_and_reproduce_the_fit() {
        let (m, x, y, n) = model();
        let l = m.training_matrix().unwrap();
        let fitted = m.fitted(&y);
        for i in 0..n {
            let s: f64 = (0..n).map(|j| l[(i, j)]).sum();
            assert!((s - 1.0).abs() < 1e-10, "row {i} sums to {s}");
            for out in 0..2 {
                let ly: f64 = (0..n).map(|j| l[(i, j)] * y[out * n + j]).sum();
                assert!((ly - fitted[out * n + i]).abs() < 1e-9);
            }
        }
        // Rows at arbitrary points reproduce the predictions there, and sum to one.
        let xq = [0.1, 0.2, -3.0, 1.0, 0.77, -0.5];
        let rq = m.smoother_rows(&x, 2, &xq).unwrap();
        let kq = kernel::cross_gram(&x, n, &xq, 3, 2, m.kernel, m.sigma2);
        let pred = m.predict_from(kq.as_ref());
        for j in 0..3 {
            let s: f64 = (0..n).map(|i| rq[(i, j)]).sum();
            assert!((s - 1.0).abs() < 1e-10);
            for out in 0..2 {
                let ly: f64 = (0..n).map(|i| rq[(i, j)] * y[out * n + i]).sum();
                assert!((ly - pred[out * 3 + j]).abs() < 1e-9);
            }
        }
        // At a training point the row equals the row of L.
        let r0 = m.smoother_rows(&x, 2, &x[6..8]).unwrap();
        for i in 0..n {
            assert!((r0[(i, 0)] - l[(3, i)]).abs() < 1e-9);
        }
        let g = m.residual_gain().unwrap();
        for i in 0..n {
            let ll: f64 = (0..n).map(|j| l[(i, j)] * l[(i, j)]).sum();
            assert!((g[i] - (ll - 2.0 * l[(i, i)])).abs() < 1e-9);
        }
    }
}
