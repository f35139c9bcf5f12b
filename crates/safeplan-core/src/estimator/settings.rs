//! Settings of the LS-SVM disturbance estimator: plain data with documented defaults.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Which variance the confidence and prediction intervals use around the bias-corrected centre
/// `d̂(x) − bias(x)`.
///
/// The centre is itself a linear smoother of the data, `(l(x) − L̃ᵀ l(x) + m̃(x))ᵀ Y`, with `l` the
/// LS-SVM smoother row, `L̃` the pilot's smoother on the training points and `m̃(x)` its row at
/// `x`. Its variance is not the variance of the uncorrected fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum IntervalVariance {
    /// `Var(x) = Σ_i l_i(x)² σ̂²(X_i)`: the variance of the *uncorrected* fit, as in the paper
    /// (eq. 8) and LS-SVMlab's `cilssvm.m`. It ignores the noise the bias estimate adds, and
    /// under-covers: pointwise 0.92–0.93 at nominal 0.95 on the sinc benchmarks (see the
    /// [module documentation](super)), 0.92–0.94 even when `(γ, σ)` come from independent data.
    Smoother,
    /// `Var(x) = Σ_i w_i(x)² σ̂²(X_i)` with `w(x) = l(x) − L̃ᵀ l(x) + m̃(x)`, the weights of the
    /// bias-corrected centre: "robust bias correction" (Calonico, Cattaneo & Farrell, JASA
    /// 113:767–779, 2018). Pointwise 0.937–0.940 with `(γ, σ)` tuned on the same data and
    /// 0.949–0.954 with `(γ, σ)` from independent data. Costs a second `n × n` by `n × m`
    /// product per query batch.
    CorrectedCentre,
}

/// How the hyper-parameters of the fourth-order bias pilot `m̃` are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PilotBandwidth {
    /// By the pilot's own leave-one-out error on the data, independently of the main fit (as
    /// LS-SVMlab's `cilssvm.m`, which uses 10-fold cross-validation). Measured: the pilot then
    /// picks `σ̃ ≈ 1.1 σ`, `γ̃ ≈ 0.6 γ`, i.e. it smooths about as much as the main fit, so the
    /// bias estimate misses what the main fit smooths away (coverage can then collapse when both pick a very wide kernel). When the
    /// main fit's `regularization` and `bandwidth` are both given, the pilot matches them as
    /// with [`PilotBandwidth::MatchMain`]: its tuning (about twenty `n × n`
    /// eigendecompositions) would cost twenty times the fixed fit.
    Tuned,
    /// The pilot uses the main fit's `(γ, σ)` with the fourth-order kernel: the choice `ρ = 1`
    /// of Calonico, Cattaneo & Farrell (2018), for which the corrected centre is a higher-order
    /// smoother at the main fit's scale. Same coverage as [`PilotBandwidth::Tuned`] within the
    /// Monte Carlo error, and a third cheaper to fit (one tuning fewer).
    MatchMain,
}

