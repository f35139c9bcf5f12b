//! The smoother data of an LS-SVM fit (`P` in one of three forms) and its products.
//!
//! At any point `x`, `d̂(x) = l(x)ᵀ Y` with `l(x) = P k(x) + Z⁻¹1/c`,
//! `P = Z⁻¹ − Z⁻¹11ᵀZ⁻¹/c`, `c = 1ᵀZ⁻¹1`; its entries sum to one. On the training points the
//! smoother matrix is `L = I − P/γ`, so the residuals are `(I − L)Y = α/γ`.

use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

use super::linalg::add_columnwise;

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
    /// factorisation `Ω ≈ F Fᵀ` of rank `r` (see [`super::fit::Lssvm::solve_lowrank`]): any fit whose
    /// kernel matrix has a small numerical rank. `packed` holds `W` column by column; the
    /// training smoother is `L = W Wᵀ`.
    LowRank,
}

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
    pub(crate) fn pack(p: MatRef<'_, f64>) -> Vec<f64> {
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
            add_columnwise(&mut l, eta_over_c);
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
