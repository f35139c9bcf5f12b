//! What a call to [`super::Planner::solve`] reports, and where an epoch's time went.

use serde::{Deserialize, Serialize};

/// How a call to [`super::Planner::solve`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Status {
    /// All requested samples are in and their fixed point is solved.
    Converged,
    /// The time budget ran out first (or nothing was solved yet); calling `solve` again
    /// continues.
    TimeLimit,
    /// Solved, but no state outside the goal can be guaranteed to reach it.
    Unreachable,
}

impl Status {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::TimeLimit => "time_limit",
            Status::Unreachable => "unreachable",
        }
    }
}

/// What a call to [`super::Planner::solve`] achieved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// How it ended.
    pub status: Status,
    /// Samples of the solution queries use.
    pub samples: usize,
    /// Completed epochs so far.
    pub epochs: usize,
    /// Value-iteration sweeps so far (a Knuth pass counts as one).
    pub sweeps: usize,
    /// Bellman residual of the current solution (0 at the exact fixed point).
    pub residual: f64,
    /// Seconds spent in `solve` so far, over all calls.
    pub seconds: f64,
    /// Bytes of the last epoch's successor graph (its contents; the graph is kept between
    /// epochs only when they patch, see [`super::PlannerSettings::rebuild_growth`]).
    pub graph_bytes: usize,
    /// `graph_bytes / samples` (0 before the first epoch). Bounded by the shape of the game:
    /// with `B = |U_n| · |D_n|` branches per sample, an unguarded nearest-rule graph holds at
    /// most `4 (B + 1) + 4 B + B / 8 + 1` bytes per sample (offsets, at most one candidate per
    /// branch, the hidden-nearest bits when patching, the goal flag) plus 8 bytes per goal hit,
    /// so at most `17 B + 5`: 4.9 kB for the defaults' 32 inputs × 9 disturbance points. A
    /// guard of `k` holds up to `k` candidates per branch.
    pub bytes_per_sample: f64,
}

/// Where the time of one epoch went (for benchmarks and profiling; not saved by
/// [`super::Planner::to_bytes`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EpochStats {
    /// Samples of the epoch.
    pub samples: usize,
    /// Whether the epoch patched the previous epoch's graph rather than building one from
    /// scratch (see [`super::PlannerSettings::rebuild_growth`]).
    pub patched: bool,
    /// Samples at which the epoch's parameters (dispersion bound, h, inputs) were computed.
    pub params_at: usize,
    /// Old branches whose target a patch recomputed (0 for a full build).
    pub retargeted_branches: usize,
    /// Seconds drawing samples.
    pub sampling_secs: f64,
    /// Seconds building the spatial index and the clearances (and stencils).
    pub index_secs: f64,
    /// Seconds computing the dispersion bound.
    pub dispersion_secs: f64,
    /// Seconds building (or patching) the successor graph.
    pub build_secs: f64,
    /// Of `build_secs`, seconds re-targeting the old rows of a patched graph.
    pub patch_secs: f64,
    /// Seconds solving its fixed point.
    pub solve_secs: f64,
    /// Seconds checking the Bellman residual.
    pub verify_secs: f64,
}

impl EpochStats {
    /// Total seconds.
    pub fn total_secs(&self) -> f64 {
        self.sampling_secs + self.index_secs + self.dispersion_secs + self.build_secs + self.solve_secs + self.verify_secs
    }
}
