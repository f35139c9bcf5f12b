//! Tests of the whole estimator: laws of the fit, brute-force checks, errors, persistence and a
//! seeded Monte Carlo coverage check.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::intervals::{Group, NoiseSpec};
use super::*;

/// Standard normal draws by Box–Muller.
fn normals(rng: &mut ChaCha8Rng, k: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(k + 1);
    while out.len() < k {
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let t = std::f64::consts::TAU * u2;
        out.push(r * t.cos());
        out.push(r * t.sin());
    }
    out.truncate(k);
    out
}

/// The normalised sinc `sin(πx)/(πx)` (MATLAB's and NumPy's `sinc`).
fn sinc(x: f64) -> f64 {
    if x == 0.0 {
        1.0
    } else {
        (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
    }
}

/// The LS-SVMlab sinc problem: `x = linspace(−3, 3, n)`, `y = sinc(x) + noise·ε`.
fn sinc_data(n: usize, noise: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f64> = (0..n).map(|i| -3.0 + 6.0 * i as f64 / (n - 1) as f64).collect();
    let e = normals(&mut rng, n);
    let y = x.iter().zip(&e).map(|(&t, &z)| sinc(t) + noise * z).collect();
    (x, y)
}

/// A small 2-D, 2-output problem.
fn planar(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f64> = (0..2 * n).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect();
    let e = normals(&mut rng, 2 * n);
    let y = (0..n)
        .flat_map(|i| {
            let (a, b) = (x[2 * i], x[2 * i + 1]);
            [(2.0 * a).sin() * b + 0.05 * e[2 * i], a * a - 0.5 * b + 0.1 * e[2 * i + 1]]
        })
        .collect();
    (x, y)
}

/// Checks `1ᵀα = 0`, that the rows of `L` and of `l(x)` sum to one, and that `L Y` and
/// `l(x)ᵀ Y` reproduce the fitted values and predictions. `l(x) = P k(x) + Z⁻¹1/c` is computed
/// through `P`, whose entries grow like `γ`: its round-off is about `γ ε` (measured 8e-7 at
/// γ = 6.6e8), hence the tolerance `1e-10 + 100 γ ε`.
fn check_smoother_laws(est: &FittedEstimator, y: &[f64]) {
    let (n, q) = (est.n_samples(), est.output_dim());
    let alpha = est.alpha();
    let fitted = est.fitted_values();
    let xq = [0.3, -0.2, 0.9, 0.9, -1.5, 0.0];
    let pred = est.predict(&xq).unwrap();
    for j in 0..q {
        let gamma = est.regularization()[j];
        let tol = 1e-10 + 100.0 * gamma * f64::EPSILON;
        let s: f64 = (0..n).map(|i| alpha[i * q + j]).sum();
        let size: f64 = (0..n).map(|i| alpha[i * q + j].abs()).sum();
        assert!(s.abs() < 1e-12 * size.max(1.0), "output {j}: 1ᵀα = {s}, Σ|α| = {size}");
        let l = est.training_smoother(j).unwrap();
        for i in 0..n {
            let row = &l[i * n..(i + 1) * n];
            assert!((row.iter().sum::<f64>() - 1.0).abs() < tol, "row {i} of L");
            let ly: f64 = row.iter().zip(0..n).map(|(v, k)| v * y[k * q + j]).sum();
            assert!((ly - fitted[i * q + j]).abs() < tol, "L Y ≠ fitted at {i}");
        }
        let rows = est.smoother_rows(&xq, j).unwrap();
        for t in 0..3 {
            let r = &rows[t * n..(t + 1) * n];
            assert!((r.iter().sum::<f64>() - 1.0).abs() < tol, "l(x_{t}) sums to {}", r.iter().sum::<f64>());
            let v: f64 = r.iter().zip(0..n).map(|(w, k)| w * y[k * q + j]).sum();
            assert!((v - pred[t * q + j]).abs() < tol, "l(x)ᵀY ≠ predict at {t}");
        }
    }
}

#[test]
fn estimator_alpha_sums_to_zero_and_smoother_laws_hold() {
    let (x, y) = planar(60, 1);
    let fixed = EstimatorSettings { regularization: Some(50.0), bandwidth: Some(0.7), ..Default::default() };
    check_smoother_laws(&Estimator::fit(&x, 60, 2, &y, 2, &fixed).unwrap(), &y);
    // Tuned: γ ≈ 6.6e8 on these data.
    check_smoother_laws(&Estimator::fit(&x, 60, 2, &y, 2, &EstimatorSettings::default()).unwrap(), &y);
}

#[test]
fn estimator_closed_form_loo_equals_brute_force() {
    let (x, y) = sinc_data(40, 0.1, 7);
    let settings = EstimatorSettings { regularization: Some(200.0), bandwidth: Some(0.6), ..Default::default() };
    let est = Estimator::fit(&x, 40, 1, &y, 1, &settings).unwrap();
    let loo = est.loo_residuals();
    for i in [0usize, 5, 17, 39] {
        let xs: Vec<f64> = (0..40).filter(|&k| k != i).map(|k| x[k]).collect();
        let ys: Vec<f64> = (0..40).filter(|&k| k != i).map(|k| y[k]).collect();
        let e = Estimator::fit(&xs, 39, 1, &ys, 1, &settings).unwrap();
        let r = y[i] - e.predict(&[x[i]]).unwrap()[0];
        assert!((r - loo[i]).abs() < 1e-8, "i = {i}: brute {r} vs closed form {}", loo[i]);
    }
    // The tuned fit's reported LOO score is the mean of its squared LOO residuals / var(y).
    let tuned = Estimator::fit(&x, 40, 1, &y, 1, &EstimatorSettings::default()).unwrap();
    let r = tuned.loo_residuals();
    let var = {
        let m = y.iter().sum::<f64>() / 40.0;
        y.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / 39.0
    };
    let score = r.iter().map(|v| v * v).sum::<f64>() / 40.0 / var;
    let h = tuned.hyperparameters()[0];
    assert!((score - h.loo_score).abs() < 1e-6 * score, "{score} vs {}", h.loo_score);
}

#[test]
fn estimator_tuning_beats_neighbouring_hyperparameters() {
    let (x, y) = sinc_data(80, 0.1, 3);
    let est = Estimator::fit(&x, 80, 1, &y, 1, &EstimatorSettings::default()).unwrap();
    let (g, s) = (est.regularization()[0], est.bandwidth()[0]);
    let mse = |e: &FittedEstimator| e.loo_residuals().iter().map(|v| v * v).sum::<f64>();
    let best = mse(&est);
    for (fg, fs) in [(3.0, 1.0), (1.0 / 3.0, 1.0), (1.0, 1.5), (1.0, 1.0 / 1.5)] {
        let other = Estimator::fit(
            &x,
            80,
            1,
            &y,
            1,
            &EstimatorSettings { regularization: Some(g * fg), bandwidth: Some(s * fs), ..Default::default() },
        )
        .unwrap();
        assert!(mse(&other) >= best * (1.0 - 1e-9), "γ×{fg}, σ×{fs} is better");
    }
}

#[test]
fn estimator_shared_outputs_equal_separate_fits_at_fixed_hyperparameters() {
    let (x, y) = planar(50, 2);
    let fixed = EstimatorSettings { regularization: Some(100.0), bandwidth: Some(0.8), ..Default::default() };
    let both = Estimator::fit(&x, 50, 2, &y, 2, &fixed).unwrap();
    let pred = both.predict(&x).unwrap();
    for j in 0..2 {
        let yj: Vec<f64> = (0..50).map(|i| y[i * 2 + j]).collect();
        let one = Estimator::fit(&x, 50, 2, &yj, 1, &fixed).unwrap();
        let p1 = one.predict(&x).unwrap();
        for i in 0..50 {
            assert!((p1[i] - pred[i * 2 + j]).abs() < 1e-9);
        }
    }
    let separate = Estimator::fit(&x, 50, 2, &y, 2, &EstimatorSettings { share_hyperparameters: false, ..Default::default() }).unwrap();
    assert_eq!(separate.hyperparameters().len(), 2);
    let (lo, hi) = separate.confidence_interval(&x[..20], 0.05, false).unwrap();
    assert!(lo.iter().zip(&hi).all(|(a, b)| a < b));
}

#[test]
fn estimator_intervals_are_ordered_and_nested() {
    let (x, y) = sinc_data(101, 0.1, 11);
    for heteroscedastic in [true, false] {
        let est = Estimator::fit(&x, 101, 1, &y, 1, &EstimatorSettings { heteroscedastic, ..Default::default() }).unwrap();
        let xq: Vec<f64> = (0..50).map(|i| -2.9 + 5.8 * i as f64 / 49.0).collect();
        let (l95, h95) = est.confidence_interval(&xq, 0.05, false).unwrap();
        let (l99, h99) = est.confidence_interval(&xq, 0.01, false).unwrap();
        let (ls, hs) = est.confidence_interval(&xq, 0.05, true).unwrap();
        let (lp, hp) = est.prediction_interval(&xq, 0.05).unwrap();
        for i in 0..50 {
            assert!(l95[i] < h95[i]);
            assert!(l99[i] < l95[i] && h95[i] < h99[i]);
            assert!(ls[i] < l95[i] && h95[i] < hs[i]);
            assert!(lp[i] < l95[i] && h95[i] < hp[i]);
        }
        let s2 = est.noise_variance(&xq).unwrap();
        let mean = s2.iter().sum::<f64>() / 50.0;
        assert!((0.005..0.02).contains(&mean), "σ̂² = {mean} (truth 0.01)");
    }
}

#[test]
fn estimator_rejects_bad_input() {
    let s = EstimatorSettings::default();
    let x = [0.0, 1.0, 2.0, 3.0];
    let y = [0.0, 1.0, 0.0, 1.0];
    assert!(matches!(Estimator::fit(&x[..2], 2, 1, &y[..2], 1, &s), Err(Error::DimensionMismatch { .. })));
    assert!(matches!(Estimator::fit(&x, 4, 1, &y[..3], 1, &s), Err(Error::DimensionMismatch { .. })));
    assert!(matches!(Estimator::fit(&x, 4, 1, &[0.0, f64::NAN, 0.0, 1.0], 1, &s), Err(Error::InvalidParameter { .. })));
    assert!(matches!(Estimator::fit(&x, 4, 1, &[0.0, f64::INFINITY, 0.0, 1.0], 1, &s), Err(Error::InvalidParameter { .. })));
    assert!(matches!(
        Estimator::fit(&x, 4, 1, &y, 1, &EstimatorSettings { bandwidth: Some(-1.0), ..Default::default() }),
        Err(Error::InvalidParameter { .. })
    ));
    // Duplicated inputs with an enormous γ: a clear Singular error, no panic.
    let xd = [0.0, 0.0, 1.0, 1.0, 2.0, 2.0];
    let yd = [0.0, 0.1, 1.0, 0.9, 0.0, 0.1];
    let r =
        Estimator::fit(&xd, 6, 1, &yd, 1, &EstimatorSettings { regularization: Some(1e14), bandwidth: Some(1e-3), ..Default::default() });
    assert!(matches!(r, Err(Error::Singular(_))), "{r:?}");
    // Duplicates are fine when tuned (and constant outputs too).
    let est = Estimator::fit(&xd, 6, 1, &[1.0; 6], 1, &s).unwrap();
    assert!((est.predict(&[0.5]).unwrap()[0] - 1.0).abs() < 1e-9);
    let est = Estimator::fit(&x, 4, 1, &y, 1, &s).unwrap();
    assert!(matches!(est.confidence_interval(&[0.5], 0.0, false), Err(Error::InvalidParameter { .. })));
    assert!(matches!(est.prediction_interval(&[0.5], 1.0), Err(Error::InvalidParameter { .. })));
    assert!(matches!(est.predict(&[f64::NAN]), Err(Error::InvalidParameter { .. })));
    let (x2, y2) = planar(10, 0);
    let e2 = Estimator::fit(&x2, 10, 2, &y2, 2, &s).unwrap();
    assert!(matches!(e2.predict(&[0.0, 1.0, 2.0]), Err(Error::DimensionMismatch { .. })));
    assert!(e2.predict(&[]).unwrap().is_empty());
    assert!(matches!(e2.smoother_rows(&[0.0, 0.0], 2), Err(Error::InvalidParameter { .. })));
}

#[test]
fn estimator_round_trips_exactly_through_bytes() {
    let (x, y) = planar(40, 5);
    let est = Estimator::fit(&x, 40, 2, &y, 2, &EstimatorSettings::default()).unwrap();
    let back = FittedEstimator::from_bytes(&est.to_bytes()).unwrap();
    assert_eq!(back, est);
    let xq = [0.1, 0.2, -0.7, 0.4];
    assert_eq!(back.confidence_interval(&xq, 0.05, true).unwrap(), est.confidence_interval(&xq, 0.05, true).unwrap());
    assert_eq!(back.prediction_interval(&xq, 0.1).unwrap(), est.prediction_interval(&xq, 0.1).unwrap());
    let bytes = est.to_bytes();
    assert!(matches!(FittedEstimator::from_bytes(&bytes[..bytes.len() / 2]), Err(Error::Corrupt(_))));
    // Bytes of another format (here: without the format tag, as saved before it existed, and
    // with another version byte) are refused with a clear error, never misread.
    for other in [bytes[8..].to_vec(), [&bytes[..7], &[0xff], &bytes[8..]].concat()] {
        match FittedEstimator::from_bytes(&other) {
            Err(Error::Corrupt(msg)) => assert!(msg.contains("another version"), "{msg}"),
            r => panic!("bytes of another format accepted: {:?}", r.map(|_| ())),
        }
    }
}

#[test]
fn estimator_loads_refuse_damage_and_forgery() {
    let (x, y) = planar(60, 7);
    let est = Estimator::fit(&x, 60, 2, &y, 2, &EstimatorSettings::default()).unwrap();
    let bytes = est.to_bytes();
    // Damage: the checksum refuses every one-byte change.
    for i in (0..bytes.len()).step_by(bytes.len() / 400 + 1) {
        let mut bad = bytes.clone();
        bad[i] ^= 0x04;
        assert!(matches!(FittedEstimator::from_bytes(&bad), Err(Error::Corrupt(_))), "byte {i} flipped was accepted");
    }
    // Forgery (a correct checksum over changed contents): the structural checks.
    let forged = |e: &FittedEstimator| crate::integrity::seal(SAVED_FORMAT, &postcard::to_allocvec(e).unwrap());
    assert_eq!(FittedEstimator::from_bytes(&forged(&est)).unwrap(), est);
    type Change = Box<dyn Fn(&mut FittedEstimator)>;
    let changes: Vec<(&str, Change)> = vec![
        ("a support value", Box::new(|e| e.groups[0].main.alpha[3] += 0.5)),
        ("the bandwidth", Box::new(|e| e.groups[0].main.sigma2 *= 1.5)),
        ("an input", Box::new(|e| e.x[0] += 0.3)),
        ("a NaN bias", Box::new(|e| e.groups[0].main.b[0] = f64::NAN)),
        ("a negative noise variance", Box::new(|e| e.groups[0].noise_train[5] = -1.0)),
        ("a zero regularisation", Box::new(|e| e.groups[0].pilot.gamma = 0.0)),
        ("an infinite smoother entry", Box::new(|e| e.groups[0].main.smoother.as_mut().unwrap().packed[2] = f64::INFINITY)),
    ];
    for (what, change) in changes {
        let mut e = est.clone();
        change(&mut e);
        assert!(matches!(FittedEstimator::from_bytes(&forged(&e)), Err(Error::Corrupt(_))), "{what} changed was accepted");
    }
}

#[test]
fn estimator_saves_in_linear_size_and_rebuilds_its_smoothers_exactly() {
    // Both smoother paths: the dense one (exact mode) and the low-rank one.
    for exact in [true, false] {
        fit::EXACT_ONLY.with(|c| c.set(exact));
        let mut sizes = Vec::new();
        for n in [150, 300] {
            let (x, y) = planar(n, 11);
            let est = Estimator::fit(&x, n, 2, &y, 2, &EstimatorSettings::default()).unwrap();
            let bytes = est.to_bytes();
            // The O(n) arrays only: inputs, and per output at most ten vectors of length n.
            assert!(bytes.len() <= 8 * n * (2 + 10 * 2) + 4096, "exact {exact}, n {n}: {} bytes", bytes.len());
            sizes.push(bytes.len());
            let back = FittedEstimator::from_bytes(&bytes).unwrap();
            assert_eq!(back, est, "exact {exact}, n {n}: the rebuilt smoothers differ");
            // Forged compact bytes whose inputs or bandwidth changed: the rebuilt smoother does
            // not match the saved bias weights (or the fit check fails), never a silent answer.
            let forged = |e: &FittedEstimator| crate::integrity::seal(SAVED_FORMAT, &postcard::to_allocvec(e).unwrap());
            let mut compact = est.clone();
            compact.groups.iter_mut().for_each(Group::strip_smoothers);
            assert_eq!(FittedEstimator::from_bytes(&forged(&compact)).unwrap(), est);
            let mut moved = compact.clone();
            moved.x[1] += 0.2;
            assert!(matches!(FittedEstimator::from_bytes(&forged(&moved)), Err(Error::Corrupt(_))));
            let mut wider = compact.clone();
            wider.groups[0].pilot.sigma2 *= 1.3;
            assert!(matches!(FittedEstimator::from_bytes(&forged(&wider)), Err(Error::Corrupt(_))));
        }
        assert!(sizes[1] < 3 * sizes[0], "exact {exact}: {sizes:?} grows faster than n");
    }
    fit::EXACT_ONLY.with(|c| c.set(false));
}

#[test]
fn estimator_fit_stops_when_asked_and_reports_it() {
    let (x, y) = planar(300, 8);
    let calls = std::sync::atomic::AtomicUsize::new(0);
    // Stop at the first check, or after a few: never a fit, always Interrupted.
    for after in [0, 3, 10] {
        calls.store(0, std::sync::atomic::Ordering::Relaxed);
        let stop = || calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed) >= after;
        let r = Estimator::fit_with_stop(&x, 300, 2, &y, 2, &EstimatorSettings::default(), &stop);
        assert!(matches!(r, Err(Error::Interrupted)), "stopped after {after} checks: {:?}", r.map(|_| ()));
    }
    // A fit that is never stopped checks often (between eigendecompositions) and equals the plain fit.
    calls.store(0, std::sync::atomic::Ordering::Relaxed);
    let counted = || {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        false
    };
    let est = Estimator::fit_with_stop(&x, 300, 2, &y, 2, &EstimatorSettings::default(), &counted).unwrap();
    assert!(calls.load(std::sync::atomic::Ordering::Relaxed) > 20, "only {} checks", calls.load(std::sync::atomic::Ordering::Relaxed));
    assert_eq!(est, Estimator::fit(&x, 300, 2, &y, 2, &EstimatorSettings::default()).unwrap());
}

