//! Rollouts of a planner's feedback against a true disturbance, one or many in parallel (the
//! Monte Carlo evaluation), from starts the planner certifies unless the caller opts out.

use rayon::prelude::*;

use super::adversary::{Adversary, AdversaryKind};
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
    /// A member of the adversary suite ([`super::adversary`]); the gradient adversary is
    /// re-aimed at every control period with the planner being flown.
    Adversary(Box<Adversary>),
}

impl RolloutDisturbance {
    /// The planner's own gradient adversary at the full bound (what `"adversarial"` names).
    ///
    /// # Errors
    /// As [`Adversary::gradient`].
    pub fn adversarial(planner: &Planner) -> Result<Self> {
        Ok(RolloutDisturbance::Adversary(Box::new(Adversary::gradient(planner, 1.0)?)))
    }
}

/// Whether a rollout may start where the planner certifies nothing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Starts {
    /// Only certified starts (finite time to goal); others are [`Error::UncertifiedStart`].
    #[default]
    Certified,
    /// Any free start; the rollout records whether it was certified.
    Any,
}

/// Drives the planner's robust feedback from `start` in closed loop (see [`simulate`]),
/// holding the last certified input where the state certifies none (see [`Feedback`]). The
/// result records the start's certified time to goal.
///
/// # Errors
/// No solution yet, a start in collision, a start the planner does not certify (unless
/// `starts` is [`Starts::Any`]), a disturbance of the wrong dimension, bad settings.
pub fn rollout(
    planner: &Planner,
    start: &[f64],
    disturbance: &RolloutDisturbance,
    settings: &SimSettings,
    starts: Starts,
) -> Result<Rollout> {
    let certified_time = certify(planner, start, starts, None)?;
    let mut run = fly(planner, start, disturbance, settings)?;
    run.certified = certified_time.is_finite();
    run.certified_time = certified_time;
    Ok(run)
}

/// The planner's time to goal at `start`, or the error that refuses the start: not a free
/// state of the right length, or (with [`Starts::Certified`]) not certified; `index` is the
/// start's row among several, for the error.
///
/// # Errors
/// As described, and an unsolved planner (with [`Starts::Any`] its time is ∞ instead).
pub fn certify(planner: &Planner, start: &[f64], starts: Starts, index: Option<usize>) -> Result<f64> {
    let problem = planner.problem();
    let n = problem.state_dim();
    if start.len() != n {
        return Err(Error::dims("start", format!("length {n}"), format!("length {}", start.len())));
    }
    crate::error::ensure_finite("start", start)?;
    if !problem.is_free(start) {
        return Err(Error::StartInCollision { state: start.to_vec() });
    }
    let time = match planner.time_to_goal(start) {
        Ok(t) => t[0],
        // Another controller flying an unsolved planner's problem: nothing is certified.
        Err(Error::NotSolved) if starts == Starts::Any => f64::INFINITY,
        Err(e) => return Err(e),
    };
    if !time.is_finite() && starts == Starts::Certified {
        return Err(Error::UncertifiedStart { state: start.to_vec(), index });
    }
    Ok(time)
}

fn fly(planner: &Planner, start: &[f64], disturbance: &RolloutDisturbance, settings: &SimSettings) -> Result<Rollout> {
    let mut feedback = Feedback::new(planner)?;
    let problem = planner.problem();
    let p = problem.dynamics.disturbance_dim();
    match disturbance {
        RolloutDisturbance::Field(f) if f.dim() != p => {
            return Err(Error::dims("disturbance field", format!("{p} components"), format!("{}", f.dim())));
        }
        RolloutDisturbance::Adversary(a) if a.dim() != p || a.position_dim() != problem.position_dim() => {
            return Err(Error::dims(
                "adversary",
                format!("{p} components over {} positions", problem.position_dim()),
                format!("{} over {}", a.dim(), a.position_dim()),
            ));
        }
        _ => {}
    }
    let gradient = match disturbance {
        RolloutDisturbance::Adversary(a) if matches!(a.kind(), AdversaryKind::Gradient) => Some(a.as_ref()),
        _ => None,
    };
    let held = std::cell::RefCell::new(vec![0.0; p]);
    let mut controller = |t: f64, x: &[f64]| -> Result<Vec<f64>> {
        if let Some(a) = gradient {
            a.gradient_at(planner, x, &mut held.borrow_mut())?;
        }
        feedback.control(t, x)
    };
    let mut field = |t: f64, pos: &[f64], d: &mut [f64]| -> Result<()> {
        match disturbance {
            RolloutDisturbance::Zero => d.iter_mut().for_each(|v| *v = 0.0),
            RolloutDisturbance::Field(f) => f.eval(pos, d),
            RolloutDisturbance::Adversary(_) if gradient.is_some() => d.copy_from_slice(&held.borrow()),
            // Only the gradient adversary can fail to evaluate, and it is handled above.
            RolloutDisturbance::Adversary(a) => a.eval(t, pos, d).unwrap_or_else(|_| d.iter_mut().for_each(|v| *v = 0.0)),
        }
        Ok(())
    };
    simulate(problem, start, settings, &mut controller, &mut field)
}

/// Rolls out the planner's robust feedback from every start (row-major `m × state_dim`) under
/// `disturbance`, in parallel over the starts (rayon). The result is in the order of the
/// starts and does not depend on the number of threads.
///
/// # Errors
/// The first start (in row order) that cannot be flown: in collision, outside the state box,
/// not certified (unless `starts` is [`Starts::Any`]; the error names its row); starts not a
/// whole number of states; an unsolved planner; as [`rollout`].
pub fn rollouts(
    planner: &Planner,
    starts: &[f64],
    disturbance: &RolloutDisturbance,
    settings: &SimSettings,
    allow: Starts,
) -> Result<Vec<Rollout>> {
    let n = planner.problem().state_dim();
    if starts.len() % n != 0 {
        return Err(Error::dims("starts", format!("a multiple of {n} values"), format!("{} values", starts.len())));
    }
    let times = starts.chunks(n).enumerate().map(|(i, x)| certify(planner, x, allow, Some(i))).collect::<Result<Vec<f64>>>()?;
    starts
        .par_chunks(n)
        .zip(times.par_iter())
        .map(|(x, &time)| {
            let mut run = fly(planner, x, disturbance, settings)?;
            run.certified = time.is_finite();
            run.certified_time = time;
            Ok(run)
        })
        .collect()
}
