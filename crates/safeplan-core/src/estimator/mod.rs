//! The disturbance estimator: LS-SVM regression with bias-corrected confidence and prediction
//! intervals (paper §III-A, Alg. 4; docs/design.md, "Estimator").
//!
//! Given samples `(X_i, Y_i)` of the disturbance (`X` row-major `n × p`, `Y` row-major `n × q`,
//! one column per disturbance component), [`Estimator::fit`] fits one LS-SVM per component with
//! the RBF kernel `exp(−‖x − z‖²/σ²)`, tunes `(γ, σ)` by closed-form leave-one-out, fits a
//! fourth-order-kernel pilot for the bias and a variance model for the noise, and returns a
//! [`FittedEstimator`] that answers predictions and intervals at any points.
//!
//! What is shared between components: with
//! [`EstimatorSettings::share_hyperparameters`] (the default) all components use one `(γ, σ)`,
//! chosen by the sum of their LOO errors normalised by each component's variance, so one Cholesky
//! factorisation of `Ω + I/γ` (and one `P`) serves all of them; likewise one pilot `(γ̃, σ̃)` and
//! one variance model `(γ_v, σ_v)`. Otherwise each component is tuned and factorised alone.
//!
//! Files: `kernel` (kernels, [`KernelKind`]), `fit` (the solve), `tuning` (LOO search),
//! `smoother` (`P` and its products), `linalg` (matrix helpers), `intervals` (bias, variance, bands), `lowrank` (pivoted Cholesky
//! for the low-rank fits of wide kernels), `normal` (quantiles), `settings`.
//!
//! # Measured coverage
//!
//! Nominal 0.95; `y = sinc(x) + s(x) ε` (normalised sinc), `x = linspace(−3, 3, 301)`, 200
//! seeded replications, evaluated at 101 points of `[−2.5, 2.5]`; "Sinc" has `s = 0.1`,
//! "HetSinc" `s(x) = 0.05 + 0.1 (x + 3)/6`; default heteroscedastic noise model. Monte Carlo
//! standard error about 0.007 for the pointwise means.
//!
//! | problem, pilot, `(γ, σ)` tuned on | CI, paper variance | CI, corrected centre | simultaneous (corrected) | prediction |
//! |---|---|---|---|---|
//! | Sinc, `Tuned`, same data | 0.929 | 0.937 | 0.97 | 0.946 |
//! | Sinc, `MatchMain`, same data | 0.921 | 0.938 | 0.975 | 0.946 |
//! | HetSinc, `Tuned`, same data | 0.928 | 0.940 | 0.965 | 0.949 |
//! | HetSinc, `MatchMain`, same data | 0.923 | 0.940 | 0.975 | 0.949 |
//! | Sinc, `Tuned`, independent data | 0.922 | 0.949 | 0.975 | 0.948 |
//! | Sinc, `MatchMain`, independent data | 0.939 | 0.954 | 0.98 | 0.947 |
//!
//! Since the pilot follows the main fit when `(γ, σ)` are both given, the "`Tuned`, independent
//! data" configuration now fits the "`MatchMain`, independent data" row. The variance model
//! was tuned on all 301 samples for this table (now on 300 of them; 20 replications: CI 0.921,
//! prediction 0.947, as before within the Monte Carlo error).
//!
//! The paper's variance (`Σ l_i² σ̂²`) ignores the variance the bias estimate adds to the
//! centre: that is the main cause of its under-coverage, and
//! [`IntervalVariance::CorrectedCentre`] (the default) removes it. What remains (≈ 0.01) is the
//! effect of choosing `(γ, σ)` on the same data (the independent-data rows). The prediction
//! intervals needed the bandwidth search to start at the median nearest-neighbour distance:
//! below it the variance model could nearly interpolate the squared residuals unseen by
//! leave-one-out (pointwise `σ̂²` off by `e^{±0.5}`), and prediction intervals covered 0.93.
//!
//! # Example
//! ```
//! use safeplan_core::estimator::{Estimator, EstimatorSettings};
//! let x: Vec<f64> = (0..40).map(|i| i as f64 / 39.0).collect();
//! let y: Vec<f64> = x.iter().map(|t| (6.0 * t).sin()).collect();
//! let est = Estimator::fit(&x, 40, 1, &y, 1, &EstimatorSettings::default()).unwrap();
//! let (lo, hi) = est.confidence_interval(&[0.5], 0.05, false).unwrap();
//! assert!(lo[0] < hi[0]);
//! ```

