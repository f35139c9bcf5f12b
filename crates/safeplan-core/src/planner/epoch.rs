//! The epoch state machine: an epoch grows the samples to its target, prepares its
//! discretisation (index, clearances, parameters, inputs), builds or patches its successor
//! graph, solves and verifies the fixed point, in chunks between deadline checks, and is
//! published as the solution queries read.

use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::graph::{EpochContext, Graph};
use super::interpolation::Stencils;
use super::params::{EpochParams, PlannerSettings};
use super::patch::Patcher;
use super::report::{EpochStats, Status};
use super::sampling::{dispersion_bound, Sampler};
use super::solve::{residual_range, Solver};
use super::spatial::SpatialIndex;
use super::successor::SampleSet;
use super::Planner;
use crate::dynamics::Stepper;
use crate::error::{Error, Result};
use crate::problem::Problem;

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

/// The discretisation of one epoch: what the successor rule reads besides the samples.
pub(super) struct Epoch {
    pub(super) params: EpochParams,
    pub(super) index: SpatialIndex,
    pub(super) stencils: Option<Stencils>,
    pub(super) clearance: Vec<f64>,
    pub(super) inputs: Vec<f64>,
    /// Motion over each step level ([`EpochParams::level_step`]).
    pub(super) steppers: Vec<Stepper>,
}

impl Epoch {
    /// The context of the successor rule over the epoch's samples (the first
    /// `params.samples` of `store`). The one place it is assembled; a method of the epoch
    /// alone, so that it borrows nothing else of an epoch in progress.
    pub(super) fn context<'a>(&'a self, problem: &'a Problem, settings: &'a PlannerSettings, store: &'a [f64]) -> EpochContext<'a> {
        EpochContext {
            problem,
            settings,
            params: &self.params,
            steppers: &self.steppers,
            samples: SampleSet {
                states: &store[..self.params.samples * problem.state_dim()],
                clearance: &self.clearance,
                index: &self.index,
                stencils: self.stencils.as_ref(),
            },
            inputs: &self.inputs,
        }
    }

    /// The inputs `U_n` for `k` points of the control set, row-major
    /// ([`crate::dynamics::Dynamics::input_set`]).
    fn inputs(problem: &Problem, k: usize) -> Vec<f64> {
        problem.dynamics.input_set(k)
    }

    /// The steppers of the epoch's step levels.
    fn steppers(problem: &Problem, params: &EpochParams) -> Vec<Stepper> {
        (0..params.levels).map(|k| problem.dynamics.stepper(params.level_step(k))).collect()
    }

    /// The epoch of a saved solution with parameters `params`, rebuilt from its samples.
    pub(super) fn restore(problem: &Problem, settings: &PlannerSettings, params: EpochParams, store: &[f64]) -> Epoch {
        let dim = problem.state_dim();
        let pd = problem.position_dim();
        let states = &store[..params.samples * dim];
        Epoch {
            index: SpatialIndex::new(states, dim, &problem.lower, &problem.periodic, &problem.metric),
            clearance: states.par_chunks(dim).map(|x| problem.world.clearance(&x[..pd])).collect(),
            inputs: Epoch::inputs(problem, params.inputs),
            steppers: Epoch::steppers(problem, &params),
            stencils: settings.stencils(problem, states),
            params,
        }
    }
}

/// A completed epoch: what queries read (immutable once published, shared with snapshots).
pub(super) struct Solution {
    pub(super) epoch: Epoch,
    pub(super) values: Vec<f64>,
    pub(super) residual: f64,
    pub(super) graph_bytes: usize,
    /// Samples at which `params` were computed (the last full build).
    pub(super) rebuilt_at: usize,
    /// The nearest rule's capture basin, which the rule vetoed by the nearest guard reads
    /// ([`Graph::basin`]; empty for the other rules).
    pub(super) basin: Vec<bool>,
}

