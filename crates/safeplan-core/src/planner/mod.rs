//! The anytime game planner (the paper's iGame, Algorithms 2–3, with the corrections of the
//! design notes): incremental sampling in epochs, the sampled AND/OR graph, its exact fixed
//! point, and the robust feedback at arbitrary states by the same one-step lookahead.
//!
//! `solve` may be called again and continues; running out of time is a status, not an error.
//! Queries read the last *completed* epoch, so they are consistent at any moment.

mod derive;
mod graph;
mod params;
mod patch;
mod problem;
mod solve;
mod successor;

use std::time::{Duration, Instant};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use graph::Graph;
pub use params::{EpochParams, PlannerSettings, Scheme, SolverKind};
use patch::Patcher;
pub use problem::Problem;
pub use solve::{residual, residual_range, Knuth, Solver, Sweeps};
pub use successor::{Outcome, SampleSet, Scratch};

use crate::dynamics::Stepper;
use crate::error::{Error, Result};
use crate::fields::Field;
use crate::interpolation::Stencils;
use crate::sampling::{dispersion_bound, Sampler};
use crate::sets::{DisturbanceSet, Region};
use crate::sim::{simulate, Rollout, SimSettings};
use crate::spatial::{SpatialIndex, MAX_DIM};
use crate::world::{check_points, World};
use graph::{guarded_value, EpochContext};

/// The context of the epoch in progress. A macro rather than a function so that it borrows
/// only the fields of `work` it reads, while a stage of `work.stage` is borrowed mutably.
macro_rules! epoch_context {
    ($problem:expr, $params:expr, $work:expr, $store:expr) => {
        EpochContext {
            problem: $problem,
            params: $params,
            stepper: $work.stepper.as_ref().expect("stepper"),
            samples: SampleSet {
                states: &$store[..$work.target * $problem.state_dim()],
                clearance: &$work.clearance,
                index: $work.index.as_ref().expect("index"),
                stencils: $work.stencils.as_ref(),
            },
            inputs: &$work.inputs,
        }
    };
}

/// Samples drawn between deadline checks.
const SAMPLE_CHUNK: usize = 8192;
/// Most nodes whose rows are built between deadline checks.
const BUILD_CHUNK: usize = 8192;
/// Most old nodes whose rows are patched between deadline checks.
const PATCH_CHUNK: usize = 65_536;
/// Nodes whose residual is checked between deadline checks.
const VERIFY_CHUNK: usize = 16_384;
/// Candidate draws per accepted sample before the free space is declared too small.
const MAX_REJECTIONS: usize = 100_000;

/// How a call to [`Planner::solve`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Status {
    /// All requested samples are in and their fixed point is solved.
    Converged,
    /// The time budget ran out first; calling `solve` again continues.
    TimeLimit,
    /// Solved, but no state outside the goal can be guaranteed to reach it.
    Unreachable,
    /// Still working (the status of progress reports during a call).
    Running,
}

impl Status {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::TimeLimit => "time_limit",
            Status::Unreachable => "unreachable",
            Status::Running => "running",
        }
    }
}

/// What a call to [`Planner::solve`] achieved.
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
    /// epochs only when they patch, see [`PlannerSettings::rebuild_growth`]).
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
/// [`Planner::to_bytes`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EpochStats {
    /// Samples of the epoch.
    pub samples: usize,
    /// Whether the epoch patched the previous epoch's graph rather than building one from
    /// scratch (see [`PlannerSettings::rebuild_growth`]).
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

/// A completed epoch: what queries read.
struct Solution {
    params: EpochParams,
    values: Vec<f64>,
    clearance: Vec<f64>,
    inputs: Vec<f64>,
    index: SpatialIndex,
    stencils: Option<Stencils>,
    stepper: Stepper,
    residual: f64,
    graph_bytes: usize,
    /// The epoch's graph, kept for the next epoch to patch (nearest rule only).
    graph: Option<Box<Graph>>,
    /// Samples at which `params` were computed (the last full build).
    rebuilt_at: usize,
}

/// The robust feedback applied more often than its time step `h`. A finite value at the state
/// where an input was chosen certifies that input for a whole step against every disturbance of
/// the set; the states in between need not be certified themselves (their lookahead can find
/// every input unreachable, when the step's end state is certified through its samples but
/// the intermediate state's own successors are not). Where no input is certified, the last
/// certified input is held until its step has elapsed, as the certificate prescribes, instead
/// of an arbitrary one.
#[derive(Default)]
struct HeldFeedback {
    certified: Option<(f64, Vec<f64>)>,
    scratch: Scratch,
    dist: Vec<f64>,
}

