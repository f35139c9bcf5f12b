//! The learned disturbance set: the rule that turns a fitted [`FittedEstimator`] into the set
//! `D(x)` a game is played against, sound by construction and never looser than the prior.
//!
//! At a position `x` whose distance `δ(x)` to the nearest training input is at most the
//! *coverage radius*, the set is the box, per component `j`,
//!
//! ```text
//! c_j(x) ± ( h_j(x) + L_j δ(x) ),   h_j(x) = max( z_S se_j(x),  q̂_j s_j(x),  max_{|x_i − x| ≤ ρ} |r_ij| )
//! ```
//!
//! intersected with the prior ball `|d| ≤ R`; beyond the coverage radius it is the prior ball
//! itself. Here `c ± z_S se` is the simultaneous confidence band (Šidák over the covered
//! points), `r_i` the closed-form leave-one-out residuals, `s(x) = √(se(x)² + σ̂²(x))` the
//! prediction scale, `q̂_j` the split-free conformal quantile of the scores `|r_ij| / s_j(X_i)` at
//! level `1 − α` (the `⌈(n + 1)(1 − α)⌉`-th smallest: intervals validated on data they were not
//! fitted to, widened where they undercover), the last term the worst leave-one-out error of the
//! data within the coverage radius `ρ` and their spread about `c(x)` (local undercoverage widens
//! the set there), and `L_j` a Lipschitz constant of the disturbance (by default twice the fit's
//! largest gradient at the data). Where a sample within `2ρ` has a leave-one-out score above
//! `refuse_factor · q̂_j` (the model is wrong there: a step, a spike, an outlier), the position is
//! refused: its set is the prior ball.
//!
//! The coverage radius is `min(coverage_fraction · σ, spacing_factor · s̄)`, `σ` the smallest
//! fitted bandwidth and `s̄` the median distance of a training input to the nearest other
//! position among them:
//! a bandwidth the data cannot confirm (a wide kernel fitted to a short smooth run) does not
//! extend the coverage beyond a few data spacings. With fewer than
//! [`LearnedSetSettings::min_samples`] samples, or too few for the conformal quantile to exist,
//! no position is covered and the set is the prior ball everywhere.
//!
//! The Lipschitz margin is a modelling assumption (the disturbance varies no faster than `L`),
//! not a theorem; everything else is computed from the data.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::estimator::{normal_quantile, sidak_alpha, FittedEstimator};
use crate::sets::GridBoxField;

/// Settings of the set rule; each field's default is given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnedSetSettings {
    /// Significance level of the simultaneous band and of the conformal quantile. Default 0.05.
    pub alpha: f64,
    /// Coverage radius as a fraction of the smallest fitted bandwidth. Default 0.25.
    pub coverage_fraction: f64,
    /// Cap of the coverage radius in median data spacings. Default 3.
    pub spacing_factor: f64,
    /// Explicit coverage radius (overrides the two rules above). Default `None`.
    pub coverage_radius: Option<f64>,
    /// Safety factor on the fit's largest gradient, the default Lipschitz constants. Default 2.
    pub lipschitz_factor: f64,
    /// Explicit Lipschitz constants, one per output (or one for all). Default `None`.
    pub lipschitz: Option<Vec<f64>>,
    /// Fewest samples from which a set is learned (below: the prior everywhere). Default
    /// [`MIN_SAMPLES`].
    pub min_samples: usize,
    /// Conformal calibration and local widening from the leave-one-out residuals. Default `true`;
    /// `false` gives the uncalibrated band of the paper (for comparison only).
    pub calibrate: bool,
    /// A training sample whose leave-one-out score exceeds this many conformal factors marks the
    /// model as wrong near it (a step, a spike, an outlier): positions within twice the coverage
    /// radius of it are refused (the prior ball). Default 2.
    pub refuse_factor: f64,
}

/// The default [`LearnedSetSettings::min_samples`]. The conformal quantile needs 19 samples at
/// α = 0.05; measured on a smooth truth, one campaign in 20 misses at 20 samples, none from 25
/// (BENCHMARKS.md, "Learned sets"); 30 keeps a margin.
pub const MIN_SAMPLES: usize = 30;

