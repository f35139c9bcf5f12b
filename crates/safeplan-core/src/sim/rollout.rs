//! Rollouts of a planner's feedback against a true disturbance, one or many in parallel (the
//! Monte Carlo evaluation).

use rayon::prelude::*;

use super::feedback::Feedback;
use super::fields::Field;
use super::{simulate, Rollout, SimSettings};
use crate::error::{Error, Result};
use crate::planner::Planner;

/// The true disturbance of a rollout.
#[derive(Debug, Clone, PartialEq)]
pub enum RolloutDisturbance {
    /// None.
    Zero,
    /// A field over the positions.
    Field(Field),
    /// The worst case for the planner's own values: norm `radius` against `∇T`, re-aimed at
    /// every control period.
    Adversarial {
        /// Its norm.
        radius: f64,
    },
}

/// Drives the planner's robust feedback from `start` in closed loop (see [`simulate`]),
/// holding the last certified input where the state certifies none (see [`Feedback`]).
///
/// # Errors
/// No solution yet, a start in collision, a field of the wrong dimension, bad settings.
pub fn rollout(planner: &Planner, start: &[f64], disturbance: &RolloutDisturbance, settings: &SimSettings) -> Result<Rollout> {
    let mut feedback = Feedback::new(planner)?;
    let problem = planner.problem();
    let p = problem.dynamics.disturbance_dim();
    if let RolloutDisturbance::Field(f) = disturbance {
        if f.dim() != p {
            return Err(Error::dims("disturbance field", format!("{p} components"), format!("{}", f.dim())));
        }
    }
    let held = std::cell::RefCell::new(vec![0.0; p]);
    let mut controller = |t: f64, x: &[f64]| -> Result<Vec<f64>> {
        if let RolloutDisturbance::Adversarial { radius } = disturbance {
            *held.borrow_mut() = adversarial(planner, x, *radius);
        }
        feedback.control(t, x)
    };
    let mut field = |_t: f64, pos: &[f64], d: &mut [f64]| match disturbance {
        RolloutDisturbance::Zero => d.iter_mut().for_each(|v| *v = 0.0),
        RolloutDisturbance::Field(f) => f.eval(pos, d),
        RolloutDisturbance::Adversarial { .. } => d.copy_from_slice(&held.borrow()),
    };
    simulate(problem, start, settings, &mut controller, &mut field)
}

/// Rolls out the planner's robust feedback from every start (row-major `m × state_dim`) under
/// `disturbance`, in parallel over the starts (rayon). The result is in the order of the
/// starts and does not depend on the number of threads.
///
/// # Errors
/// The first start that cannot be simulated (in collision, outside the state box, of the wrong
/// dimension) or an unsolved planner.
pub fn rollouts(planner: &Planner, starts: &[f64], disturbance: &RolloutDisturbance, settings: &SimSettings) -> Result<Vec<Rollout>> {
    let n = planner.problem().state_dim();
    if starts.len() % n != 0 {
        return Err(Error::dims("starts", format!("a multiple of {n} values"), format!("{} values", starts.len())));
    }
    starts.par_chunks(n).map(|x| rollout(planner, x, disturbance, settings)).collect()
}

/// The disturbance of norm `radius` pushing against the steepest descent of T at `x`
/// (along `Eᵀ ∇T`, by central differences over half a step's travel).
fn adversarial(planner: &Planner, x: &[f64], radius: f64) -> Vec<f64> {
    let problem = planner.problem();
    let n = problem.state_dim();
    let p = problem.dynamics.disturbance_dim();
    let e = problem.dynamics.disturbance_matrix();
    let step = planner.params().map_or(0.0, |params| params.step);
    let delta = 0.5 * step * problem.speed_bound;
    let mut probes = Vec::with_capacity(2 * n * n);
    for i in 0..n {
        for sign in [1.0, -1.0] {
            let mut y = x.to_vec();
            y[i] += sign * delta;
            probes.extend(y);
        }
    }
    let t = planner.time_to_goal(&probes).unwrap_or_default();
    let grad: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (t[2 * i], t[2 * i + 1]);
            if a.is_finite() && b.is_finite() {
                (a - b) / (2.0 * delta)
            } else {
                0.0
            }
        })
        .collect();
    let mut d: Vec<f64> = (0..p).map(|j| (0..n).map(|i| e[i * p + j] * grad[i]).sum()).collect();
    let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm > 0.0 {
        d.iter_mut().for_each(|v| *v *= radius / norm);
    }
    d
}
