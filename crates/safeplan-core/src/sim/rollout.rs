//! Monte Carlo evaluation: many closed-loop rollouts of one planner's feedback, in parallel.

use rayon::prelude::*;

use crate::error::Result;
use crate::planner::{Planner, RolloutDisturbance};
use crate::sim::{Rollout, SimSettings};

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
        return Err(crate::error::Error::dims("starts", format!("a multiple of {n} values"), format!("{} values", starts.len())));
    }
    starts.par_chunks(n).map(|x| planner.rollout(x, disturbance, settings)).collect()
}
