//! The sampled game as an AND/OR graph: for each sample, groups of branches, each branch a
//! list of candidate successors. For the paper's order (`max_d min_u`) a group is one
//! disturbance and holds one branch, the union over inputs; for the controller's order
//! (`min_u max_d`) a group is one input and holds one branch per disturbance.

use rayon::prelude::*;

use crate::dynamics::Stepper;
use crate::error::{Error, Result};

use super::params::{EpochParams, PlannerSettings};
use super::successor::{branch, swept_free, Outcome, SampleSet, Scratch};
use crate::problem::Problem;

/// Marks a candidate that is a goal hit: the low bits index [`Graph::hits`].
pub const HIT: u32 = 1 << 31;

/// The branches of every sample, in compressed rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Graph {
    /// Groups per node.
    pub groups: usize,
    /// Branches per group.
    pub per_group: usize,
    /// Whether the outer operator is the max over disturbances (the paper's order).
    pub disturbance_first: bool,
    /// Cost of a step to a sampled successor, κ (of the shortest step level).
    pub kappa: f64,
    /// Inputs per step level (the controller's order): group `g` holds its input for level
    /// `g / controls` ([`EpochContext::level_of`]), at the cost `κ · 2^level`. Equal to
    /// `groups` with one level.
    pub controls: usize,
    /// Goal nodes (value 0).
    pub goal: Vec<bool>,
    /// Start of each branch's candidates; one more entry than branches.
    pub offsets: Vec<u32>,
    /// Candidates: sample indices, or [`HIT`] `| k`.
    pub candidates: Vec<u32>,
    /// Goal-hit costs.
    pub hits: Vec<f64>,
    /// Whether branches are weighted stencils (`κ + Σ w T(y)`) rather than minima.
    pub interpolating: bool,
    /// Whether a branch is the guarded nearest rule: `κ + max_j T(y_j)` over its candidates
    /// (the nearest visible samples), ∞ if any is unreachable (see `veto_nearest`).
    pub guarded: bool,
    /// With `guarded`: only the first candidate (the nearest visible sample) makes a branch
    /// unreachable, which is otherwise worth `κ` plus the largest value of its candidates
    /// inside [`Graph::basin`] ([`GuardVeto::Nearest`](super::params::GuardVeto::Nearest)).
    pub veto_nearest: bool,
    /// With `veto_nearest`: the samples in the capture basin of the nearest sample's rule,
    /// once Knuth's first pass has found it (empty before).
    pub basin: Vec<bool>,
    /// Weights parallel to `candidates` when interpolating (0 for hits).
    pub weights: Vec<f64>,
    /// Whether branches carry steering margins: `κ + max(T(y_0), min_j (T(y_j) + m_j))`
    /// ([`PlannerSettings::steering`], [`steered_value`]).
    pub steered: bool,
    /// The margins `m_j`, parallel to `candidates` when `steered` (0 for hits). Single
    /// precision: a margin is a fraction of a step, and the graph holds several per branch.
    pub margins: Vec<f32>,
    /// With cell probes, the length of a branch's segments: a branch `(x, u, d)` holds the
    /// motions under `d` from the sample and from each probe, one segment of exactly this many
    /// candidates each (a motion's guards, the nearest first, padded with it), and is worth the
    /// largest of its segments' values (each vetoed by its own nearest). 0: a branch is one
    /// motion.
    pub segment: usize,
    /// With cell probes ([`PlannerSettings::cell_radius`]), which inputs of which nodes are
    /// probed (`node · groups + input`): the others' rows are dead. Empty for a graph without
    /// probes (the first pass, which finds the inputs worth probing).
    pub probed: Vec<bool>,
    /// When epochs patch (nearest rule, `rebuild_growth > 1`), one bit per branch (64 to a
    /// word): the branch's nearest sample is hidden by a wall (its candidate is a farther
    /// visible sample, or it has none). What patching needs to tell such branches from the ones
    /// dead by collision; empty otherwise.
    pub hidden: Vec<u64>,
}

/// Where a cell probe lies: free (its motions are computed), outside the free states (the
/// input is dead: the sample's cell reaches an obstacle or the workspace's edge), or in the
/// goal (arrived).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ProbeKind {
    Free,
    Blocked,
    InGoal,
}

/// One node's rows, built in parallel and appended in order.
#[derive(Default)]
struct NodeRows {
    lens: Vec<u32>,
    candidates: Vec<u32>,
    hits: Vec<f64>,
    weights: Vec<f64>,
    margins: Vec<f32>,
    /// Branches (within the node) whose nearest sample is hidden.
    hidden: Vec<u32>,
}

