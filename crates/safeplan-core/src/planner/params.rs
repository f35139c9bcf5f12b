//! Settings of the planner and the per-epoch discretisation parameters derived from them.

use serde::{Deserialize, Serialize};

use super::interpolation::Stencils;
use super::sampling::SamplerKind;
use crate::error::{Error, Result};
use crate::problem::Problem;

/// Most [`PlannerSettings::step_levels`].
pub const MAX_STEP_LEVELS: usize = 4;

/// Smallest [`PlannerSettings::epoch_growth`].
pub const MIN_EPOCH_GROWTH: f64 = 1.001;

/// Largest [`PlannerSettings::max_probes`].
pub const MAX_PROBES: usize = 100_000_000;

/// The successor rule and goal treatment of the game's Bellman step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Scheme {
    /// The paper's iGame: min over the ball `B(x + h f, ε)` of the sampled values, goal dilated
    /// by `M h + ζ`, `κ = h − ζ`, lower value `max_d min_u`. Optimistic at practical sample
    /// counts; kept to reproduce the paper.
    Igame,
    /// Value of the nearest visible sample, exact goal hitting (`s h` for a motion entering the
    /// goal at fraction `s`), `κ = h`, and the controller's value `min_u max_d`, which the
    /// feedback actually guarantees.
    Nearest,
    /// Barycentric interpolation on a simplex of samples containing the successor: the
    /// Delaunay triangulation of the samples for 2-D states, the Delaunay simplex of the
    /// successor's nearest samples in other dimensions; any unreachable stencil vertex makes
    /// the successor unreachable; otherwise as [`Scheme::Nearest`] (whose rule it falls back to
    /// outside the samples' hull or with a stencil vertex out of sight).
    Barycentric,
}

impl Scheme {
    /// Parses a scheme name.
    ///
    /// # Errors
    /// An unknown name.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "igame" => Ok(Scheme::Igame),
            "nearest" => Ok(Scheme::Nearest),
            "barycentric" => Ok(Scheme::Barycentric),
            other => Err(Error::invalid("scheme", format!("expected 'igame', 'nearest' or 'barycentric', got {other:?}"))),
        }
    }

    /// The name [`Scheme::parse`] accepts.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Igame => "igame",
            Scheme::Nearest => "nearest",
            Scheme::Barycentric => "barycentric",
        }
    }

    /// Whether successors are weighted stencils (solved by sweeps, not Knuth's algorithm).
    pub fn interpolates(self) -> bool {
        matches!(self, Scheme::Barycentric)
    }

    /// Whether a branch entering the goal is worth its exact hitting time.
    pub fn exact_hitting(self) -> bool {
        !matches!(self, Scheme::Igame)
    }

    /// Whether the disturbance moves first in the Bellman step (`max_d min_u`).
    pub fn disturbance_first(self) -> bool {
        matches!(self, Scheme::Igame)
    }
}

/// Which of a successor's guards make it unreachable (the guarded nearest rule,
/// [`PlannerSettings::nearest_candidates`] above 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum GuardVeto {
    /// Any unreachable guard: the successor is worth `κ + max_j T(y_j)` over its `k` guards.
    Any,
    /// The nearest visible sample alone: the successor is unreachable if that sample is, and
    /// otherwise worth `κ` plus the largest value of its guards inside the unguarded rule's
    /// capture basin. The kernel is that basin less the samples whose guards wait on one
    /// another in a cycle (0.5 % of B3's samples); the values keep the guard's upper bound.
    #[default]
    Nearest,
}

impl GuardVeto {
    /// Parses a veto name.
    ///
    /// # Errors
    /// An unknown name.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "any" => Ok(GuardVeto::Any),
            "nearest" => Ok(GuardVeto::Nearest),
            other => Err(Error::invalid("guard_veto", format!("expected 'any' or 'nearest', got {other:?}"))),
        }
    }

    /// The name [`GuardVeto::parse`] accepts.
    pub fn name(self) -> &'static str {
        match self {
            GuardVeto::Any => "any",
            GuardVeto::Nearest => "nearest",
        }
    }
}

/// How each epoch's fixed point is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SolverKind {
    /// Knuth's algorithm where it applies (every rule but interpolation), sweeps for interpolation.
    Auto,
    /// Knuth's generalisation of Dijkstra's algorithm: exact, one pass.
    Knuth,
    /// Jacobi value-iteration sweeps from `T = ∞` until nothing changes (parallel).
    Sweeps,
}

