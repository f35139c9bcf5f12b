//! Queries of the last completed solution: the one-step lookahead that gives the guaranteed
//! time to goal and the robust input at any state, in batches or one state at a time, and the
//! solution's successor graph.

use rayon::prelude::*;

use super::epoch::Solution;
use super::graph::{guarded_value, margin_f32, steered_value, vetoed_value, Graph};
use super::successor::{Outcome, Scratch};
use super::Planner;
use crate::error::{ensure_len, Error, Result};
use crate::world::check_points;

/// Working memory of single-state queries ([`Planner::certified_input`]), kept by a caller
/// that queries often (a closed loop) so that each query allocates nothing but its result.
#[derive(Default)]
pub struct QueryScratch {
    scratch: Scratch,
    dist: Vec<f64>,
    state: Vec<f64>,
    rank: Ranking,
    /// Disturbances whose end states are checked.
    check: Vec<f64>,
    /// End states to check.
    ends: Vec<f64>,
}

/// The robust input at a state ([`Planner::certified_input`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Certified {
    /// The guaranteed time to goal (∞ where no input is certified).
    pub value: f64,
    /// The input.
    pub input: Vec<f64>,
    /// How long the input is certified for: the step of its level.
    pub step: f64,
}

/// The inputs in the order of the robust key, and each input's worst branch value.
#[derive(Default)]
struct Ranking {
    order: Vec<usize>,
    worst: Vec<f64>,
    key: Vec<(f64, usize, f64, f64)>,
}

/// Ranks the inputs of the branch values `q` (`nu × nd`): min over u of the max over d; ties
/// by fewer unreachable branches, the mean over d of the finite ones, then the value under the
/// centre disturbance (the last extreme point), then the index.
fn ranked_inputs(q: &[f64], nd: usize, rank: &mut Ranking) {
    let nu = q.len() / nd;
    rank.key.clear();
    rank.worst.clear();
    for row in q.chunks_exact(nd) {
        let worst = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let infinite = row.iter().filter(|v| !v.is_finite()).count();
        let finite = nd - infinite;
        let mean = if finite == 0 { f64::INFINITY } else { row.iter().filter(|v| v.is_finite()).sum::<f64>() / finite as f64 };
        rank.key.push((worst, infinite, mean, row[nd - 1]));
        rank.worst.push(worst);
    }
    rank.order.clear();
    rank.order.extend(0..nu);
    let key = &rank.key;
    rank.order.sort_by(|&a, &b| {
        let (ka, kb) = (key[a], key[b]);
        ka.0.total_cmp(&kb.0).then(ka.1.cmp(&kb.1)).then(ka.2.total_cmp(&kb.2)).then(ka.3.total_cmp(&kb.3)).then(a.cmp(&b))
    });
}

/// Appends to the extreme points `points` (`p` values each, the centre last) the midpoints of
/// the set's edges: consecutive vertices of a polygon (`p = 2`), or the vertices of a box that
/// differ in one coordinate (the `2^p` corners in binary order).
fn with_edge_midpoints(points: &mut Vec<f64>, p: usize) {
    let vertices = points.len() / p.max(1) - 1;
    if p == 0 || vertices < 2 {
        return;
    }
    let mid = |a: usize, b: usize, points: &mut Vec<f64>| {
        for i in 0..p {
            let v = 0.5 * (points[a * p + i] + points[b * p + i]);
            points.push(v);
        }
    };
    if p == 2 {
        for j in 0..vertices {
            mid(j, (j + 1) % vertices, points);
        }
    } else if vertices == 1 << p {
        for c in 0..vertices {
            for bit in 0..p {
                if c & (1 << bit) == 0 {
                    mid(c, c | (1 << bit), points);
                }
            }
        }
    }
}

/// How one branch `(u, d)` of the lookahead at a state ends, for diagnostics
/// ([`Planner::branch_fates`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BranchFate {
    /// The motion collides or leaves the state box (or the input's swept hull is not free).
    Dead,
    /// The motion ends free but where the robot cannot stop before a barrier (the stopping rule).
    CannotStop,
    /// The motion enters the goal.
    Hit,
    /// The successor's sampled value is finite.
    Certified,
    /// The successor's samples are outside the capture basin (its value is ∞).
    Outside,
}

