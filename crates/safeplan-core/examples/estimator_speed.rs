//! Speed of the LS-SVM disturbance estimator (for the "Estimator speed" table of BENCHMARKS.md).
//!
//! Data: `x` uniform in `[0, 1]²`, `d(x) = (sin 3x₁ cos 2x₂, 0.5 cos 3x₁) + 0.05 ε` (two outputs,
//! seeded ChaCha8). Times `fit` with fixed `(γ, σ)` and a pointwise 95 % confidence interval at
//! 2000 new points, and `fit` with tuned hyper-parameters.
//!
//! ```text
//! cargo run --release -p safeplan-core --example estimator_speed            # the whole table
//! cargo run --release -p safeplan-core --example estimator_speed -- fixed 2000 4000
//! cargo run --release -p safeplan-core --example estimator_speed -- tuned 300 1000
//! ```
//!
//! The fixed `(γ, σ) = (200, 1.15)` are close to what leave-one-out tuning chooses on these data
//! (printed by the `tuned` rows).
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeplan_core::estimator::{Estimator, EstimatorSettings};

/// Fixed regularisation of the `fixed` rows.
const GAMMA: f64 = 200.0;
/// Fixed bandwidth of the `fixed` rows.
const SIGMA: f64 = 1.15;
/// Number of query points of the confidence interval.
const QUERIES: usize = 2000;

/// `n` samples of the field: inputs row-major `n × 2`, outputs row-major `n × 2`.
fn field(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f64> = (0..2 * n).map(|_| rng.random::<f64>()).collect();
    let mut y = Vec::with_capacity(2 * n);
    for i in 0..n {
        let (a, b) = (x[2 * i], x[2 * i + 1]);
        let truth = [(3.0 * a).sin() * (2.0 * b).cos(), 0.5 * (3.0 * a).cos()];
        for t in truth {
            // Box–Muller, one normal per draw pair.
            let u1: f64 = 1.0 - rng.random::<f64>();
            let u2: f64 = rng.random::<f64>();
            y.push(t + 0.05 * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos());
        }
    }
    (x, y)
}

/// Times one fixed-hyper-parameter fit and the confidence interval at [`QUERIES`] points.
fn fixed(n: usize) {
    let (x, y) = field(n, 1);
    let (xq, _) = field(QUERIES, 2);
    let settings = EstimatorSettings { regularization: Some(GAMMA), bandwidth: Some(SIGMA), ..Default::default() };
    let t = Instant::now();
    let est = Estimator::fit(&x, n, 2, &y, 2, &settings).expect("fit");
    let fit = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let (lo, hi) = est.confidence_interval(&xq, 0.05, false).expect("interval");
    let ci = t.elapsed().as_secs_f64();
    let width = lo.iter().zip(&hi).map(|(l, h)| h - l).sum::<f64>() / lo.len() as f64;
    let h = est.hyperparameters()[0];
    println!(
        "| fixed | {n} | {fit:.3} | {ci:.3} | {:.3} | γ = {:.3e}, σ = {:.3}; pilot ({:.3e}, {:.3}); variance {:?}; mean CI width {width:.4} |",
        fit + ci,
        h.main.0,
        h.main.1,
        h.pilot.0,
        h.pilot.1,
        h.variance.map(|(g, s)| (format!("{g:.3e}"), format!("{s:.3}")))
    );
}

/// Times one fit with all hyper-parameters tuned.
fn tuned(n: usize) {
    let (x, y) = field(n, 1);
    let t = Instant::now();
    let est = Estimator::fit(&x, n, 2, &y, 2, &EstimatorSettings::default()).expect("fit");
    let fit = t.elapsed().as_secs_f64();
    let h = est.hyperparameters()[0];
    println!(
        "| tuned | {n} | {fit:.3} | | | γ = {:.3e}, σ = {:.3}; pilot ({:.3e}, {:.3}); variance {:?}; LOO score {:.4} |",
        h.main.0,
        h.main.1,
        h.pilot.0,
        h.pilot.1,
        h.variance.map(|(g, s)| (format!("{g:.3e}"), format!("{s:.3}"))),
        h.loo_score
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sizes = |default: &[usize]| -> Vec<usize> {
        let v: Vec<usize> = args.iter().skip(1).filter_map(|s| s.parse().ok()).collect();
        if v.is_empty() {
            default.to_vec()
        } else {
            v
        }
    };
    let mode = args.first().map_or("all", String::as_str);
    println!("| mode | n | fit (s) | CI at {QUERIES} (s) | total (s) | hyper-parameters |");
    println!("|---|---:|---:|---:|---:|---|");
    if matches!(mode, "all" | "fixed") {
        for n in sizes(&[500, 1000, 2000, 4000]) {
            fixed(n);
        }
    }
    if matches!(mode, "all" | "tuned") {
        for n in sizes(&[300, 1000, 2000]) {
            tuned(n);
        }
    }
}