impl SolverKind {
    /// Parses a solver name.
    ///
    /// # Errors
    /// An unknown name.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "auto" => Ok(SolverKind::Auto),
            "knuth" => Ok(SolverKind::Knuth),
            "sweeps" => Ok(SolverKind::Sweeps),
            other => Err(Error::invalid("solver", format!("expected 'auto', 'knuth' or 'sweeps', got {other:?}"))),
        }
    }

    /// The name [`SolverKind::parse`] accepts.
    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Auto => "auto",
            SolverKind::Knuth => "knuth",
            SolverKind::Sweeps => "sweeps",
        }
    }
}

/// Planner settings; every field has a documented default ([`Default`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerSettings {
    /// Successor rule (default [`Scheme::Nearest`]: measured far more accurate than the paper's
    /// rule, and sound; see BENCHMARKS.md).
    pub scheme: Scheme,
    /// State sampler (default Halton: low dispersion).
    pub sampler: SamplerKind,
    /// Fixed-point solver (default auto: Knuth for the nearest rules, guarded or not, and the
    /// paper's; sweeps from Knuth's upper bound for interpolation).
    pub solver: SolverKind,
    /// Time-step exponent θ > 0 in `h = (L / v) (ζ / L)^{1/(1+θ)}` (default 0.5), with `ζ` the
    /// dispersion bound in the state metric, `L` the workspace's largest side and `v` the
    /// position's speed under full control: the paper's `h = ζ^{1/(1+θ)}` made independent of
    /// the units (the two agree on a unit workspace at unit speed). θ = 0.5 was measured more
    /// accurate than the paper's θ = 1 on B2 and B3; see BENCHMARKS.md.
    pub theta: f64,
    /// Samples of the first epoch (default 1000).
    pub initial_samples: usize,
    /// Factor by which each epoch grows the sample set (default 1.5; at least
    /// [`MIN_EPOCH_GROWTH`]).
    pub epoch_growth: f64,
    /// Nearest rule: factor of growth after which an epoch recomputes its parameters
    /// (dispersion bound, h, inputs) and builds its successor graph from scratch (default 1:
    /// every epoch does; ≥ 1). With a factor > 1, epochs in between keep the parameters of the last such epoch and patch its graph:
    /// rows for the new samples, and new targets for the old branches a new sample may have
    /// become the nearest of (the same graph a build from scratch at those parameters gives).
    /// The rebuilds fall on the epoch sizes `initial_samples · epoch_growth^k` that have grown
    /// by this factor since the last one (see [`PlannerSettings::params_samples`]). The other
    /// rules always build from scratch. Patching makes epochs 1.5–3× cheaper but keeps h, and
    /// on B1 the error follows h, not n: at equal solve time rebuilding every epoch was more
    /// accurate (BENCHMARKS.md, "Incremental growth"), hence the default.
    pub rebuild_growth: f64,
    /// Nearest rule: how many nearest samples visible from a successor point guard its value.
    /// The successor is worth the largest value of its `k` nearest visible samples (of those
    /// [`PlannerSettings::guard_veto`] leaves in). `None` (the default) picks by the state's
    /// dimension when the problem is built ([`PlannerSettings::default_nearest_candidates`]; 1
    /// when patching, which re-targets the nearest sample alone).
    /// Why: in 4-D the samples are sparse (dispersion 0.30 at 8000 samples) and the nearest
    /// sample of a successor is often a slower one a little farther away, so the min over the
    /// inputs picks such errors: with the nearest's value the 3-D unicycle's values were
    /// optimistic (mean `T − T*` −0.004 to −0.013 s against hj-reachability) and did not
    /// converge with n, and certified times were exceeded more often; with the largest they
    /// are conservative, and Knuth's pass solves the rule exactly (BENCHMARKS.md, "Higher
    /// dimensions"). Not with patching (`rebuild_growth > 1`).
    pub nearest_candidates: Option<usize>,
    /// Nearest rule with a guard: which guards make a successor unreachable (default
    /// [`GuardVeto::Nearest`]: the nearest visible sample alone).
    /// Why: a successor vetoed by any of its guards loses about a guard's radius at the capture
    /// basin's edge on every step, an erosion that acts like an extra disturbance of that
    /// radius per step and shrinks only as `ζ^{θ/(1+θ)}`; measured, it called 16–20 % of the 3-D
    /// unicycle's and 19–20 % of the 4-D double integrator's reachable states unreachable, at
    /// every sample count. Since queries check every certificate one step further, the guard
    /// is no longer what keeps certified states safe: with the nearest's veto the adversary
    /// suite found no failure either, the kernels grew (double integrator 0.596 → 0.737 and
    /// 0.419 → 0.693) and the false negatives fell to 7–9 % (3-D) and 14 % (4-D), while the
    /// values stay an upper bound away from the basin's edge (BENCHMARKS.md, "The nearest
    /// guard's veto").
    pub guard_veto: GuardVeto,
    /// Radius of a sample's cell probes, in dispersion bounds (nearest rule).
    /// A sample's input must be certified not only from the sample but from the `2 N` points
    /// this far from it along each axis of the state metric (`N` the state's dimension), the
    /// same input from all of them; 0 turns the probes off. `None` (the default) picks by the
    /// state's dimension when the problem is built
    /// ([`PlannerSettings::default_cell_radius`]).
    /// Why: a sample's value stands for the states near it, which queries and closed loops
    /// visit; where the capture basin is a sliver thinner than the sample spacing (a slow
    /// unicycle between a wall and an obstacle), a sample's value can be finite while the
    /// states around it certify nothing, and the chain of certificates breaks there (85 of
    /// 5 200 certified runs failed against the adversary suite). With the probes a sample's value
    /// holds for the ball they span, so the planner steers clear of such slivers (BENCHMARKS.md,
    /// "Cell probes").
    pub cell_radius: Option<f64>,
    /// Nearest rule: whether a successor is worth, instead of its nearest visible sample's
    /// time, the larger of that time and the least over its [`STEERING_CANDIDATES`] nearest
    /// visible samples of the sample's time plus the time to steer from the successor to it in a
    /// straight line against every disturbance ([`crate::steering::Steering`]). Only where the
    /// dynamics allow it (a control that sets the state's velocity: the single integrator,
    /// linear dynamics without `A x`) and with the plain nearest rule (no guard, no cell
    /// probes, no patching); `None` (the default) turns it on there.
    /// Why: with the nearest sample's time the minimum over the inputs seeks the successors
    /// whose nearest sample happens to lie nearer the goal, and where the disturbance set is
    /// small nothing offsets it: on B2 at `r = 0.01` the certified times were below the true
    /// minimum by 0.011–0.013 s on average and flown up to 1.086× the claim, and with a known
    /// current of 0.7 the claim was 9 % below the physical minimum; with the margins every such
    /// case was conservative and kept. Why never below the nearest's time: a candidate behind
    /// it lends its time only if its input is free from the successor, and near obstacles it is
    /// not; the least alone doubled a capture basin in front of a narrow gap (0.47 → 0.91) and,
    /// with a veto by the nearest, still flew certified starts of a campaign world at up to
    /// 13.8× their claim (docs/design.md, "Steering margins"; BENCHMARKS.md, "The time claims
    /// kept").
    pub steering: Option<bool>,
    /// Nearest rule: how many step lengths a branch may hold its input for, `h, 2h, …,
    /// 2^{k−1} h`. Each input of `U_n` is tried for each length, its step cost the length
    /// held, and the feedback holds the chosen input for its own length. `None` (the default)
    /// picks by the state's dimension when the problem is built
    /// ([`PlannerSettings::default_step_levels`]). Why: beyond 2-D the error is mostly the
    /// successor rule's conservative bias, paid once per step, and the capture basin erodes by
    /// about a sample spacing per step near barriers; longer steps pay both less often but die
    /// near walls, where the short step remains. At most [`MAX_STEP_LEVELS`]; not with
    /// steering margins or patching.
    pub step_levels: Option<usize>,
    /// Fewest inputs in `U_n` (default 8).
    pub min_inputs: usize,
    /// Most inputs in `U_n` (default 32); `U_n` grows as `4 ln n`, in powers of two, between.
    pub max_inputs: usize,
    /// Directions of the robust max over a disturbance disc (default 8).
    pub disturbance_directions: usize,
    /// Dispersion probes per sample (default 16).
    pub probes_per_sample: f64,
    /// Cap on the dispersion probes (default 2 000 000; at most [`MAX_PROBES`]: the probes of
    /// one epoch are computed in one piece of work, which Ctrl-C does not interrupt).
    pub max_probes: usize,
    /// Sweeps per epoch before giving up on convergence (default 100 000).
    pub max_sweeps: usize,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        PlannerSettings {
            scheme: Scheme::Nearest,
            sampler: SamplerKind::Halton,
            solver: SolverKind::Auto,
            theta: 0.5,
            initial_samples: 1000,
            epoch_growth: 1.5,
            rebuild_growth: 1.0,
            nearest_candidates: None,
            guard_veto: GuardVeto::Nearest,
            cell_radius: None,
            steering: None,
            step_levels: None,
            min_inputs: 8,
            max_inputs: 32,
            disturbance_directions: 8,
            probes_per_sample: 16.0,
            max_probes: 2_000_000,
            max_sweeps: 100_000,
        }
    }
}