impl Planner {
    /// The fate of every branch of the one-step lookahead at `x` (`inputs × disturbance
    /// points`, inputs outermost, the points as [`crate::sets::DisturbanceSet::extreme_points`]
    /// gives them): why a state is not certified. For diagnostics.
    ///
    /// # Errors
    /// `x` of the wrong length; no solution yet.
    pub fn branch_fates(&self, x: &[f64]) -> Result<Vec<BranchFate>> {
        ensure_len("state", x, self.problem.state_dim())?;
        let sol = self.solution()?;
        let ctx = sol.epoch.context(&self.problem, &self.settings, &self.store);
        let (mut scratch, mut dist) = (Scratch::default(), Vec::new());
        let mut fates = Vec::new();
        let mut dead = Vec::new();
        ctx.for_each_branch(x, &mut scratch, &mut dist, |u, d, o, cands, weights, _| {
            fates.push(match o {
                Outcome::Hit(_) => BranchFate::Hit,
                Outcome::Candidates if self.branch_value(ctx.kappa_of(u), sol, o, cands, weights).is_finite() => BranchFate::Certified,
                Outcome::Candidates => BranchFate::Outside,
                Outcome::Dead => {
                    dead.push((fates.len(), u, d));
                    BranchFate::Dead
                }
            });
        });
        // A dead branch is the stopping rule's if its motion itself ends free (`dist` now holds
        // the disturbance points the branches used).
        let (n, pd) = (self.problem.state_dim(), self.problem.position_dim());
        let p = self.problem.dynamics.disturbance_dim();
        let mut path = Vec::new();
        for (at, u, d) in dead {
            path.clear();
            ctx.stepper_of(u).step(x, ctx.control(u), &dist[d * p..(d + 1) * p], &mut path);
            let end = &path[path.len() - n..];
            if self.problem.is_free(end) && self.problem.cannot_stop_clear_by(end, self.problem.world.clearance(&end[..pd])) {
                fates[at] = BranchFate::CannotStop;
            }
        }
        Ok(fates)
    }

    /// Why `x` is not certified (`None` if it is), in one sentence: not a free state, no input
    /// whose every branch stays free and ends certified (and what the inputs' branches hit), or
    /// inputs the lookahead certifies but the check one step further refuses.
    ///
    /// # Errors
    /// `x` of the wrong length; no solution yet.
    pub fn why_uncertified(&self, x: &[f64]) -> Result<Option<String>> {
        ensure_len("state", x, self.problem.state_dim())?;
        let mut state = x.to_vec();
        self.problem.wrap(&mut state);
        if self.time_to_goal(&state)?[0].is_finite() {
            return Ok(None);
        }
        if !self.problem.is_free(&state) {
            return Ok(Some("the state is not free: in an obstacle or outside the state box".into()));
        }
        let fates = self.branch_fates(&state)?;
        let sol = self.solution()?;
        let ctx = sol.epoch.context(&self.problem, &self.settings, &self.store);
        let nu = ctx.input_count();
        let inputs = match sol.epoch.params.levels {
            1 => format!("{nu} inputs"),
            levels => format!("{nu} inputs ({} held for each of {levels} step lengths)", ctx.controls()),
        };
        let rows = fates.chunks(fates.len() / nu.max(1));
        let count = |f: BranchFate| rows.clone().filter(|r| r.contains(&f)).count();
        if self.bellman_values(&state)?[0].is_finite() {
            return Ok(Some(
                "the one-step lookahead certifies an input, but the check one step further refuses every such input: an end state of each (under an extreme point or edge midpoint of the disturbance set) certifies no input of its own (the state is at the capture basin's edge; more samples move the edge)"
                    .to_string(),
            ));
        }
        Ok(Some(format!(
            "no input is certified: of {inputs}, {} have a motion that collides or leaves the state box, {} end where the robot cannot stop or turn away before a barrier, and {} lead to states outside the capture basin (an input can count several times)",
            count(BranchFate::Dead),
            count(BranchFate::CannotStop),
            count(BranchFate::Outside)
        )))
    }

    fn solution(&self) -> Result<&Solution> {
        self.solution.as_deref().ok_or(Error::NotSolved)
    }