impl Default for LearnedSetSettings {
    fn default() -> Self {
        LearnedSetSettings {
            alpha: 0.05,
            coverage_fraction: 0.25,
            spacing_factor: 3.0,
            coverage_radius: None,
            lipschitz_factor: 2.0,
            lipschitz: None,
            min_samples: MIN_SAMPLES,
            calibrate: true,
            refuse_factor: 2.0,
        }
    }
}

impl LearnedSetSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(Error::invalid("alpha", format!("must lie in (0, 1), got {}", self.alpha)));
        }
        for (name, v) in [
            ("coverage_fraction", self.coverage_fraction),
            ("spacing_factor", self.spacing_factor),
            ("lipschitz_factor", self.lipschitz_factor),
            ("refuse_factor", self.refuse_factor),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(name, format!("must be finite and ≥ 0, got {v}")));
            }
        }
        if let Some(r) = self.coverage_radius {
            if !(r.is_finite() && r >= 0.0) {
                return Err(Error::invalid("coverage_radius", format!("must be finite and ≥ 0, got {r}")));
            }
        }
        if let Some(l) = &self.lipschitz {
            if l.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(Error::invalid("lipschitz", format!("must be finite and ≥ 0, got {l:?}")));
            }
        }
        Ok(())
    }
}

/// The rule's per-fit quantities, computed once per fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The coverage radius `ρ` (0 when the fit is refused).
    pub coverage_radius: f64,
    /// Lipschitz constants, one per output.
    pub lipschitz: Vec<f64>,
    /// Conformal factors `q̂_j`, one per output (`None`: calibration off).
    pub conformal: Option<Vec<f64>>,
    /// Samples of the fit.
    pub samples: usize,
    /// Why no position is covered, if none can be (too few samples).
    pub refused: Option<String>,
    /// Per training sample, whether its leave-one-out score exceeds `refuse_factor` conformal
    /// factors (empty when uncalibrated).
    pub suspect: Vec<bool>,
}

/// Node sets: per point a box (before the ball), and whether the data cover the point.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSets {
    /// Lower bounds, row-major `m × q`, within `[-R, R]`.
    pub low: Vec<f64>,
    /// Upper bounds, same layout.
    pub high: Vec<f64>,
    /// Whether each point is covered by data (else its box is `[-R, R]^q`).
    pub covered: Vec<bool>,
}

/// The median of a non-empty slice (the lower middle value for even lengths).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[(v.len() - 1) / 2]
}

/// The calibration of `est` under `settings`.
///
/// # Errors
/// Invalid settings, or Lipschitz constants of the wrong length.
pub fn calibrate(est: &FittedEstimator, settings: &LearnedSetSettings) -> Result<Calibration> {
    settings.validate()?;
    let (n, p, q) = (est.n_samples(), est.input_dim(), est.output_dim());
    let x = est.training_inputs();
    let lipschitz = match &settings.lipschitz {
        Some(l) if l.len() == q => l.clone(),
        Some(l) if l.len() == 1 => vec![l[0]; q],
        Some(l) => return Err(Error::dims("lipschitz", format!("1 or {q} values"), format!("{}", l.len()))),
        None => fit_lipschitz(est, settings.lipschitz_factor)?,
    };
    let min_required = settings.min_samples.max(conformal_min_samples(settings.alpha));
    if n < min_required {
        return Ok(Calibration {
            coverage_radius: 0.0,
            lipschitz,
            conformal: None,
            samples: n,
            refused: Some(format!("{n} samples, fewer than the {min_required} a learned set needs")),
            suspect: Vec::new(),
        });
    }
    let coverage_radius = match settings.coverage_radius {
        Some(r) => r,
        None => {
            let sigma = est.bandwidth().into_iter().fold(f64::INFINITY, f64::min);
            let spacing = median(
                (0..n)
                    .map(|i| {
                        let xi = &x[i * p..(i + 1) * p];
                        // To the nearest *other position*: a repeated run repeats its inputs.
                        let d = (0..n)
                            .map(|j| crate::sets::dist(xi, &x[j * p..(j + 1) * p]))
                            .filter(|&d| d > 0.0)
                            .fold(f64::INFINITY, f64::min);
                        if d.is_finite() {
                            d
                        } else {
                            0.0
                        }
                    })
                    .collect(),
            );
            (settings.coverage_fraction * sigma).min(settings.spacing_factor * spacing)
        }
    };
    let (conformal, suspect) = if settings.calibrate {
        let loo = est.loo_residuals();
        let se = est.standard_error(x)?;
        let noise = est.noise_variance(x)?;
        let k = conformal_rank(n, settings.alpha);
        let score = |i: usize, j: usize| loo[i * q + j].abs() / scale(se[i * q + j], noise[i * q + j]);
        let factors: Vec<f64> = (0..q)
            .map(|j| {
                let mut scores: Vec<f64> = (0..n).map(|i| score(i, j)).collect();
                scores.sort_by(f64::total_cmp);
                scores[k - 1]
            })
            .collect();
        let suspect = (0..n).map(|i| (0..q).any(|j| score(i, j) > settings.refuse_factor * factors[j])).collect();
        (Some(factors), suspect)
    } else {
        (None, Vec::new())
    };
    Ok(Calibration { coverage_radius, lipschitz, conformal, samples: n, refused: None, suspect })
}