#[test]
fn estimator_corrected_centre_variance_uses_the_centre_weights() {
    // At fixed hyper-parameters the interval centre predict − bias is linear in Y; its weights,
    // found by perturbing each observation, must give Σ w² = the CorrectedCentre variance at
    // unit noise, and the smoother rows Σ l² = the Smoother variance. Exactly on the exact path;
    // on the low-rank one the centre's coefficients are exact and the variance comes from the
    // low-rank smoother (measured 1e-8 relative apart).
    for (exact, tol) in [(true, 1e-9), (false, 1e-6)] {
        fit::EXACT_ONLY.with(|c| c.set(exact));
        centre_weights_match_the_variance(tol);
    }
    fit::EXACT_ONLY.with(|c| c.set(false));
}

/// See [`estimator_corrected_centre_variance_uses_the_centre_weights`].
fn centre_weights_match_the_variance(tol: f64) {
    let n = 60;
    let (x, y) = sinc_data(n, 0.1, 4);
    let d2 = kernel::pairwise_sq_dists(&x, n, 1);
    let xq = [0.3, 1.1, -2.0];
    let parts = |y: &[f64], kind: IntervalVariance| {
        let main = tuning::Choice { gamma: 20.0, sigma2: 0.5, score: f64::NAN };
        let pilot = tuning::Choice { gamma: 300.0, sigma2: 0.8, score: f64::NAN };
        let mut g = Group::build(&d2, n, 1, vec![0], y.to_vec(), main, pilot, NoiseSpec::Homoscedastic, &|| false).unwrap();
        g.noise_train = vec![1.0; n];
        let p = g.parts(&x, 1, &xq, false, &g.prepare(kind).unwrap());
        let centre: Vec<f64> = p.fit.iter().zip(&p.bias).map(|(f, b)| f - b).collect();
        (centre, p.variance)
    };
    let (c0, var_c) = parts(&y, IntervalVariance::CorrectedCentre);
    let (_, var_s) = parts(&y, IntervalVariance::Smoother);
    let mut w2 = [0.0; 3];
    for i in 0..n {
        let mut yp = y.clone();
        yp[i] += 1.0;
        let (c1, _) = parts(&yp, IntervalVariance::CorrectedCentre);
        for j in 0..3 {
            w2[j] += (c1[j] - c0[j]).powi(2);
        }
    }
    for j in 0..3 {
        assert!((w2[j] - var_c[j]).abs() < tol * var_c[j], "Σw² {} vs {}", w2[j], var_c[j]);
        assert!(var_c[j] > var_s[j], "the corrected centre is noisier than the fit");
    }
}