/// Everything the successor rule needs in one epoch.
pub struct EpochContext<'a> {
    /// The problem.
    pub problem: &'a Problem,
    /// The settings (the scheme and its rules).
    pub settings: &'a PlannerSettings,
    /// The epoch's parameters.
    pub params: &'a EpochParams,
    /// Motion over each step level (`h · 2^k`).
    pub steppers: &'a [Stepper],
    /// The sample set.
    pub samples: SampleSet<'a>,
    /// Inputs, row-major `|U| × control_dim`.
    pub inputs: &'a [f64],
}

impl EpochContext<'_> {
    /// Number of branch inputs: every control of `U_n` at every step level.
    pub fn input_count(&self) -> usize {
        self.controls() * self.steppers.len()
    }

    /// Number of controls in `U_n`.
    pub fn controls(&self) -> usize {
        self.inputs.len() / self.problem.dynamics.control_dim()
    }

    /// The step level of branch input `u` (levels outermost).
    pub fn level_of(&self, u: usize) -> usize {
        u / self.controls()
    }

    /// The control of branch input `u`.
    pub fn control(&self, u: usize) -> &[f64] {
        let m = self.problem.dynamics.control_dim();
        let c = u % self.controls();
        &self.inputs[c * m..(c + 1) * m]
    }

    /// The motion of branch input `u` over its step.
    pub fn stepper_of(&self, u: usize) -> &Stepper {
        &self.steppers[self.level_of(u)]
    }

    /// The cost of branch input `u`'s step: `κ · 2^level`.
    pub fn kappa_of(&self, u: usize) -> f64 {
        self.params.level_kappa(self.level_of(u))
    }

    /// All branch outcomes from `x`: calls `f(u, d, outcome, candidates, weights, hidden)` for
    /// every input and disturbance extreme point, inputs outermost (`hidden`: see
    /// [`Scratch::hidden`]).
    pub fn for_each_branch(
        &self,
        x: &[f64],
        scratch: &mut Scratch,
        disturbances: &mut Vec<f64>,
        mut f: impl FnMut(usize, usize, Outcome, &[u32], &[f64], bool),
    ) {
        let p = self.problem.dynamics.disturbance_dim();
        self.problem.disturbance.extreme_points(&x[..self.problem.position_dim()], p, disturbances);
        let free_radius = self.problem.world.clearance(&x[..self.problem.position_dim()]);
        for u in 0..self.input_count() {
            self.input_branches(x, u, free_radius, scratch, disturbances, |d, o, c, w, h, _| {
                f(u, d, o, c, w, h);
                true
            });
        }
    }

    /// The branch outcomes of input `u` from `x` (position clearance `free_radius`) under the
    /// disturbances `disturbances` (`p` values each): calls `f(d, outcome, candidates, weights,
    /// hidden, end)` for each, in order, until it returns false (`end`: the wrapped end state,
    /// for [`Outcome::Candidates`]). Every branch is dead if the motions' swept hull is not free.
    pub fn input_branches(
        &self,
        x: &[f64],
        u: usize,
        free_radius: f64,
        scratch: &mut Scratch,
        disturbances: &[f64],
        mut f: impl FnMut(usize, Outcome, &[u32], &[f64], bool, &[f64]) -> bool,
    ) {
        let p = self.problem.dynamics.disturbance_dim();
        let nd = disturbances.len() / p.max(1);
        let n = self.problem.state_dim();
        let stepper = self.stepper_of(u);
        let pieces = stepper.substeps;
        let pad = self.problem.path_pad(stepper.h / pieces as f64);
        let len = pieces * n;
        let input = self.control(u);
        let mut paths = std::mem::take(&mut scratch.paths);
        paths.clear();
        stepper.step_all(x, input, &disturbances[..nd * p], p, &mut paths);
        let goal_cut = self.settings.scheme.exact_hitting();
        if nd > 1 && !swept_free(self.problem, x, &paths, nd, pieces, free_radius, pad, goal_cut, scratch) {
            for d in 0..nd {
                if !f(d, Outcome::Dead, &[], &[], false, &[]) {
                    break;
                }
            }
        } else {
            for d in 0..nd {
                let path = &paths[d * len..(d + 1) * len];
                let o = branch(self.problem, self.settings, self.params, stepper, &self.samples, x, path, free_radius, scratch);
                if !f(d, o, &scratch.candidates, &scratch.weights, scratch.hidden, &scratch.end) {
                    break;
                }
            }
        }
        scratch.paths = paths;
    }

    /// Probe points of a sample's cell ([`PlannerSettings::cell_radius`]).
    pub fn cell_probes(&self) -> usize {
        self.settings.cell_probes(self.problem.state_dim())
    }

    /// Writes probe `k` of the cell of `x` to `out`: `x` moved by the cell radius (in the state
    /// metric) along axis `k / 2`, down for even `k`, up for odd, and wrapped.
    pub fn probe_point(&self, x: &[f64], k: usize, out: &mut Vec<f64>) {
        let r = self.settings.cell_radius.unwrap_or(0.0) * self.params.dispersion;
        let axis = k / 2;
        let sign = if k % 2 == 0 { -1.0 } else { 1.0 };
        out.clear();
        out.extend_from_slice(x);
        out[axis] += sign * r / self.problem.metric[axis];
        // The cell holds no states beyond the state box's bounds (a speed limit, the
        // workspace's edge): the probe stays inside.
        if self.problem.periodic[axis].is_none() {
            out[axis] = out[axis].clamp(self.problem.lower[axis], self.problem.upper[axis]);
        }
        self.problem.wrap(out);
    }

    /// The branches of a sample's row, inputs outermost: for each input its branches from the
    /// sample, as [`EpochContext::for_each_branch`] gives them, then from each cell probe
    /// (branch index `k · nd + d` for the motion from point `k` under disturbance `d`, point 0
    /// the sample). A probe outside the free states makes its branches dead; a probe in the
    /// goal makes them goal hits at no cost.
    ///
    /// With `probed`, only the inputs it marks are computed, the others' branches are dead.
    pub fn for_each_probed_branch(
        &self,
        x: &[f64],
        probed: Option<&[bool]>,
        scratch: &mut Scratch,
        disturbances: &mut Vec<f64>,
        mut f: impl FnMut(usize, usize, Outcome, &[u32], &[f64], bool),
    ) {
        let probes = self.cell_probes();
        if probes == 0 {
            return self.for_each_branch(x, scratch, disturbances, f);
        }
        let p = self.problem.dynamics.disturbance_dim();
        let pd = self.problem.position_dim();
        let nd = self.problem.disturbance.count(p);
        let mut points = std::mem::take(&mut scratch.probes);
        points.clear();
        points.extend_from_slice(x);
        let mut y = Vec::with_capacity(x.len());
        for k in 0..probes {
            self.probe_point(x, k, &mut y);
            points.extend_from_slice(&y);
        }
        let n = x.len();
        let kinds: Vec<ProbeKind> = points
            .chunks_exact(n)
            .enumerate()
            .map(|(k, y)| match k {
                0 => ProbeKind::Free,
                _ if !self.problem.is_free(y) => ProbeKind::Blocked,
                _ if self.settings.is_goal_state(self.problem, y, self.params.goal_dilation) => ProbeKind::InGoal,
                _ => ProbeKind::Free,
            })
            .collect();
        let mut extremes = std::mem::take(&mut scratch.probe_extremes);
        extremes.clear();
        let mut radii = Vec::with_capacity(probes + 1);
        for y in points.chunks_exact(n) {
            self.problem.disturbance.extreme_points(&y[..pd], p, disturbances);
            extremes.extend_from_slice(disturbances);
            radii.push(self.problem.world.clearance(&y[..pd]));
        }
        let per = nd * p;
        for u in 0..self.input_count() {
            // Once a branch of the input is dead the input is worth ∞ whatever its other
            // branches lead to: the probes left are not computed (their branches are dead).
            let mut dead = probed.is_some_and(|m| !m[u]);
            for (k, y) in points.chunks_exact(n).enumerate() {
                match kinds[k] {
                    _ if dead => {
                        for d in 0..nd {
                            f(u, k * nd + d, Outcome::Dead, &[], &[], false);
                        }
                    }
                    ProbeKind::Blocked | ProbeKind::InGoal => {
                        let o = if kinds[k] == ProbeKind::Blocked { Outcome::Dead } else { Outcome::Hit(0.0) };
                        dead = kinds[k] == ProbeKind::Blocked;
                        for d in 0..nd {
                            f(u, k * nd + d, o, &[], &[], false);
                        }
                    }
                    ProbeKind::Free => {
                        let mut emitted = 0;
                        self.input_branches(y, u, radii[k], scratch, &extremes[k * per..(k + 1) * per], |d, o, c, w, h, _| {
                            dead |= o == Outcome::Dead;
                            f(u, k * nd + d, o, c, w, h);
                            emitted = d + 1;
                            !dead
                        });
                        for d in emitted..nd {
                            f(u, k * nd + d, Outcome::Dead, &[], &[], false);
                        }
                    }
                }
            }
        }
        scratch.probes = points;
        scratch.probe_extremes = extremes;
    }

    /// The rows of a probed node (see [`Graph::with_probes`]): per input and disturbance, the
    /// motions from the sample and its probes merged into one branch of segments.
    fn merged_rows(&self, x: &[f64], probed: &[bool], scratch: &mut Scratch, dist: &mut Vec<f64>, rows: &mut NodeRows) {
        let nd = self.problem.disturbance.count(self.problem.dynamics.disturbance_dim());
        let seg = self.settings.guard().max(1);
        let nu = self.input_count();
        // Per branch: dead, latest hit, and its segments (appended in the order of the probes).
        let mut dead = vec![false; nu * nd];
        let mut hit = vec![f64::NEG_INFINITY; nu * nd];
        let mut segments: Vec<Vec<u32>> = vec![Vec::new(); nu * nd];
        self.for_each_probed_branch(x, Some(probed), scratch, dist, |u, b, o, cands, _, _| {
            let at = u * nd + b % nd;
            match o {
                Outcome::Dead => dead[at] = true,
                Outcome::Hit(c) => hit[at] = hit[at].max(c),
                Outcome::Candidates => {
                    let list = &mut segments[at];
                    list.extend(cands.iter().take(seg).copied());
                    list.extend(std::iter::repeat_n(cands[0], seg.saturating_sub(cands.len())));
                }
            }
        });
        for at in 0..nu * nd {
            let before = rows.candidates.len();
            if !dead[at] {
                if !segments[at].is_empty() {
                    rows.candidates.extend_from_slice(&segments[at]);
                } else if hit[at].is_finite() {
                    rows.candidates.push(HIT | rows.hits.len() as u32);
                    rows.hits.push(hit[at]);
                }
            }
            rows.lens.push((rows.candidates.len() - before) as u32);
        }
    }

    fn node_rows(
        &self,
        x: &[f64],
        groups: usize,
        per_group: usize,
        disturbance_first: bool,
        probed: Option<&[bool]>,
        scratch: &mut Scratch,
        dist: &mut Vec<f64>,
    ) -> NodeRows {
        let branches = groups * per_group;
        let interpolating = self.settings.scheme.interpolates();
        let steered = self.settings.steers();
        let mut rows = NodeRows { lens: Vec::with_capacity(branches), ..Default::default() };
        let track_hidden = self.settings.patches();
        if !disturbance_first {
            // One branch per (u, d), visited in branch order: append directly.
            let mut visit = |_, _, o, cands: &[u32], w: &[f64], hidden| {
                let before = rows.candidates.len();
                if hidden && track_hidden {
                    rows.hidden.push(rows.lens.len() as u32);
                }
                match o {
                    Outcome::Dead => {}
                    Outcome::Hit(c) => {
                        rows.candidates.push(HIT | rows.hits.len() as u32);
                        rows.hits.push(c);
                        if interpolating {
                            rows.weights.push(0.0);
                        }
                        if steered {
                            rows.margins.push(0.0);
                        }
                    }
                    Outcome::Candidates => {
                        rows.candidates.extend_from_slice(cands);
                        if interpolating {
                            rows.weights.extend_from_slice(w);
                        }
                        if steered {
                            rows.margins.extend(w.iter().map(|&m| margin_f32(m)));
                        }
                    }
                }
                rows.lens.push((rows.candidates.len() - before) as u32);
            };
            match probed {
                Some(mask) => self.merged_rows(x, mask, scratch, dist, &mut rows),
                None => self.for_each_branch(x, scratch, dist, &mut visit),
            }
            return rows;
        }
        // The paper's order: one branch per d, the union over inputs of their candidates.
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); branches];
        let mut hit_cost: Vec<f64> = vec![f64::INFINITY; branches];
        self.for_each_branch(x, scratch, dist, |_, d, o, cands, _, _| match o {
            Outcome::Dead => {}
            Outcome::Hit(c) => hit_cost[d] = hit_cost[d].min(c),
            Outcome::Candidates => lists[d].extend_from_slice(cands),
        });
        for (b, list) in lists.iter_mut().enumerate() {
            list.sort_unstable();
            list.dedup();
            let before = rows.candidates.len();
            if hit_cost[b].is_finite() {
                rows.candidates.push(HIT | rows.hits.len() as u32);
                rows.hits.push(hit_cost[b]);
            }
            rows.candidates.extend_from_slice(list);
            rows.lens.push((rows.candidates.len() - before) as u32);
        }
        rows
    }
}