impl IntervalVariance {
    /// Every variant, with the name Python and scenario files give it.
    pub const NAMED: [(&'static str, IntervalVariance); 2] =
        [("corrected", IntervalVariance::CorrectedCentre), ("smoother", IntervalVariance::Smoother)];

    /// The name of this variant (`"corrected"` or `"smoother"`).
    pub fn name(self) -> &'static str {
        named(&Self::NAMED, self)
    }

    /// The variant of a name.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for any other name.
    pub fn parse(name: &str) -> Result<Self> {
        parse("interval_variance", &Self::NAMED, name)
    }
}

impl PilotBandwidth {
    /// Every variant, with the name Python and scenario files give it.
    pub const NAMED: [(&'static str, PilotBandwidth); 2] = [("tuned", PilotBandwidth::Tuned), ("match", PilotBandwidth::MatchMain)];

    /// The name of this variant (`"tuned"` or `"match"`).
    pub fn name(self) -> &'static str {
        named(&Self::NAMED, self)
    }

    /// The variant of a name.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for any other name.
    pub fn parse(name: &str) -> Result<Self> {
        parse("pilot", &Self::NAMED, name)
    }
}

fn named<T: PartialEq + Copy>(table: &[(&'static str, T)], value: T) -> &'static str {
    table.iter().find(|(_, v)| *v == value).map_or("", |(n, _)| n)
}

fn parse<T: Copy>(parameter: &str, table: &[(&'static str, T)], name: &str) -> Result<T> {
    table.iter().find(|(n, _)| *n == name).map(|(_, v)| *v).ok_or_else(|| {
        let names: Vec<String> = table.iter().map(|(n, _)| format!("'{n}'")).collect();
        Error::invalid(parameter, format!("must be {}, got {name:?}", names.join(" or ")))
    })
}

/// Settings of [`crate::estimator::Estimator::fit`].
///
/// The RBF kernel is `K(x, z) = exp(−‖x − z‖² / σ²)`, `σ` the *bandwidth* (LS-SVMlab 1.8 writes
/// `exp(−‖x − z‖² / (2·sig2))`, so `sig2 = σ² / 2`). Inputs enter the kernel unscaled: give
/// coordinates of comparable range (one isotropic bandwidth is used).
///
/// # Example
/// ```
/// use safeplan_core::estimator::EstimatorSettings;
/// let s = EstimatorSettings { heteroscedastic: false, ..Default::default() };
/// assert!(s.validate().is_ok());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimatorSettings {
    /// The regularisation `γ > 0` of the LS-SVM (`Z = Ω + I/γ`). `None` (default): chosen by
    /// closed-form leave-one-out.
    pub regularization: Option<f64>,
    /// The bandwidth `σ > 0` of `exp(−‖x − z‖²/σ²)`. `None` (default): chosen by closed-form
    /// leave-one-out.
    pub bandwidth: Option<f64>,
    /// Estimate a state-dependent noise variance `σ̂²(x)` with a second LS-SVM fitted to the
    /// squared residuals (default `true`); `false` uses one homoscedastic `σ̂²` per output. Its
    /// `(γ_v, σ_v)` are tuned by leave-one-out on at most 200 evenly spaced samples (every
    /// `n/200`-th), and the model is fitted to all samples with `γ_v` scaled by `200/n` (the
    /// same amount of smoothing).
    pub heteroscedastic: bool,
    /// Outputs (disturbance components) share one `(γ, σ)` for the main fit, the pilot and the
    /// variance model, chosen by the summed normalised leave-one-out error, so that one Cholesky
    /// factorisation serves all of them (default `true`). `false` tunes and factorises each
    /// output on its own.
    pub share_hyperparameters: bool,
    /// The variance of the intervals' centre (default [`IntervalVariance::CorrectedCentre`]).
    pub interval_variance: IntervalVariance,
    /// How the bias pilot's `(γ, σ)` are chosen (default [`PilotBandwidth::Tuned`]).
    pub pilot_bandwidth: PilotBandwidth,
    /// Search range `[lo, hi]` of `γ` when it is tuned (default `[1e-3, 1e10]`). The optimum of
    /// smooth low-noise data often sits at large `γ`.
    pub regularization_range: [f64; 2],
    /// Search range `[lo, hi]` of `σ` when it is tuned (all three models). `None` (default): from
    /// the data, from the median nearest-neighbour distance of the inputs (of the variance
    /// model's tuning samples for that model; narrower kernels
    /// cannot interpolate between samples, and leave-one-out cannot see it) to `√10` times their
    /// diameter.
    pub bandwidth_range: Option<[f64; 2]>,
}

impl Default for EstimatorSettings {
    fn default() -> Self {
        EstimatorSettings {
            regularization: None,
            bandwidth: None,
            heteroscedastic: true,
            share_hyperparameters: true,
            interval_variance: IntervalVariance::CorrectedCentre,
            pilot_bandwidth: PilotBandwidth::Tuned,
            regularization_range: [1e-3, 1e10],
            bandwidth_range: None,
        }
    }
}

impl EstimatorSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite or non-positive `γ` or `σ`, or a search range
    /// that is not `0 < lo ≤ hi < ∞`, or a `γ` range above `1e12` (the system `Ω + I/γ` is then
    /// numerically singular).
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(name, format!("must be finite and > 0, got {v}")))
            }
        };
        if let Some(g) = self.regularization {
            positive("regularization", g)?;
        }
        if let Some(s) = self.bandwidth {
            positive("bandwidth", s)?;
        }
        let range = |name: &str, r: [f64; 2]| {
            if r[0].is_finite() && r[1].is_finite() && r[0] > 0.0 && r[0] <= r[1] {
                Ok(())
            } else {
                Err(Error::invalid(name, format!("must satisfy 0 < lo ≤ hi < ∞, got [{}, {}]", r[0], r[1])))
            }
        };
        range("regularization_range", self.regularization_range)?;
        if self.regularization_range[1] > 1e12 {
            return Err(Error::invalid(
                "regularization_range",
                format!(
                    "the upper end must be at most 1e12 (Ω + I/γ is numerically singular beyond), got {}",
                    self.regularization_range[1]
                ),
            ));
        }
        if let Some(r) = self.bandwidth_range {
            range("bandwidth_range", r)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimator_settings_validate() {
        assert!(EstimatorSettings::default().validate().is_ok());
        let bad = [
            EstimatorSettings { regularization: Some(0.0), ..Default::default() },
            EstimatorSettings { bandwidth: Some(f64::NAN), ..Default::default() },
            EstimatorSettings { regularization_range: [10.0, 1.0], ..Default::default() },
            EstimatorSettings { regularization_range: [1.0, 1e20], ..Default::default() },
            EstimatorSettings { bandwidth_range: Some([-1.0, 1.0]), ..Default::default() },
        ];
        for s in bad {
            assert!(matches!(s.validate(), Err(Error::InvalidParameter { .. })));
        }
    }

    #[test]
    fn names_round_trip() {
        for (name, v) in IntervalVariance::NAMED {
            assert_eq!(IntervalVariance::parse(name).unwrap(), v);
            assert_eq!(v.name(), name);
        }
        for (name, v) in PilotBandwidth::NAMED {
            assert_eq!(PilotBandwidth::parse(name).unwrap(), v);
            assert_eq!(v.name(), name);
        }
        assert!(matches!(PilotBandwidth::parse("Tuned"), Err(Error::InvalidParameter { .. })));
    }
}
