//! The LS-SVM as a linear smoother.
//!
//! At any point `x`, `d̂(x) = l(x)ᵀ Y` with `l(x) = P k(x) + Z⁻¹1/c`,
//! `P = Z⁻¹ − Z⁻¹11ᵀZ⁻¹/c`, `c = 1ᵀZ⁻¹1`; its entries sum to one. On the training points the
//! smoother matrix is `L = I − P/γ`, so the residuals are `(I − L)Y = α/γ`.

use faer::{Mat, MatRef};

use super::fit::{Form, Lssvm};
use super::kernel;
use crate::error::{Error, Result};

/// Smoother rows at query points: an `n × m` matrix whose column `j` is `l(xq_j)`.
///
/// `x` is the row-major `n × p` training input, `xq` the row-major `m × p` queries.
///
/// # Errors
/// [`Error::NotFitted`] if the model was fitted without smoother data.
pub(crate) fn rows(model: &Lssvm, x: &[f64], p: usize, xq: &[f64]) -> Result<Mat<f64>> {
    let n = model.n;
    let m = xq.len() / p.max(1);
    let kq = kernel::cross_gram(x, n, xq, m, p, model.kernel, model.sigma2);
    let s = model.smoother.as_ref().ok_or(Error::NotFitted)?;
    Ok(s.unpack(n).rows(kq))
}

/// Adds the vector `v` to every column of `a`.
pub(crate) fn add_columnwise(a: &mut Mat<f64>, v: &[f64]) {
    for j in 0..a.ncols() {
        for (i, vi) in v.iter().enumerate() {
            a[(i, j)] += vi;
        }
    }
}

/// The training smoother matrix `L = I − P/γ` (`n × n`).
///
/// # Errors
/// [`Error::NotFitted`] if the model was fitted without smoother data.
pub(crate) fn training_matrix(model: &Lssvm) -> Result<Mat<f64>> {
    let s = model.smoother.as_ref().ok_or(Error::NotFitted)?;
    let pm = s.p_matrix(model.n);
    Ok(Mat::from_fn(model.n, model.n, |i, j| f64::from(u8::from(i == j)) - pm[(i, j)] / model.gamma))
}

/// `diag(LLᵀ − L − Lᵀ)_i = Σ_j P_ij²/γ² − 1`: minus one plus the squared norm of row `i` of
/// `I − L`. In the homoscedastic case `E e_i² = σ² (1 + g_i)`.
///
/// # Errors
/// [`Error::NotFitted`] if the model was fitted without smoother data.
pub(crate) fn residual_gain(model: &Lssvm) -> Result<Vec<f64>> {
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

#[cfg(test)]
mod tests {
    use super::super::kernel::KernelKind;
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
        let sys = super::super::fit::System { d2: &d2, n, dim: 2, kernel: KernelKind::Rbf, gamma: 30.0, sigma2: 0.7 };
        let m = Lssvm::fit(&sys, &ycm, 2, Some(super::super::fit::Form::Inverse)).unwrap();
        (m, x, ycm, n)
    }

    #[test]
    fn estimator_smoother_rows_sum_to_one_and_reproduce_the_fit() {
        let (m, x, y, n) = model();
        let l = training_matrix(&m).unwrap();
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
        let rq = rows(&m, &x, 2, &xq).unwrap();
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
        let r0 = rows(&m, &x, 2, &x[6..8]).unwrap();
        for i in 0..n {
            assert!((r0[(i, 0)] - l[(3, i)]).abs() < 1e-9);
        }
        let g = residual_gain(&m).unwrap();
        for i in 0..n {
            let ll: f64 = (0..n).map(|j| l[(i, j)] * l[(i, j)]).sum();
            assert!((g[i] - (ll - 2.0 * l[(i, i)])).abs() < 1e-9);
        }
    }
}