/// A coverage benchmark: `y = sinc(x) + s(x) ε`, `x = linspace(−3, 3, n)`.
#[derive(Debug, Clone, Copy)]
enum Problem {
    /// `s = 0.1` (LS-SVMlab's sinc example).
    Sinc,
    /// `s(x) = 0.05 + 0.1 (x + 3)/6` (heteroscedastic).
    HetSinc,
}

impl Problem {
    fn noise_sd(self, x: f64) -> f64 {
        match self {
            Problem::Sinc => 0.1,
            Problem::HetSinc => 0.05 + 0.1 * (x + 3.0) / 6.0,
        }
    }

    fn data(self, n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let (x, truth) = sinc_data(n, 0.0, 0);
        let e = normals(&mut ChaCha8Rng::seed_from_u64(seed), n);
        let y = (0..n).map(|i| truth[i] + self.noise_sd(x[i]) * e[i]).collect();
        (x, y)
    }
}

/// Mean coverages at nominal 0.95 on 101 points of `[−2.5, 2.5]` (away from the edges).
#[derive(Debug, Clone, Copy, Default)]
struct Coverage {
    /// Mean pointwise confidence-interval coverage of sinc(x).
    ci: f64,
    /// Fraction of replications whose simultaneous band covers sinc at all 101 points.
    simultaneous: f64,
    /// Mean pointwise coverage of a fresh observation by the prediction interval.
    pi: f64,
}