mod fit;
mod intervals;
mod kernel;
mod linalg;
mod lowrank;
mod normal;
mod settings;
mod smoother;
mod tuning;

#[cfg(test)]
mod tests;

use serde::{Deserialize, Serialize};

pub use kernel::KernelKind;
pub use normal::{normal_quantile, sidak_alpha};
pub use settings::{EstimatorSettings, IntervalVariance, PilotBandwidth};

use crate::error::{ensure_finite, Error, Result};
use fit::Lssvm;
use intervals::{Group, Noise, NoiseSpec};
pub use tuning::Stop;
use tuning::{Axis, Cost, Target};

/// Largest training set accepted. Fitting costs `O(n³)` time; measured peak memory is about
/// `5 n²` doubles with `(γ, σ)` given (≈ 4 GB at the limit) and `23 n²` when they are tuned (two
/// tuning threads; ≈ 18 GB at the limit). A fitted estimator stores two packed `n × n` matrices
/// per group of outputs.
pub const MAX_SAMPLES: usize = 10_000;

/// The first bytes of a saved estimator ([`FittedEstimator::to_bytes`]): a magic word and a
/// version. Bump the last byte whenever [`FittedEstimator`] (or what it holds) changes shape, so
/// that old bytes are refused with a clear error instead of being misread (postcard records no
/// field names). Version 2: a CRC-32 at the end (`crate::integrity`).
const SAVED_FORMAT: &[u8; 8] = b"spestm\x00\x02";

/// Queries are evaluated in chunks of this many points (bounds the `n × m` work matrices).
const QUERY_CHUNK: usize = 512;

/// The hyper-parameters chosen for one output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Hyperparameters {
    /// `(γ, σ)` of the main fit.
    pub main: (f64, f64),
    /// `(γ, σ)` of the fourth-order bias pilot.
    pub pilot: (f64, f64),
    /// `(γ, σ)` of the heteroscedastic variance model (`None` when homoscedastic).
    pub variance: Option<(f64, f64)>,
    /// The normalised mean squared LOO residual of the main fit (its tuning score; NaN when
    /// `γ` and `σ` were both given).
    pub loo_score: f64,
}

/// Fits the estimator. See the [module documentation](self).
#[derive(Debug, Clone, Copy, Default)]
pub struct Estimator;

impl Estimator {
    /// Fits the LS-SVM(s), the bias pilot(s) and the noise model(s).
    ///
    /// # Arguments
    /// * `x` — inputs, row-major `n × p`.
    /// * `y` — outputs (disturbance samples), row-major `n × q`.
    /// * `settings` — see [`EstimatorSettings`]; `regularization` and `bandwidth` fix the main
    ///   fit. With both given the pilot uses them too (as [`PilotBandwidth::MatchMain`]) and the
    ///   fit costs three Cholesky factorisations (no eigendecomposition of `n × n` matrices); the
    ///   variance model is always tuned, on at most 200 samples.
    ///
    /// # Errors
    /// * [`Error::DimensionMismatch`] for `n < 3`, `p = 0`, `q = 0` or wrong lengths.
    /// * [`Error::InvalidParameter`] for non-finite data or invalid settings.
    /// * [`Error::ResourceLimit`] for `n >` [`MAX_SAMPLES`].
    /// * [`Error::Singular`] when `Ω + I/γ` is not numerically positive definite (a too large
    ///   `γ`, or a tiny bandwidth with duplicated inputs).
    pub fn fit(x: &[f64], n: usize, p: usize, y: &[f64], q: usize, settings: &EstimatorSettings) -> Result<FittedEstimator> {
        Estimator::fit_with_stop(x, n, p, y, q, settings, &|| false)
    }

