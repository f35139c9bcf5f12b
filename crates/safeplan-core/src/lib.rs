//! safeplan-core: safe, time-optimal feedback planning for robots with partly unknown dynamics.
//!
//! The robot follows `ẋ = g(x, u) + E d(x)` with known `g` and a disturbance `d` bounded by a
//! (possibly state-dependent) set. The [`planner`] solves the time-optimal approach–evasion game
//! on incrementally sampled states, giving a robust feedback and its capture basin.

//!
//! Modules, from the bottom up (each uses only those above it): [`error`]; [`sets`] (regions,
//! control and disturbance sets); [`world`] (workspace and collisions); [`dynamics`];
//! [`problem`] (the game: world, dynamics, goal, disturbance set); [`planner`] (its sampled
//! solution and feedback); [`sim`] (the closed loop: integrator, true fields, feedback,
//! rollouts); [`controller`] (the learning loop's bank of games, the guarantees, the safety
//! filter over the prior game). The [`estimator`] of the disturbance stands apart: it uses
//! [`error`] only. Saved planners and estimators share one envelope ([`integrity`]: a format tag
//! and a CRC-32), which the bindings also put around the dynamics, fields and adversaries they
//! pickle.

pub mod control_affine;
pub mod controller;
pub mod dynamics;
pub mod error;
pub mod estimator;
pub mod flow_residual;
pub mod goal_box;
pub mod integrity;
pub mod learned_set;
pub mod planner;
pub mod problem;
pub mod sets;
pub mod sim;
pub mod steering;
pub mod world;

#[cfg(test)]
mod test_support;

pub use error::{Error, Result};