/// Coverage over `reps` seeded replications, for both [`IntervalVariance`] variants (from the
/// same fits: the variant only changes the evaluation). With `independent_tuning` the main fit's
/// `(γ, σ)` are tuned on an independent replicate (removes the selection effect).
fn coverage(problem: Problem, pilot: PilotBandwidth, reps: usize, n: usize, seed: u64, independent_tuning: bool) -> [Coverage; 2] {
    use rayon::prelude::*;
    let xq: Vec<f64> = (0..101).map(|i| -2.5 + 5.0 * i as f64 / 100.0).collect();
    let truth: Vec<f64> = xq.iter().map(|&t| sinc(t)).collect();
    let per: Vec<[Coverage; 2]> = (0..reps)
        .into_par_iter()
        .map(|r| {
            let seed = seed + r as u64;
            let mut settings = EstimatorSettings { pilot_bandwidth: pilot, ..Default::default() };
            if independent_tuning {
                let (xa, ya) = problem.data(n, seed + 500_000);
                let a = Estimator::fit(&xa, n, 1, &ya, 1, &settings).unwrap();
                settings.regularization = Some(a.regularization()[0]);
                settings.bandwidth = Some(a.bandwidth()[0]);
            }
            let (x, y) = problem.data(n, seed);
            let mut est = Estimator::fit(&x, n, 1, &y, 1, &settings).unwrap();
            let fresh = normals(&mut ChaCha8Rng::seed_from_u64(seed + 1_000_000), xq.len());
            let m = xq.len() as f64;
            [IntervalVariance::Smoother, IntervalVariance::CorrectedCentre].map(|kind| {
                est.settings.interval_variance = kind;
                let (lo, hi) = est.confidence_interval(&xq, 0.05, false).unwrap();
                let (ls, hs) = est.confidence_interval(&xq, 0.05, true).unwrap();
                let (lp, hp) = est.prediction_interval(&xq, 0.05).unwrap();
                let inside = |l: &[f64], h: &[f64], i: usize, v: f64| l[i] <= v && v <= h[i];
                let ci = (0..xq.len()).filter(|&i| inside(&lo, &hi, i, truth[i])).count() as f64 / m;
                let all = (0..xq.len()).all(|i| inside(&ls, &hs, i, truth[i]));
                let pi = (0..xq.len()).filter(|&i| inside(&lp, &hp, i, truth[i] + problem.noise_sd(xq[i]) * fresh[i])).count() as f64 / m;
                Coverage { ci, simultaneous: f64::from(u8::from(all)), pi }
            })
        })
        .collect();
    let k = reps as f64;
    [0, 1].map(|v| Coverage {
        ci: per.iter().map(|c| c[v].ci).sum::<f64>() / k,
        simultaneous: per.iter().map(|c| c[v].simultaneous).sum::<f64>() / k,
        pi: per.iter().map(|c| c[v].pi).sum::<f64>() / k,
    })
}