    /// [`Estimator::fit`] that polls `stop` between its pieces of work (each at most one
    /// `n × n` eigendecomposition of the tuning or one factorisation of a fit; seconds at
    /// `n` in the thousands) and gives up once it returns `true`.
    ///
    /// # Errors
    /// As [`Estimator::fit`], and [`Error::Interrupted`] when `stop` returned `true`.
    pub fn fit_with_stop(
        x: &[f64],
        n: usize,
        p: usize,
        y: &[f64],
        q: usize,
        settings: &EstimatorSettings,
        stop: Stop<'_>,
    ) -> Result<FittedEstimator> {
        settings.validate()?;
        if n < 3 {
            return Err(Error::dims("x", "at least 3 samples", format!("n = {n}")));
        }
        if p == 0 || q == 0 {
            return Err(Error::dims("data", "at least one input and one output column", format!("p = {p}, q = {q}")));
        }
        if n > MAX_SAMPLES {
            return Err(Error::ResourceLimit(format!("the estimator accepts at most {MAX_SAMPLES} samples (O(n²) memory), got {n}")));
        }
        if x.len() != n * p {
            return Err(Error::dims("x", format!("shape ({n}, {p}), i.e. length {}", n * p), format!("length {}", x.len())));
        }
        if y.len() != n * q {
            return Err(Error::dims("y", format!("shape ({n}, {q}), i.e. length {}", n * q), format!("length {}", y.len())));
        }
        ensure_finite("x", x)?;
        ensure_finite("y", y)?;

        tuning::check(stop)?;
        let d2 = kernel::pairwise_sq_dists(x, n, p);
        tuning::check(stop)?;
        let lg = |v: f64| v.log10();
        let main_fixed = settings.regularization.is_some() && settings.bandwidth.is_some();
        // The default bandwidth range (an O(n²) pass over the distances) only serves a search:
        // the main fit's σ, or a tuned pilot.
        let searched = settings.bandwidth.is_none() || (matches!(settings.pilot_bandwidth, PilotBandwidth::Tuned) && !main_fixed);
        let sigma2_range = match settings.bandwidth_range {
            Some([lo, hi]) => (lg(lo * lo), lg(hi * hi)),
            None if searched => {
                let (nn2, diam2) = kernel::distance_scales(&d2, n);
                (lg(nn2), lg(10.0 * diam2))
            }
            None => (f64::NAN, f64::NAN),
        };
        let range = Axis::Range(sigma2_range.0, sigma2_range.1.max(sigma2_range.0));
        let gamma_range = Axis::Range(lg(settings.regularization_range[0]), lg(settings.regularization_range[1]));
        let main_gamma = settings.regularization.map_or(gamma_range, |g| Axis::Fixed(lg(g)));
        let main_sigma2 = settings.bandwidth.map_or(range, |s| Axis::Fixed(lg(s * s)));

        let partition: Vec<Vec<usize>> =
            if settings.share_hyperparameters { vec![(0..q).collect()] } else { (0..q).map(|j| vec![j]).collect() };
        let mut groups = Vec::with_capacity(partition.len());
        for outputs in partition {
            let k = outputs.len();
            let yg: Vec<f64> = outputs.iter().flat_map(|&j| (0..n).map(move |i| y[i * q + j])).collect();
            let var: Vec<f64> = (0..k).map(|c| intervals::sample_variance(&yg[c * n..(c + 1) * n])).collect();
            // Each output's LOO error counts relative to its variance (constant outputs count 1).
            let weights: Vec<f64> = var.iter().map(|&v| if v > 0.0 { 1.0 / v } else { 1.0 }).collect();
            let target = Target { y: &yg, k, weights, cost: Cost::Mse };
            let main_choice = tuning::tune(&d2, n, p, KernelKind::Rbf, &target, main_gamma, main_sigma2, stop)?;
            // With the main fit's (γ, σ) both given, the pilot matches them: tuning it would cost
            // twenty eigendecompositions, far more than the fixed fit itself.
            let pilot_choice = match settings.pilot_bandwidth {
                PilotBandwidth::Tuned if !main_fixed => tuning::tune(&d2, n, p, KernelKind::Rbf4, &target, gamma_range, range, stop)?,
                PilotBandwidth::Tuned | PilotBandwidth::MatchMain => tuning::Choice { score: f64::NAN, ..main_choice },
            };
            let noise = if settings.heteroscedastic {
                NoiseSpec::Heteroscedastic { gamma: gamma_range, sigma2: settings.bandwidth_range.map(|_| range) }
            } else {
                NoiseSpec::Homoscedastic
            };
            groups.push(Group::build(&d2, n, p, outputs, yg, main_choice, pilot_choice, noise, stop)?);
        }
        let mut map = vec![(0, 0); q];
        for (g, group) in groups.iter().enumerate() {
            for (c, &j) in group.outputs.iter().enumerate() {
                map[j] = (g, c);
            }
        }
        Ok(FittedEstimator { settings: settings.clone(), n, p, q, x: x.to_vec(), groups, map })
    }
}

