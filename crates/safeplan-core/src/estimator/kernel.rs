//! Kernels and kernel matrices.
//!
//! Convention: the RBF kernel is `K(x, z) = exp(−‖x − z‖² / σ²)` with `σ` the bandwidth; the code
//! passes `σ²` around as `sigma2`. LS-SVMlab 1.8 uses `exp(−‖x − z‖² / (2·sig2))`, i.e.
//! `sig2 = σ²/2`.

use faer::Mat;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Below this many kernel entries, matrices are built on one thread (rayon's overhead would
/// dominate).
pub(crate) const PARALLEL_ENTRIES: usize = 1 << 15;

/// Beyond this `‖x − z‖²/σ²` the kernels are below `1e-307` and taken as zero.
const UNDERFLOW: f64 = 708.0;

/// The kernel families of the estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum KernelKind {
    /// `exp(−‖x − z‖²/σ²)`: the main fit and the variance model.
    Rbf,
    /// The fourth-order Gaussian kernel `½(d + 2 − ‖u‖²) φ_d(u)` of the bias pilot, with
    /// `u = √2 (x − z)/σ` so that its Gaussian factor is the RBF above, normalised to 1 at 0:
    /// `(1 − 2‖x − z‖²/((d + 2) σ²)) exp(−‖x − z‖²/σ²)`. Its moments of order 1 to 3 vanish
    /// (a smoother of order four), and its Fourier transform `∝ (2 + ‖ω‖²) e^{−‖ω‖²/2}` is
    /// positive, so its Gram matrices are positive semi-definite.
    Rbf4,
}

impl KernelKind {
    /// The kernel value at squared distance `r2 = ‖x − z‖²`.
    ///
    /// # Arguments
    /// * `r2` — squared Euclidean distance (≥ 0).
    /// * `sigma2` — squared bandwidth `σ²` (> 0).
    /// * `dim` — input dimension `d` (enters only [`KernelKind::Rbf4`]).
    ///
    /// # Example
    /// ```
    /// use safeplan_core::estimator::KernelKind;
    /// assert!((KernelKind::Rbf.eval_sq(2.0, 2.0, 1) - (-1.0f64).exp()).abs() < 1e-15);
    /// ```
    pub fn eval_sq(self, r2: f64, sigma2: f64, dim: usize) -> f64 {
        let t = r2 / sigma2;
        let e = exp_neg(t);
        match self {
            KernelKind::Rbf => e,
            KernelKind::Rbf4 => fourth_order(t, dim as f64 + 2.0, e),
        }
    }
}

/// `exp(−t)` for `t ≥ 0`, within 2 ulp of `f64::exp` (measured in the tests); zero beyond
/// [`UNDERFLOW`]. The kernel matrices are half of a fit's time, and libm's `exp` (≈ 70 ns a
/// call measured here, with its underflow path) dominated them; this branch-free version inlines.
#[inline(always)]
pub(crate) fn exp_neg(x: f64) -> f64 {
    // ln 2 split as in fdlibm: its leading 32 bits, and the rest.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    // −t = k ln 2 + r, |r| ≤ ln 2 / 2; exp(r) by its Taylor series to r¹³ (remainder < 1e-17).
    // Round to nearest by the 1.5·2⁵² trick (|x| < 2⁵¹): `f64::round` is a libm call on the
    // baseline x86-64 target. It differs from `round` only at exact ties (half-way points).
    const ROUND: f64 = 6_755_399_441_055_744.0;
    const INV_FACTORIALS: [f64; 13] = [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        1.0 / 2.0,
        1.0,
        1.0,
    ];
    let clamped = if x < UNDERFLOW { x } else { UNDERFLOW };
    let shifted = -clamped * std::f64::consts::LOG2_E + ROUND;
    let k = shifted - ROUND;
    let r = (-clamped - k * LN2_HI) - k * LN2_LO;
    let mut p = 1.0 / 6_227_020_800.0;
    for c in INV_FACTORIALS {
        p = p * r + c;
    }
    // 2^k for −1022 ≤ k ≤ 0 (t ≤ 708): `shifted` holds k in its low mantissa bits.
    let scale = f64::from_bits(shifted.to_bits().wrapping_sub(ROUND.to_bits()).wrapping_add(1023) << 52);
    let e = p * scale;
    if x < UNDERFLOW {
        e
    } else if x.is_nan() {
        x
    } else {
        0.0
    }
}

/// The fourth-order kernel from its Gaussian factor `e = exp(−t)`, `t = ‖x − z‖²/σ²`,
/// `d = dim + 2`: one expression for every place that builds it, so that they agree bit for bit.
#[inline(always)]
fn fourth_order(t: f64, d: f64, e: f64) -> f64 {
    (1.0 - 2.0 * t / d) * e
}

