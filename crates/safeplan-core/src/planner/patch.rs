//! Patching a nearest-rule graph after samples were added, at the same epoch parameters: the
//! rows of the new samples are built as usual, and in the old rows only the branches whose
//! target can have changed are re-targeted, without redoing their collision checks.
//!
//! A branch's outcome (dead by collision or by leaving the state box, goal hit, or a free end
//! state `e`) does not depend on the samples; only its candidate does. With the nearest rule
//! that candidate is the nearest sample `y₀` of `e` when `y₀` is visible from `e`. Adding
//! samples changes it only if a new sample `s` has `|e − s| ≤ |e − y₀|` (so it can be the new
//! nearest), which a bucket grid over the new samples answers in a few distance evaluations;
//! branches whose nearest sample was hidden by a wall (flagged in [`Graph::hidden`]) are always
//! re-targeted. Re-targeting runs the same [`targets`] as a fresh build, on the full index, so
//! the patched graph equals the graph built from scratch on the same samples and parameters.

use rayon::prelude::*;

use crate::error::{Error, Result};

use super::graph::{set_bit, EpochContext, Graph, HIT};
use super::successor::{end_clearance, free_end, targets, Scratch};
use crate::problem::Problem;

/// A bucket grid over the samples added since the graph was built.
struct Grid {
    lower: Vec<f64>,
    cell: Vec<f64>,
    counts: Vec<usize>,
    period: Vec<Option<f64>>,
    /// The state metric's weights (as the index's).
    weights: Vec<f64>,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    /// About one sample per cell, over the state box.
    fn new(problem: &Problem, states: &[f64], first: usize) -> Self {
        let n = problem.state_dim();
        let added = (states.len() / n - first).max(1);
        let range: Vec<f64> = (0..n).map(|i| (problem.upper[i] - problem.lower[i]).max(1e-12)).collect();
        let volume: f64 = range.iter().product();
        let mut side = (volume / added as f64).powf(1.0 / n as f64);
        let mut counts: Vec<usize>;
        loop {
            counts = range.iter().map(|r| ((r / side).ceil() as usize).max(1)).collect();
            if counts.iter().product::<usize>() <= 4 * added + 64 {
                break;
            }
            side *= 1.5;
        }
        let cell: Vec<f64> = (0..n).map(|i| range[i] / counts[i] as f64).collect();
        let period = problem.periodic.clone();
        let weights = problem.metric.clone();
        let mut grid = Grid { lower: problem.lower.clone(), cell, counts, period, weights, start: Vec::new(), items: Vec::new() };
        let total: usize = grid.counts.iter().product();
        let ids: Vec<usize> = (first..states.len() / n).map(|k| grid.cell_of(&states[k * n..(k + 1) * n])).collect();
        let mut start = vec![0u32; total + 1];
        for &c in &ids {
            start[c + 1] += 1;
        }
        for c in 0..total {
            start[c + 1] += start[c];
        }
        let mut fill: Vec<u32> = start[..total].to_vec();
        let mut items = vec![0u32; ids.len()];
        for (k, &c) in ids.iter().enumerate() {
            items[fill[c] as usize] = (first + k) as u32;
            fill[c] += 1;
        }
        grid.start = start;
        grid.items = items;
        grid
    }

    fn axis_cell(&self, i: usize, v: f64) -> isize {
        let t = (v - self.lower[i]) / self.cell[i];
        // floor without a libm call
        let c = t as isize;
        c - (t < c as f64) as isize
    }

    fn cell_of(&self, x: &[f64]) -> usize {
        let mut id = 0;
        for i in (0..self.counts.len()).rev() {
            let c = self.axis_cell(i, x[i]).clamp(0, self.counts[i] as isize - 1) as usize;
            id = id * self.counts[i] + c;
        }
        id
    }

    /// Squared distance in the index's metric (periodic coordinates wrap).
    fn dist2(&self, a: &[f64], b: &[f64]) -> f64 {
        let mut d2 = 0.0;
        for i in 0..self.counts.len() {
            let mut d = (a[i] - b[i]).abs();
            if let Some(p) = self.period[i] {
                d = d.rem_euclid(p);
                d = d.min(p - d);
            }
            d *= self.weights[i];
            d2 += d * d;
        }
        d2
    }

