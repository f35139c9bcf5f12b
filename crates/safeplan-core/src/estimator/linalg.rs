//! Small dense-matrix helpers shared by the estimator's parts.

use faer::Mat;

/// Adds the vector `v` to every column of `a`.
pub(crate) fn add_columnwise(a: &mut Mat<f64>, v: &[f64]) {
    for j in 0..a.ncols() {
        for (i, vi) in v.iter().enumerate() {
            a[(i, j)] += vi;
        }
    }
}