/// Independent exponentials per batch of [`exp_neg_lanes`]: one Horner chain alone is bound by
/// the latency of its 26 dependent operations; eight side by side fill the vector units.
const LANES: usize = 8;

/// [`exp_neg`] of every lane (branch-free, so the compiler vectorises it).
#[inline(always)]
fn exp_neg_lanes(t: &mut [f64; LANES]) {
    for v in t.iter_mut() {
        *v = exp_neg(*v);
    }
}

/// `out_i = K(r2(i))` for the kernel `kind`, in batches of [`LANES`] exponentials, with the
/// widest vector instructions the processor has (chosen at run time: the build targets baseline
/// x86-64). Entry for entry equal to [`KernelKind::eval_sq`] on every instruction set (the same
/// operations, correctly rounded, and no fused multiply-adds).
#[inline]
pub(crate) fn kernel_values(out: &mut [f64], kind: KernelKind, sigma2: f64, dim: usize, r2: impl Fn(usize) -> f64) {
    pulp::Arch::new().dispatch(KernelValues { out, kind, sigma2, dim, r2 });
}

/// The arguments of [`kernel_values`], for [`pulp::Arch::dispatch`].
struct KernelValues<'a, F> {
    out: &'a mut [f64],
    kind: KernelKind,
    sigma2: f64,
    dim: usize,
    r2: F,
}

impl<F: Fn(usize) -> f64> pulp::WithSimd for KernelValues<'_, F> {
    type Output = ();

    // Inlined into the dispatcher's function, which carries the target features.
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let KernelValues { out, kind, sigma2, dim, r2 } = self;
        let d = dim as f64 + 2.0;
        let fourth = kind == KernelKind::Rbf4;
        // Full batches with a fixed trip count (so that the divisions vectorise too), then the
        // tail padded with zeros.
        let full = out.len() / LANES * LANES;
        let (head, tail) = out.split_at_mut(full);
        for (b, chunk) in head.chunks_exact_mut(LANES).enumerate() {
            let mut t = [0.0; LANES];
            for (l, tl) in t.iter_mut().enumerate() {
                *tl = r2(b * LANES + l) / sigma2;
            }
            kernel_batch(&t, chunk, fourth, d);
        }
        let mut t = [UNDERFLOW; LANES];
        for (l, tl) in t.iter_mut().take(tail.len()).enumerate() {
            *tl = r2(full + l) / sigma2;
        }
        kernel_batch(&t, tail, fourth, d);
    }
}

/// One batch of [`kernel_values`] from `t = r²/σ²`: `out` takes the first `out.len()` entries.
/// A function, not a closure, so that it inlines into the dispatched code (a closure is compiled
/// on its own, for the baseline instruction set).
#[inline(always)]
fn kernel_batch(t: &[f64; LANES], out: &mut [f64], fourth: bool, d: f64) {
    let mut e = *t;
    exp_neg_lanes(&mut e);
    for (l, o) in out.iter_mut().enumerate() {
        *o = if fourth { fourth_order(t[l], d, e[l]) } else { e[l] };
    }
}

/// Squared Euclidean distance of two points.
#[inline(always)]
pub(crate) fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum()
}

/// The symmetric `n × n` matrix of squared distances of the rows of `x` (row-major `n × p`),
/// stored column-major (equal to row-major by symmetry).
pub(crate) fn pairwise_sq_dists(x: &[f64], n: usize, p: usize) -> Vec<f64> {
    let mut d2 = vec![0.0; n * n];
    let fill = |(j, col): (usize, &mut [f64])| {
        let xj = &x[j * p..(j + 1) * p];
        for (i, v) in col.iter_mut().enumerate() {
            *v = sq_dist(&x[i * p..(i + 1) * p], xj);
        }
    };
    if n * n >= PARALLEL_ENTRIES {
        d2.par_chunks_mut(n.max(1)).enumerate().for_each(fill);
    } else {
        d2.chunks_mut(n.max(1)).enumerate().for_each(fill);
    }
    d2
}

/// The Gram matrix `Ω_ij = K(X_i, X_j)` from precomputed squared distances, plus `shift` on the
/// diagonal (`1/γ` gives `Z = Ω + I/γ`).
pub(crate) fn gram(d2: &[f64], n: usize, kind: KernelKind, sigma2: f64, dim: usize, shift: f64) -> Mat<f64> {
    debug_assert_eq!(d2.len(), n * n);
    let mut out = Mat::<f64>::zeros(n, n);
    for_each_column(&mut out, n * n >= PARALLEL_ENTRIES, |j, col| {
        kernel_values(col, kind, sigma2, dim, |i| d2[j * n + i]);
        col[j] += shift;
    });
    out
}