/// What an epoch that keeps the previous parameters takes over from the published solution.
struct Base {
    params: EpochParams,
    inputs: Vec<f64>,
    steppers: Vec<Stepper>,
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
pub(super) struct Work {
    target: usize,
    stage: Stage,
    /// Set once the samples are in.
    epoch: Option<Epoch>,
    build_chunk: usize,
    patch_chunk: usize,
    residual: Option<(usize, f64)>,
    stats: EpochStats,
    base: Option<Base>,
    rebuilt_at: usize,
    /// Samples in the store when the epoch began.
    pub(super) start_len: usize,
    /// The sampler as it was when the epoch began ([`Planner::snapshot`]).
    pub(super) start_sampler: Sampler,
}

impl Planner {
    pub(super) fn solve_inner(
        &mut self,
        max_samples: usize,
        deadline: Option<Instant>,
        stop: &dyn Fn() -> bool,
        one_epoch: bool,
    ) -> Result<Status> {
        loop {
            let current = self.solution.as_ref().map_or(0, |s| s.epoch.params.samples);
            if self.work.is_none() {
                if current >= max_samples {
                    return Ok(self.final_status());
                }
                let mut target = self.settings.next_epoch_size(current);
                if self.solution.is_none() {
                    // Samples taken over from another game (`derive`) are used at once: the
                    // first epoch solves them all instead of repeating the small epochs.
                    target = target.max(self.store.len() / self.problem.state_dim());
                }
                let target = target.min(max_samples);
                // The parameters are computed at a sample count that depends on the target
                // only (so resumed and split solves agree); the graph of a solution with the
                // same parameters is patched.
                let rebuilt_at = self.settings.params_samples(target);
                let cached_graph = self.cached_graph.take();
                let base = match self.solution.as_deref() {
                    Some(sol) if rebuilt_at < target && sol.rebuilt_at == rebuilt_at => Some(Base {
                        params: sol.epoch.params,
                        inputs: sol.epoch.inputs.clone(),
                        steppers: sol.epoch.steppers.clone(),
                        clearance: sol.epoch.clearance.clone(),
                        graph: cached_graph,
                    }),
                    _ => None,
                };
                self.work = Some(Work {
                    target,
                    stage: Stage::Sampling,
                    epoch: None,
                    build_chunk: 256,
                    patch_chunk: 1024,
                    residual: None,
                    stats: EpochStats { samples: target, params_at: rebuilt_at, ..Default::default() },
                    base,
                    rebuilt_at,
                    start_len: self.store.len(),
                    start_sampler: self.sampler.clone(),
                });
            }
            if stop() || deadline.is_some_and(|d| Instant::now() >= d) {
                return Ok(Status::TimeLimit);
            }
            let slice = Instant::now() + Duration::from_millis(40);
            let slice = deadline.map_or(slice, |d| d.min(slice));
            self.advance(slice)?;
            if one_epoch && self.work.is_none() {
                // An epoch was just published: hand it to the caller before the next begins.
                let done = self.solution.as_ref().is_some_and(|s| s.epoch.params.samples >= max_samples);
                return Ok(if done { self.final_status() } else { Status::TimeLimit });
            }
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
                    let epoch = work.epoch.as_ref().expect("prepared");
                    let ctx = epoch.context(&self.problem, &self.settings, &self.store);
                    let goal = (0..work.target)
                        .map(|i| {
                            self.settings.is_goal_state(&self.problem, &self.store[i * dim..(i + 1) * dim], epoch.params.goal_dilation)
                        })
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
                let ctx = work.epoch.as_ref().expect("prepared").context(&self.problem, &self.settings, &self.store);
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
                let ctx = work.epoch.as_ref().expect("prepared").context(&self.problem, &self.settings, &self.store);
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
                    let solver = Solver::for_graph(&self.settings, &graph);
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
                    let ctx = work.epoch.as_ref().expect("prepared").context(&self.problem, &self.settings, &self.store);
                    // With cell probes the first pass found the inputs worth probing: the
                    // second builds their rows with the probes and solves again.
                    work.stage = match graph.probe_pass(&ctx, solver.values()) {
                        Some(next) => Stage::Building(Box::new(next)),
                        None => Stage::Verifying(graph, solver),
                    };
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
        let index = SpatialIndex::new(states, dim, &self.problem.lower, &self.problem.periodic, &self.problem.metric);
        let stencils = self.settings.stencils(&self.problem, states);
        work.stats.index_secs += started.elapsed().as_secs_f64();
        work.epoch = Some(Epoch {
            params: EpochParams { samples: n, ..base.params },
            index,
            stencils,
            clearance,
            inputs: base.inputs,
            steppers: base.steppers,
        });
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
        let index = SpatialIndex::new(states, dim, &self.problem.lower, &self.problem.periodic, &self.problem.metric);
        let clearance = states.par_chunks(dim).map(|x| self.problem.world.clearance(&x[..pd])).collect();
        let s = &self.settings;
        let at = work.rebuilt_at;
        let prefix = (at < n)
            .then(|| SpatialIndex::new(&states[..at * dim], dim, &self.problem.lower, &self.problem.periodic, &self.problem.metric));
        let probes = ((s.probes_per_sample * at as f64) as usize).clamp(100, s.max_probes);
        let mid = Instant::now();
        let zeta = dispersion_bound(prefix.as_ref().unwrap_or(&index), &self.problem.lower, &self.problem.upper, probes, |p| {
            self.problem.world.clearance(&p[..pd])
        });
        work.stats.dispersion_secs += mid.elapsed().as_secs_f64();
        work.stats.index_secs += (mid - started).as_secs_f64();
        let params = EpochParams {
            samples: n,
            ..EpochParams::new(
                s,
                at,
                zeta,
                self.problem.speed_bound,
                self.problem.lipschitz,
                self.problem.length_scale,
                self.problem.speed_scale,
            )
        };
        let inputs = Epoch::inputs(&self.problem, params.inputs);
        let steppers = Epoch::steppers(&self.problem, &params);
        let mid = Instant::now();
        let stencils = self.settings.stencils(&self.problem, states);
        work.stats.index_secs += mid.elapsed().as_secs_f64();
        work.epoch = Some(Epoch { params, index, stencils, clearance, inputs, steppers });
    }

    fn publish(&mut self, work: Work) {
        let Work { stage, epoch, residual, stats, rebuilt_at, .. } = work;
        self.stats.push(stats);
        let (graph, solver) = match stage {
            Stage::Verifying(g, s) => (g, s),
            _ => unreachable!("publish after verifying"),
        };
        self.sweeps += solver.sweeps();
        let values = solver.into_values();
        let mut graph = graph;
        let basin = std::mem::take(&mut graph.basin);
        let residual = residual.map_or(f64::INFINITY, |r| r.1);
        self.epochs += 1;
        self.solution = Some(Arc::new(Solution {
            epoch: epoch.expect("prepared"),
            values,
            residual,
            graph_bytes: graph.len_bytes(),
            rebuilt_at,
            basin,
        }));
        self.cached_graph = self.settings.patches().then(|| {
            graph.shrink_to_fit();
            graph
        });
    }
}
