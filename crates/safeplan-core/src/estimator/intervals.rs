//! Bias-corrected confidence and prediction intervals (De Brabanter et al. 2011, as in the
//! LS-SVMlab 1.8 toolbox, with the corrections of docs/design.md, "Estimator").
//!
//! * Bias by double smoothing: `bias(x) = l(x)ᵀ m̃ − m̃(x)`, `m̃` a pilot LS-SVM with the
//!   fourth-order kernel [`KernelKind::Rbf4`], tuned by its own leave-one-out error or at the
//!   main fit's `(γ, σ)` ([`super::PilotBandwidth`]). `l(x)ᵀ m̃` is the main LS-SVM fitted to
//!   `m̃` (one more right-hand side of the same factorisation), evaluated at `x`.
//! * Noise variance: heteroscedastic
//!   `σ̂²(x) = max(S(x)ᵀe², 0) / (1 + S(x)ᵀ diag(LLᵀ − L − Lᵀ))`, `S` the smoother of a second
//!   LS-SVM fitted to the squared residuals `e²`; or homoscedastic
//!   `σ̂² = ‖(I − L)Y‖² / tr[(I − L)ᵀ(I − L)]`.
//! * Variance of the centre: `Σ_i w_i(x)² σ̂²(X_i)` with `w = l` (the paper) or the weights of the
//!   bias-corrected centre (see [`IntervalVariance`]).
//! * Intervals: `d̂ − bias ± z √Var` (confidence), `d̂ − bias ± z √(σ̂²(x) + Var)` (prediction).

use faer::{Mat, MatRef};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::fit::{Lssvm, System};
use super::kernel::{self, KernelKind};
use super::settings::IntervalVariance;
use super::smoother::{Form, Unpacked};
use super::tuning::{self, Axis, Choice, Cost, Stop, Target};
use crate::error::Result;

/// Floor of the heteroscedastic denominator `1 + S(x)ᵀ diag(LLᵀ − L − Lᵀ)`.
pub(crate) const DENOMINATOR_FLOOR: f64 = 1e-6;
/// Floor of noise variances, relative to the sample variance of the output.
pub(crate) const VARIANCE_FLOOR_REL: f64 = 1e-12;

/// The noise-variance model of one group of outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) enum Noise {
    /// One `σ̂²` per output.
    Homoscedastic {
        /// `σ̂²_j`.
        variance: Vec<f64>,
    },
    /// An LS-SVM with columns `e²_1, …, e²_k, g` (`g = diag(LLᵀ − L − Lᵀ)`).
    Heteroscedastic {
        /// The variance model.
        model: Lssvm,
    },
}

/// Relative agreement of the bias weights `Z⁻¹1/c` of a rebuilt smoother with the saved ones
/// ([`Group::rebuild_dense_smoothers`]): rounding, far below any change of inputs or
/// hyperparameters.
const REBUILD_TOL: f64 = 1e-9;

/// Everything the intervals of one group of outputs sharing a factorisation need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Group {
    /// The outputs (columns of `Y`) of this group.
    pub outputs: Vec<usize>,
    /// The main fit (with smoother).
    pub main: Lssvm,
    /// The bias pilot (fourth-order kernel, with smoother).
    pub pilot: Lssvm,
    /// The noise model.
    pub noise: Noise,
    /// Main fit at the training points, column-major `n × k`.
    pub fitted: Vec<f64>,
    /// The main LS-SVM fitted to the pilot's training values `m̃` (same factorisation): its
    /// prediction at `x` is `l(x)ᵀ m̃`, computed without forming `l(x)`. Support values,
    /// column-major `n × k`.
    pub smoothed_pilot_alpha: Vec<f64>,
    /// Bias terms of that fit (length `k`).
    pub smoothed_pilot_b: Vec<f64>,
    /// `σ̂²(X_i)`, column-major `n × k`.
    pub noise_train: Vec<f64>,
    /// Floor of the noise variance, one per output.
    pub noise_floor: Vec<f64>,
    /// LOO scores of the main fit, the pilot and the noise model (NaN where not tuned).
    pub scores: [f64; 3],
}