impl HeldFeedback {
    fn control(&mut self, planner: &Planner, sol: &Solution, t: f64, x: &[f64]) -> Vec<f64> {
        let (value, u) = planner.certified_input(sol, x, &mut self.scratch, &mut self.dist);
        if value.is_finite() {
            self.certified = Some((t, u.clone()));
            return u;
        }
        match &self.certified {
            Some((since, held)) if t - since < sol.params.step - 1e-12 => held.clone(),
            _ => u,
        }
    }
}

/// What an epoch that keeps the previous parameters takes over from the published solution.
struct Base {
    params: EpochParams,
    inputs: Vec<f64>,
    stepper: Stepper,
    clearance: Vec<f64>,
    graph: Option<Box<Graph>>,
}

enum Stage {
    Sampling,
    Patching(Box<Graph>, Box<Patcher>),
    Building(Box<Graph>),
    Solving(Box<Graph>, Solver),
    Verifying(Box<Graph>, Solver),
}

/// An epoch in progress.
struct Work {
    target: usize,
    stage: Stage,
    params: Option<EpochParams>,
    index: Option<SpatialIndex>,
    stencils: Option<Stencils>,
    clearance: Vec<f64>,
    inputs: Vec<f64>,
    stepper: Option<Stepper>,
    build_chunk: usize,
    patch_chunk: usize,
    residual: Option<(usize, f64)>,
    stats: EpochStats,
    base: Option<Base>,
    rebuilt_at: usize,
}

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
    problem: Problem,
    seed: u64,
    sampler: Sampler,
    store: Vec<f64>,
    solution: Option<Solution>,
    work: Option<Work>,
    epochs: usize,
    sweeps: usize,
    seconds: f64,
    stats: Vec<EpochStats>,
}

impl Planner {
    /// A planner for the game of reaching `goal` in `world` under `dynamics` against every
    /// disturbance of `disturbance`.
    ///
    /// # Errors
    /// See [`Problem::new`].
    pub fn new(
        world: World,
        dynamics: crate::dynamics::Dynamics,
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
        let problem = Problem::new(world, dynamics, goal, disturbance, settings)?;
        if problem.state_dim() > MAX_DIM {
            return Err(Error::invalid("dynamics", format!("state dimension {} exceeds the supported {MAX_DIM}", problem.state_dim())));
        }
        let sampler = Sampler::new(problem.settings.sampler, problem.lower.clone(), problem.upper.clone(), seed);
        Ok(Planner {
            problem,
            seed,
            sampler,
            store: Vec::new(),
            solution: None,
            work: None,
            epochs: 0,
            sweeps: 0,
            seconds: 0.0,
            stats: Vec::new(),
        })
    }

    /// The problem.
    pub fn problem(&self) -> &Problem {
        &self.problem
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
        self.solution.as_ref().map(|s| &s.params)
    }

    /// Samples of the current solution, row-major `n × state_dim`.
    pub fn samples(&self) -> &[f64] {
        let n = self.solution.as_ref().map_or(0, |s| s.params.samples);
        &self.store[..n * self.problem.state_dim()]
    }

    /// Times to goal at the samples of the current solution.
    pub fn sample_times(&self) -> &[f64] {
        self.solution.as_ref().map_or(&[], |s| &s.values)
    }

    /// The inputs `U_n` of the current solution, row-major.
    pub fn inputs(&self) -> &[f64] {
        self.solution.as_ref().map_or(&[], |s| &s.inputs)
    }

    /// Where the time of each epoch completed by this object went, oldest first (not saved).
    pub fn epoch_stats(&self) -> &[EpochStats] {
        &self.stats
    }

    /// The report of the state as it is.
    pub fn report(&self, status: Status) -> SolveReport {
        SolveReport {
            status,
            samples: self.solution.as_ref().map_or(0, |s| s.params.samples),
            epochs: self.epochs,
            sweeps: self.sweeps,
            residual: self.solution.as_ref().map_or(f64::INFINITY, |s| s.residual),
            seconds: self.seconds,
            graph_bytes: self.solution.as_ref().map_or(0, |s| s.graph_bytes),
            bytes_per_sample: self.solution.as_ref().map_or(0.0, |s| s.graph_bytes as f64 / s.params.samples.max(1) as f64),
        }
    }