/// A fitted estimator: predictions, intervals and diagnostics at arbitrary points.
///
/// All point arrays are row-major `m × p`; all results are row-major `m × q`. Serialisable with
/// serde (exact: [`FittedEstimator::to_bytes`] / [`FittedEstimator::from_bytes`] round-trip every
/// bit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedEstimator {
    settings: EstimatorSettings,
    n: usize,
    p: usize,
    q: usize,
    /// Training inputs, row-major `n × p`.
    x: Vec<f64>,
    groups: Vec<Group>,
    /// Output `j` is column `map[j].1` of group `map[j].0`.
    map: Vec<(usize, usize)>,
}

/// Which ingredients an evaluation needs.
#[derive(Clone, Copy)]
struct Want {
    noise: bool,
}

/// Interval ingredients at `m` points, row-major `m × q`.
struct Evaluated {
    fit: Vec<f64>,
    bias: Vec<f64>,
    variance: Vec<f64>,
    noise: Vec<f64>,
}

impl FittedEstimator {
    /// Number of training samples `n`.
    pub fn n_samples(&self) -> usize {
        self.n
    }

    /// Input dimension `p`.
    pub fn input_dim(&self) -> usize {
        self.p
    }

    /// Output dimension `q`.
    pub fn output_dim(&self) -> usize {
        self.q
    }

    /// The settings of the fit.
    pub fn settings(&self) -> &EstimatorSettings {
        &self.settings
    }

    /// Training inputs, row-major `n × p`.
    pub fn training_inputs(&self) -> &[f64] {
        &self.x
    }

    /// Checks a query array and returns the number of points.
    fn check_points(&self, x: &[f64]) -> Result<usize> {
        if x.len() % self.p != 0 {
            return Err(Error::dims(
                "x",
                format!("shape (m, {}), i.e. a length divisible by {}", self.p, self.p),
                format!("length {}", x.len()),
            ));
        }
        ensure_finite("x", x)?;
        Ok(x.len() / self.p)
    }

    /// Checks a significance level.
    fn check_alpha(alpha: f64) -> Result<()> {
        if alpha.is_finite() && alpha > 0.0 && alpha < 1.0 {
            Ok(())
        } else {
            Err(Error::invalid("alpha", format!("the significance level must lie in (0, 1), got {alpha}")))
        }
    }

    /// Per output `j`, a value of group `map[j].0` at column `map[j].1`.
    fn per_output<T: Copy>(&self, f: impl Fn(&Group, usize) -> T) -> Vec<T> {
        self.map.iter().map(|&(g, c)| f(&self.groups[g], c)).collect()
    }

    /// Converts a column-major `rows × k` block of group `g` into row-major `rows × q` output.
    fn scatter(&self, g: usize, block: &[f64], rows: usize, out: &mut [f64], row0: usize) {
        for (c, &j) in self.groups[g].outputs.iter().enumerate() {
            for i in 0..rows {
                out[(row0 + i) * self.q + j] = block[c * rows + i];
            }
        }
    }