impl Graph {
    /// An empty graph for `n` nodes of the given shape.
    pub fn new(ctx: &EpochContext, goal: Vec<bool>) -> Self {
        let nd = ctx.problem.disturbance.count(ctx.problem.dynamics.disturbance_dim());
        let disturbance_first = ctx.settings.scheme.disturbance_first();
        let (groups, per_group) = if disturbance_first { (nd, 1) } else { (ctx.input_count(), nd) };
        Graph {
            groups,
            per_group,
            disturbance_first,
            kappa: ctx.params.kappa,
            controls: if disturbance_first { groups } else { ctx.controls() },
            goal,
            offsets: vec![0],
            candidates: Vec::new(),
            hits: Vec::new(),
            interpolating: ctx.settings.scheme.interpolates(),
            guarded: ctx.settings.guarded(),
            veto_nearest: ctx.settings.vetoes_by_nearest(),
            basin: Vec::new(),
            weights: Vec::new(),
            steered: ctx.settings.steers(),
            margins: Vec::new(),
            hidden: Vec::new(),
            probed: Vec::new(),
            segment: 0,
        }
    }

    /// The graph of the second pass of cell probes: the same nodes, each input's row holding
    /// its branches from the cell probes too, built only for the inputs `probed`
    /// ([`Graph::inputs_to_probe`] of the first pass).
    ///
    /// Each branch merges the motions under one disturbance from the sample and its probes
    /// ([`Graph::segment`]), so the graph has as many branches as the first pass's: a branch
    /// is dead if any of its motions is, a goal hit (at the latest of their times) if all of
    /// them hit, and otherwise the max over the segments of the others (a hit costs at most
    /// `κ`, below any sampled successor's `κ + T`). The max needs the guarded rule's reading,
    /// even with one guard.
    fn with_probes(ctx: &EpochContext, goal: Vec<bool>, probed: Vec<bool>) -> Self {
        let mut g = Graph::new(ctx, goal);
        g.probed = probed;
        g.segment = ctx.settings.guard().max(1);
        g.guarded = true;
        g
    }