/// The lower triangle (diagonal included) of [`gram`]: all a Cholesky factorisation reads, at
/// half the kernel evaluations. The strict upper triangle is zero.
pub(crate) fn gram_lower(d2: &[f64], n: usize, kind: KernelKind, sigma2: f64, dim: usize, shift: f64) -> Mat<f64> {
    debug_assert_eq!(d2.len(), n * n);
    let mut out = Mat::<f64>::zeros(n, n);
    for_each_column(&mut out, n * n >= PARALLEL_ENTRIES, |j, col| {
        kernel_values(&mut col[j..], kind, sigma2, dim, |i| d2[j * n + j + i]);
        col[j] += shift;
    });
    out
}

/// The lower triangles of the [`KernelKind::Rbf`] and [`KernelKind::Rbf4`] systems at one
/// bandwidth, `(Ω + I·shift, Ω̃ + I·shift4)`, from one exponential per entry (the two kernels
/// share their Gaussian factor). Equal, entry for entry, to two calls of [`gram_lower`].
pub(crate) fn gram_lower_pair(d2: &[f64], n: usize, sigma2: f64, dim: usize, shift: f64, shift4: f64) -> (Mat<f64>, Mat<f64>) {
    debug_assert_eq!(d2.len(), n * n);
    let mut rbf = Mat::<f64>::zeros(n, n);
    let mut rbf4 = Mat::<f64>::zeros(n, n);
    let d = dim as f64 + 2.0;
    let each = |(j, (a, b)): (usize, (faer::ColMut<'_, f64>, faer::ColMut<'_, f64>))| {
        let (a, b) = (contiguous(a), contiguous(b));
        kernel_values(&mut a[j..], KernelKind::Rbf, sigma2, dim, |i| d2[j * n + j + i]);
        // The fourth-order kernel from the same exponentials, as `KernelKind::eval_sq`.
        for (i, (bi, &ai)) in b[j..].iter_mut().zip(&a[j..]).enumerate() {
            *bi = fourth_order(d2[j * n + j + i] / sigma2, d, ai);
        }
        a[j] += shift;
        b[j] += shift4;
    };
    if n * n >= PARALLEL_ENTRIES {
        rbf.par_col_iter_mut().zip(rbf4.par_col_iter_mut()).enumerate().for_each(each);
    } else {
        rbf.col_iter_mut().zip(rbf4.col_iter_mut()).enumerate().for_each(each);
    }
    (rbf, rbf4)
}

/// The cross kernel matrix `K_ij = K(X_i, Xq_j)` (`n × m`): column `j` is `k(Xq_j)`.
///
/// `x` is row-major `n × p`, `xq` row-major `m × p`.
pub(crate) fn cross_gram(x: &[f64], n: usize, xq: &[f64], m: usize, p: usize, kind: KernelKind, sigma2: f64) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(n, m);
    for_each_column(&mut out, n * m >= PARALLEL_ENTRIES, |j, col| {
        let z = &xq[j * p..(j + 1) * p];
        kernel_values(col, kind, sigma2, p, |i| sq_dist(&x[i * p..(i + 1) * p], z));
    });
    out
}

/// Sets `out[(i, j)] = value(i, j)` column by column, in parallel if asked.
pub(crate) fn fill_columns(out: &mut Mat<f64>, parallel: bool, value: impl Fn(usize, usize) -> f64 + Sync) {
    let each = |(j, mut col): (usize, faer::ColMut<'_, f64>)| {
        for i in 0..col.nrows() {
            col[i] = value(i, j);
        }
    };
    if parallel {
        out.par_col_iter_mut().enumerate().for_each(each);
    } else {
        out.col_iter_mut().enumerate().for_each(each);
    }
}

/// Calls `each(j, column j)` for every column of `out` (column-major, contiguous), in parallel
/// if asked.
fn for_each_column(out: &mut Mat<f64>, parallel: bool, each: impl Fn(usize, &mut [f64]) + Sync) {
    if parallel {
        out.par_col_iter_mut().enumerate().for_each(|(j, col)| each(j, contiguous(col)));
    } else {
        out.col_iter_mut().enumerate().for_each(|(j, col)| each(j, contiguous(col)));
    }
}

/// A column of a column-major matrix as a slice.
fn contiguous(col: faer::ColMut<'_, f64>) -> &mut [f64] {
    col.try_as_col_major_mut().expect("columns of an owned matrix are contiguous").as_slice_mut()
}