    /// Evaluates fit, bias, centre variance and (optionally) noise at the queries.
    fn evaluate(&self, x: &[f64], want: Want) -> Result<Evaluated> {
        let m = self.check_points(x)?;
        let mut e = Evaluated {
            fit: vec![0.0; m * self.q],
            bias: vec![0.0; m * self.q],
            variance: vec![0.0; m * self.q],
            noise: vec![0.0; if want.noise { m * self.q } else { 0 }],
        };
        let kind = self.settings.interval_variance;
        let prep = self.groups.iter().map(|g| g.prepare(kind)).collect::<Result<Vec<_>>>()?;
        for start in (0..m).step_by(QUERY_CHUNK) {
            let end = (start + QUERY_CHUNK).min(m);
            let xq = &x[start * self.p..end * self.p];
            let rows = end - start;
            for (g, group) in self.groups.iter().enumerate() {
                let parts = group.parts(&self.x, self.p, xq, want.noise, &prep[g]);
                self.scatter(g, &parts.fit, rows, &mut e.fit, start);
                self.scatter(g, &parts.bias, rows, &mut e.bias, start);
                self.scatter(g, &parts.variance, rows, &mut e.variance, start);
                if let Some(noise) = &parts.noise {
                    self.scatter(g, noise, rows, &mut e.noise, start);
                }
            }
        }
        Ok(e)
    }

    /// The LS-SVM prediction `d̂(x)` (without bias correction).
    ///
    /// # Returns
    /// Row-major `m × q`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `x.len()` is not a multiple of `p`;
    /// [`Error::InvalidParameter`] for non-finite values.
    pub fn predict(&self, x: &[f64]) -> Result<Vec<f64>> {
        let m = self.check_points(x)?;
        let mut out = vec![0.0; m * self.q];
        for start in (0..m).step_by(QUERY_CHUNK) {
            let end = (start + QUERY_CHUNK).min(m);
            let xq = &x[start * self.p..end * self.p];
            for (g, group) in self.groups.iter().enumerate() {
                let kq = kernel::cross_gram(&self.x, self.n, xq, end - start, self.p, group.main.kernel, group.main.sigma2);
                let v = group.main.predict_from(kq.as_ref());
                self.scatter(g, &v, end - start, &mut out, start);
            }
        }
        Ok(out)
    }

    /// The estimated smoothing bias `bias(x) = l(x)ᵀ m̃ − m̃(x)` of [`FittedEstimator::predict`]
    /// (double smoothing with the fourth-order pilot `m̃`); the interval centre is
    /// `predict(x) − bias(x)`.
    ///
    /// # Returns
    /// Row-major `m × q`.
    ///
    /// # Errors
    /// As [`FittedEstimator::predict`].
    pub fn bias_correction(&self, x: &[f64]) -> Result<Vec<f64>> {
        Ok(self.evaluate(x, Want { noise: false })?.bias)
    }

    /// The estimated noise variance `σ̂²(x)` (constant per output when homoscedastic).
    ///
    /// # Returns
    /// Row-major `m × q`.
    ///
    /// # Errors
    /// As [`FittedEstimator::predict`].
    pub fn noise_variance(&self, x: &[f64]) -> Result<Vec<f64>> {
        Ok(self.evaluate(x, Want { noise: true })?.noise)
    }

    /// The standard error of the interval centre, `√Var(x)` (see [`IntervalVariance`]).
    ///
    /// # Returns
    /// Row-major `m × q`.
    ///
    /// # Errors
    /// As [`FittedEstimator::predict`].
    pub fn standard_error(&self, x: &[f64]) -> Result<Vec<f64>> {
        Ok(self.evaluate(x, Want { noise: false })?.variance.into_iter().map(f64::sqrt).collect())
    }