#[test]
fn estimator_sinc_coverage_monte_carlo() {
    // 20 seeded replications of LS-SVMlab's sinc problem, n = 301, nominal 0.95, default
    // settings (tuned pilot, heteroscedastic noise model). Measured with these seeds:
    // Smoother (the paper's variance) CI 0.909, CorrectedCentre CI 0.922, prediction 0.948;
    // over 200 replications 0.929 / 0.937 / 0.946 (estimator_sinc_coverage_measurement and the
    // table in mod.rs). Per replication the coverage is bimodal (the errors are smooth in x), so
    // the mean of 20 has a standard error of about 0.02: the bounds sit two of them below the
    // measurement and fail for a standard error ~20 % too small.
    let [paper, fixed] = coverage(Problem::Sinc, PilotBandwidth::Tuned, 20, 301, 0, false);
    println!("sinc n=301, 20 reps: Smoother variance {paper:?}");
    println!("sinc n=301, 20 reps: CorrectedCentre variance {fixed:?}");
    assert!(fixed.ci > 0.88, "pointwise CI coverage {}", fixed.ci);
    assert!(fixed.ci >= paper.ci, "the corrected-centre variance is the wider one");
    assert!(fixed.pi > 0.92, "prediction-interval coverage {}", fixed.pi);
}

