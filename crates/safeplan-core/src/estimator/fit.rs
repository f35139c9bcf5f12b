//! The LS-SVM solve: one Cholesky factorisation of `Z = Ω + I/γ`, two right-hand sides.
//!
//! With `ν = Z⁻¹Y`, `η = Z⁻¹1`, `c = 1ᵀη`: `b = 1ᵀν / c`, `α = ν − η b`, and
//! `d̂(x) = Σ_i α_i K(x, X_i) + b`. Several outputs (columns of `Y`) share the factorisation.
//! When the smoother is needed, `P = Z⁻¹ − ηηᵀ/c` (the top-left block of the inverse of the
//! bordered KKT matrix) is formed once from the factor.

use faer::linalg::matmul::triangular::BlockStructure;
use faer::linalg::solvers::DenseSolveCore;
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::prelude::Solve;
use faer::{Mat, MatRef, Side};
use serde::{Deserialize, Serialize};

use super::kernel::{self, KernelKind};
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

/// How a [`Smoother`] holds `P`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) enum Form {
    /// `P` itself (one triangular inversion more than the factorisation, `≈ n³` flops in all):
    /// the main fit, whose `P` enters the leave-one-out residuals and the noise model.
    Inverse,
    /// The Cholesky factor `L` of `Z`, `P v = Z⁻¹v − (η/c) 1ᵀZ⁻¹v` by two triangular solves
    /// (`n³/3` flops): the bias pilot, whose `P̃` is only ever applied to query batches.
    Factor,
    /// `P = γ (I − W Wᵀ)` with `W = [H | v]` (`n × (r + 1)`), from a pivoted Cholesky
    /// factorisation `Ω ≈ F Fᵀ` of rank `r` (see [`Lssvm::solve_lowrank`]): any fit whose
    /// kernel matrix has a small numerical rank. `packed` holds `W` column by column; the
    /// training smoother is `L = W Wᵀ`.
    LowRank,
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

/// The smoother data of a fit: everything `l(x)` and `L` need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Smoother {
    /// What `packed` holds.
    pub form: Form,
    /// `P = Z⁻¹ − Z⁻¹11ᵀZ⁻¹/c` ([`Form::Inverse`], symmetric) or the Cholesky factor `L` of `Z`
    /// ([`Form::Factor`]): lower triangle packed column by column.
    pub packed: Vec<f64>,
    /// `Z⁻¹1 / c`: the smoother weights of the bias term.
    pub eta_over_c: Vec<f64>,
    /// `γ` (the scale of `P` in [`Form::LowRank`]; absent, zero, in models saved before it).
    #[serde(default)]
    pub gamma: f64,
}

impl Smoother {
    /// `P` as a dense `n × n` matrix (`O(n³)` for [`Form::Factor`]).
    pub fn p_matrix(&self, n: usize) -> Mat<f64> {
        match self.form {
            Form::Inverse => self.unpack(n).into_dense(),
            Form::Factor | Form::LowRank => self.apply(n, Mat::<f64>::identity(n, n).as_ref()),
        }
    }

    /// `P v` for the columns of `v` (`n × m`).
    pub fn apply(&self, n: usize, v: MatRef<'_, f64>) -> Mat<f64> {
        self.unpack(n).apply(v)
    }

