//! A game derived from another on the same samples: the controller bank's warm start.

use super::Planner;
use crate::error::{Error, Result};
use crate::sets::DisturbanceSet;

impl Planner {
    /// A planner for the same world, dynamics, goal, settings and seed against another
    /// disturbance set, which takes over this planner's samples (the sampler's position and
    /// every sample drawn so far), so that sampling and the rejection of colliding draws are
    /// not repeated, and the two games are solved on the same states.
    ///
    /// With nested disturbance sets (`disturbance ⊆` this planner's set at every state, e.g.
    /// balls of a smaller radius with the same directions) the derived game's time to goal is
    /// at most this one's at every shared sample once both are solved at the same size: the
    /// Bellman operator is monotone in the set. The derived planner starts unsolved, and its
    /// first epoch solves all the samples taken over (up to the `solve` call's budget) rather
    /// than growing to them again; an exact one-pass solve (Knuth) leaves nothing for a value
    /// warm start to save.
    ///
    /// # Errors
    /// As [`Planner::new`]; [`Error::InvalidParameter`] if a ball set's directions differ from
    /// the settings.
    pub fn derive(&self, disturbance: DisturbanceSet) -> Result<Planner> {
        let p = &self.problem;
        if let DisturbanceSet::Ball { directions, .. } = &disturbance {
            if *directions != self.settings.disturbance_directions {
                return Err(Error::invalid("disturbance_directions", "the derived set must use the settings' directions"));
            }
        }
        let goal = p.goal.region().clone();
        let mut derived = Planner::new(p.world.clone(), p.dynamics.clone(), goal, disturbance, self.settings.clone(), self.seed)?;
        if let Some(b) = &p.goal_box {
            derived = derived.with_goal_box(b.lower.clone(), b.upper.clone())?;
        }
        derived.sampler = self.sampler.clone();
        derived.store = self.store.clone();
        Ok(derived)
    }
}
