//! Pivoted Cholesky (Nyström) factorisation of kernel matrices, for the low-rank fits.
//!
//! Wide kernels have a small numerical rank `r` on the training inputs (`r ≈ 280` at `σ = 0.2`
//! on the unit square to a residual of `1e-8`, `r ≈ 50` at `σ = 1.15`). A pivoted Cholesky
//! factorisation `Ω ≈ F Fᵀ`, stopped once every residual diagonal entry is below a tolerance,
//! costs `n r²` flops and `n r` kernel evaluations; [`super::fit::Lssvm::solve_lowrank`] then
//! solves the LS-SVM, and forms its smoother, through `F` by Woodbury in `O(n r²)`.

use faer::Mat;

/// Greedy pivoted Cholesky factorisation `K ≈ F Fᵀ` of a symmetric positive semi-definite
/// `n × n` matrix with constant diagonal `diag0`, from its columns (`column(j, out)` writes
/// column `j`): stops once every residual diagonal entry is at most `tol`. Returns the pivots,
/// `F` (`n × r`, `F_J` exactly lower triangular) and the trace of the residual `K − F Fᵀ`
/// (its 2-norm bound: the residual is positive semi-definite); `None` when `max_rank` pivots do
/// not reach `tol`.
pub(crate) fn pivoted_cholesky(
    n: usize,
    diag0: f64,
    mut column: impl FnMut(usize, &mut [f64]),
    tol: f64,
    max_rank: usize,
) -> Option<(Vec<usize>, Mat<f64>, f64)> {
    let max_rank = max_rank.min(n);
    let mut diag = vec![diag0; n];
    let mut f = Mat::<f64>::zeros(n, max_rank);
    let mut pivots = Vec::new();
    let mut col = vec![0.0; n];
    loop {
        let (best, &d) = diag.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
        if d <= tol {
            break;
        }
        let j = pivots.len();
        if j == max_rank || !d.is_finite() {
            return None;
        }
        column(best, &mut col);
        if j > 0 {
            let fb: Vec<f64> = (0..j).map(|t| f[(best, t)]).collect();
            // Sequential: a matrix-vector product per pivot gains nothing from threads (it is
            // bound by memory traffic) and would wake them `r` times.
            faer::linalg::matmul::matmul(
                faer::MatMut::from_column_major_slice_mut(&mut col, n, 1),
                faer::Accum::Add,
                f.as_ref().subcols(0, j),
                faer::MatRef::from_column_major_slice(&fb, j, 1),
                -1.0,
                faer::Par::Seq,
            );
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
    let trace = diag.iter().map(|d| d.max(0.0)).sum();
    let r = pivots.len();
    Some((pivots, f.subcols(0, r).to_owned(), trace))
}