    /// Grows the sample set to `max_samples` in epochs and solves each epoch's fixed point,
    /// until done, past `deadline`, or `stop()` returns true (checked between chunks of work of
    /// a few tens of milliseconds). Work in progress is kept for the next call.
    ///
    /// # Errors
    /// `max_samples` of zero, a free space too small to sample, or a graph too large.
    pub fn solve(&mut self, max_samples: usize, deadline: Option<Instant>, stop: &dyn Fn() -> bool) -> Result<SolveReport> {
        if max_samples == 0 {
            return Err(Error::invalid("max_samples", "must be positive"));
        }
        let started = Instant::now();
        let result = self.solve_inner(max_samples, deadline, stop);
        self.seconds += started.elapsed().as_secs_f64();
        let status = result?;
        Ok(self.report(status))
    }

    fn solve_inner(&mut self, max_samples: usize, deadline: Option<Instant>, stop: &dyn Fn() -> bool) -> Result<Status> {
        loop {
            let current = self.solution.as_ref().map_or(0, |s| s.params.samples);
            if self.work.is_none() {
                if current >= max_samples {
                    return Ok(self.final_status());
                }
                let mut target = self.problem.settings.next_epoch_size(current);
                if self.solution.is_none() {
                    // Samples taken over from another game (`derive`) are used at once: the
                    // first epoch solves them all instead of repeating the small epochs.
                    target = target.max(self.store.len() / self.problem.state_dim());
                }
                let target = target.min(max_samples);
                // The parameters are computed at a sample count that depends on the target
                // only (so resumed and split solves agree); the graph of a solution with the
                // same parameters is patched.
                let rebuilt_at = self.problem.settings.params_samples(target);
                let base = match self.solution.as_mut() {
                    Some(sol) if rebuilt_at < target && sol.rebuilt_at == rebuilt_at => Some(Base {
                        params: sol.params,
                        inputs: sol.inputs.clone(),
                        stepper: sol.stepper.clone(),
                        clearance: sol.clearance.clone(),
                        graph: sol.graph.take(),
                    }),
                    Some(sol) => {
                        sol.graph = None;
                        None
                    }
                    None => None,
                };
                self.work = Some(Work {
                    target,
                    stage: Stage::Sampling,
                    params: None,
                    index: None,
                    clearance: Vec::new(),
                    inputs: Vec::new(),
                    stencils: None,
                    stepper: None,
                    build_chunk: 256,
                    patch_chunk: 1024,
                    residual: None,
                    stats: EpochStats { samples: target, params_at: rebuilt_at, ..Default::default() },
                    base,
                    rebuilt_at,
                });
            }
            if stop() || deadline.is_some_and(|d| Instant::now() >= d) {
                return Ok(Status::TimeLimit);
            }
            let slice = Instant::now() + Duration::from_millis(40);
            let slice = deadline.map_or(slice, |d| d.min(slice));
            self.advance(slice)?;
        }
    }

    fn final_status(&self) -> Status {
        match &self.solution {
            // Only goal samples (value 0) finite: nothing outside the goal is guaranteed.
            Some(s) if s.values.iter().all(|t| !t.is_finite() || *t == 0.0) => Status::Unreachable,
            _ => Status::Converged,
        }
    }

    /// Advances the epoch in progress until `slice` passes.
    fn advance(&mut self, slice: Instant) -> Result<()> {
        let mut work = self.work.take().expect("work in progress");
        let result = self.advance_work(&mut work, slice);
        match result {
            Ok(true) => self.publish(work),
            Ok(false) => self.work = Some(work),
            Err(e) => {
                self.work = Some(work);
                return Err(e);
            }
        }
        Ok(())
    }

    /// Returns true when the epoch's fixed point is reached.
    fn advance_work(&mut self, work: &mut Work, slice: Instant) -> Result<bool> {
        let dim = self.problem.state_dim();
        loop {
            let started = Instant::now();
            let before = work.stats;
            let bucket = match &work.stage {
                Stage::Sampling => 0,
                Stage::Patching(..) | Stage::Building(_) => 1,
                Stage::Solving(..) => 2,
                Stage::Verifying(..) => 3,
            };
            let done = self.advance_stage(work, dim, slice)?;
            let secs = started.elapsed().as_secs_f64();
            let stats = &mut work.stats;
            match bucket {
                // Preparing the epoch times its own parts.
                0 => {
                    stats.sampling_secs += secs - (stats.index_secs - before.index_secs) - (stats.dispersion_secs - before.dispersion_secs)
                }
                1 => stats.build_secs += secs,
                2 => stats.solve_secs += secs,
                _ => stats.verify_secs += secs,
            }
            if done {
                return Ok(true);
            }
            if Instant::now() >= slice {
                return Ok(false);
            }
        }
    }