/// The prediction scale `√(se² + σ̂²)`, floored away from zero.
fn scale(se: f64, noise: f64) -> f64 {
    (se * se + noise.max(0.0)).sqrt().max(1e-12)
}

/// The rank `⌈(n + 1)(1 − α)⌉` of the conformal quantile among `n` scores.
fn conformal_rank(n: usize, alpha: f64) -> usize {
    (((n + 1) as f64) * (1.0 - alpha) - 1e-9).ceil() as usize
}

/// The fewest scores for which the conformal quantile at level `1 − α` exists
/// (`⌈(n + 1)(1 − α)⌉ ≤ n`): 19 at `α = 0.05`.
pub fn conformal_min_samples(alpha: f64) -> usize {
    let mut n = 1;
    while conformal_rank(n, alpha) > n {
        n += 1;
    }
    n
}

/// `factor` times the largest gradient norm of each output's fit at the training inputs
/// (central differences).
fn fit_lipschitz(est: &FittedEstimator, factor: f64) -> Result<Vec<f64>> {
    let (n, p, q) = (est.n_samples(), est.input_dim(), est.output_dim());
    let x = est.training_inputs();
    let extent = (0..p)
        .map(|a| {
            let col = (0..n).map(|i| x[i * p + a]);
            col.clone().fold(f64::NEG_INFINITY, f64::max) - col.fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    let step = 1e-4 * extent.max(1.0);
    let mut grad2 = vec![0.0; n * q];
    for a in 0..p {
        let mut plus = x.to_vec();
        let mut minus = x.to_vec();
        for i in 0..n {
            plus[i * p + a] += step;
            minus[i * p + a] -= step;
        }
        let (fp, fm) = (est.predict(&plus)?, est.predict(&minus)?);
        for t in 0..n * q {
            grad2[t] += ((fp[t] - fm[t]) / (2.0 * step)).powi(2);
        }
    }
    Ok((0..q).map(|j| factor * (0..n).map(|i| grad2[i * q + j]).fold(0.0, f64::max).sqrt()).collect())
}

/// The sets at `points` (row-major `m × p`) before the ball: the covered points' calibrated
/// boxes clipped to `[-R, R]`, the others `[-R, R]^q`. A covered box that misses the ball
/// `|d| ≤ R` (the data contradict the prior there) is replaced by `[-R, R]^q` and counted as
/// not covered.
///
/// # Errors
/// A prior radius that is not finite and ≥ 0, points of the wrong width, or non-finite values.
pub fn node_sets(est: &FittedEstimator, cal: &Calibration, points: &[f64], prior_radius: f64, alpha: f64) -> Result<NodeSets> {
    if !(prior_radius.is_finite() && prior_radius >= 0.0) {
        return Err(Error::invalid("prior_bound", format!("must be finite and ≥ 0, got {prior_radius}")));
    }
    let (n, p, q) = (est.n_samples(), est.input_dim(), est.output_dim());
    let r = prior_radius;
    let dist = est.nearest_data_distance(points)?;
    let m = dist.len();
    let mut low = vec![-r; m * q];
    let mut high = vec![r; m * q];
    let mut covered: Vec<bool> = dist.iter().map(|&d| cal.refused.is_none() && d <= cal.coverage_radius).collect();
    let idx: Vec<usize> = (0..m).filter(|&i| covered[i]).collect();
    if idx.is_empty() {
        return Ok(NodeSets { low, high, covered });
    }
    let xc: Vec<f64> = idx.iter().flat_map(|&i| points[i * p..(i + 1) * p].iter().copied()).collect();
    let mc = idx.len();
    let (clo, chi) = est.confidence_interval(&xc, alpha, true)?;
    let (se, noise) = match cal.conformal {
        Some(_) => (est.standard_error(&xc)?, est.noise_variance(&xc)?),
        None => (Vec::new(), Vec::new()),
    };
    let (loo, y) = if cal.conformal.is_some() { (est.loo_residuals(), training_outputs(est)) } else { (Vec::new(), Vec::new()) };
    let x = est.training_inputs();
    for (c, &i) in idx.iter().enumerate() {
        let z = &points[i * p..(i + 1) * p];
        // The worst leave-one-out error of the data near the point, and their spread about the
        // centre here: a step or spike between data points shows in both.
        let mut local = vec![0.0f64; q];
        let mut refuse = false;
        if cal.conformal.is_some() {
            for t in 0..n {
                let dt = crate::sets::dist(&x[t * p..(t + 1) * p], z);
                refuse |= cal.suspect[t] && dt <= 2.0 * cal.coverage_radius;
                if dt <= cal.coverage_radius {
                    for j in 0..q {
                        let centre = 0.5 * (clo[c * q + j] + chi[c * q + j]);
                        local[j] = local[j].max(loo[t * q + j].abs()).max((y[t * q + j] - centre).abs());
                    }
                }
            }
        }
        let mut fits_ball = 0.0;
        for j in 0..q {
            let k = c * q + j;
            let centre = 0.5 * (clo[k] + chi[k]);
            let mut half = 0.5 * (chi[k] - clo[k]);
            if let Some(qh) = &cal.conformal {
                half = half.max(qh[j] * scale(se[k], noise[k])).max(local[j]);
            }
            half += cal.lipschitz[j] * dist[i];
            let (lo, hi) = ((centre - half).max(-r), (centre + half).min(r));
            fits_ball += if lo > 0.0 {
                lo * lo
            } else if hi < 0.0 {
                hi * hi
            } else {
                0.0
            };
            low[i * q + j] = lo.min(hi);
            high[i * q + j] = hi.max(lo);
        }
        if refuse
            || fits_ball.sqrt() > r
            || (0..q).any(|j| low[i * q + j] > high[i * q + j] || centre_outside(clo[c * q + j], chi[c * q + j], r))
        {
            covered[i] = false;
            for j in 0..q {
                low[i * q + j] = -r;
                high[i * q + j] = r;
            }
        }
    }
    debug_assert_eq!(mc, idx.len());
    Ok(NodeSets { low, high, covered })
}

/// The training outputs `Y = d̂(X) + α/γ` (the fit's residuals are `α/γ`), row-major `n × q`.
fn training_outputs(est: &FittedEstimator) -> Vec<f64> {
    let q = est.output_dim();
    let gamma = est.regularization();
    let fitted = est.fitted_values();
    let alpha = est.alpha();
    (0..fitted.len()).map(|t| fitted[t] + alpha[t] / gamma[t % q]).collect()
}

/// Whether a band lies wholly outside `[-r, r]` (the clip would invert it).
fn centre_outside(lo: f64, hi: f64, r: f64) -> bool {
    lo > r || hi < -r
}

/// A learned set on a grid, ready for the planner, with what it was built from.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedField {
    /// The field, intersected with the prior ball.
    pub field: GridBoxField,
    /// Whether each grid node (C order) is covered by data.
    pub covered: Vec<bool>,
    /// The calibration used.
    pub calibration: Calibration,
}

/// The learned set on a regular grid of `shape` nodes over `[lower, upper]`: [`node_sets`] at
/// the nodes, each node's box widened to the hull of its own and its `3^k − 1` grid neighbours'
/// (so that the multilinear interpolation the planner uses contains, in every cell, the box of
/// each of the cell's nodes), intersected with the prior ball `|d| ≤ R` whose polygon in the
/// plane has `directions` sides.
///
/// # Errors
/// As [`calibrate`] and [`node_sets`]; a grid of the wrong dimension or with fewer than two
/// nodes on an axis.
///
/// # Example
/// ```
/// use safeplan_core::estimator::{Estimator, EstimatorSettings};
/// use safeplan_core::learned_set::{learned_field, LearnedSetSettings};
/// let x: Vec<f64> = (0..40).flat_map(|i| [0.1 + 0.02 * i as f64, 0.5]).collect();
/// let y: Vec<f64> = (0..40).flat_map(|i| [0.2 + 0.01 * ((i * 7) % 5) as f64, 0.0]).collect();
/// let est = Estimator::fit(&x, 40, 2, &y, 2, &EstimatorSettings::default()).unwrap();
/// let set = learned_field(&est, &[0.0, 0.0], &[1.0, 1.0], &[11, 11], 0.5, 8, &LearnedSetSettings::default()).unwrap();
/// assert!(set.field.sup_norm() <= 0.5);
/// ```
pub fn learned_field(
    est: &FittedEstimator,
    lower: &[f64],
    upper: &[f64],
    shape: &[usize],
    prior_radius: f64,
    directions: usize,
    settings: &LearnedSetSettings,
) -> Result<LearnedField> {
    let k = est.input_dim();
    let q = est.output_dim();
    if lower.len() != k || upper.len() != k || shape.len() != k {
        return Err(Error::dims(
            "grid",
            format!("{k} axes (the estimator's inputs)"),
            format!("{}, {} and {}", lower.len(), upper.len(), shape.len()),
        ));
    }
    if shape.iter().any(|&s| s < 2) {
        return Err(Error::invalid("shape", format!("needs at least 2 points per axis, got {shape:?}")));
    }
    let cal = calibrate(est, settings)?;
    let nodes: usize = shape.iter().product();
    let mut points = vec![0.0; nodes * k];
    for node in 0..nodes {
        let mut rest = node;
        for a in (0..k).rev() {
            let i = rest % shape[a];
            rest /= shape[a];
            points[node * k + a] = lower[a] + (upper[a] - lower[a]) * i as f64 / (shape[a] - 1) as f64;
        }
    }
    let sets = node_sets(est, &cal, &points, prior_radius, settings.alpha)?;
    let (low, high) = neighbour_hull(&sets.low, &sets.high, shape, q);
    let field = GridBoxField::new(lower.to_vec(), upper.to_vec(), shape.to_vec(), low, high, q)?.with_ball(prior_radius, directions)?;
    Ok(LearnedField { field, covered: sets.covered, calibration: cal })
}

/// Each node's box widened to the hull of the boxes of its grid neighbours (C order, `q`
/// values per node), axis by axis.
pub fn neighbour_hull(low: &[f64], high: &[f64], shape: &[usize], q: usize) -> (Vec<f64>, Vec<f64>) {
    let k = shape.len();
    let mut lo = low.to_vec();
    let mut hi = high.to_vec();
    let mut strides = vec![1usize; k];
    for a in (0..k.saturating_sub(1)).rev() {
        strides[a] = strides[a + 1] * shape[a + 1];
    }
    let nodes: usize = shape.iter().product();
    for a in 0..k {
        let (src_lo, src_hi) = (lo.clone(), hi.clone());
        for node in 0..nodes {
            let i = (node / strides[a]) % shape[a];
            for nb in [i.wrapping_sub(1), i + 1] {
                if nb >= shape[a] {
                    continue;
                }
                let other = node + nb * strides[a] - i * strides[a];
                for j in 0..q {
                    lo[node * q + j] = lo[node * q + j].min(src_lo[other * q + j]);
                    hi[node * q + j] = hi[node * q + j].max(src_hi[other * q + j]);
                }
            }
        }
    }
    (lo, hi)
}

/// The sup of `|d|` over the sets at the covered points, at most the prior radius (the prior
/// radius when none is covered): the bound of the paper's global ball. It holds only where
/// the data cover the space; elsewhere the ball is an extrapolation.
pub fn covered_bound(sets: &NodeSets, q: usize, prior_radius: f64) -> f64 {
    let mut best: Option<f64> = None;
    for (i, _) in sets.covered.iter().enumerate().filter(|(_, c)| **c) {
        let corner = (0..q).map(|j| sets.low[i * q + j].abs().max(sets.high[i * q + j].abs()).powi(2)).sum::<f64>().sqrt();
        best = Some(best.map_or(corner, |b: f64| b.max(corner)));
    }
    best.map_or(prior_radius, |b| b.min(prior_radius))
}

/// The critical value of the simultaneous band over `m · q` values (Šidák), for reports.
pub fn simultaneous_z(alpha: f64, values: usize) -> f64 {
    normal_quantile(1.0 - 0.5 * sidak_alpha(alpha, values))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::{Estimator, EstimatorSettings};
    use crate::sets::{clip_ball_polygon_by_box, norm, DisturbanceSet};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A fit to `n` samples along a path through the lower half of the unit square of a field
    /// that is 0.3 to the right, with noise 0.01.
    fn path_fit(n: usize, seed: u64) -> FittedEstimator {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut x = Vec::new();
        let mut y = Vec::new();
        for i in 0..n {
            let t = i as f64 / n as f64;
            x.extend([0.1 + 0.8 * t, 0.2 + 0.1 * (6.0 * t).sin()]);
            y.extend([0.3 + 0.01 * (rng.random::<f64>() - 0.5), 0.01 * (rng.random::<f64>() - 0.5)]);
        }
        Estimator::fit(&x, n, 2, &y, 2, &EstimatorSettings::default()).unwrap()
    }

    #[test]
    fn the_represented_set_contains_the_node_sets_under_interpolation_and_lies_in_the_prior_ball() {
        let est = path_fit(120, 1);
        let settings = LearnedSetSettings::default();
        let shape = [21, 21];
        let r = 0.5;
        let set = learned_field(&est, &[0.0, 0.0], &[1.0, 1.0], &shape, r, 8, &settings).unwrap();
        assert!(set.covered.iter().any(|c| *c), "the path covers some nodes");
        assert!(set.covered.iter().any(|c| !*c), "and leaves others to the prior");
        let cal = &set.calibration;
        let mut nodes = Vec::new();
        for i in 0..shape[0] {
            for j in 0..shape[1] {
                nodes.extend([i as f64 / 20.0, j as f64 / 20.0]);
            }
        }
        let raw = node_sets(&est, cal, &nodes, r, settings.alpha).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let set_d = DisturbanceSet::Grid(set.field.clone());
        let mut pts = Vec::new();
        for _ in 0..4000 {
            let pos = [rng.random::<f64>(), rng.random::<f64>()];
            let (ci, cj) = (((pos[0] * 20.0).floor() as usize).min(19), ((pos[1] * 20.0).floor() as usize).min(19));
            let (mut lo, mut hi) = ([0.0; 2], [0.0; 2]);
            set.field.bounds(&pos, &mut lo, &mut hi);
            // Every corner node's own set lies in the interpolated box.
            for (a, b) in [(ci, cj), (ci + 1, cj), (ci, cj + 1), (ci + 1, cj + 1)] {
                let node = a * shape[1] + b;
                for c in 0..2 {
                    assert!(lo[c] <= raw.low[node * 2 + c] + 1e-12 && hi[c] >= raw.high[node * 2 + c] - 1e-12);
                }
            }
            // The polytope played against contains box ∩ ball (support functions) and lies in
            // the prior game's polygon; every member of the set lies in the ball.
            set_d.extreme_points(&pos, 2, &mut pts);
            assert_eq!(pts.len() / 2, set_d.count(2));
            for t in 0..64 {
                let a = std::f64::consts::TAU * t as f64 / 64.0;
                let dir = [a.cos(), a.sin()];
                let support = pts.chunks(2).map(|v| v[0] * dir[0] + v[1] * dir[1]).fold(f64::MIN, f64::max);
                // The support of box ∩ ball along dir, sampled finely.
                let mut truth = f64::MIN;
                for s in 0..=40 {
                    for u in 0..=40 {
                        let d = [lo[0] + (hi[0] - lo[0]) * s as f64 / 40.0, lo[1] + (hi[1] - lo[1]) * u as f64 / 40.0];
                        if norm(&d) <= r {
                            truth = truth.max(d[0] * dir[0] + d[1] * dir[1]);
                        }
                    }
                }
                assert!(support >= truth - 1e-12, "support {support} < {truth}");
            }
            for v in pts.chunks(2) {
                for j in 0..8 {
                    // The prior's polygon has its vertices at angles 2πj/8, its sides' normals
                    // half-way between.
                    let a = std::f64::consts::TAU * (j as f64 + 0.5) / 8.0;
                    assert!(v[0] * a.cos() + v[1] * a.sin() <= r + 1e-12, "outside the prior's polygon");
                }
            }
            let mut d = [rng.random_range(lo[0]..=hi[0]), rng.random_range(lo[1]..=hi[1])];
            set.field.clip_into(&pos, &mut d);
            assert!(set.field.contains(&pos, &d) && norm(&d) <= r + 1e-12);
        }
        assert!(set.field.sup_norm() <= r);
        assert!(set_d.bound() <= r);
    }

    #[test]
    fn training_outputs_are_recovered() {
        let n = 50;
        let x: Vec<f64> = (0..n).flat_map(|i| [0.02 * i as f64, 0.5]).collect();
        let y: Vec<f64> = (0..n).flat_map(|i| [(0.3 * i as f64).sin() * 0.2, 0.01 * ((i * 7) % 5) as f64]).collect();
        let est = Estimator::fit(&x, n, 2, &y, 2, &EstimatorSettings::default()).unwrap();
        let back = training_outputs(&est);
        assert!(back.iter().zip(&y).all(|(a, b)| (a - b).abs() < 1e-6), "{:?}", &back[..4]);
    }

    #[test]
    fn beyond_coverage_the_set_is_the_prior_ball_not_its_box() {
        let est = path_fit(120, 2);
        let set = learned_field(&est, &[0.0, 0.0], &[1.0, 1.0], &[11, 11], 0.5, 8, &LearnedSetSettings::default()).unwrap();
        // The top right corner is far from the path.
        let node = 11 * 11 - 1;
        assert!(!set.covered[node]);
        assert!(set.field.contains(&[1.0, 1.0], &[0.35, 0.35]));
        assert!(!set.field.contains(&[1.0, 1.0], &[0.4, 0.4]), "the box corner (norm 0.57) is not in the set");
        assert!((set.field.sup_norm() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn too_few_samples_cover_nothing() {
        let est = path_fit(MIN_SAMPLES - 1, 3);
        let set = learned_field(&est, &[0.0, 0.0], &[1.0, 1.0], &[11, 11], 0.5, 8, &LearnedSetSettings::default()).unwrap();
        assert!(set.covered.iter().all(|c| !*c));
        assert!(set.calibration.refused.is_some());
        assert_eq!(conformal_min_samples(0.05), 19);
        let est = path_fit(MIN_SAMPLES, 3);
        let set = learned_field(&est, &[0.0, 0.0], &[1.0, 1.0], &[11, 11], 0.5, 8, &LearnedSetSettings::default()).unwrap();
        assert!(set.covered.iter().any(|c| *c));
    }

    #[test]
    fn the_coverage_radius_is_capped_by_the_data_spacing() {
        // 34 samples of a constant field along a short segment: a wide bandwidth fits best.
        let n = 34;
        let x: Vec<f64> = (0..n).flat_map(|i| [0.3 + 0.01 * i as f64, 0.3]).collect();
        let y: Vec<f64> = (0..n).flat_map(|i| [0.2 + 1e-4 * ((i * 7) % 5) as f64, 0.0]).collect();
        let est = Estimator::fit(&x, n, 2, &y, 2, &EstimatorSettings::default()).unwrap();
        let cal = calibrate(&est, &LearnedSetSettings::default()).unwrap();
        let sigma = est.bandwidth()[0];
        assert!(cal.coverage_radius <= 3.0 * 0.01 + 1e-12, "radius {} (bandwidth {sigma})", cal.coverage_radius);
    }

    #[test]
    fn a_known_drift_is_kept_inside_the_ball() {
        // A box that pokes out of the ball: the polygon keeps the drift to the right, stays in
        // the prior's polygon, and is the prior's polygon where the box holds the ball.
        let poly = clip_ball_polygon_by_box([0.2, -0.1], [0.6, 0.1], 0.5, 8);
        assert!(poly.iter().all(|v| v[0] >= 0.2 - 1e-12 && v[1].abs() <= 0.1 + 1e-12));
        assert!(poly.iter().any(|v| v[0] > 0.5), "the prior polygon's vertex beyond R is kept");
        let full = clip_ball_polygon_by_box([-0.5, -0.5], [0.5, 0.5], 0.5, 8);
        let prior = DisturbanceSet::Ball { radius: 0.5, directions: 8 };
        let mut pts = Vec::new();
        prior.extreme_points(&[0.0, 0.0], 2, &mut pts);
        let prior_vertices: Vec<[f64; 2]> = pts.chunks(2).take(8).map(|v| [v[0], v[1]]).collect();
        assert_eq!(full, prior_vertices);
    }
}