    /// After the first pass solved this graph to `t`: the second pass's graph of cell probes
    /// (rows not built yet), or `None` without probes or after the second pass. The one step
    /// from the first pass to the second, for epochs and for [`super::Planner::graph`].
    pub fn probe_pass(&self, ctx: &EpochContext, t: &[f64]) -> Option<Graph> {
        (ctx.cell_probes() > 0 && self.probed.is_empty()).then(|| Graph::with_probes(ctx, self.goal.clone(), self.inputs_to_probe(t)))
    }

    /// The inputs worth probing after the first pass solved this graph to `t`: those whose row
    /// is finite (a sample outside the first pass's capture basin has none). Probes only add
    /// branches to a row, so under the same values a row worth ∞ stays so; the second pass's
    /// values can differ (with the nearest guard's veto a guard that leaves the smaller basin
    /// leaves the max too), so an input skipped here is dead where a full build might find
    /// it finite: conservative, never the other way.
    fn inputs_to_probe(&self, t: &[f64]) -> Vec<bool> {
        (0..self.len() * self.groups)
            .into_par_iter()
            .map(|k| {
                let i = k / self.groups;
                if self.goal[i] || !t[i].is_finite() {
                    return false;
                }
                let base = k * self.per_group;
                (base..base + self.per_group).all(|b| self.branch_value(b, t).is_finite())
            })
            .collect()
    }