    /// The added samples within squared distance `r2` of `q`: the nearest and the distance to
    /// it, and the second nearest distance (∞ if none).
    fn nearest_within(&self, states: &[f64], q: &[f64], r2: f64) -> Option<(u32, f64, f64)> {
        let n = self.counts.len();
        let r = r2.sqrt();
        // Per axis: the first cell and how many, wrapping on periodic axes.
        let mut from = [0isize; super::spatial::MAX_DIM];
        let mut span = [0usize; super::spatial::MAX_DIM];
        for i in 0..n {
            let k = self.counts[i] as isize;
            let ri = r / self.weights[i];
            let (mut a, mut b) = (self.axis_cell(i, q[i] - ri), self.axis_cell(i, q[i] + ri));
            if self.period[i].is_some() {
                if b - a + 1 >= k {
                    (a, b) = (0, k - 1);
                }
            } else {
                a = a.clamp(0, k - 1);
                b = b.clamp(0, k - 1);
            }
            from[i] = a;
            span[i] = (b - a + 1) as usize;
        }
        let mut at = [0usize; super::spatial::MAX_DIM];
        let mut best: Option<(u32, f64, f64)> = None;
        loop {
            let mut id = 0;
            for i in (0..n).rev() {
                let c = (from[i] + at[i] as isize).rem_euclid(self.counts[i] as isize) as usize;
                id = id * self.counts[i] + c;
            }
            for &s in &self.items[self.start[id] as usize..self.start[id + 1] as usize] {
                let d2 = self.dist2(q, &states[s as usize * n..(s as usize + 1) * n]);
                if d2 <= r2 {
                    best = match best {
                        None => Some((s, d2, f64::INFINITY)),
                        Some((b, bd, second)) if d2 < bd || (d2 == bd && s < b) => Some((s, d2, bd.min(second))),
                        Some((b, bd, second)) => Some((b, bd, second.min(d2))),
                    };
                }
            }
            // Next cell of the box, odometer-wise.
            let mut i = 0;
            loop {
                if i == n {
                    return best;
                }
                at[i] += 1;
                if at[i] < span[i] {
                    break;
                }
                at[i] = 0;
                i += 1;
            }
        }
    }
}

/// A change to one old branch: its new candidate (none: dead) and hidden flag.
type Change = (usize, Option<u32>, bool);

/// The patch of a graph in progress: old rows are re-targeted in chunks, then the rows of the
/// added samples are built by [`Graph::build_more`].
pub struct Patcher {
    old: usize,
    next: usize,
    grid: Grid,
    /// Changes that alter a branch's length, applied when all old rows are done.
    stash: Vec<(usize, Option<u32>)>,
    /// Branches whose target was recomputed so far.
    pub retargeted: usize,
}

impl Patcher {
    /// Starts patching `graph` (rows for its first `graph.built()` samples, built with the
    /// parameters of `ctx`) to the samples of `ctx`; `goal` flags every sample of `ctx`.
    pub fn new(ctx: &EpochContext, graph: &mut Graph, goal: Vec<bool>) -> Self {
        let old = graph.built();
        debug_assert!(goal[..old] == graph.goal[..old], "goal flags of the old samples are unchanged");
        graph.goal = goal;
        let grid = Grid::new(ctx.problem, ctx.samples.states, old);
        Patcher { old, next: 0, grid, stash: Vec::new(), retargeted: 0 }
    }

    /// Whether every old row is re-targeted (then [`Patcher::finish`]).
    pub fn rows_done(&self) -> bool {
        self.next >= self.old
    }

    /// Re-targets the next `count` old rows (in parallel, applied in order).
    pub fn patch_more(&mut self, ctx: &EpochContext, graph: &mut Graph, count: usize) {
        let start = self.next;
        let end = (start + count).min(self.old);
        let g: &Graph = graph;
        let grid = &self.grid;
        let rows: Vec<(Vec<Change>, usize)> = (start..end)
            .into_par_iter()
            .map_init(
                || (Scratch::default(), Vec::new(), Vec::new()),
                |(scratch, dist, paths), i| {
                    let mut out = Vec::new();
                    let r = if g.goal[i] { 0 } else { patch_row(ctx, g, grid, i, scratch, dist, paths, &mut out) };
                    (out, r)
                },
            )
            .collect();
        for (changes, retargeted) in rows {
            self.retargeted += retargeted;
            for (b, new, hidden) in changes {
                set_bit(&mut graph.hidden, b, hidden);
                let (s, e) = (graph.offsets[b] as usize, graph.offsets[b + 1] as usize);
                match (e - s, new) {
                    (1, Some(c)) => graph.candidates[s] = c,
                    (0, None) => {}
                    _ => self.stash.push((b, new)),
                }
            }
        }
        self.next = end;
    }