    /// One step of the epoch's current stage; returns true when the fixed point is verified.
    fn advance_stage(&mut self, work: &mut Work, dim: usize, slice: Instant) -> Result<bool> {
        {
            match &mut work.stage {
                Stage::Sampling => {
                    let have = self.store.len() / dim;
                    if have < work.target {
                        self.draw_samples((work.target - have).min(SAMPLE_CHUNK))?;
                    } else {
                        let cached = match work.base.take() {
                            Some(base) => self.prepare_patch(work, base),
                            None => {
                                self.prepare_epoch(work);
                                None
                            }
                        };
                        let params = work.params.as_ref().expect("params");
                        let ctx = epoch_context!(&self.problem, params, work, &self.store);
                        let goal = (0..work.target)
                            .map(|i| self.problem.is_goal_state(&self.store[i * dim..(i + 1) * dim], params.goal_dilation))
                            .collect();
                        let patched = cached.is_some();
                        work.stage = match cached {
                            Some(mut graph) => {
                                let patcher = Patcher::new(&ctx, &mut graph, goal);
                                Stage::Patching(graph, Box::new(patcher))
                            }
                            None => Stage::Building(Box::new(Graph::new(&ctx, goal))),
                        };
                        work.stats.patched = patched;
                    }
                }
                Stage::Patching(graph, patcher) => {
                    let params = work.params.as_ref().expect("params");
                    let ctx = epoch_context!(&self.problem, params, work, &self.store);
                    if !patcher.rows_done() {
                        let started = Instant::now();
                        patcher.patch_more(&ctx, graph, work.patch_chunk);
                        let secs = started.elapsed().as_secs_f64().max(1e-6);
                        work.stats.patch_secs += secs;
                        work.patch_chunk = ((work.patch_chunk as f64 * 0.004 / secs) as usize).clamp(16, PATCH_CHUNK);
                    } else {
                        patcher.finish(graph)?;
                        work.stats.retargeted_branches = patcher.retargeted;
                        let graph = match std::mem::replace(&mut work.stage, Stage::Sampling) {
                            Stage::Patching(g, _) => g,
                            _ => unreachable!("stage is Patching"),
                        };
                        // The rows of the added samples are built as in a full build.
                        work.stage = Stage::Building(graph);
                    }
                }
                Stage::Building(graph) => {
                    let params = work.params.as_ref().expect("params");
                    let ctx = epoch_context!(&self.problem, params, work, &self.store);
                    if graph.built() < graph.len() {
                        // Chunks sized to take about a slice's tenth, so stops are answered promptly.
                        let started = Instant::now();
                        graph.build_more(&ctx, work.build_chunk)?;
                        let secs = started.elapsed().as_secs_f64().max(1e-6);
                        work.build_chunk = ((work.build_chunk as f64 * 0.004 / secs) as usize).clamp(16, BUILD_CHUNK);
                    } else {
                        let graph = match std::mem::replace(&mut work.stage, Stage::Sampling) {
                            Stage::Building(g) => g,
                            _ => unreachable!("stage is Building"),
                        };
                        let solver = match self.problem.settings.solver_used() {
                            SolverKind::Knuth => Solver::Knuth(Box::new(Knuth::new(&graph))),
                            _ if graph.needs_descent() => {
                                Solver::Bounded(Box::new(Knuth::new(&graph)), None, self.problem.settings.max_sweeps)
                            }
                            _ => Solver::Sweeps(Sweeps::new(&graph, self.problem.settings.max_sweeps)),
                        };
                        work.stage = Stage::Solving(graph, solver);
                    }
                }
                Stage::Solving(graph, solver) => {
                    if solver.work(graph, slice) {
                        work.residual = Some((0, 0.0));
                        let (graph, solver) = match std::mem::replace(&mut work.stage, Stage::Sampling) {
                            Stage::Solving(g, s) => (g, s),
                            _ => unreachable!("stage is Solving"),
                        };
                        work.stage = Stage::Verifying(graph, solver);
                    }
                }
                Stage::Verifying(graph, solver) => {
                    // The Bellman residual of the result, in chunks: 0 at an exact fixed point.
                    let (start, worst) = work.residual.expect("verifying");
                    let end = (start + VERIFY_CHUNK).min(graph.len());
                    let r = residual_range(graph, solver.values(), start, end);
                    work.residual = Some((end, worst.max(r)));
                    if end == graph.len() {
                        return Ok(true);
                    }
                }
            }
        }
        Ok(false)
    }