/// The measurement behind the defaults and tolerances (slow: run with `--ignored`; `REPS`
/// replications, default 200).
#[test]
#[ignore]
fn estimator_sinc_coverage_measurement() {
    let reps: usize = std::env::var("REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
    for (problem, independent) in [(Problem::Sinc, false), (Problem::HetSinc, false), (Problem::Sinc, true)] {
        for pilot in [PilotBandwidth::Tuned, PilotBandwidth::MatchMain] {
            let [paper, fixed] = coverage(problem, pilot, reps, 301, 10_000, independent);
            println!(
                "{problem:?} n=301 {reps} reps, pilot {pilot:?}, independent tuning {independent}:\n  \
                 Smoother        {paper:?}\n  CorrectedCentre {fixed:?}"
            );
        }
    }
}

/// The largest `|a − b| / max(|a|, |b|, floor)` over two equally long slices.
fn worst_relative(a: &[f64], b: &[f64], floor: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(u, v)| (u - v).abs() / u.abs().max(v.abs()).max(floor)).fold(0.0, f64::max)
}

#[test]
fn estimator_lowrank_fit_equals_the_exact_path() {
    // Wide kernels at fixed (γ, σ): the main fit, the pilot and the variance model all take the
    // low-rank path; the same fit with the low-rank path switched off must give the same
    // predictions and fitted values (refined to the exact system: measured ≤ 9.2e-10 relative,
    // both paths at their round-off for κ ≈ γ·n), and intervals, LOO residuals and noise
    // variances within the low-rank smoother's accuracy (LOWRANK_TOL = 1e-6 relative to 1/γ;
    // measured ≤ 4e-5).
    let n = 600;
    let (x, y) = planar(n, 9);
    let (xq, _) = planar(300, 10);
    let mut failures = Vec::new();
    for (gamma, sigma) in [(100.0, 1.5), (100.0, 0.6), (1000.0, 0.8)] {
        for heteroscedastic in [true, false] {
            let settings = EstimatorSettings { regularization: Some(gamma), bandwidth: Some(sigma), heteroscedastic, ..Default::default() };
            let fast = Estimator::fit(&x, n, 2, &y, 2, &settings).unwrap();
            let g = &fast.groups[0];
            let form = |m: &Lssvm| m.smoother.as_ref().map(|s| s.form);
            assert_eq!(form(&g.main), Some(smoother::Form::LowRank), "γ = {gamma}, σ = {sigma}: main fit low-rank");
            assert_eq!(form(&g.pilot), Some(smoother::Form::LowRank), "γ = {gamma}, σ = {sigma}: pilot low-rank");
            fit::EXACT_ONLY.with(|c| c.set(true));
            let exact = Estimator::fit(&x, n, 2, &y, 2, &settings).unwrap();
            fit::EXACT_ONLY.with(|c| c.set(false));
            assert_eq!(form(&exact.groups[0].main), Some(smoother::Form::Inverse));
            let scale = 1e-3;
            let (coefficients, smoother) = (5e-9, 2e-4);
            let (cl, ch) = fast.confidence_interval(&xq, 0.05, false).unwrap();
            let (el, eh) = exact.confidence_interval(&xq, 0.05, false).unwrap();
            let (pl, ph) = fast.prediction_interval(&xq, 0.05).unwrap();
            let (ql, qh) = exact.prediction_interval(&xq, 0.05).unwrap();
            let checks = [
                ("predict", coefficients, worst_relative(&fast.predict(&xq).unwrap(), &exact.predict(&xq).unwrap(), scale)),
                ("fitted", coefficients, worst_relative(&fast.fitted_values(), &exact.fitted_values(), scale)),
                ("loo", smoother, worst_relative(&fast.loo_residuals(), &exact.loo_residuals(), scale)),
                ("noise", smoother, worst_relative(&fast.noise_variance(&xq).unwrap(), &exact.noise_variance(&xq).unwrap(), 1e-12)),
                ("se", smoother, worst_relative(&fast.standard_error(&xq).unwrap(), &exact.standard_error(&xq).unwrap(), 1e-12)),
                ("CI low", smoother, worst_relative(&cl, &el, scale)),
                ("CI high", smoother, worst_relative(&ch, &eh, scale)),
                ("PI low", smoother, worst_relative(&pl, &ql, scale)),
                ("PI high", smoother, worst_relative(&ph, &qh, scale)),
            ];
            let rank = g.main.smoother.as_ref().unwrap().packed.len() / n - 1;
            let rank_p = g.pilot.smoother.as_ref().unwrap().packed.len() / n - 1;
            let shown: Vec<String> = checks.iter().map(|(what, _, worst)| format!("{what} {worst:.1e}")).collect();
            println!("γ = {gamma}, σ = {sigma}, heteroscedastic {heteroscedastic}, ranks {rank}/{rank_p}: {}", shown.join(", "));
            for (what, limit, worst) in checks {
                if worst.is_nan() || worst >= limit {
                    failures.push(format!("γ = {gamma}, σ = {sigma}, {what}: relative difference {worst:e}"));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn a_constant_field_gets_the_widest_bandwidth_the_data_allow() {
    // Exact residuals of a constant current along a curved path: every bandwidth fits, and the
    // smallest score among them is rounding noise. It chose 0.02 at 300 samples (a learned set
    // covering a tube of 0.005); the smoothest of the ties is the one the data confirm.
    for n in [40, 100, 300] {
        let x: Vec<f64> = (0..n)
            .flat_map(|i| {
                let t = i as f64 / (n - 1) as f64;
                [0.3 + 0.2 * (3.0 * t).sin(), t]
            })
            .collect();
        let y: Vec<f64> = (0..n).flat_map(|_| [0.7, 0.0]).collect();
        let est = Estimator::fit(&x, n, 2, &y, 2, &EstimatorSettings::default()).unwrap();
        assert!(est.bandwidth().iter().all(|&s| s > 1.0), "n = {n}: bandwidth {:?}", est.bandwidth());
    }
}