    /// Applies the changes of branch lengths (one pass over the candidates, only if any).
    ///
    /// # Errors
    /// More candidates than 32-bit offsets can address (the graph is then left unchanged).
    pub fn finish(&mut self, graph: &mut Graph) -> Result<()> {
        debug_assert!(self.rows_done());
        if self.stash.is_empty() {
            return Ok(());
        }
        let length = |b: usize| (graph.offsets[b + 1] - graph.offsets[b]) as i64;
        let total = graph.candidates.len() as i64 + self.stash.iter().map(|&(b, new)| new.is_some() as i64 - length(b)).sum::<i64>();
        if total >= HIT as i64 {
            return Err(Error::ResourceLimit("the successor graph has more than 2^31 entries: use fewer samples or inputs".into()));
        }
        let branches = self.old * graph.branches_per_node();
        let mut candidates = Vec::with_capacity(total as usize);
        let mut stash = std::mem::take(&mut self.stash).into_iter().peekable();
        let mut old_start = 0usize;
        for b in 0..branches {
            let old_end = graph.offsets[b + 1] as usize;
            match stash.peek() {
                Some(&(sb, new)) if sb == b => {
                    candidates.extend(new);
                    stash.next();
                }
                _ => candidates.extend_from_slice(&graph.candidates[old_start..old_end]),
            }
            graph.offsets[b + 1] = candidates.len() as u32;
            old_start = old_end;
        }
        graph.candidates = candidates;
        Ok(())
    }
}

/// Re-targets the branches of old row `i` that may have changed; returns how many were
/// recomputed and pushes the changes to `out`.
#[allow(clippy::too_many_arguments)]
fn patch_row(
    ctx: &EpochContext,
    graph: &Graph,
    grid: &Grid,
    i: usize,
    scratch: &mut Scratch,
    dist: &mut Vec<f64>,
    paths: &mut Vec<f64>,
    out: &mut Vec<Change>,
) -> usize {
    let problem = ctx.problem;
    let n = problem.state_dim();
    let pd = problem.position_dim();
    let p = problem.dynamics.disturbance_dim();
    let states = ctx.samples.states;
    let x = &states[i * n..(i + 1) * n];
    problem.disturbance.extreme_points(&x[..pd], p, dist);
    let nd = dist.len() / p;
    let per_node = graph.branches_per_node();
    debug_assert_eq!(per_node, ctx.input_count() * nd, "the graph's shape is the epoch's");
    let free_radius = problem.world.clearance(&x[..pd]);
    let mut retargeted = 0;
    for u in 0..ctx.input_count() {
        // Patching has one step level (validated), but the motion is the input's own.
        let stepper = ctx.stepper_of(u);
        let pieces = stepper.substeps;
        let len = pieces * n;
        let base = i * per_node + u * nd;
        // Branches that can change: a free end state (one sampled candidate) or a hidden one.
        let live = |b: usize| {
            let (s, e) = (graph.offsets[b] as usize, graph.offsets[b + 1] as usize);
            (e > s && graph.candidates[s] & HIT == 0) || graph.is_hidden(b)
        };
        if !(base..base + nd).any(live) {
            continue;
        }
        let input = ctx.control(u);
        paths.clear();
        for d in 0..nd {
            stepper.step(x, input, &dist[d * p..(d + 1) * p], paths);
        }
        for d in 0..nd {
            let b = base + d;
            if !live(b) {
                continue;
            }
            let (s, e) = (graph.offsets[b] as usize, graph.offsets[b + 1] as usize);
            debug_assert!(e - s <= 1, "the nearest rule keeps at most one candidate");
            let old = (e > s).then(|| graph.candidates[s]);
            let hidden = graph.is_hidden(b);
            let path = &paths[d * len..(d + 1) * len];
            free_end(problem, path, pieces, scratch);
            let mut nearest = None;
            if !hidden {
                // The old nearest y₀ stays the nearest unless an added sample is as close (a
                // relative margin covers the index's rounding of distances); if one is, the
                // nearest is the closest of them or y₀, unless two are too close to call, when
                // the index decides as in a fresh build.
                let y0 = old.expect("a live branch that is not hidden has its candidate");
                let r2 = grid.dist2(&scratch.end, &states[y0 as usize * n..(y0 as usize + 1) * n]);
                const MARGIN: f64 = 1e-9;
                match grid.nearest_within(states, &scratch.end, r2 * (1.0 + MARGIN) + f64::MIN_POSITIVE) {
                    None => continue,
                    Some((s, d2, second)) => {
                        let second = second.min(r2);
                        if d2 < second * (1.0 - 2.0 * MARGIN) {
                            nearest = Some(s);
                        }
                    }
                }
            }
            retargeted += 1;
            let end_clear = end_clearance(problem, x, path, pieces, free_radius);
            targets(problem, ctx.settings, ctx.params, &ctx.samples, end_clear, nearest, scratch);
            let new = scratch.candidates.first().copied();
            if new != old || scratch.hidden != hidden {
                out.push((b, new, scratch.hidden));
            }
        }
    }
    retargeted
}