/// Interval ingredients of one group at `m` query points (each column-major `m × k`).
pub(crate) struct Parts {
    /// The LS-SVM prediction `d̂(x)`.
    pub fit: Vec<f64>,
    /// The estimated bias `l(x)ᵀ m̃ − m̃(x)`.
    pub bias: Vec<f64>,
    /// The variance of the interval centre.
    pub variance: Vec<f64>,
    /// The noise variance `σ̂²(x)`, when asked for.
    pub noise: Option<Vec<f64>>,
}

/// `aᵀ b` for `a` (`n × m`) and column-major `b` (`n × k`), column-major `m × k`.
fn at_b(a: MatRef<'_, f64>, b: &[f64], k: usize) -> Vec<f64> {
    let n = a.nrows();
    let out = a.transpose() * MatRef::from_column_major_slice(b, n, k);
    let m = a.ncols();
    let mut v = vec![0.0; m * k];
    for j in 0..k {
        for i in 0..m {
            v[j * m + i] = out[(i, j)];
        }
    }
    v
}

/// `Σ_i w_ij² d_ic` for the columns `j` of `w` (`n × m`) and `c` of column-major `d` (`n × k`):
/// column-major `m × k`, one pass over `w`.
fn weighted_squares(w: MatRef<'_, f64>, d: &[f64], k: usize) -> Vec<f64> {
    let (n, m) = (w.nrows(), w.ncols());
    let column = |j: usize| -> Vec<f64> {
        let col = w.col(j);
        (0..k).map(|c| (0..n).map(|i| col[i] * col[i] * d[c * n + i]).sum()).collect()
    };
    let per_query: Vec<Vec<f64>> =
        if n * m >= kernel::PARALLEL_ENTRIES { (0..m).into_par_iter().map(column).collect() } else { (0..m).map(column).collect() };
    (0..k).flat_map(|c| per_query.iter().map(move |q| q[c])).collect()
}

/// How the noise variance is estimated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum NoiseSpec {
    /// One `σ̂²` per output.
    Homoscedastic,
    /// A variance LS-SVM tuned (LOO, mean absolute error as in LS-SVMlab) on these `log10` axes,
    /// on at most [`NOISE_TUNING_SAMPLES`] evenly spaced samples.
    Heteroscedastic {
        /// Axis of `log10 γ`.
        gamma: Axis,
        /// Axis of `log10 σ²`; `None`: from the median nearest-neighbour distance of the tuning
        /// samples to `√10` times their diameter.
        sigma2: Option<Axis>,
    },
}

/// The variance model's `(γ, σ)` are tuned on at most this many samples (every `n/N`-th one).
///
/// Its targets, squared residuals, are so noisy that leave-one-out prefers heavy smoothing
/// (measured at `n = 1000`: `γ_v ≈ 0.02`), which a subsample resolves as well as the full set;
/// tuning on all `n` would cost fifteen to twenty `n × n` eigendecompositions, more than the rest
/// of a fixed-hyper-parameter fit (at 300 samples still 0.1 s, a third of a fixed fit at
/// `n = 2000`; 200 cost a third of that). The model is then fitted to all `n` samples with
/// `γ_v = γ_sub · N/n`: the LS-SVM objective `‖w‖² + γ Σ e_i²` weighs the data by `γ n`, so this
/// keeps the subsample's amount of smoothing. Below `N` samples nothing changes.
pub(crate) const NOISE_TUNING_SAMPLES: usize = 200;

/// `count` indices spread evenly over `0..n` (all of them when `count ≥ n`).
fn even_subsample(n: usize, count: usize) -> Vec<usize> {
    if count >= n {
        return (0..n).collect();
    }
    (0..count).map(|j| j * n / count).collect()
}