    /// One-step lookahead at `x`: the value and the index of the robust input; the inputs in
    /// the order of the robust key ([`ranked_inputs`]) and each input's worst branch value are
    /// written to `rank`.
    ///
    /// With `cells`, the lookahead of a sample's row in the graph: each input's branches from
    /// the cell probes too ([`EpochContext::for_each_probed_branch`]).
    fn lookahead(
        &self,
        sol: &Solution,
        x: &[f64],
        scratch: &mut Scratch,
        dist: &mut Vec<f64>,
        rank: &mut Ranking,
        cells: bool,
    ) -> (f64, usize) {
        let ctx = sol.epoch.context(&self.problem, &self.settings, &self.store);
        let nu = ctx.input_count();
        let nd = self.problem.disturbance.count(self.problem.dynamics.disturbance_dim()) * if cells { 1 + ctx.cell_probes() } else { 1 };
        let mut q = vec![f64::INFINITY; nu * nd];
        let value = |u: usize, d: usize, o, cands: &[u32], weights: &[f64], _| {
            q[u * nd + d] = self.branch_value(ctx.kappa_of(u), sol, o, cands, weights)
        };
        if cells {
            ctx.for_each_probed_branch(x, None, scratch, dist, value);
        } else {
            ctx.for_each_branch(x, scratch, dist, value);
        }
        ranked_inputs(&q, nd, rank);
        let best = rank.order[0];
        let value = if !self.problem.is_free(x) {
            f64::INFINITY
        } else if self.settings.is_goal_state(&self.problem, x, sol.epoch.params.goal_dilation) {
            0.0
        } else if self.settings.scheme.disturbance_first() {
            (0..nd).map(|d| (0..nu).map(|u| q[u * nd + d]).fold(f64::INFINITY, f64::min)).fold(f64::NEG_INFINITY, f64::max)
        } else {
            rank.worst[best]
        };
        (value, best)
    }

    /// The lookahead at `x` checked one step further: the robust input is the first in the
    /// key's order whose every end state (under the set's extreme points and the midpoints of
    /// its edges) that does not reach the goal has a finite lookahead of its own; the value is
    /// that input's, ∞ if none has (the unchecked best input is then returned).
    ///
    /// Why: a sample's value stands for the states whose guard it is, but a state a sample
    /// spacing away can lose what its guards have (an obstacle's corner on the other side, the
    /// workspace's edge nearer): measured on the 3-D unicycle at 32 000 samples, for 0.9 % of
    /// the certified states some end state of the robust input had no certified input at all,
    /// half of them only at an edge midpoint, where a constant field in an edge direction drove a
    /// run into an obstacle. The paper's order (`max_d min_u`) names no input to check.
    fn checked_lookahead(&self, sol: &Solution, x: &[f64], s: &mut QueryScratch) -> (f64, usize) {
        let QueryScratch { scratch, dist, rank, check, ends, .. } = s;
        let (value, best) = self.lookahead(sol, x, scratch, dist, rank, false);
        if !value.is_finite() || value == 0.0 || self.settings.scheme.disturbance_first() {
            return (value, best);
        }
        let ctx = sol.epoch.context(&self.problem, &self.settings, &self.store);
        let n = self.problem.state_dim();
        let pd = self.problem.position_dim();
        let p = self.problem.dynamics.disturbance_dim();
        self.problem.disturbance.extreme_points(&x[..pd], p, check);
        with_edge_midpoints(check, p);
        let free_radius = self.problem.world.clearance(&x[..pd]);
        for &u in &rank.order {
            let worst = rank.worst[u];
            if !worst.is_finite() {
                break;
            }
            ends.clear();
            let mut free = true;
            ctx.input_branches(x, u, free_radius, scratch, check, |_, o, _, _, _, end| {
                match o {
                    Outcome::Dead => free = false,
                    Outcome::Hit(_) => {}
                    Outcome::Candidates => ends.extend_from_slice(&end[..n]),
                }
                free
            });
            if free && ends.chunks_exact(n).all(|e| self.has_certified_input(sol, e, u, scratch, dist)) {
                return (worst, u);
            }
        }
        (f64::INFINITY, best)
    }

    /// Whether some input is certified at `e` (its lookahead is finite), trying `hint` first:
    /// the search stops at the first input whose every branch is finite.
    fn has_certified_input(&self, sol: &Solution, e: &[f64], hint: usize, scratch: &mut Scratch, dist: &mut Vec<f64>) -> bool {
        if !self.problem.is_free(e) {
            return false;
        }
        if self.settings.is_goal_state(&self.problem, e, sol.epoch.params.goal_dilation) {
            return true;
        }
        let ctx = sol.epoch.context(&self.problem, &self.settings, &self.store);
        let pd = self.problem.position_dim();
        let p = self.problem.dynamics.disturbance_dim();
        self.problem.disturbance.extreme_points(&e[..pd], p, dist);
        let free_radius = self.problem.world.clearance(&e[..pd]);
        let nu = ctx.input_count();
        (0..nu).map(|k| (hint + k) % nu).any(|u| {
            let mut finite = true;
            ctx.input_branches(e, u, free_radius, scratch, dist, |_, o, cands, weights, _, _| {
                finite = self.branch_value(ctx.kappa_of(u), sol, o, cands, weights).is_finite();
                finite
            });
            finite
        })
    }

