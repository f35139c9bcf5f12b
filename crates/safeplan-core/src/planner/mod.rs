//! The anytime game planner (the paper's iGame, Algorithms 2–3, with the corrections of the
//! design notes): incremental sampling in epochs, the sampled AND/OR graph, its exact fixed
//! point, and the robust feedback at arbitrary states by the same one-step lookahead.
//!
//! The planner owns the game ([`Problem`]) and how it is discretised ([`PlannerSettings`]).
//! `solve` may be called again and continues; running out of time is a status, not an error.
//! Queries read the last *completed* epoch, so they are consistent at any moment; the completed
//! solution is shared (`Arc`), so [`Planner::snapshot`] gives, at the cost of a copy of the
//! samples, a read-only planner that other threads can query while this one solves on.

mod derive;
mod epoch;
mod graph;
mod interpolation;
mod params;
mod patch;
mod query;
mod report;
mod sampling;
mod saved;
mod simplex_stencil;
mod solve;
mod spatial;
mod successor;

use std::sync::Arc;
use std::time::Instant;

pub use graph::Graph;
pub use params::{
    EpochParams, GuardVeto, OptionValue, PlannerSettings, Scheme, SolverKind, MAX_PROBES, MAX_STEP_LEVELS, MIN_EPOCH_GROWTH, OPTION_NAMES,
};
pub use query::{BranchFate, Certified, QueryScratch};
pub use report::{EpochStats, SolveReport, Status};
pub use sampling::SamplerKind;
pub use solve::{residual, residual_range, Knuth, Solver, Sweeps};

use crate::dynamics::Dynamics;
use crate::error::{Error, Result};
use crate::problem::Problem;
use crate::sets::{DisturbanceSet, Region};
use crate::world::World;
use epoch::{Solution, Work};
use sampling::Sampler;
use spatial::MAX_DIM;

/// The sample budget of a `solve` bounded by time alone: more samples than any solve reaches
/// in practice (the graph of so many exceeds memory first), so the time limit ends the call.
pub const SAMPLES_WITHOUT_LIMIT: usize = 1 << 26;

/// The anytime game planner.
///
/// # Example
/// ```
/// use safeplan_core::{dynamics::Dynamics, planner::{Planner, PlannerSettings}, sets::{DisturbanceSet, Region}, world::World};
/// let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![], 0.0).unwrap();
/// let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
/// let dist = DisturbanceSet::Ball { radius: 0.3, directions: 8 };
/// let mut p = Planner::new(world, Dynamics::single_integrator(2, 1.0).unwrap(), goal, dist, PlannerSettings::default(), 0).unwrap();
/// p.solve(2000, None, &|| false).unwrap();
/// assert!(p.time_to_goal(&[0.2, 0.2]).unwrap()[0].is_finite());
/// ```
pub struct Planner {
    problem: Arc<Problem>,
    settings: PlannerSettings,
    seed: u64,
    sampler: Sampler,
    store: Vec<f64>,
    /// The last completed epoch, shared with the snapshots taken since.
    solution: Option<Arc<Solution>>,
    /// The last epoch's graph, kept for the next epoch to patch (nearest rule only).
    cached_graph: Option<Box<Graph>>,
    work: Option<Work>,
    epochs: usize,
    sweeps: usize,
    seconds: f64,
    /// How the last `solve` ended (what [`Planner::report`] says).
    status: Status,
    stats: Vec<EpochStats>,
}

impl Planner {
    /// A planner for the game of reaching `goal` in `world` under `dynamics` against every
    /// disturbance of `disturbance`.
    ///
    /// # Errors
    /// Settings out of range, a ball set whose directions differ from the settings', a state
    /// of more than the supported dimensions, or a problem [`Problem::new`] refuses.
    pub fn new(
        world: World,
        dynamics: Dynamics,
        goal: Region,
        disturbance: DisturbanceSet,
        settings: PlannerSettings,
        seed: u64,
    ) -> Result<Self> {
        if let DisturbanceSet::Ball { directions, .. } = &disturbance {
            if *directions != settings.disturbance_directions {
                return Err(Error::invalid("disturbance_directions", "the disturbance set and the settings disagree"));
            }
        }
        settings.validate()?;
        let problem = Problem::new(world, dynamics, goal, disturbance)?;
        if settings.steers() && problem.steering.is_none() {
            return Err(Error::invalid(
                "steering",
                format!(
                    "needs a control that sets the state's velocity and can hold the robot still against every \
                     disturbance (the single integrator, linear dynamics with A = 0, B of full row rank and a drift \
                     below the authority left), not {}",
                    problem.dynamics.name()
                ),
            ));
        }
        let settings = settings.resolved(problem.state_dim(), problem.steering.is_some());
        settings.validate()?;
        if problem.state_dim() > MAX_DIM {
            return Err(Error::invalid("dynamics", format!("state dimension {} exceeds the supported {MAX_DIM}", problem.state_dim())));
        }
        let sampler = Sampler::new(settings.sampler, problem.lower.clone(), problem.upper.clone(), seed);
        Ok(Planner {
            problem: Arc::new(problem),
            settings,
            seed,
            sampler,
            store: Vec::new(),
            solution: None,
            cached_graph: None,
            work: None,
            epochs: 0,
            sweeps: 0,
            seconds: 0.0,
            status: Status::TimeLimit,
            stats: Vec::new(),
        })
    }