/// Squared-distance statistics that set the default bandwidth search range: the median squared
/// nearest-neighbour distance and the largest squared distance. Both are positive (a fallback
/// of `1` replaces a zero, e.g. when all inputs coincide).
pub(crate) fn distance_scales(d2: &[f64], n: usize) -> (f64, f64) {
    let mut nn: Vec<f64> = (0..n)
        .map(|j| (0..n).filter(|&i| i != j).map(|i| d2[j * n + i]).filter(|&v| v > 0.0).fold(f64::INFINITY, f64::min))
        .filter(|v| v.is_finite())
        .collect();
    let max = d2.iter().copied().fold(0.0, f64::max);
    if nn.is_empty() || max <= 0.0 {
        return (1.0, 1.0);
    }
    nn.sort_by(f64::total_cmp);
    (nn[nn.len() / 2], max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimator_rbf4_is_a_fourth_order_kernel() {
        // In 1-D with t = x/σ: ∫ K = c, ∫ t² K = 0 (fourth order); check by quadrature.
        let sigma2 = 0.7_f64;
        let (mut m0, mut m2, mut m4) = (0.0, 0.0, 0.0);
        let h = 1e-3;
        for k in -20_000..=20_000 {
            let x = k as f64 * h;
            let v = KernelKind::Rbf4.eval_sq(x * x, sigma2, 1) * h;
            m0 += v;
            m2 += x * x * v;
            m4 += x.powi(4) * v;
        }
        assert!(m0 > 0.1);
        assert!(m2.abs() < 1e-9 * m0, "second moment {m2}");
        assert!(m4.abs() > 1e-3, "fourth moment {m4}");
        // In 2-D the radial second moment ∫ ‖x‖² K d²x vanishes too.
        let mut r0 = 0.0;
        let mut r2 = 0.0;
        for k in 0..20_000 {
            let r = (k as f64 + 0.5) * h;
            let v = KernelKind::Rbf4.eval_sq(r * r, sigma2, 2) * r * h;
            r0 += v;
            r2 += r * r * v;
        }
        assert!(r2.abs() < 1e-9 * r0, "2-D second moment {r2}");
    }

    #[test]
    fn estimator_exp_neg_matches_the_standard_exp() {
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let t = i as f64 * 707.9 / 200_000.0 + 1e-3 * (i % 7) as f64;
            let (a, b) = (exp_neg(t), (-t).exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 4.0 * f64::EPSILON, "relative error {worst:e}");
        assert_eq!(exp_neg(0.0), 1.0);
        assert_eq!(exp_neg(1e6), 0.0);
        assert!(exp_neg(f64::NAN).is_nan());
    }

    #[test]
    fn estimator_batched_kernel_values_equal_the_scalar_ones() {
        // Whatever vector instructions the dispatcher picks, entry for entry equal (bits) to
        // `eval_sq`, including a tail shorter than a batch and values beyond the underflow.
        let r2: Vec<f64> = (0..1003).map(|i| if i % 97 == 0 { 0.0 } else { (i as f64 * 0.7311).powi(2) / 40.0 }).collect();
        for kind in [KernelKind::Rbf, KernelKind::Rbf4] {
            for (sigma2, dim) in [(0.04, 2), (1.3, 1), (0.9, 4)] {
                let mut out = vec![f64::NAN; r2.len()];
                kernel_values(&mut out, kind, sigma2, dim, |i| r2[i]);
                for (i, (&o, &r)) in out.iter().zip(&r2).enumerate() {
                    assert_eq!(o.to_bits(), kind.eval_sq(r, sigma2, dim).to_bits(), "{kind:?} σ² = {sigma2}, entry {i}");
                }
            }
        }
    }

    #[test]
    fn estimator_gram_is_symmetric_and_matches_cross_gram() {
        let x = [0.0, 0.0, 1.0, 0.5, -0.3, 2.0];
        let d2 = pairwise_sq_dists(&x, 3, 2);
        let g = gram(&d2, 3, KernelKind::Rbf, 1.5, 2, 0.25);
        let c = cross_gram(&x, 3, &x, 3, 2, KernelKind::Rbf, 1.5);
        for i in 0..3 {
            assert!((g[(i, i)] - 1.25).abs() < 1e-15);
            for j in 0..3 {
                assert_eq!(g[(i, j)], g[(j, i)]);
                if i != j {
                    assert!((g[(i, j)] - c[(i, j)]).abs() < 1e-15);
                }
            }
        }
        assert!((c[(0, 1)] - (-(1.0 + 0.25) / 1.5f64).exp()).abs() < 1e-15);
    }
}