    /// Nodes whose rows are built.
    pub fn built(&self) -> usize {
        (self.offsets.len() - 1) / (self.groups * self.per_group)
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.goal.len()
    }

    /// Whether the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.goal.is_empty()
    }

    /// Branches per node.
    pub fn branches_per_node(&self) -> usize {
        self.groups * self.per_group
    }

    /// Builds the rows of the next `count` nodes (in parallel, appended in order).
    ///
    /// # Errors
    /// More candidates than 32-bit offsets can address.
    pub fn build_more(&mut self, ctx: &EpochContext, count: usize) -> Result<()> {
        let start = self.built();
        let end = (start + count).min(self.len());
        let n = ctx.problem.state_dim();
        let (groups, per_group, df) = (self.groups, self.per_group, self.disturbance_first);
        let goal = &self.goal;
        let probed = &self.probed;
        let rows: Vec<NodeRows> = (start..end)
            .into_par_iter()
            .map_init(
                || (Scratch::default(), Vec::new()),
                |(scratch, dist), i| {
                    if goal[i] || (!probed.is_empty() && !probed[i * groups..(i + 1) * groups].contains(&true)) {
                        NodeRows { lens: vec![0; groups * per_group], ..Default::default() }
                    } else {
                        let mask = if probed.is_empty() { None } else { Some(&probed[i * groups..(i + 1) * groups]) };
                        ctx.node_rows(&ctx.samples.states[i * n..(i + 1) * n], groups, per_group, df, mask, scratch, dist)
                    }
                },
            )
            .collect();
        let track_hidden = ctx.settings.patches();
        for r in rows {
            let base = self.hits.len() as u32;
            let first = self.offsets.len() - 1;
            if track_hidden {
                self.hidden.resize((first + r.lens.len()).div_ceil(64), 0);
                for &b in &r.hidden {
                    set_bit(&mut self.hidden, first + b as usize, true);
                }
            }
            for &len in &r.lens {
                let last = *self.offsets.last().expect("offsets start with 0") as u64;
                let next = last + len as u64;
                if next >= HIT as u64 {
                    return Err(Error::ResourceLimit("the successor graph has more than 2^31 entries: use fewer samples or inputs".into()));
                }
                self.offsets.push(next as u32);
            }
            self.candidates.extend(r.candidates.iter().map(|&c| if c & HIT != 0 { HIT | ((c & !HIT) + base) } else { c }));
            self.hits.extend_from_slice(&r.hits);
            self.weights.extend_from_slice(&r.weights);
            self.margins.extend_from_slice(&r.margins);
        }
        Ok(())
    }

    /// Value of branch `b` under the values `t`.
    #[inline]
    pub fn branch_value(&self, b: usize, t: &[f64]) -> f64 {
        let (s, e) = (self.offsets[b] as usize, self.offsets[b + 1] as usize);
        if self.interpolating {
            return self.stencil_value(s, e, t);
        }
        if self.steered {
            let margins = self.margins[s..e].iter().map(|&m| m as f64);
            return steered_value(self.kappa, &self.candidates[s..e], margins, &self.hits, t);
        }
        let kappa = self.kappa_of(b);
        if self.guarded {
            return match self.candidates[s..e].first() {
                None => f64::INFINITY,
                // A branch is one motion: a hit, or sampled candidates only.
                Some(&c) if c & HIT != 0 => self.hits[(c & !HIT) as usize],
                Some(_) if self.veto_nearest => vetoed_value(kappa, &self.candidates[s..e], t, &self.basin, self.segment),
                Some(_) => guarded_value(kappa, self.candidates[s..e].iter().map(|&y| t[y as usize])),
            };
        }
        let mut best_t = f64::INFINITY;
        let mut best_hit = f64::INFINITY;
        for &c in &self.candidates[s..e] {
            if c & HIT != 0 {
                best_hit = best_hit.min(self.hits[(c & !HIT) as usize]);
            } else {
                best_t = best_t.min(t[c as usize]);
            }
        }
        best_hit.min(kappa + best_t)
    }

    /// The step cost of branch `b`: `κ · 2^level` of its group's step level (`κ` with one
    /// level, and in the paper's order, which has one).
    #[inline]
    pub fn kappa_of(&self, b: usize) -> f64 {
        if self.controls >= self.groups {
            return self.kappa;
        }
        let level = (b / self.per_group) % self.groups / self.controls;
        self.kappa * (1u32 << level) as f64
    }

    /// Whether Knuth's pass gives only an upper bound (the max over a stencil's vertices),
    /// from which sweeps descend to the fixed point.
    pub fn needs_descent(&self) -> bool {
        self.interpolating
    }

    /// Whether a branch resolves on its last settled candidate (a max, as the guarded rule and
    /// Knuth's upper bound of a stencil) rather than on its first (a min).
    pub fn resolves_on_last(&self) -> bool {
        self.interpolating || self.guarded
    }

    /// `κ + Σ w T(y)` over candidates `s..e` (a lone hit is its cost; ∞ if a vertex is ∞).
    #[inline]
    fn stencil_value(&self, s: usize, e: usize, t: &[f64]) -> f64 {
        if s == e {
            return f64::INFINITY;
        }
        let c = self.candidates[s];
        if c & HIT != 0 {
            return self.hits[(c & !HIT) as usize];
        }
        let mut v = self.kappa;
        for k in s..e {
            v += self.weights[k] * t[self.candidates[k] as usize];
        }
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    }

    /// The Bellman operator at node `i` under the values `t`.
    pub fn node_value(&self, i: usize, t: &[f64]) -> f64 {
        self.combine(i, |b| self.branch_value(b, t))
    }

    /// Node `i`'s value after a decrease of branch values in group `g` only, given its value
    /// `before` (branch values only decrease during Knuth's pass). For the controller's order
    /// (min over groups) that is `min(before, group g)`; otherwise the whole node is combined.
    #[inline]
    pub fn combine_group_change(&self, i: usize, g: usize, branch_value: &[f64], before: f64) -> f64 {
        if self.disturbance_first || self.goal[i] {
            return self.combine(i, |b| branch_value[b]);
        }
        let base = (i * self.groups + g) * self.per_group;
        let group = branch_value[base..base + self.per_group].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        before.min(group)
    }

    /// Combines node `i`'s branch values (given by `value`) with the game's operators.
    #[inline]
    pub fn combine(&self, i: usize, value: impl Fn(usize) -> f64) -> f64 {
        if self.goal[i] {
            return 0.0;
        }
        let base = i * self.groups * self.per_group;
        if self.disturbance_first {
            // max over groups (d) of min over branches.
            let mut outer = f64::NEG_INFINITY;
            for g in 0..self.groups {
                let mut mid = f64::INFINITY;
                for j in 0..self.per_group {
                    mid = mid.min(value(base + g * self.per_group + j));
                }
                outer = outer.max(mid);
                if outer == f64::INFINITY {
                    break;
                }
            }
            outer
        } else {
            // min over groups (u) of max over branches (d).
            let mut outer = f64::INFINITY;
            for g in 0..self.groups {
                let mut mid = f64::NEG_INFINITY;
                for j in 0..self.per_group {
                    mid = mid.max(value(base + g * self.per_group + j));
                    if mid >= outer {
                        break;
                    }
                }
                outer = outer.min(mid);
            }
            outer
        }
    }

    /// Bytes held by the graph.
    pub fn memory_bytes(&self) -> usize {
        self.offsets.capacity() * 4
            + self.candidates.capacity() * 4
            + self.hits.capacity() * 8
            + self.weights.capacity() * 8
            + self.margins.capacity() * 4
            + self.goal.capacity()
            + self.hidden.capacity() * 8
    }

    /// Bytes of the graph's contents (its vectors' lengths; [`Graph::memory_bytes`] counts
    /// their capacities).
    pub fn len_bytes(&self) -> usize {
        self.offsets.len() * 4
            + self.candidates.len() * 4
            + self.hits.len() * 8
            + self.weights.len() * 8
            + self.margins.len() * 4
            + self.goal.len()
            + self.hidden.len() * 8
    }

    /// Releases spare capacity (a kept graph then holds [`Graph::len_bytes`]).
    pub fn shrink_to_fit(&mut self) {
        self.offsets.shrink_to_fit();
        self.candidates.shrink_to_fit();
        self.hits.shrink_to_fit();
        self.weights.shrink_to_fit();
        self.margins.shrink_to_fit();
        self.goal.shrink_to_fit();
        self.hidden.shrink_to_fit();
    }

    /// Whether branch `b`'s nearest sample is hidden (see [`Graph::hidden`]).
    #[inline]
    pub fn is_hidden(&self, b: usize) -> bool {
        self.hidden.get(b / 64).is_some_and(|w| w >> (b % 64) & 1 == 1)
    }
}