/// Sample variance (divisor `n − 1`).
pub(crate) fn sample_variance(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    v.iter().map(|t| (t - mean) * (t - mean)).sum::<f64>() / (n - 1.0).max(1.0)
}

/// Relative tolerance of [`Group::reproduces_fit`]: honest fits (exact and low-rank paths,
/// `n` from 60 to 2000, `γ` up to `1e10`) were measured below `2e-16`; the low-rank path's
/// refinement accepts corrections up to `1e-9` of a column when it stalls.
const FIT_CHECK_TOL: f64 = 1e-9;

/// Training rows at which [`Group::reproduces_fit`] checks a loaded fit.
const CHECKED_ROWS: usize = 16;

/// Whether every value is finite.
fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Lssvm {
    /// Whether every stored number is finite and the scales `γ`, `σ²` positive (a check of
    /// loaded models).
    fn values_finite(&self) -> bool {
        self.gamma.is_finite()
            && self.gamma > 0.0
            && self.sigma2.is_finite()
            && self.sigma2 > 0.0
            && finite(&self.alpha)
            && finite(&self.b)
            && self.smoother.as_ref().is_none_or(|s| finite(&s.packed) && finite(&s.eta_over_c) && s.gamma.is_finite())
    }
}

impl Group {
    /// Whether every stored number is finite, every scale positive and every variance `≥ 0`
    /// (a check of loaded estimators).
    pub fn values_finite(&self) -> bool {
        let noise = match &self.noise {
            Noise::Homoscedastic { variance } => variance.iter().all(|v| v.is_finite() && *v >= 0.0),
            Noise::Heteroscedastic { model } => model.values_finite(),
        };
        noise
            && self.main.values_finite()
            && self.pilot.values_finite()
            && finite(&self.fitted)
            && finite(&self.smoothed_pilot_alpha)
            && finite(&self.smoothed_pilot_b)
            && self.noise_train.iter().all(|v| v.is_finite() && *v >= 0.0)
            && self.noise_floor.iter().all(|v| v.is_finite() && *v > 0.0)
    }

    /// Leaves out the smoother matrices (up to `n(n + 1)/2` numbers each), which
    /// [`Group::rebuild_smoothers`] computes again: the compact saved form.
    pub fn strip_smoothers(&mut self) {
        for fit in [&mut self.main, &mut self.pilot] {
            if let Some(s) = fit.smoother.as_mut() {
                s.packed = Vec::new();
            }
        }
    }

    /// Whether a smoother matrix was left out ([`Group::strip_smoothers`]).
    pub fn has_stripped_smoother(&self) -> bool {
        [&self.main, &self.pilot].iter().any(|fit| fit.smoother.as_ref().is_some_and(|s| s.packed.is_empty()))
    }

    /// Computes the left-out smoother matrices again, from the training inputs' squared
    /// distances `d2` and the stored `γ`, `σ²`, with the solves [`Group::build`] ran (the main
    /// system with its `2k` right-hand sides, the pilot's with `k`). The bias weights `Z⁻¹1/c`
    /// must come out as stored, to [`REBUILD_TOL`] of their largest magnitude: otherwise the
    /// inputs or the hyperparameters are not those fitted, and `false` is returned.
    ///
    /// # Errors
    /// [`crate::Error::Singular`] when a system is not positive definite.
    pub fn rebuild_smoothers(&mut self, d2: &[f64], p: usize) -> Result<bool> {
        let k = self.outputs.len();
        for (fit, columns) in [(&mut self.main, 2 * k), (&mut self.pilot, k)] {
            let Some(stored) = fit.smoother.as_ref().filter(|s| s.packed.is_empty()) else {
                continue;
            };
            let Some(rebuilt) = fit.rebuild_smoother(d2, p, stored.form, columns)? else {
                return Ok(false);
            };
            let scale = stored.eta_over_c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let matches = rebuilt.form == stored.form
                && stored.eta_over_c.iter().zip(&rebuilt.eta_over_c).all(|(a, b)| (a - b).abs() <= REBUILD_TOL * scale);
            if !matches {
                return Ok(false);
            }
            fit.smoother = Some(rebuilt);
        }
        Ok(true)
    }

