//! Queries of the last completed solution: the one-step lookahead that gives the guaranteed
//! time to goal and the robust input at any state, in batches or one state at a time, and the
//! solution's successor graph.

use rayon::prelude::*;

use super::epoch::Solution;
use super::graph::{guarded_value, Graph};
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
}

impl Planner {
    fn solution(&self) -> Result<&Solution> {
        self.solution.as_deref().ok_or(Error::NotSolved)
    }

    /// One-step lookahead at `x`: the value and the index of the robust input.
    fn lookahead(&self, sol: &Solution, x: &[f64], scratch: &mut Scratch, dist: &mut Vec<f64>) -> (f64, usize) {
        let ctx = sol.epoch.context(&self.problem, &self.settings, &self.store);
        let nu = ctx.input_count();
        let nd = self.problem.disturbance.count(self.problem.dynamics.disturbance_dim());
        let mut q = vec![f64::INFINITY; nu * nd];
        let kappa = sol.epoch.params.kappa;
        let guarded = self.settings.guarded();
        ctx.for_each_branch(x, scratch, dist, |u, d, o, cands, weights, _| {
            q[u * nd + d] = match o {
                Outcome::Dead => f64::INFINITY,
                Outcome::Hit(c) => c,
                Outcome::Candidates if weights.is_empty() && guarded => guarded_value(kappa, cands.iter().map(|&y| sol.values[y as usize])),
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
        } else if self.settings.is_goal_state(&self.problem, x, sol.epoch.params.goal_dilation) {
            0.0
        } else if self.settings.scheme.disturbance_first() {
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
            sol.epoch.inputs[u * m..(u + 1) * m].to_vec()
        })?;
        Ok(rows.concat())
    }

    /// The robust input at one state `x` with its guaranteed time to goal (∞ where no input
    /// is certified), in one lookahead: what a closed loop queries at every control period
    /// (the closed-loop feedback). Reads the last completed solution.
    ///
    /// # Errors
    /// `x` of the wrong length; no solution yet.
    pub fn certified_input(&self, x: &[f64], scratch: &mut QueryScratch) -> Result<(f64, Vec<f64>)> {
        ensure_len("state", x, self.problem.state_dim())?;
        let sol = self.solution()?;
        let m = self.problem.dynamics.control_dim();
        let QueryScratch { scratch, dist, state } = scratch;
        state.clear();
        state.extend_from_slice(x);
        self.problem.wrap(state);
        let (value, u) = self.lookahead(sol, state, scratch, dist);
        Ok((value, sol.epoch.inputs[u * m..(u + 1) * m].to_vec()))
    }

    /// The successor graph kept from the last epoch for the next one to patch (nearest rule;
    /// `None` for the other rules, before the first epoch, while an epoch is in progress, and
    /// after loading). It equals [`Planner::graph`].
    pub fn cached_graph(&self) -> Option<&Graph> {
        self.cached_graph.as_deref()
    }

    /// The successor graph of the current solution, rebuilt from scratch with its parameters
    /// (for benchmarks, tests and inspection: solving it reproduces [`Planner::sample_times`]).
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
        Ok(graph)
    }
}