/// The guarded nearest rule: `κ` plus the largest of the guard values (∞ if any is ∞). The
/// largest, not the nearest's: beyond 2-D the samples are sparse, and the nearest sample of a
/// successor is often a faster state a little off it, so the min over inputs seeks such errors;
/// the max is an upper bound of the values around the end state, and a min-max rule that
/// Knuth's pass solves exactly.
#[inline]
pub fn guarded_value(kappa: f64, guards: impl Iterator<Item = f64>) -> f64 {
    kappa + guards.fold(f64::NEG_INFINITY, f64::max)
}

/// A branch with steering margins: its goal-hit cost, or `κ` plus the larger of the first
/// candidate's time (the nearest steerable sample's: the plain nearest rule) and the least of
/// `T(y) + m` over the candidates. The margins only raise the nearest rule's value, never lower
/// it: a candidate behind the nearest lends its time only by the steering argument, which
/// assumes the input it uses is also free from the successor, and near obstacles it is not
/// (`benches/steering_claims.py`: certified starts flown at 13.8 times their claim when the
/// least alone was taken). A function of the candidates that Knuth's pass solves: ∞ until the
/// first candidate settles, then falling as the others do, each at least `κ` above it. Its
/// capture basin is the nearest rule's. Graph and queries share it, with the margins as the
/// graph stores them.
#[inline]
pub fn steered_value(kappa: f64, candidates: &[u32], margins: impl Iterator<Item = f64>, hits: &[f64], t: &[f64]) -> f64 {
    let floor = match candidates.first() {
        None => return f64::INFINITY,
        Some(&c) if c & HIT == 0 => kappa + t[c as usize],
        Some(_) => f64::NEG_INFINITY,
    };
    let mut best = f64::INFINITY;
    for (&c, m) in candidates.iter().zip(margins) {
        best = best.min(if c & HIT != 0 { hits[(c & !HIT) as usize] } else { kappa + t[c as usize] + m });
    }
    floor.max(best)
}