    /// What one branch of step cost `kappa` is worth on the solution's values.
    fn branch_value(&self, kappa: f64, sol: &Solution, o: Outcome, cands: &[u32], weights: &[f64]) -> f64 {
        match o {
            Outcome::Dead => f64::INFINITY,
            Outcome::Hit(c) => c,
            // As the graph values the branch, its margins rounded as it stores them, so that the
            // lookahead at a sample is the graph's Bellman operator there.
            Outcome::Candidates if self.settings.steers() => {
                steered_value(kappa, cands, weights.iter().map(|&m| margin_f32(m) as f64), &[], &sol.values)
            }
            Outcome::Candidates if weights.is_empty() && self.settings.vetoes_by_nearest() => {
                vetoed_value(kappa, cands, &sol.values, &sol.basin, 0)
            }
            Outcome::Candidates if weights.is_empty() && self.settings.guarded() => {
                guarded_value(kappa, cands.iter().map(|&y| sol.values[y as usize]))
            }
            Outcome::Candidates if weights.is_empty() => {
                kappa + cands.iter().map(|&y| sol.values[y as usize]).fold(f64::INFINITY, f64::min)
            }
            Outcome::Candidates => kappa + cands.iter().zip(weights).map(|(&y, w)| w * sol.values[y as usize]).sum::<f64>(),
        }
    }