    /// The packed matrix as a dense one, for repeated products: [`Form::Inverse`] gives `P`
    /// (both triangles), [`Form::Factor`] `L` (zero above the diagonal).
    pub fn unpack(&self, n: usize) -> Unpacked<'_> {
        if self.form == Form::LowRank {
            let dense = MatRef::from_column_major_slice(&self.packed, n, self.packed.len() / n).to_owned();
            return Unpacked { smoother: self, dense, gamma: self.gamma };
        }
        let mut dense = Mat::<f64>::zeros(n, n);
        let mut at = 0;
        for j in 0..n {
            let col = &self.packed[at..at + n - j];
            at += n - j;
            for (t, &v) in col.iter().enumerate() {
                dense[(j + t, j)] = v;
            }
            if self.form == Form::Inverse {
                for (t, &v) in col.iter().enumerate().skip(1) {
                    dense[(j, j + t)] = v;
                }
            }
        }
        Unpacked { smoother: self, dense, gamma: self.gamma }
    }

    /// `P_ii`.
    pub fn p_diagonal(&self, n: usize) -> Vec<f64> {
        match self.form {
            Form::Inverse => (0..n).map(|i| self.packed[Self::packed_offset(n, i, i)]).collect(),
            Form::Factor => {
                let p = self.p_matrix(n);
                (0..n).map(|i| p[(i, i)]).collect()
            }
            Form::LowRank => {
                let w = MatRef::from_column_major_slice(&self.packed, n, self.packed.len() / n);
                let mut d = vec![0.0; n];
                for j in 0..w.ncols() {
                    for (acc, v) in d.iter_mut().zip(w.col(j).iter()) {
                        *acc += v * v;
                    }
                }
                d.into_iter().map(|l| self.gamma * (1.0 - l)).collect()
            }
        }
    }

    /// Offset of `P_ij` in the packed lower triangle (column-major, column `j` holds rows
    /// `j..n`).
    pub fn packed_offset(n: usize, i: usize, j: usize) -> usize {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        // Columns 0..j hold n + (n − 1) + … + (n − j + 1) = j·n − j(j − 1)/2 entries.
        j * n - j * j.saturating_sub(1) / 2 + (i - j)
    }

    /// Packs the lower triangle of a symmetric matrix.
    fn pack(p: MatRef<'_, f64>) -> Vec<f64> {
        let n = p.nrows();
        let mut out = Vec::with_capacity(n * (n + 1) / 2);
        for j in 0..n {
            for i in j..n {
                out.push(p[(i, j)]);
            }
        }
        out
    }
}

/// A [`Smoother`] unpacked once for many products (unpacking costs `n²` copies).
pub(crate) struct Unpacked<'a> {
    smoother: &'a Smoother,
    /// `P`, `L` or `W`, see [`Smoother::unpack`].
    dense: Mat<f64>,
    /// `γ`.
    gamma: f64,
}

impl Unpacked<'_> {
    /// `P v` for the columns of `v` (`n × m`).
    pub fn apply(&self, v: MatRef<'_, f64>) -> Mat<f64> {
        match self.smoother.form {
            Form::Inverse => &self.dense * v,
            Form::Factor => {
                let par = faer::get_global_parallelism();
                let n = self.dense.nrows();
                let mut u = v.to_owned();
                solve_lower_triangular_in_place(self.dense.as_ref(), u.as_mut(), par);
                solve_upper_triangular_in_place(self.dense.transpose(), u.as_mut(), par);
                for j in 0..u.ncols() {
                    let s: f64 = (0..n).map(|i| u[(i, j)]).sum();
                    for (i, e) in self.smoother.eta_over_c.iter().enumerate() {
                        u[(i, j)] -= e * s;
                    }
                }
                u
            }
            Form::LowRank => {
                // γ (v − W (Wᵀ v)).
                let mut u = v.to_owned();
                self.project_out(u.as_mut());
                u * faer::Scale(self.gamma)
            }
        }
    }

    /// `v ← v − W (Wᵀ v)` ([`Form::LowRank`]: `P v = γ` times this).
    fn project_out(&self, v: faer::MatMut<'_, f64>) {
        let wtv = self.dense.transpose() * v.as_ref();
        faer::linalg::matmul::matmul(v, faer::Accum::Add, self.dense.as_ref(), wtv.as_ref(), -1.0, faer::get_global_parallelism());
    }

    /// Smoother rows `l(x) = P k(x) + Z⁻¹1/c` at the columns `k(x)` of `kq` (`n × m`), in
    /// `kq`'s storage where the form allows.
    pub fn rows(&self, mut kq: Mat<f64>) -> Mat<f64> {
        let eta_over_c = &self.smoother.eta_over_c;
        if self.smoother.form != Form::LowRank {
            let mut l = self.apply(kq.as_ref());
            super::smoother::add_columnwise(&mut l, eta_over_c);
            return l;
        }
        // γ (k − W (Wᵀ k)) + η/c, the last step fused into one pass.
        self.project_out(kq.as_mut());
        let gamma = self.gamma;
        let each = |mut col: faer::ColMut<'_, f64>| {
            for (i, e) in eta_over_c.iter().enumerate() {
                col[i] = gamma * col[i] + e;
            }
        };
        if kq.nrows() * kq.ncols() >= super::kernel::PARALLEL_ENTRIES {
            rayon::iter::ParallelIterator::for_each(kq.par_col_iter_mut(), each);
        } else {
            kq.col_iter_mut().for_each(each);
        }
        kq
    }

    /// The dense matrix (`P`, `L` or `W`).
    pub fn into_dense(self) -> Mat<f64> {
        self.dense
    }
}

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