/// A margin in single precision, rounded up: the values stay upper bounds.
#[inline]
pub fn margin_f32(m: f64) -> f32 {
    let r = m as f32;
    if (r as f64) < m && r.is_finite() {
        // The next larger float (margins are positive, so its bits are one more).
        f32::from_bits(r.to_bits() + 1)
    } else {
        r
    }
}

pub(crate) fn set_bit(words: &mut [u64], b: usize, on: bool) {
    if on {
        words[b / 64] |= 1 << (b % 64);
    } else {
        words[b / 64] &= !(1 << (b % 64));
    }
}

/// The guarded rule vetoed by the nearest guard alone: ∞ if the first guard (the nearest
/// visible sample) is outside the nearest rule's capture basin, else `κ` plus the largest value
/// of the guards inside it (∞ if one of them is: the max over them is a superior function, so
/// Knuth's pass solves it). With `segment > 0` the guards are segments of that many, each with
/// its own nearest first ([`Graph::segment`]): any of them outside the basin vetoes.
#[inline]
pub fn vetoed_value(kappa: f64, guards: &[u32], t: &[f64], basin: &[bool], segment: usize) -> f64 {
    let step = if segment == 0 { guards.len().max(1) } else { segment };
    if guards.is_empty() || guards.iter().step_by(step).any(|&first| !basin[first as usize]) {
        return f64::INFINITY;
    }
    kappa + guards.iter().filter(|&&y| basin[y as usize]).map(|&y| t[y as usize]).fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests {
    use super::{guarded_value, vetoed_value};

    #[test]
    fn only_the_nearest_guard_vetoes_and_guards_outside_the_basin_are_ignored() {
        let t = [0.5, 0.9, f64::INFINITY, 0.7];
        let basin = [true, true, false, true];
        assert_eq!(vetoed_value(0.1, &[0, 2, 3], &t, &basin, 0), 0.1 + 0.7);
        assert_eq!(vetoed_value(0.1, &[2, 0, 1], &t, &basin, 0), f64::INFINITY);
        // Segments of two (a probed branch): each segment's nearest vetoes, not the others.
        assert_eq!(vetoed_value(0.1, &[0, 2, 3, 1], &t, &basin, 2), 0.1 + 0.9);
        assert_eq!(vetoed_value(0.1, &[0, 3, 2, 1], &t, &basin, 2), f64::INFINITY);
        assert_eq!(vetoed_value(0.1, &[0, 3, 2, 1], &t, &basin, 0), 0.1 + 0.9);
        // A guard inside the basin whose value is unknown (∞) keeps the branch unresolved.
        let t = [0.5, f64::INFINITY, f64::INFINITY, 0.7];
        assert_eq!(vetoed_value(0.1, &[0, 1], &t, &basin, 0), f64::INFINITY);
    }

    #[test]
    fn guarded_value_is_kappa_plus_the_largest_guard() {
        assert_eq!(guarded_value(0.1, [0.5, 0.9, 0.7].into_iter()), 0.1 + 0.9);
        assert_eq!(guarded_value(0.1, [0.5, f64::INFINITY].into_iter()), f64::INFINITY);
    }
}
