//! safeplan-core: safe, time-optimal feedback planning for robots with partly unknown dynamics.
//!
//! The robot follows `ẋ = g(x, u) + E d(x)` with known `g` and a disturbance `d` bounded by a
//! (possibly state-dependent) set. The [`planner`] solves the time-optimal approach–evasion game
//! on incrementally sampled states, giving a robust feedback and its capture basin.

pub mod dynamics;
pub mod error;
pub mod estimator;
pub mod evaluation;
pub mod fields;
pub mod interpolation;
pub mod planner;
pub mod sampling;
pub mod sets;
pub mod sim;
pub mod simplex_stencil;
pub mod spatial;
pub mod world;

pub use error::{Error, Result};