/// A value given for a named option ([`PlannerSettings::set`]), as a binding or a
/// configuration file reads it: the settings, not their readers, decide what each name accepts.
#[derive(Debug, Clone, PartialEq)]
pub enum OptionValue {
    /// No value (`None`): the default, where the option has one that is resolved later.
    Absent,
    /// A name.
    Text(String),
    /// An integer.
    Int(i64),
    /// A real number.
    Float(f64),
    /// A truth value.
    Bool(bool),
    /// A value of another type, by its type's name (always refused).
    Other(String),
}

/// How many nearest samples of a successor compete, each with its steering margin, for its
/// value under [`PlannerSettings::steering`]. Measured on B2 at 16 000 samples (mean `T − T*`
/// at `r = 0.01` / `0.3`): 3 candidates +0.0075 / +0.042 s, 4 +0.0060 / +0.038, 6 +0.0048 /
/// +0.035, 8 +0.0040 / +0.034, the solve growing with them (4.3, 6.3, 7.5 s at 4, 6, 8).
pub const STEERING_CANDIDATES: usize = 4;

/// The names [`PlannerSettings::set`] accepts.
pub const OPTION_NAMES: [&str; 18] = [
    "scheme",
    "solver",
    "sampler",
    "theta",
    "initial_samples",
    "epoch_growth",
    "rebuild_growth",
    "nearest_candidates",
    "guard_veto",
    "cell_radius",
    "steering",
    "step_levels",
    "min_inputs",
    "max_inputs",
    "disturbance_directions",
    "probes_per_sample",
    "max_probes",
    "max_sweeps",
];