    /// Bias-corrected confidence intervals for the disturbance `d(x)`:
    /// `d̂(x) − bias(x) ± z √Var(x)`.
    ///
    /// # Arguments
    /// * `x` — query points, row-major `m × p`.
    /// * `alpha` — significance level in `(0, 1)` (0.05 for 95 % intervals).
    /// * `simultaneous` — `false`: pointwise, `z = z_{1−α/2}`; `true`: the band holds jointly at
    ///   all `m · q` values with probability at least `1 − α` (Šidák: each interval at level
    ///   [`sidak_alpha`]`(α, m·q)`). Use it when taking a supremum over points.
    ///
    /// # Returns
    /// `(lower, upper)`, each row-major `m × q`. Valid only where there is data: far from the
    /// training inputs (see [`FittedEstimator::nearest_data_distance`]) the band is narrow and
    /// meaningless.
    ///
    /// # Errors
    /// As [`FittedEstimator::predict`]; [`Error::InvalidParameter`] for `alpha` outside `(0, 1)`.
    pub fn confidence_interval(&self, x: &[f64], alpha: f64, simultaneous: bool) -> Result<(Vec<f64>, Vec<f64>)> {
        Self::check_alpha(alpha)?;
        let e = self.evaluate(x, Want { noise: false })?;
        let level = if simultaneous { sidak_alpha(alpha, e.fit.len()) } else { alpha };
        let z = normal_quantile(1.0 - 0.5 * level);
        Ok(Self::band(&e, z, |i| e.variance[i]))
    }

    /// Bias-corrected prediction intervals for a new observation at `x`:
    /// `d̂(x) − bias(x) ± z_{1−α/2} √(σ̂²(x) + Var(x))` (pointwise).
    ///
    /// # Returns
    /// `(lower, upper)`, each row-major `m × q`.
    ///
    /// # Errors
    /// As [`FittedEstimator::confidence_interval`].
    pub fn prediction_interval(&self, x: &[f64], alpha: f64) -> Result<(Vec<f64>, Vec<f64>)> {
        Self::check_alpha(alpha)?;
        let e = self.evaluate(x, Want { noise: true })?;
        let z = normal_quantile(1.0 - 0.5 * alpha);
        Ok(Self::band(&e, z, |i| e.variance[i] + e.noise[i]))
    }

    /// `centre ± z √var`.
    fn band(e: &Evaluated, z: f64, var: impl Fn(usize) -> f64) -> (Vec<f64>, Vec<f64>) {
        (0..e.fit.len())
            .map(|i| {
                let c = e.fit[i] - e.bias[i];
                let h = z * var(i).max(0.0).sqrt();
                (c - h, c + h)
            })
            .unzip()
    }