    /// Whether the main fit's kernel expansion `Σ_j α_j K(x_i, x_j) + b` equals the stored
    /// fitted value `y_i − α_i/γ` at [`CHECKED_ROWS`] training inputs spread over the set, to
    /// [`FIT_CHECK_TOL`] of the magnitude of the terms summed (`Σ_j |α_j| + |b| + |fitted_i|`,
    /// since `|K| ≤ 1`): the LS-SVM equations the fit solved, which a changed coefficient,
    /// bandwidth or input breaks. `O(CHECKED_ROWS · n · p)`.
    pub fn reproduces_fit(&self, x: &[f64], p: usize) -> bool {
        let (n, k) = (self.main.n, self.main.k);
        let rows: Vec<usize> = even_subsample(n, CHECKED_ROWS);
        let xq: Vec<f64> = rows.iter().flat_map(|&i| x[i * p..(i + 1) * p].iter().copied()).collect();
        let kq = kernel::cross_gram(x, n, &xq, rows.len(), p, self.main.kernel, self.main.sigma2);
        let pred = self.main.predict_from(kq.as_ref());
        (0..k).all(|c| {
            let mass: f64 = self.main.alpha[c * n..(c + 1) * n].iter().map(|a| a.abs()).sum::<f64>() + self.main.b[c].abs();
            rows.iter().enumerate().all(|(r, &i)| {
                let stored = self.fitted[c * n + i];
                (pred[c * rows.len() + r] - stored).abs() <= FIT_CHECK_TOL * (mass + stored.abs())
            })
        })
    }