impl OptionValue {
    fn wrong(&self, name: &str, expected: &str) -> Error {
        let got = match self {
            OptionValue::Absent => "None".to_string(),
            OptionValue::Text(t) => format!("the text {t:?}"),
            OptionValue::Int(i) => format!("the integer {i}"),
            OptionValue::Float(f) => format!("the number {f}"),
            OptionValue::Bool(b) => format!("the truth value {b}"),
            OptionValue::Other(t) => format!("a value of type {t}"),
        };
        Error::invalid(format!("option {name}"), format!("expected {expected}, got {got}"))
    }

    fn text(&self, name: &str) -> Result<&str> {
        match self {
            OptionValue::Text(t) => Ok(t),
            _ => Err(self.wrong(name, "a name")),
        }
    }

    fn real(&self, name: &str) -> Result<f64> {
        match self {
            OptionValue::Float(f) => Ok(*f),
            OptionValue::Int(i) => Ok(*i as f64),
            _ => Err(self.wrong(name, "a number")),
        }
    }

    fn count(&self, name: &str) -> Result<usize> {
        match self {
            OptionValue::Int(i) => usize::try_from(*i).map_err(|_| self.wrong(name, "a non-negative integer")),
            _ => Err(self.wrong(name, "a non-negative integer")),
        }
    }
}

impl PlannerSettings {
    /// Sets the option `name` (one of [`OPTION_NAMES`]) from a value of any type, checking the
    /// type only; [`PlannerSettings::validate`] checks the ranges.
    ///
    /// # Errors
    /// An unknown name, or a value of the wrong type.
    pub fn set(&mut self, name: &str, value: &OptionValue) -> Result<()> {
        match name {
            "scheme" => self.scheme = Scheme::parse(value.text(name)?)?,
            "solver" => self.solver = SolverKind::parse(value.text(name)?)?,
            "sampler" => self.sampler = SamplerKind::parse(value.text(name)?)?,
            "theta" => self.theta = value.real(name)?,
            "initial_samples" => self.initial_samples = value.count(name)?,
            "epoch_growth" => self.epoch_growth = value.real(name)?,
            "rebuild_growth" => self.rebuild_growth = value.real(name)?,
            "nearest_candidates" => {
                self.nearest_candidates = match value {
                    OptionValue::Absent => None,
                    v => Some(v.count(name)?),
                }
            }
            "guard_veto" => self.guard_veto = GuardVeto::parse(value.text(name)?)?,
            "cell_radius" => {
                self.cell_radius = match value {
                    OptionValue::Absent => None,
                    v => Some(v.real(name)?),
                }
            }
            "steering" => {
                self.steering = match value {
                    OptionValue::Absent => None,
                    OptionValue::Bool(b) => Some(*b),
                    v => return Err(v.wrong(name, "True, False or None")),
                }
            }
            "step_levels" => {
                self.step_levels = match value {
                    OptionValue::Absent => None,
                    v => Some(v.count(name)?),
                }
            }
            "min_inputs" => self.min_inputs = value.count(name)?,
            "max_inputs" => self.max_inputs = value.count(name)?,
            "disturbance_directions" => self.disturbance_directions = value.count(name)?,
            "probes_per_sample" => self.probes_per_sample = value.real(name)?,
            "max_probes" => self.max_probes = value.count(name)?,
            "max_sweeps" => self.max_sweeps = value.count(name)?,
            other => return Err(Error::UnknownOption { name: other.into(), known: OPTION_NAMES.join(", ") }),
        }
        Ok(())
    }