    fn draw_samples(&mut self, count: usize) -> Result<()> {
        let dim = self.problem.state_dim();
        let mut x = vec![0.0; dim];
        for _ in 0..count {
            let mut tries = 0;
            loop {
                self.sampler.next_into(&mut x);
                if self.problem.is_free(&x) {
                    break;
                }
                tries += 1;
                if tries > MAX_REJECTIONS {
                    return Err(Error::InvalidProblem("the free space is too small to sample: almost every state collides".into()));
                }
            }
            self.store.extend_from_slice(&x);
        }
        Ok(())
    }

    /// Index and clearances of an epoch that keeps the parameters of `base` (no dispersion
    /// bound: the old one still bounds the larger set's dispersion). Returns the graph to patch,
    /// if `base` kept one (after loading a saved planner it did not: the graph is built from
    /// scratch with the same parameters, which gives the same graph).
    fn prepare_patch(&self, work: &mut Work, base: Base) -> Option<Box<Graph>> {
        let dim = self.problem.state_dim();
        let pd = self.problem.position_dim();
        let n = work.target;
        let states = &self.store[..n * dim];
        let started = Instant::now();
        let old = base.clearance.len();
        let mut clearance = base.clearance;
        clearance.par_extend(states[old * dim..].par_chunks(dim).map(|x| self.problem.world.clearance(&x[..pd])));
        work.clearance = clearance;
        work.index = Some(SpatialIndex::new(states, dim, &self.problem.lower, &self.problem.periodic));
        work.stencils = self.problem.stencils(states);
        work.stats.index_secs += started.elapsed().as_secs_f64();
        work.params = Some(EpochParams { samples: n, ..base.params });
        work.inputs = base.inputs;
        work.stepper = Some(base.stepper);
        base.graph
    }

    /// Index, clearances, dispersion bound and the epoch's parameters (computed on the first
    /// `work.rebuilt_at` samples: all of them, unless the epoch keeps the parameters of an
    /// earlier sample count whose solution is not at hand).
    fn prepare_epoch(&self, work: &mut Work) {
        let dim = self.problem.state_dim();
        let pd = self.problem.position_dim();
        let n = work.target;
        let states = &self.store[..n * dim];
        let started = Instant::now();
        let index = SpatialIndex::new(states, dim, &self.problem.lower, &self.problem.periodic);
        work.clearance = states.par_chunks(dim).map(|x| self.problem.world.clearance(&x[..pd])).collect();
        let s = &self.problem.settings;
        let at = work.rebuilt_at;
        let prefix = (at < n).then(|| SpatialIndex::new(&states[..at * dim], dim, &self.problem.lower, &self.problem.periodic));
        let probes = ((s.probes_per_sample * at as f64) as usize).clamp(100, s.max_probes);
        let mid = Instant::now();
        let zeta = dispersion_bound(prefix.as_ref().unwrap_or(&index), &self.problem.lower, &self.problem.upper, probes, |p| {
            self.problem.world.clearance(&p[..pd])
        });
        work.stats.dispersion_secs += mid.elapsed().as_secs_f64();
        work.stats.index_secs += (mid - started).as_secs_f64();
        let params = EpochParams { samples: n, ..EpochParams::new(s, at, zeta, self.problem.speed_bound, self.problem.lipschitz) };
        let m = self.problem.dynamics.control_dim();
        let control_set = self.problem.dynamics.control_set();
        let mut inputs = vec![0.0; params.inputs * m];
        for (k, u) in inputs.chunks_mut(m).enumerate() {
            control_set.input(k, u);
        }
        work.inputs = inputs;
        work.stepper = Some(self.problem.dynamics.stepper(params.step));
        let mid = Instant::now();
        work.stencils = self.problem.stencils(states);
        work.stats.index_secs += mid.elapsed().as_secs_f64();
        work.index = Some(index);
        work.params = Some(params);
    }

    fn publish(&mut self, work: Work) {
        let Work { stage, params, index, stencils, clearance, inputs, stepper, residual, stats, rebuilt_at, .. } = work;
        self.stats.push(stats);
        let (graph, solver) = match stage {
            Stage::Verifying(g, s) => (g, s),
            _ => unreachable!("publish after verifying"),
        };
        self.sweeps += solver.sweeps();
        let values = solver.into_values();
        let residual = residual.map_or(f64::INFINITY, |r| r.1);
        self.epochs += 1;
        self.solution = Some(Solution {
            params: params.expect("params"),
            values,
            clearance,
            inputs,
            index: index.expect("index"),
            stencils,
            stepper: stepper.expect("stepper"),
            residual,
            graph_bytes: graph.len_bytes(),
            graph: self.problem.settings.patches().then(|| {
                let mut graph = graph;
                graph.shrink_to_fit();
                graph
            }),
            rebuilt_at,
        });
    }