    fn batch<T: Send>(&self, states: &[f64], f: impl Fn(&Solution, &[f64], &mut QueryScratch) -> T + Sync) -> Result<Vec<T>> {
        let dim = self.problem.state_dim();
        check_points("states", states, dim)?;
        let sol = self.solution()?;
        Ok(states
            .par_chunks(dim)
            .map_init(
                || (QueryScratch::default(), vec![0.0; dim]),
                |(scratch, x), s| {
                    x.copy_from_slice(s);
                    self.problem.wrap(x);
                    f(sol, x, scratch)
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
        self.batch(states, |sol, x, s| self.checked_lookahead(sol, x, s).0)
    }

    /// The one-step lookahead on the solution's values at `states`, without the check one step
    /// further: the Bellman step of the sampled game, which the stored sample times satisfy (what
    /// loading a saved planner verifies). Not a certificate: for diagnostics (how much of the
    /// basin the check of [`Planner::time_to_goal`] refuses) and for that verification.
    ///
    /// # Errors
    /// As [`Planner::time_to_goal`].
    pub fn bellman_values(&self, states: &[f64]) -> Result<Vec<f64>> {
        self.batch(states, |sol, x, s| self.lookahead(sol, x, &mut s.scratch, &mut s.dist, &mut s.rank, false).0)
    }

    /// The Bellman step of the graph's rows at `states` (samples, or states treated as
    /// samples): [`Planner::bellman_values`] with each input's branches from the cell probes
    /// too ([`PlannerSettings::cell_radius`](super::params::PlannerSettings::cell_radius)), what
    /// the stored sample times satisfy.
    ///
    /// # Errors
    /// As [`Planner::time_to_goal`].
    pub fn sample_bellman_values(&self, states: &[f64]) -> Result<Vec<f64>> {
        self.batch(states, |sol, x, s| self.lookahead(sol, x, &mut s.scratch, &mut s.dist, &mut s.rank, true).0)
    }

    /// The robust feedback at `states`, row-major `m × control_dim`.
    ///
    /// # Errors
    /// As [`Planner::time_to_goal`].
    pub fn control(&self, states: &[f64]) -> Result<Vec<f64>> {
        let rows = self.batch(states, |sol, x, s| {
            let u = self.checked_lookahead(sol, x, s).1;
            sol.epoch.context(&self.problem, &self.settings, &self.store).control(u).to_vec()
        })?;
        Ok(rows.concat())
    }

    /// How long the robust feedback at `states` holds its input: the step of the chosen
    /// input's level ([`PlannerSettings::step_levels`](super::params::PlannerSettings::step_levels);
    /// the step `h` with one level).
    ///
    /// # Errors
    /// As [`Planner::time_to_goal`].
    pub fn control_steps(&self, states: &[f64]) -> Result<Vec<f64>> {
        self.batch(states, |sol, x, s| {
            let u = self.checked_lookahead(sol, x, s).1;
            let ctx = sol.epoch.context(&self.problem, &self.settings, &self.store);
            ctx.stepper_of(u).h
        })
    }

    /// The robust input at one state `x` with its guaranteed time to goal (∞ where no input
    /// is certified), in one lookahead: what a closed loop queries at every control period
    /// (the closed-loop feedback). Reads the last completed solution.
    ///
    /// # Errors
    /// `x` of the wrong length; no solution yet.
    pub fn certified_input(&self, x: &[f64], scratch: &mut QueryScratch) -> Result<Certified> {
        ensure_len("state", x, self.problem.state_dim())?;
        let sol = self.solution()?;
        let mut state = std::mem::take(&mut scratch.state);
        state.clear();
        state.extend_from_slice(x);
        self.problem.wrap(&mut state);
        let (value, u) = self.checked_lookahead(sol, &state, scratch);
        scratch.state = state;
        let ctx = sol.epoch.context(&self.problem, &self.settings, &self.store);
        Ok(Certified { value, input: ctx.control(u).to_vec(), step: ctx.stepper_of(u).h })
    }

    /// The successor graph kept from the last epoch for the next one to patch (nearest rule;
    /// `None` for the other rules, before the first epoch, while an epoch is in progress, and
    /// after loading). It equals [`Planner::graph`].
    pub fn cached_graph(&self) -> Option<&Graph> {
        self.cached_graph.as_deref()
    }

    /// The successor graph of the current solution, rebuilt from scratch with its parameters
    /// (for benchmarks, tests and inspection: solving it reproduces [`Planner::sample_times`]), with
    /// the solution's capture basin for the rule vetoed by the nearest guard.
    ///
    /// # Errors
    /// No solution yet, or a graph too large.
    pub fn graph(&self) -> Result<Graph> {
        let sol = self.solution()?;
        let dim = self.problem.state_dim();
        let n = sol.epoch.params.samples;
        let ctx = sol.epoch.context(&self.problem, &self.settings, &self.store);
        let goal = (0..n)
            .map(|i| self.settings.is_goal_state(&self.problem, &self.store[i * dim..(i + 1) * dim], sol.epoch.params.goal_dilation))
            .collect();
        let mut graph = Graph::new(&ctx, goal);
        graph.build_more(&ctx, n)?;
        if ctx.cell_probes() > 0 {
            // The second pass of the cell probes, as the epoch built it.
            let mut solver = super::solve::Solver::for_graph(&self.settings, &graph);
            solver.work(&mut graph, std::time::Instant::now() + std::time::Duration::from_secs(86_400 * 365));
            if let Some(next) = graph.probe_pass(&ctx, solver.values()) {
                graph = next;
                graph.build_more(&ctx, n)?;
            }
        }
        graph.basin.clone_from(&sol.basin);
        Ok(graph)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_midpoints_of_a_polygon_and_a_box() {
        // A square as a polygon (centre last): four midpoints, cyclically.
        let mut square = vec![1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0, 0.0, 0.0];
        with_edge_midpoints(&mut square, 2);
        assert_eq!(&square[10..], &[0.5, 0.5, -0.5, 0.5, -0.5, -0.5, 0.5, -0.5]);
        // The 8 corners of a cube in binary order: 12 edges, each midpoint with one zero.
        let mut cube: Vec<f64> = (0..8).flat_map(|c| (0..3).map(move |i| if (c >> i) & 1 == 1 { 1.0 } else { -1.0 })).collect();
        cube.extend([0.0; 3]);
        with_edge_midpoints(&mut cube, 3);
        let mids: Vec<&[f64]> = cube[27..].chunks_exact(3).collect();
        assert_eq!(mids.len(), 12);
        assert!(mids.iter().all(|m| m.iter().filter(|v| **v == 0.0).count() == 1 && m.iter().all(|v| v.abs() <= 1.0)));
        // Only the centre: nothing to add.
        let mut centre = vec![0.0, 0.0];
        with_edge_midpoints(&mut centre, 2);
        assert_eq!(centre.len(), 2);
    }

    #[test]
    fn inputs_rank_by_worst_then_unreachable_then_mean() {
        let inf = f64::INFINITY;
        // Three inputs, three branches each (the centre last).
        let q = [2.0, 1.0, 1.0, /* */ 2.0, 0.5, 0.5, /* */ inf, 0.1, 0.1, /* */ 2.0, 0.5, 0.5];
        let mut rank = Ranking::default();
        ranked_inputs(&q, 3, &mut rank);
        assert_eq!(rank.order, vec![1, 3, 0, 2]);
        assert_eq!(rank.worst, vec![2.0, 2.0, inf, 2.0]);
    }
}