    /// The settings as a planner of states of `state_dim` dimensions uses them: steering
    /// margins on where `can_steer` (the problem has a [`crate::steering::Steering`]) and the
    /// rule is the plain nearest one, the nearest rule's guard resolved by the dimension where it is not
    /// given ([`PlannerSettings::default_nearest_candidates`]; unresolved when patching; 1
    /// with steering), no cell probes with steering.
    pub fn resolved(mut self, state_dim: usize, can_steer: bool) -> Self {
        if self.steering.is_none() {
            let plain = self.scheme == Scheme::Nearest
                && self.rebuild_growth == 1.0
                && self.step_levels.is_none_or(|k| k == 1)
                && self.nearest_candidates.is_none_or(|k| k == 1)
                && self.cell_radius.is_none_or(|r| r == 0.0);
            self.steering = Some(can_steer && plain);
        }
        if self.steers() {
            self.nearest_candidates.get_or_insert(1);
            self.cell_radius.get_or_insert(0.0);
        }
        if self.nearest_candidates.is_none() && self.scheme == Scheme::Nearest && self.rebuild_growth == 1.0 {
            self.nearest_candidates = Some(PlannerSettings::default_nearest_candidates(state_dim));
        }
        if self.cell_radius.is_none() {
            self.cell_radius = Some(if self.has_cells() { PlannerSettings::default_cell_radius(state_dim) } else { 0.0 });
        }
        if self.step_levels.is_none() {
            let mixes = self.scheme == Scheme::Nearest && self.rebuild_growth == 1.0 && !self.steers();
            self.step_levels = Some(if mixes { PlannerSettings::default_step_levels(state_dim) } else { 1 });
        }
        self
    }

    /// The default [`PlannerSettings::step_levels`] for states of `state_dim` dimensions: 3
    /// for 3-D states (the unicycle), 1 otherwise. Measured (BENCHMARKS.md, "Step levels"): on
    /// the 3-D unicycle at 16 000 samples three levels cut the mean error against
    /// hj-reachability from 0.034 to 0.009 s and the uncertified reachable states from 15 % to
    /// 6 %, and grew the kernels of the soundness worlds by 12–30 %, with no failure against the
    /// adversary suite; in 4-D the double integrator's long holds die against its speed box
    /// (the same kernels to three digits, for 2–3 times the solve); 2-D keeps its steering
    /// margins, which do not mix with levels.
    pub fn default_step_levels(state_dim: usize) -> usize {
        if state_dim == 3 {
            3
        } else {
            1
        }
    }

    /// The step levels in use (1 before the problem resolves the default).
    pub fn levels(&self) -> usize {
        self.step_levels.unwrap_or(1)
    }

    /// The Delaunay stencils of an interpolating scheme over these states (2-D states; other
    /// dimensions find a simplex among each point's nearest samples when it is queried).
    pub(crate) fn stencils(&self, problem: &Problem, states: &[f64]) -> Option<Stencils> {
        if self.scheme.interpolates() && problem.state_dim() == 2 {
            Stencils::new(states)
        } else {
            None
        }
    }