    /// Closed-form leave-one-out residuals `Y_i − d̂_{−i}(X_i) = α_i / P_ii` of the main fit.
    ///
    /// # Returns
    /// Row-major `n × q`.
    pub fn loo_residuals(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.n * self.q];
        for (g, group) in self.groups.iter().enumerate() {
            if let Some(r) = group.main.loo_residuals() {
                self.scatter(g, &r, self.n, &mut out, 0);
            }
        }
        out
    }

    /// The main fit at the training points, `L Y` (row-major `n × q`).
    pub fn fitted_values(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.n * self.q];
        for (g, group) in self.groups.iter().enumerate() {
            self.scatter(g, &group.fitted, self.n, &mut out, 0);
        }
        out
    }

    /// The regularisation `γ` of each output's main fit (length `q`).
    pub fn regularization(&self) -> Vec<f64> {
        self.per_output(|g, _| g.main.gamma)
    }

    /// The bandwidth `σ` of `exp(−‖x − z‖²/σ²)` of each output's main fit (length `q`).
    pub fn bandwidth(&self) -> Vec<f64> {
        self.per_output(|g, _| g.main.sigma2.sqrt())
    }

    /// The support values `α` (row-major `n × q`); `1ᵀα = 0` for each output.
    pub fn alpha(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.n * self.q];
        for (g, group) in self.groups.iter().enumerate() {
            self.scatter(g, &group.main.alpha, self.n, &mut out, 0);
        }
        out
    }

    /// The LS-SVM bias term (intercept) `b` of each output (length `q`). Not the smoothing bias:
    /// see [`FittedEstimator::bias_correction`].
    pub fn bias(&self) -> Vec<f64> {
        self.per_output(|g, c| g.main.b[c])
    }

    /// The hyper-parameters of each output's main fit, pilot and variance model (length `q`).
    pub fn hyperparameters(&self) -> Vec<Hyperparameters> {
        self.per_output(|g, _| Hyperparameters {
            main: (g.main.gamma, g.main.sigma2.sqrt()),
            pilot: (g.pilot.gamma, g.pilot.sigma2.sqrt()),
            variance: match &g.noise {
                Noise::Homoscedastic { .. } => None,
                Noise::Heteroscedastic { model } => Some((model.gamma, model.sigma2.sqrt())),
            },
            loo_score: g.scores[0],
        })
    }

    /// The smoother rows `l(x)` of output `output` at the queries: `predict(x) = l(x)ᵀ Y`.
    ///
    /// # Returns
    /// Row-major `m × n` (row `j` is `l(x_j)`, summing to one).
    ///
    /// # Errors
    /// As [`FittedEstimator::predict`]; [`Error::InvalidParameter`] for `output ≥ q`.
    pub fn smoother_rows(&self, x: &[f64], output: usize) -> Result<Vec<f64>> {
        let m = self.check_points(x)?;
        let &(g, _) = self.map.get(output).ok_or_else(|| Error::invalid("output", format!("must be below {}, got {output}", self.q)))?;
        let l = self.groups[g].main.smoother_rows(&self.x, self.p, x)?;
        Ok((0..m * self.n).map(|t| l[(t % self.n, t / self.n)]).collect())
    }

    /// The training smoother matrix `L = I − P/γ` of output `output` (`L Y` = fitted values).
    ///
    /// # Returns
    /// Row-major `n × n`; rows sum to one.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for `output ≥ q`.
    pub fn training_smoother(&self, output: usize) -> Result<Vec<f64>> {
        let &(g, _) = self.map.get(output).ok_or_else(|| Error::invalid("output", format!("must be below {}, got {output}", self.q)))?;
        let l = self.groups[g].main.training_matrix()?;
        let n = self.n;
        Ok((0..n * n).map(|t| l[(t / n, t % n)]).collect())
    }

    /// Euclidean distance from each query to its nearest training input (length `m`). The
    /// intervals mean something only where this is small against [`FittedEstimator::bandwidth`]
    /// (the planner keeps the prior bound elsewhere).
    ///
    /// # Errors
    /// As [`FittedEstimator::predict`].
    pub fn nearest_data_distance(&self, x: &[f64]) -> Result<Vec<f64>> {
        use rayon::prelude::*;
        let m = self.check_points(x)?;
        let p = self.p;
        Ok((0..m)
            .into_par_iter()
            .map(|j| {
                let z = &x[j * p..(j + 1) * p];
                self.x.chunks_exact(p).map(|xi| kernel::sq_dist(xi, z)).fold(f64::INFINITY, f64::min).sqrt()
            })
            .collect())
    }

    /// Saves the fitted estimator (postcard) in a compact form: everything but the dense
    /// smoother matrices (up to `n(n + 1)/2` numbers each, two per group of outputs), which
    /// [`FittedEstimator::from_bytes`] computes again from the training inputs and the fitted
    /// hyperparameters. So the bytes grow as `n`, not `n²`, and loading costs the two
    /// factorisations of a fit at fixed hyperparameters (no tuning). The restored estimator
    /// predicts and bounds as the saved one did, to rounding.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut compact = self.clone();
        compact.groups.iter_mut().for_each(Group::strip_smoothers);
        crate::integrity::seal(SAVED_FORMAT, &postcard::to_allocvec(&compact).expect("plain vectors and numbers always serialise"))
    }

    /// Restores an estimator saved by [`FittedEstimator::to_bytes`].
    ///
    /// # Errors
    /// [`Error::Corrupt`] for bytes that are not a saved estimator, whose checksum does not
    /// match (a damaged file), or whose contents are inconsistent
    /// ([`FittedEstimator::check_consistency`]).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let body = crate::integrity::open(SAVED_FORMAT, bytes, "an estimator")?;
        let mut e: FittedEstimator =
            postcard::from_bytes(body).map_err(|e| Error::Corrupt(format!("the saved estimator cannot be read: {e}")))?;
        e.check_layout(true)?;
        if e.groups.iter().any(Group::has_stripped_smoother) {
            let d2 = kernel::pairwise_sq_dists(&e.x, e.n, e.p);
            for g in &mut e.groups {
                let rebuilt = g
                    .rebuild_smoothers(&d2, e.p)
                    .map_err(|err| Error::Corrupt(format!("the saved estimator's smoother cannot be rebuilt: {err}")))?;
                if !rebuilt {
                    return Err(Error::Corrupt(
                        "inconsistent estimator: the smoother rebuilt from the saved inputs does not match the saved one".into(),
                    ));
                }
            }
        }
        e.check_consistency()?;
        Ok(e)
    }

    /// Checks that every stored array has the size the dimensions imply (so that a corrupted
    /// saved state cannot make a later query index out of bounds), that the settings are valid,
    /// every number finite and every scale positive, and that the main fit reproduces its stored
    /// fitted values at a few training inputs (the kernel expansion `Σ α_j K(x_i, x_j) + b`
    /// against `y_i − α_i/γ`, to `1e-9` of the magnitude of its terms).
    ///
    /// # Errors
    /// [`Error::Corrupt`] naming the first inconsistency.
    pub fn check_consistency(&self) -> Result<()> {
        self.check_layout(false)
    }

    /// [`FittedEstimator::check_consistency`]; `compact` also accepts the dense smoothers left out
    /// by [`FittedEstimator::to_bytes`].
    fn check_layout(&self, compact: bool) -> Result<()> {
        let bad = |what: &str| Err(Error::Corrupt(format!("inconsistent estimator: {what}")));
        let (n, p, q) = (self.n, self.p, self.q);
        if n < 3 || p == 0 || q == 0 || n > MAX_SAMPLES || self.x.len() != n * p {
            return bad("dimensions");
        }
        if self.settings.validate().is_err() {
            return bad("settings");
        }
        if !self.x.iter().all(|v| v.is_finite()) {
            return bad("training inputs not finite");
        }
        if self.map.len() != q {
            return bad("output map");
        }
        let lssvm_ok = |m: &Lssvm, k: usize, smoother: bool| {
            m.n == n
                && m.k == k
                && m.alpha.len() == n * k
                && m.b.len() == k
                && m.gamma > 0.0
                && m.sigma2 > 0.0
                && match &m.smoother {
                    Some(s) => {
                        s.eta_over_c.len() == n
                            && match s.form {
                                smoother::Form::LowRank => {
                                    s.gamma == m.gamma
                                        && s.packed.len() % n == 0
                                        && ((1..=n / 2 + 1).contains(&(s.packed.len() / n)) || (compact && s.packed.is_empty()))
                                }
                                _ => s.packed.len() == n * (n + 1) / 2 || (compact && s.packed.is_empty()),
                            }
                    }
                    None => !smoother,
                }
        };
        let mut seen = vec![false; q];
        for (gi, g) in self.groups.iter().enumerate() {
            let k = g.outputs.len();
            if k == 0
                || !lssvm_ok(&g.main, k, true)
                || !lssvm_ok(&g.pilot, k, true)
                || g.main.kernel != KernelKind::Rbf
                || g.pilot.kernel != KernelKind::Rbf4
                || g.fitted.len() != n * k
                || g.smoothed_pilot_alpha.len() != n * k
                || g.smoothed_pilot_b.len() != k
                || g.noise_train.len() != n * k
                || g.noise_floor.len() != k
            {
                return bad("group arrays");
            }
            match &g.noise {
                Noise::Homoscedastic { variance } if variance.len() != k => return bad("noise variance"),
                Noise::Heteroscedastic { model } if !lssvm_ok(model, k + 1, false) => return bad("noise model"),
                _ => {}
            }
            for (c, &j) in g.outputs.iter().enumerate() {
                if j >= q || seen[j] || self.map[j] != (gi, c) {
                    return bad("output map");
                }
                seen[j] = true;
            }
        }
        if !seen.iter().all(|&s| s) {
            return bad("output map");
        }
        for g in &self.groups {
            if !g.values_finite() {
                return bad("a stored value is not finite or a scale not positive");
            }
            if !g.reproduces_fit(&self.x, p) {
                return bad("the main fit does not reproduce its fitted values");
            }
        }
        Ok(())
    }
}