    /// Fits one group of outputs: the main LS-SVM at `main`, the fourth-order pilot at `pilot`
    /// (both with smoother data), the main system once more on the pilot's training values (for
    /// the bias; the same factorisation solves `[Y | m̃]`), and the noise model.
    ///
    /// `yg` is column-major `n × k` (`k = outputs.len()`).
    ///
    /// # Errors
    /// [`crate::Error::Singular`] from the solves or the variance model's tuning.
    pub fn build(
        d2: &[f64],
        n: usize,
        p: usize,
        outputs: Vec<usize>,
        yg: Vec<f64>,
        main_choice: Choice,
        pilot_choice: Choice,
        noise: NoiseSpec,
        stop: Stop<'_>,
    ) -> Result<Group> {
        tuning::check(stop)?;
        let k = outputs.len();
        let (main_g, main_s2) = (main_choice.gamma, main_choice.sigma2);
        let (pilot_g, pilot_s2) = (pilot_choice.gamma, pilot_choice.sigma2);
        // Kernel matrices of small numerical rank: the low-rank fits (Lssvm::solve_lowrank).
        // The two factorisations are sequential pivot by pivot: run them side by side (in the
        // tests' exact mode, a thread-local switch, on this thread).
        let main_sys = System { d2, n, dim: p, kernel: KernelKind::Rbf, gamma: main_g, sigma2: main_s2 };
        let pilot_sys = System { kernel: KernelKind::Rbf4, gamma: pilot_g, sigma2: pilot_s2, ..main_sys };
        let pilot_factor = || pilot_sys.lowrank_factor();
        let main_factor = || main_sys.lowrank_factor();
        #[cfg(test)]
        let side_by_side = !super::fit::EXACT_ONLY.with(std::cell::Cell::get);
        #[cfg(not(test))]
        let side_by_side = true;
        let (pilot_f, main_f) = if side_by_side { rayon::join(pilot_factor, main_factor) } else { (pilot_factor(), main_factor()) };
        // The exact systems: the low-rank fits refine their coefficients on them, the others
        // factorise them. At one bandwidth (the pilot matching the main fit) both share their
        // exponentials.
        let (mut main_z, mut pilot_z) = if pilot_s2 == main_s2 {
            let (z, zp) = kernel::gram_lower_pair(d2, n, main_s2, p, 1.0 / main_g, 1.0 / pilot_g);
            (Some(z), Some(zp))
        } else {
            (None, None)
        };
        let pilot = {
            let z = pilot_z.take().unwrap_or_else(|| pilot_sys.z_lower());
            let lowrank = match &pilot_f {
                Some(f) => Lssvm::solve_lowrank(&pilot_sys, f.as_ref(), Some(z.as_ref()), &yg, k, true)?,
                None => None,
            };
            match lowrank {
                Some(fit) => fit,
                None => Lssvm::solve(&pilot_sys, z, &yg, k, Some(Form::Factor))?,
            }
        };
        drop(pilot_f);
        tuning::check(stop)?;
        let pilot_train = pilot.fitted(&yg);
        let mut rhs = yg.clone();
        rhs.extend_from_slice(&pilot_train);
        let both = {
            let z = main_z.take().unwrap_or_else(|| main_sys.z_lower());
            let lowrank = match &main_f {
                Some(f) => Lssvm::solve_lowrank(&main_sys, f.as_ref(), Some(z.as_ref()), &rhs, 2 * k, true)?,
                None => None,
            };
            match lowrank {
                Some(fit) => fit,
                None => Lssvm::solve(&main_sys, z, &rhs, 2 * k, Some(Form::Inverse))?,
            }
        };
        drop(main_f);
        tuning::check(stop)?;
        let smoothed_pilot_alpha = both.alpha[n * k..].to_vec();
        let smoothed_pilot_b = both.b[k..].to_vec();
        let main_fit = Lssvm { alpha: both.alpha[..n * k].to_vec(), b: both.b[..k].to_vec(), k, ..both };
        let floor: Vec<f64> = (0..k)
            .map(|c| VARIANCE_FLOOR_REL * sample_variance(&yg[c * n..(c + 1) * n]).max(f64::MIN_POSITIVE) + f64::MIN_POSITIVE)
            .collect();
        // diag(LLᵀ − L − Lᵀ): one pass over P, shared by the noise model and its training values.
        let gain = main_fit.residual_gain()?;
        let targets = noise_targets(&main_fit, &gain);
        let (noise, noise_score) = match noise {
            NoiseSpec::Homoscedastic => (Noise::Homoscedastic { variance: homoscedastic_variance(&main_fit, &gain) }, f64::NAN),
            NoiseSpec::Heteroscedastic { gamma, sigma2 } => {
                // Each output's mean absolute LOO error relative to its mean squared residual;
                // the last column (the denominator's g) is carried along, not scored.
                let mut weights: Vec<f64> =
                    (0..k).map(|c| 1.0 / (targets[c * n..(c + 1) * n].iter().sum::<f64>() / n as f64).max(floor[c])).collect();
                weights.push(0.0);
                let idx = even_subsample(n, NOISE_TUNING_SAMPLES);
                let ns = idx.len();
                let (d2s, ts) = if ns == n {
                    (d2.to_vec(), targets.clone())
                } else {
                    (
                        idx.iter().flat_map(|&j| idx.iter().map(move |&i| d2[j * n + i])).collect(),
                        (0..=k).flat_map(|c| idx.iter().map(move |&i| (c, i))).map(|(c, i)| targets[c * n + i]).collect(),
                    )
                };
                let sigma2 = sigma2.unwrap_or_else(|| {
                    let (nn2, diam2) = kernel::distance_scales(&d2s, ns);
                    Axis::Range(nn2.log10(), (10.0 * diam2).log10().max(nn2.log10()))
                });
                let t = Target { y: &ts, k: k + 1, weights, cost: Cost::Mae };
                let mut c = tuning::tune(&d2s, ns, p, KernelKind::Rbf, &t, gamma, sigma2, stop)?;
                tuning::check(stop)?;
                drop(d2s);
                c.gamma *= ns as f64 / n as f64;
                let sys = System { d2, n, dim: p, kernel: KernelKind::Rbf, gamma: c.gamma, sigma2: c.sigma2 };
                let model = Lssvm::fit_auto(&sys, &targets, k + 1, None)?;
                (Noise::Heteroscedastic { model }, c.score)
            }
        };
        let noise_train = Group::noise_at_training(&noise, &targets, n, k, &floor);
        Ok(Group {
            fitted: main_fit.fitted(&yg),
            outputs,
            main: main_fit,
            pilot,
            smoothed_pilot_alpha,
            smoothed_pilot_b,
            noise,
            noise_train,
            noise_floor: floor,
            scores: [main_choice.score, pilot_choice.score, noise_score],
        })
    }