    /// Whether the scheme treats `x` as arrived: in the goal, or for iGame within its dilation.
    pub(crate) fn is_goal_state(&self, problem: &Problem, x: &[f64], dilation: f64) -> bool {
        let pos = &x[..problem.position_dim()];
        match self.scheme {
            // The paper's dilated goal, but only where the goal is in sight: a dilation that
            // reaches through a wall would mark the far side as arrived. The goal box, if any,
            // is not dilated.
            Scheme::Igame => {
                problem.goal.distance(pos) <= dilation
                    && problem.world.motion_free(pos, &problem.goal.closest_point(pos))
                    && problem.goal_box.as_ref().is_none_or(|b| b.contains(&x[problem.position_dim()..]))
            }
            Scheme::Nearest | Scheme::Barycentric => problem.in_goal(x),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// The first field out of range, named.
    pub fn validate(&self) -> Result<()> {
        if !(self.theta.is_finite() && self.theta > 0.0) {
            return Err(Error::invalid("theta", format!("must be finite and > 0, got {}", self.theta)));
        }
        if self.initial_samples < 10 {
            return Err(Error::invalid("initial_samples", format!("must be at least 10, got {}", self.initial_samples)));
        }
        // Below 1.001 the epoch sizes grow by less than a sample per epoch (the search for the
        // next size took billions of steps at 1 + 1e-15).
        if !(self.epoch_growth.is_finite() && self.epoch_growth >= MIN_EPOCH_GROWTH) {
            return Err(Error::invalid("epoch_growth", format!("must be finite and ≥ {MIN_EPOCH_GROWTH}, got {}", self.epoch_growth)));
        }
        if !(self.rebuild_growth.is_finite() && self.rebuild_growth >= 1.0) {
            return Err(Error::invalid("rebuild_growth", format!("must be finite and ≥ 1, got {}", self.rebuild_growth)));
        }
        if let Some(k) = self.nearest_candidates {
            if !(1..=64).contains(&k) {
                return Err(Error::invalid("nearest_candidates", format!("must be in [1, 64], got {k}")));
            }
            if k > 1 && self.scheme != Scheme::Nearest {
                return Err(Error::invalid(
                    "nearest_candidates",
                    format!("guards the 'nearest' scheme only, got {k} with {:?}", self.scheme.name()),
                ));
            }
            if k > 1 && self.rebuild_growth > 1.0 {
                return Err(Error::invalid(
                    "nearest_candidates",
                    "patching (rebuild_growth > 1) re-targets the nearest sample only: use nearest_candidates = 1 with it",
                ));
            }
        }
        if let Some(r) = self.cell_radius {
            if !(r.is_finite() && (0.0..=1.0).contains(&r)) {
                return Err(Error::invalid("cell_radius", format!("must be in [0, 1] (dispersion bounds), got {r}")));
            }
            if r > 0.0 && !self.has_cells() {
                return Err(Error::invalid(
                    "cell_radius",
                    "probes the cells of the 'nearest' rule without patching (rebuild_growth = 1) only",
                ));
            }
        }
        if self.steers() {
            let clash = if self.scheme != Scheme::Nearest {
                Some(format!("the {:?} scheme", self.scheme.name()))
            } else if self.rebuild_growth > 1.0 {
                Some("patching (rebuild_growth > 1)".to_string())
            } else if self.guard() > 1 {
                Some(format!("a guard of {} samples (nearest_candidates)", self.guard()))
            } else if self.cell_radius.unwrap_or(0.0) > 0.0 {
                Some("cell probes (cell_radius > 0)".to_string())
            } else {
                None
            };
            if let Some(clash) = clash {
                return Err(Error::invalid("steering", format!("margins the plain 'nearest' rule only, not {clash}")));
            }
        }
        if !(1..=MAX_STEP_LEVELS).contains(&self.levels()) {
            return Err(Error::invalid("step_levels", format!("must be in [1, {MAX_STEP_LEVELS}], got {}", self.levels())));
        }
        if self.levels() > 1 {
            let clash = if self.scheme != Scheme::Nearest {
                Some(format!("the {:?} scheme", self.scheme.name()))
            } else if self.rebuild_growth > 1.0 {
                Some("patching (rebuild_growth > 1)".to_string())
            } else if self.steers() {
                Some("steering margins (steering=True)".to_string())
            } else {
                None
            };
            if let Some(clash) = clash {
                return Err(Error::invalid("step_levels", format!("mixes step lengths of the 'nearest' rule only, not {clash}")));
            }
        }
        if self.min_inputs < 2 || self.max_inputs < self.min_inputs || self.max_inputs > 4096 {
            return Err(Error::invalid(
                "min_inputs/max_inputs",
                format!("need 2 ≤ min_inputs ≤ max_inputs ≤ 4096, got {} and {}", self.min_inputs, self.max_inputs),
            ));
        }
        if !(3..=256).contains(&self.disturbance_directions) {
            return Err(Error::invalid("disturbance_directions", format!("must be in [3, 256], got {}", self.disturbance_directions)));
        }
        let probes_ok = self.probes_per_sample.is_finite() && self.probes_per_sample > 0.0;
        if !(probes_ok && (100..=MAX_PROBES).contains(&self.max_probes)) {
            return Err(Error::invalid(
                "probes_per_sample/max_probes",
                format!(
                    "need probes_per_sample > 0 and 100 ≤ max_probes ≤ {MAX_PROBES}, got {:?} and {}",
                    self.probes_per_sample, self.max_probes
                ),
            ));
        }
        if self.solver == SolverKind::Knuth && self.scheme.interpolates() {
            return Err(Error::invalid(
                "solver",
                "Knuth's algorithm needs a min rule; interpolation is solved by sweeps ('auto' or 'sweeps')",
            ));
        }
        if self.max_sweeps == 0 {
            return Err(Error::invalid("max_sweeps", "must be positive"));
        }
        Ok(())
    }

    /// Size of the input set `U_n` at `n` samples: `4 ln n` rounded down to a power of two
    /// (evenly spread nested directions), clamped to `[min_inputs, max_inputs]`.
    pub fn inputs_at(&self, n: usize) -> usize {
        let want = (4.0 * (n.max(2) as f64).ln()) as usize;
        let pow2 = if want == 0 { 1 } else { 1usize << (usize::BITS - 1 - want.leading_zeros()) };
        pow2.clamp(self.min_inputs, self.max_inputs)
    }

    /// The solver actually used.
    pub fn solver_used(&self) -> SolverKind {
        match (self.solver, self.scheme.interpolates()) {
            (SolverKind::Auto, true) => SolverKind::Sweeps,
            (SolverKind::Auto, false) => SolverKind::Knuth,
            (s, _) => s,
        }
    }

    /// The guard of the nearest rule when `nearest_candidates` is not given: 1 (the nearest
    /// sample alone) for 2-D states, 2 above. Measured with the nearest guard's veto (which
    /// makes the guard's size a matter of accuracy only: the kernel is the same): on the 3-D
    /// unicycle against hj-reachability, mean `|ΔT|` 0.0137 / 0.0155 / 0.0124 s at 8 000 /
    /// 16 000 / 32 000 samples with 2 guards against 0.0257 / 0.0282 / 0.0233 s with 3, both
    /// conservative on average, the same false negatives; on the 4-D double integrator 0.227 /
    /// 0.202 / 0.194 s against 0.357 / 0.320 / 0.302 s. With 1 (the nearest's value) the 3-D
    /// values were optimistic. Against the adversary suite in two worlds with a robot radius,
    /// no failure with 2 (BENCHMARKS.md, "The nearest guard's veto"). In 2-D the nearest's value
    /// is already conservative (the input directions' quantisation dominates its error).
    pub fn default_nearest_candidates(state_dim: usize) -> usize {
        match state_dim {
            0..=2 => 1,
            _ => 2,
        }
    }

    /// The cell probes' radius when `cell_radius` is not given: 0.15 for 3-D states, 0 (no
    /// probes) otherwise. Measured on the slow unicycle of `benches/soundness.py` (world c,
    /// 5 200 certified runs against the adversary suite at each of 6 000 and 12 000 samples):
    /// failures 85 → 0 at 12 000, times exceeded in 15 runs and by at most 3 % (without probes
    /// in 257, by up to 157 %), the kernel 0.634 → 0.555; 0.10 left 1 failure at 6 000. On the other 3-D
    /// cases of that bench no failure either, kernels 9–35 % smaller; the B2 unicycle's error
    /// against hj-reachability 0.0155 → 0.0336 s (conservative), the solve about twice as long.
    /// In 2-D no certified run has failed without probes; the 4-D double integrator has not
    /// failed either, and probes at 0.1 cut its kernel from 0.74 to 0.29 (BENCHMARKS.md, "Cell
    /// probes").
    pub fn default_cell_radius(state_dim: usize) -> f64 {
        match state_dim {
            3 => 0.15,
            _ => 0.0,
        }
    }

    /// Whether the rule's samples stand for cells that can be probed (the nearest rule without
    /// patching: a probed branch is the max over its motions' guards, which interpolation's
    /// weights do not compose with).
    pub fn has_cells(&self) -> bool {
        self.scheme == Scheme::Nearest && self.rebuild_growth == 1.0
    }

    /// Probe points per sample: `2 N` with a positive cell radius, else none.
    pub fn cell_probes(&self, state_dim: usize) -> usize {
        if self.cell_radius.unwrap_or(0.0) > 0.0 {
            2 * state_dim
        } else {
            0
        }
    }

    /// Whether successors carry steering margins ([`PlannerSettings::steering`]; false before
    /// the problem resolves the default).
    pub fn steers(&self) -> bool {
        self.steering == Some(true)
    }

    /// The nearest rule's guard (1 before the problem resolves the default).
    pub fn guard(&self) -> usize {
        if self.scheme == Scheme::Nearest {
            self.nearest_candidates.unwrap_or(1)
        } else {
            1
        }
    }

    /// Whether the nearest rule is guarded by more than one sample (see
    /// [`PlannerSettings::nearest_candidates`]).
    pub fn guarded(&self) -> bool {
        self.guard() > 1
    }

    /// Whether only the nearest guard vetoes a successor ([`GuardVeto::Nearest`] with a guard):
    /// the capture basin is then the nearest rule's, found by a first pass. (Steering margins
    /// need no veto: their rule is never below the nearest rule's, so its basin is the same.)
    pub fn vetoes_by_nearest(&self) -> bool {
        self.guarded() && self.guard_veto == GuardVeto::Nearest
    }

    /// Whether epochs between rebuilds patch the previous graph (nearest rule, `rebuild_growth > 1`).
    pub fn patches(&self) -> bool {
        self.scheme == Scheme::Nearest && self.rebuild_growth > 1.0
    }

    /// The sample count at which the parameters of an epoch of `n` samples are computed: `n`
    /// unless the nearest rule patches (`rebuild_growth > 1`), else the last rebuild size at
    /// most `n` (`n` itself below `initial_samples`). Rebuild sizes are `initial_samples`, then
    /// each first epoch size ([`PlannerSettings::next_epoch_size`]) at least `rebuild_growth`
    /// times the previous one. A function of `n` alone, so that solving in several calls, or
    /// after loading, gives the same parameters as one call.
    pub fn params_samples(&self, n: usize) -> usize {
        if !self.patches() || n <= self.initial_samples {
            return n;
        }
        let mut size = self.initial_samples as f64;
        let mut rebuilt = self.initial_samples;
        loop {
            size *= self.epoch_growth;
            let s = size.round() as usize;
            if s > n {
                return rebuilt;
            }
            if s as f64 >= self.rebuild_growth * rebuilt as f64 {
                rebuilt = s;
            }
        }
    }

    /// The epoch sizes: `initial_samples · growth^k`, rounded.
    pub fn next_epoch_size(&self, current: usize) -> usize {
        let mut n = self.initial_samples as f64;
        while (n.round() as usize) <= current {
            n *= self.epoch_growth;
        }
        n.round() as usize
    }
}

/// Discretisation of one epoch, derived from the dispersion bound.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpochParams {
    /// Samples in the epoch.
    pub samples: usize,
    /// Dispersion upper bound ζ.
    pub dispersion: f64,
    /// Time step h.
    pub step: f64,
    /// Cost of a step κ.
    pub kappa: f64,
    /// Ball radius ε of the iGame successor rule.
    pub ball_radius: f64,
    /// Goal dilation of the iGame rule (`M h + ζ`; 0 for exact hitting).
    pub goal_dilation: f64,
    /// Number of inputs |U_n|.
    pub inputs: usize,
    /// Step lengths a branch may hold its input for: `h · 2^k`, `k < levels`
    /// ([`PlannerSettings::step_levels`]).
    pub levels: usize,
}

impl EpochParams {
    /// Parameters from the dispersion bound `zeta`, the speed bound `m`, the Lipschitz constant
    /// `l`, and the problem's length and speed scales `length` and `speed` (the step is
    /// `h = (L / v) (ζ / L)^{1/(1+θ)}`, see [`PlannerSettings::theta`]).
    pub fn new(settings: &PlannerSettings, samples: usize, zeta: f64, m: f64, l: f64, length: f64, speed: f64) -> Self {
        let h = length / speed * (zeta / length).powf(1.0 / (1.0 + settings.theta));
        let (kappa, dilation) = match settings.scheme {
            // κ = h − ζ, kept positive when ζ is large (a coarse sample set).
            Scheme::Igame => ((h - zeta).max(0.1 * h), m * h + zeta),
            Scheme::Nearest | Scheme::Barycentric => (h, 0.0),
        };
        EpochParams {
            samples,
            dispersion: zeta,
            step: h,
            kappa,
            ball_radius: 2.0 * zeta + l * h * zeta + m * l * h * h,
            goal_dilation: dilation,
            inputs: settings.inputs_at(samples),
            levels: settings.levels(),
        }
    }

    /// The step of level `k`: `h · 2^k`.
    pub fn level_step(&self, k: usize) -> f64 {
        self.step * (1u32 << k) as f64
    }

    /// The cost of a step of level `k`: `κ · 2^k` (`κ = h` for the rules that mix levels).
    pub fn level_kappa(&self, k: usize) -> f64 {
        self.kappa * (1u32 << k) as f64
    }

    /// Branch inputs: every input of `U_n` at every level, levels outermost.
    pub fn branch_inputs(&self) -> usize {
        self.inputs * self.levels
    }
}