    /// The planner of the same game with a goal that also bounds the coordinates beyond the
    /// position ([`Problem::with_goal_box`]): e.g. a double integrator asked to arrive at rest,
    /// `|v_i| ≤ 0.05`.
    ///
    /// # Errors
    /// A planner that has drawn samples already, or the errors of [`Problem::with_goal_box`].
    pub fn with_goal_box(mut self, lower: Vec<f64>, upper: Vec<f64>) -> Result<Self> {
        if !self.store.is_empty() || self.work.is_some() || self.solution.is_some() {
            return Err(Error::invalid("goal bounds", "must be set before the first solve"));
        }
        let problem = Arc::unwrap_or_clone(self.problem).with_goal_box(lower, upper)?;
        self.problem = Arc::new(problem);
        Ok(self)
    }

    /// The game.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The settings in use (with the defaults that depend on the problem resolved).
    pub fn settings(&self) -> &PlannerSettings {
        &self.settings
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Whether an epoch is in progress (the next `solve` continues it).
    pub fn has_pending_work(&self) -> bool {
        self.work.is_some()
    }

    /// Parameters of the current solution.
    pub fn params(&self) -> Option<&EpochParams> {
        self.solution.as_ref().map(|s| &s.epoch.params)
    }

    /// Samples of the current solution, row-major `n × state_dim`.
    pub fn samples(&self) -> &[f64] {
        let n = self.solution.as_ref().map_or(0, |s| s.epoch.params.samples);
        &self.store[..n * self.problem.state_dim()]
    }

    /// Times to goal at the samples of the current solution.
    pub fn sample_times(&self) -> &[f64] {
        self.solution.as_ref().map_or(&[], |s| &s.values)
    }

    /// The inputs `U_n` of the current solution, row-major.
    pub fn inputs(&self) -> &[f64] {
        self.solution.as_ref().map_or(&[], |s| &s.epoch.inputs)
    }

    /// Where the time of each epoch completed by this object went, oldest first (not saved).
    pub fn epoch_stats(&self) -> &[EpochStats] {
        &self.stats
    }

    /// The report of the state as it is, with the status of the last `solve`
    /// ([`Status::TimeLimit`] before the first).
    pub fn report(&self) -> SolveReport {
        let sol = self.solution.as_ref();
        SolveReport {
            status: self.status,
            samples: sol.map_or(0, |s| s.epoch.params.samples),
            epochs: self.epochs,
            sweeps: self.sweeps,
            residual: sol.map_or(f64::INFINITY, |s| s.residual),
            seconds: self.seconds,
            graph_bytes: sol.map_or(0, |s| s.graph_bytes),
            bytes_per_sample: sol.map_or(0.0, |s| s.graph_bytes as f64 / s.epoch.params.samples.max(1) as f64),
        }
    }

    /// Grows the sample set to `max_samples` in epochs and solves each epoch's fixed point,
    /// until done, past `deadline`, or `stop()` returns true (checked between chunks of work of
    /// a few tens of milliseconds). Work in progress is kept for the next call.
    ///
    /// # Errors
    /// `max_samples` of zero, a free space too small to sample, or a graph too large.
    pub fn solve(&mut self, max_samples: usize, deadline: Option<Instant>, stop: &dyn Fn() -> bool) -> Result<SolveReport> {
        self.solve_with(max_samples, deadline, stop, false)
    }

    /// [`Planner::solve`] that also returns as soon as an epoch completes (status
    /// [`Status::TimeLimit`] while samples remain): for callers that look at every epoch (a
    /// progress log, a termination condition), which a slice of work could otherwise span.
    ///
    /// # Errors
    /// As [`Planner::solve`].
    pub fn solve_one_epoch(&mut self, max_samples: usize, deadline: Option<Instant>, stop: &dyn Fn() -> bool) -> Result<SolveReport> {
        self.solve_with(max_samples, deadline, stop, true)
    }

    fn solve_with(
        &mut self,
        max_samples: usize,
        deadline: Option<Instant>,
        stop: &dyn Fn() -> bool,
        one_epoch: bool,
    ) -> Result<SolveReport> {
        if max_samples == 0 {
            return Err(Error::invalid("max_samples", "must be positive"));
        }
        let started = Instant::now();
        let result = self.solve_inner(max_samples, deadline, stop, one_epoch);
        self.seconds += started.elapsed().as_secs_f64();
        self.status = result?;
        Ok(self.report())
    }

    /// The planner as it was when the epoch in progress began (itself, if none is): the last
    /// completed solution (shared, not copied), the samples and the sampler's position of that
    /// moment, the counters and the status as they are, and no work in progress.
    ///
    /// Every query of the snapshot answers as this planner's would, and the snapshot is a
    /// planner in its own right: solving it, saving it or deriving from it gives what this
    /// planner would have given at that moment (an epoch in progress is redone from its start,
    /// with the same result). Costs a copy of the samples. A planner that solves in one thread
    /// publishes snapshots for queries in others, which then never wait for the solve.
    pub fn snapshot(&self) -> Planner {
        let (len, sampler) = match &self.work {
            Some(work) => (work.start_len, work.start_sampler.clone()),
            None => (self.store.len(), self.sampler.clone()),
        };
        Planner {
            problem: Arc::clone(&self.problem),
            settings: self.settings.clone(),
            seed: self.seed,
            sampler,
            store: self.store[..len].to_vec(),
            solution: self.solution.clone(),
            cached_graph: None,
            work: None,
            epochs: self.epochs,
            sweeps: self.sweeps,
            seconds: self.seconds,
            status: self.status,
            stats: self.stats.clone(),
        }
    }

    /// Bytes held by the current solution and the sample store (the graph is reported apart).
    pub fn memory_bytes(&self) -> usize {
        let sol = self.solution.as_ref().map_or(0, |s| {
            (s.values.capacity() + s.epoch.clearance.capacity()) * 8 + s.epoch.params.samples * (self.problem.state_dim() * 8 + 8)
        });
        self.store.capacity() * 8 + sol
    }
}