    /// The noise variance at the training points and the floor, from the variance model's
    /// `targets` ([`noise_targets`] of the main fit, `n × (k + 1)`).
    pub fn noise_at_training(noise: &Noise, targets: &[f64], n: usize, k: usize, floor: &[f64]) -> Vec<f64> {
        match noise {
            Noise::Homoscedastic { variance } => (0..n * k).map(|t| variance[t / n].max(floor[t / n])).collect(),
            Noise::Heteroscedastic { model } => {
                // Fitted values of the variance model: targets − α/γ.
                let f = model.fitted(targets);
                (0..n * k)
                    .map(|t| {
                        let (i, j) = (t % n, t / n);
                        let den = (1.0 + f[k * n + i]).max(DENOMINATOR_FLOOR);
                        (f[t].max(0.0) / den).max(floor[j])
                    })
                    .collect()
            }
        }
    }

    /// Unpacks the smoothers (the pilot's only for the corrected centre): once per call, not per
    /// chunk of queries.
    ///
    /// # Errors
    /// [`crate::Error::NotFitted`] without smoother data.
    pub fn prepare(&self, kind: IntervalVariance) -> Result<Prepared<'_>> {
        fn unpack(model: &Lssvm) -> Result<Unpacked<'_>> {
            model.smoother.as_ref().map(|s| s.unpack(model.n)).ok_or(crate::Error::NotFitted)
        }
        let main = unpack(&self.main)?;
        let pilot = if kind == IntervalVariance::CorrectedCentre { Some(unpack(&self.pilot)?) } else { None };
        Ok(Prepared { main, pilot })
    }

    /// The interval ingredients at the row-major `m × p` queries `xq`, with `prep` from
    /// [`Group::prepare`] for the same interval variance.
    pub fn parts(&self, x: &[f64], p: usize, xq: &[f64], want_noise: bool, prep: &Prepared<'_>) -> Parts {
        let n = self.main.n;
        let k = self.main.k;
        let m = xq.len() / p.max(1);
        let kq = kernel::cross_gram(x, n, xq, m, p, self.main.kernel, self.main.sigma2);
        let fit = self.main.predict_from(kq.as_ref());
        let kp = if self.pilot.sigma2 == self.main.sigma2 {
            // Same bandwidth (the pilot matches the main fit): reuse the exponentials.
            let c = 2.0 / ((p as f64 + 2.0) * self.main.sigma2);
            par_from_fn(n, m, |i, j| {
                let r2 = kernel::sq_dist(&x[i * p..(i + 1) * p], &xq[j * p..(j + 1) * p]);
                (1.0 - c * r2) * kq[(i, j)]
            })
        } else {
            kernel::cross_gram(x, n, xq, m, p, KernelKind::Rbf4, self.pilot.sigma2)
        };
        let pilot_x = self.pilot.predict_from(kp.as_ref());
        let lm = at_b(kq.as_ref(), &self.smoothed_pilot_alpha, k);
        let bias: Vec<f64> = (0..m * k).map(|t| lm[t] + self.smoothed_pilot_b[t / m] - pilot_x[t]).collect();
        // Low-rank smoothers (Form::LowRank) apply in `4 n r` flops per query, dense ones in `2 n²`.
        let l = prep.main.rows(kq);
        let w = match &prep.pilot {
            None => l,
            Some(pilot) => {
                // w = l − L̃ᵀl + m̃(x) = P̃ (k̃(x) + l/γ̃) + Z̃⁻¹1/c̃, in k̃'s storage.
                let mut arg = kp;
                let inv = 1.0 / self.pilot.gamma;
                let each = |(mut a, l): (faer::ColMut<'_, f64>, faer::ColRef<'_, f64>)| {
                    for i in 0..a.nrows() {
                        a[i] += l[i] * inv;
                    }
                };
                if n * m >= kernel::PARALLEL_ENTRIES {
                    arg.par_col_iter_mut().zip(l.par_col_iter()).for_each(each);
                } else {
                    arg.col_iter_mut().zip(l.col_iter()).for_each(each);
                }
                drop(l);
                pilot.rows(arg)
            }
        };
        let variance = weighted_squares(w.as_ref(), &self.noise_train, k);
        let noise = if want_noise {
            Some(match &self.noise {
                Noise::Homoscedastic { variance } => (0..m * k).map(|t| variance[t / m].max(self.noise_floor[t / m])).collect(),
                Noise::Heteroscedastic { model } => {
                    let kv = kernel::cross_gram(x, n, xq, m, p, model.kernel, model.sigma2);
                    let t = model.predict_from(kv.as_ref());
                    (0..m * k)
                        .map(|s| {
                            let (i, j) = (s % m, s / m);
                            let den = (1.0 + t[k * m + i]).max(DENOMINATOR_FLOOR);
                            (t[s].max(0.0) / den).max(self.noise_floor[j])
                        })
                        .collect()
                }
            })
        } else {
            None
        };
        Parts { fit, bias, variance, noise }
    }
}