    fn solution(&self) -> Result<&Solution> {
        self.solution.as_ref().ok_or(Error::NotSolved)
    }

    /// One-step lookahead at `x`: the value and the index of the robust input.
    fn lookahead(&self, sol: &Solution, x: &[f64], scratch: &mut Scratch, dist: &mut Vec<f64>) -> (f64, usize) {
        let dim = self.problem.state_dim();
        let ctx = EpochContext {
            problem: &self.problem,
            params: &sol.params,
            stepper: &sol.stepper,
            samples: SampleSet {
                states: &self.store[..sol.params.samples * dim],
                clearance: &sol.clearance,
                index: &sol.index,
                stencils: sol.stencils.as_ref(),
            },
            inputs: &sol.inputs,
        };
        let nu = ctx.input_count();
        let nd = self.problem.disturbance.count(self.problem.dynamics.disturbance_dim());
        let mut q = vec![f64::INFINITY; nu * nd];
        let kappa = sol.params.kappa;
        let guarded = self.problem.settings.guarded();
        ctx.for_each_branch(x, scratch, dist, |u, d, o, cands, weights, _| {
            q[u * nd + d] = match o {
                Outcome::Dead => f64::INFINITY,
                Outcome::Hit(c) => c,
                Outcome::Candidates if weights.is_empty() && guarded => {
                    guarded_value(kappa, sol.values[cands[0] as usize], cands.iter().map(|&y| sol.values[y as usize]))
                }
                Outcome::Candidates if weights.is_empty() => {
                    kappa + cands.iter().map(|&y| sol.values[y as usize]).fold(f64::INFINITY, f64::min)
                }
                Outcome::Candidates => kappa + cands.iter().zip(weights).map(|(&y, w)| w * sol.values[y as usize]).sum::<f64>(),
            };
        });
        // The robust input: min over u of max over d; ties by fewer unreachable branches, the
        // mean over d, then the value under the centre disturbance (the last extreme point).
        let key = |u: usize| {
            let row = &q[u * nd..(u + 1) * nd];
            let worst = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let infinite = row.iter().filter(|v| !v.is_finite()).count();
            let finite: Vec<f64> = row.iter().cloned().filter(|v| v.is_finite()).collect();
            let mean = if finite.is_empty() { f64::INFINITY } else { finite.iter().sum::<f64>() / finite.len() as f64 };
            (worst, infinite, mean, row[nd - 1])
        };
        let mut best = 0;
        let mut best_key = key(0);
        for u in 1..nu {
            let k = key(u);
            let better =
                k.0.total_cmp(&best_key.0).then(k.1.cmp(&best_key.1)).then(k.2.total_cmp(&best_key.2)).then(k.3.total_cmp(&best_key.3));
            if better.is_lt() {
                best = u;
                best_key = k;
            }
        }
        let value = if !self.problem.is_free(x) {
            f64::INFINITY
        } else if self.problem.is_goal_state(x, sol.params.goal_dilation) {
            0.0
        } else if self.problem.settings.scheme.disturbance_first() {
            (0..nd).map(|d| (0..nu).map(|u| q[u * nd + d]).fold(f64::INFINITY, f64::min)).fold(f64::NEG_INFINITY, f64::max)
        } else {
            best_key.0
        };
        (value, best)
    }

    fn batch<T: Send>(&self, states: &[f64], f: impl Fn(&Solution, &[f64], &mut Scratch, &mut Vec<f64>) -> T + Sync) -> Result<Vec<T>> {
        let dim = self.problem.state_dim();
        check_points("states", states, dim)?;
        let sol = self.solution()?;
        Ok(states
            .par_chunks(dim)
            .map_init(
                || (Scratch::default(), Vec::new(), vec![0.0; dim]),
                |(scratch, dist, x), s| {
                    x.copy_from_slice(s);
                    self.problem.wrap(x);
                    f(sol, x, scratch, dist)
                },
            )
            .collect())
    }