/// `Mat::from_fn` for the `n × m` query-side matrices, column by column in parallel when large.
fn par_from_fn(n: usize, m: usize, value: impl Fn(usize, usize) -> f64 + Sync) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(n, m);
    kernel::fill_columns(&mut out, n * m >= kernel::PARALLEL_ENTRIES, value);
    out
}

/// A group's smoothers unpacked for one call's queries.
pub(crate) struct Prepared<'a> {
    /// The main fit's `P`.
    main: Unpacked<'a>,
    /// The pilot's factor (corrected centre only).
    pilot: Option<Unpacked<'a>>,
}

/// The targets of the heteroscedastic variance model, column-major `n × (k + 1)`: the squared
/// residuals `e² = (α/γ)²` of each output, then `g = diag(LLᵀ − L − Lᵀ)` (`gain`, from
/// [`Lssvm::residual_gain`]).
pub(crate) fn noise_targets(main: &Lssvm, gain: &[f64]) -> Vec<f64> {
    let mut t: Vec<f64> = main.alpha.iter().map(|a| (a / main.gamma) * (a / main.gamma)).collect();
    t.extend_from_slice(gain);
    t
}

/// The homoscedastic `σ̂²_j = ‖e_j‖² / tr[(I − L)ᵀ(I − L)]` of every output of `main`, with
/// `gain` from [`Lssvm::residual_gain`].
pub(crate) fn homoscedastic_variance(main: &Lssvm, gain: &[f64]) -> Vec<f64> {
    let n = main.n;
    let trace: f64 = gain.iter().map(|gi| 1.0 + gi).sum::<f64>().max(DENOMINATOR_FLOOR);
    (0..main.k).map(|j| main.alpha[j * n..(j + 1) * n].iter().map(|a| (a / main.gamma) * (a / main.gamma)).sum::<f64>() / trace).collect()
}