    /// Guaranteed times to goal at `states` (row-major `m × state_dim`); ∞ outside the
    /// capture basin, in collision or outside the state box.
    ///
    /// # Errors
    /// Wrong length or non-finite values; no solution yet.
    pub fn time_to_goal(&self, states: &[f64]) -> Result<Vec<f64>> {
        self.batch(states, |sol, x, s, d| self.lookahead(sol, x, s, d).0)
    }

    /// The robust feedback at `states`, row-major `m × control_dim`.
    ///
    /// # Errors
    /// As [`Planner::time_to_goal`].
    pub fn control(&self, states: &[f64]) -> Result<Vec<f64>> {
        let m = self.problem.dynamics.control_dim();
        let rows = self.batch(states, |sol, x, s, d| {
            let u = self.lookahead(sol, x, s, d).1;
            sol.inputs[u * m..(u + 1) * m].to_vec()
        })?;
        Ok(rows.concat())
    }

    /// The successor graph kept from the last epoch for the next one to patch (nearest rule;
    /// `None` for the other rules, before the first epoch, while an epoch is in progress, and
    /// after loading). It equals [`Planner::graph`].
    pub fn cached_graph(&self) -> Option<&Graph> {
        self.solution.as_ref().and_then(|s| s.graph.as_deref())
    }

    /// The successor graph of the current solution, rebuilt from scratch with its parameters
    /// (for benchmarks, tests and inspection: solving it reproduces [`Planner::sample_times`]).
    ///
    /// # Errors
    /// No solution yet, or a graph too large.
    pub fn graph(&self) -> Result<Graph> {
        let sol = self.solution()?;
        let dim = self.problem.state_dim();
        let n = sol.params.samples;
        let ctx = EpochContext {
            problem: &self.problem,
            params: &sol.params,
            stepper: &sol.stepper,
            samples: SampleSet {
                states: &self.store[..n * dim],
                clearance: &sol.clearance,
                index: &sol.index,
                stencils: sol.stencils.as_ref(),
            },
            inputs: &sol.inputs,
        };
        let goal = (0..n).map(|i| self.problem.is_goal_state(&self.store[i * dim..(i + 1) * dim], sol.params.goal_dilation)).collect();
        let mut graph = Graph::new(&ctx, goal);
        graph.build_more(&ctx, n)?;
        Ok(graph)
    }

    /// Drives the robust feedback from `start` in closed loop (see [`crate::sim::simulate`]),
    /// holding the last certified input where the state certifies none (see `HeldFeedback`).
    ///
    /// # Errors
    /// No solution yet, a start in collision, a field of the wrong dimension, bad settings.
    pub fn rollout(&self, start: &[f64], disturbance: &RolloutDisturbance, settings: &SimSettings) -> Result<Rollout> {
        let sol = self.solution()?;
        let p = self.problem.dynamics.disturbance_dim();
        if let RolloutDisturbance::Field(f) = disturbance {
            if f.dim() != p {
                return Err(Error::dims("disturbance field", format!("{p} components"), format!("{}", f.dim())));
            }
        }
        let held = std::cell::RefCell::new(vec![0.0; p]);
        let mut feedback = HeldFeedback::default();
        let mut controller = |t: f64, x: &[f64]| -> Result<Vec<f64>> {
            if let RolloutDisturbance::Adversarial { radius } = disturbance {
                *held.borrow_mut() = self.adversarial(sol, x, *radius);
            }
            Ok(feedback.control(self, sol, t, x))
        };
        let mut field = |_t: f64, pos: &[f64], d: &mut [f64]| match disturbance {
            RolloutDisturbance::Zero => d.iter_mut().for_each(|v| *v = 0.0),
            RolloutDisturbance::Field(f) => f.eval(pos, d),
            RolloutDisturbance::Adversarial { .. } => d.copy_from_slice(&held.borrow()),
        };
        simulate(&self.problem, start, settings, &mut controller, &mut field)
    }

    /// The robust input at `x` with its value (∞ where no input is certified).
    fn certified_input(&self, sol: &Solution, x: &[f64], scratch: &mut Scratch, dist: &mut Vec<f64>) -> (f64, Vec<f64>) {
        let m = self.problem.dynamics.control_dim();
        let mut y = x.to_vec();
        self.problem.wrap(&mut y);
        let (value, u) = self.lookahead(sol, &y, scratch, dist);
        (value, sol.inputs[u * m..(u + 1) * m].to_vec())
    }

    /// The disturbance of norm `radius` pushing against the steepest descent of T at `x`
    /// (along `Eᵀ ∇T`, by central differences over half a step's travel).
    fn adversarial(&self, sol: &Solution, x: &[f64], radius: f64) -> Vec<f64> {
        let n = self.problem.state_dim();
        let p = self.problem.dynamics.disturbance_dim();
        let e = self.problem.dynamics.disturbance_matrix();
        let delta = 0.5 * sol.params.step * self.problem.speed_bound;
        let mut probes = Vec::with_capacity(2 * n * n);
        for i in 0..n {
            for sign in [1.0, -1.0] {
                let mut y = x.to_vec();
                y[i] += sign * delta;
                probes.extend(y);
            }
        }
        let t = self.time_to_goal(&probes).unwrap_or_default();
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

    /// Bytes held by the current solution and the sample store (the graph is reported apart).
    pub fn memory_bytes(&self) -> usize {
        let sol = self
            .solution
            .as_ref()
            .map_or(0, |s| (s.values.capacity() + s.clearance.capacity()) * 8 + s.params.samples * (self.problem.state_dim() * 8 + 8));
        self.store.capacity() * 8 + sol
    }
}

/// Prefix of a saved planner: a magic word and the format's version, bumped whenever [`Saved`]
/// (or what it holds, such as [`PlannerSettings`]) changes shape, so that old bytes are refused
/// with a clear error instead of being misread (postcard records no field names).
const SAVED_FORMAT: &[u8; 8] = b"spplan\x00\x02";

/// The saved form of a planner: enough to rebuild it exactly.
#[derive(Serialize, Deserialize)]
struct Saved {
    problem: Problem,
    seed: u64,
    sampler: Sampler,
    store: Vec<f64>,
    solution: Option<(EpochParams, Vec<f64>, f64, usize)>,
    epochs: usize,
    sweeps: usize,
    seconds: f64,
}

impl Planner {
    /// Saves the planner (the work of an unfinished epoch is redone after loading; the result
    /// is the same).
    pub fn to_bytes(&self) -> Vec<u8> {
        let saved = Saved {
            problem: self.problem.clone(),
            seed: self.seed,
            sampler: self.sampler.clone(),
            store: self.store.clone(),
            solution: self.solution.as_ref().map(|s| (s.params, s.values.clone(), s.residual, s.graph_bytes)),
            epochs: self.epochs,
            sweeps: self.sweeps,
            seconds: self.seconds,
        };
        let mut bytes = SAVED_FORMAT.to_vec();
        bytes.extend(postcard::to_allocvec(&saved).expect("serialisable"));
        bytes
    }

    /// Restores a planner saved by [`Planner::to_bytes`].
    ///
    /// # Errors
    /// Bytes that are not a saved planner.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let body = bytes.strip_prefix(SAVED_FORMAT.as_slice()).ok_or_else(|| {
            Error::Corrupt("not a planner saved in this format (saved by another version of safeplan, or not a planner)".into())
        })?;
        let saved: Saved = postcard::from_bytes(body).map_err(|e| Error::Corrupt(e.to_string()))?;
        let mut p = Planner {
            problem: saved.problem,
            seed: saved.seed,
            sampler: saved.sampler,
            store: saved.store,
            solution: None,
            work: None,
            epochs: saved.epochs,
            sweeps: saved.sweeps,
            seconds: saved.seconds,
            stats: Vec::new(),
        };
        if let Some((params, values, residual, graph_bytes)) = saved.solution {
            let dim = p.problem.state_dim();
            let pd = p.problem.position_dim();
            let n = params.samples;
            if values.len() != n || p.store.len() < n * dim {
                return Err(Error::Corrupt("solution and samples disagree".into()));
            }
            let states = &p.store[..n * dim];
            let index = SpatialIndex::new(states, dim, &p.problem.lower, &p.problem.periodic);
            let clearance = states.par_chunks(dim).map(|x| p.problem.world.clearance(&x[..pd])).collect();
            let m = p.problem.dynamics.control_dim();
            let control_set = p.problem.dynamics.control_set();
            let mut inputs = vec![0.0; params.inputs * m];
            for (k, u) in inputs.chunks_mut(m).enumerate() {
                control_set.input(k, u);
            }
            let stepper = p.problem.dynamics.stepper(params.step);
            let rebuilt_at = p.problem.settings.params_samples(n);
            let stencils = p.problem.stencils(states);
            p.solution = Some(Solution {
                params,
                values,
                clearance,
                inputs,
                index,
                stencils,
                stepper,
                residual,
                graph_bytes,
                graph: None,
                rebuilt_at,
            });
        }
        Ok(p)
    }
}
