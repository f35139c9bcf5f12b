//! Fixed-point solvers for one epoch's graph: Knuth's one-pass generalisation of Dijkstra's
//! algorithm and Jacobi value-iteration sweeps. Both start from `T = ∞` (an upper bound), so they
//! reach the same exact fixed point; both work in chunks so a caller can stop between them.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::time::Instant;

use rayon::prelude::*;

use super::graph::{Graph, HIT};
use super::params::{PlannerSettings, SolverKind};

/// Nodes per parallel chunk of a sweep.
const SWEEP_CHUNK: usize = 16_384;
/// Candidates scanned between deadline checks in Knuth's set-up.
const SETUP_CHUNK: usize = 1 << 21;

/// The end of the run of branches from `start` holding about [`SETUP_CHUNK`] candidates.
fn chunk_end(graph: &Graph, start: usize, branches: usize) -> usize {
    let limit = graph.offsets[start] as usize + SETUP_CHUNK;
    let mut end = (start + 1).min(branches);
    let mut step = 1024;
    while end < branches {
        let next = (end + step).min(branches);
        if graph.offsets[next] as usize > limit {
            if step == 1 {
                break;
            }
            step /= 2;
        } else {
            end = next;
        }
    }
    end
}
/// Heap pops between deadline checks.
const KNUTH_CHUNK: usize = 1024;

/// A solver in progress.
pub enum Solver {
    /// Knuth's algorithm.
    Knuth(Box<Knuth>),
    /// Jacobi sweeps.
    Sweeps(Sweeps),
    /// Interpolation: Knuth's pass on the max-vertex rule for an upper bound with the right
    /// capture basin, then sweeps descending from it.
    Bounded(Box<Knuth>, Option<Sweeps>, usize),
    /// The guarded rule vetoed by the nearest guard ([`Graph::veto_nearest`]): Knuth's pass on
    /// the nearest sample alone for the capture basin, written to [`Graph::basin`], then the
    /// values inside it by Knuth's pass, or by sweeps (at most the given number).
    Vetoed(Box<Knuth>, Option<Box<Solver>>, Option<usize>),
}

impl Solver {
    /// The solver the settings choose for `graph`: the two passes of the rule vetoed by the
    /// nearest guard, Knuth's pass, Knuth's upper bound then sweeps (interpolation), or sweeps.
    pub fn for_graph(settings: &PlannerSettings, graph: &Graph) -> Solver {
        match settings.solver_used() {
            kind if graph.veto_nearest => Solver::Vetoed(
                Box::new(Knuth::with_rule(graph, Counted::First)),
                None,
                (kind == SolverKind::Sweeps).then_some(settings.max_sweeps),
            ),
            SolverKind::Knuth => Solver::Knuth(Box::new(Knuth::new(graph))),
            _ if graph.needs_descent() => Solver::Bounded(Box::new(Knuth::new(graph)), None, settings.max_sweeps),
            _ => Solver::Sweeps(Sweeps::new(graph, settings.max_sweeps)),
        }
    }

    /// Works until done or past `deadline`; returns whether the fixed point is reached.
    pub fn work(&mut self, graph: &mut Graph, deadline: Instant) -> bool {
        match self {
            Solver::Knuth(k) => k.work(graph, deadline),
            Solver::Sweeps(s) => s.work(graph, deadline),
            Solver::Bounded(k, sweeps, max_sweeps) => {
                if sweeps.is_none() {
                    if !k.work(graph, deadline) {
                        return false;
                    }
                    *sweeps = Some(Sweeps::from_values(graph, k.t.clone(), *max_sweeps));
                }
                sweeps.as_mut().expect("sweeps").work(graph, deadline)
            }
            Solver::Vetoed(first, second, sweeps) => {
                if second.is_none() {
                    if !first.work(graph, deadline) {
                        return false;
                    }
                    graph.basin = first.t.iter().map(|v| v.is_finite()).collect();
                    *second = Some(Box::new(match *sweeps {
                        Some(max_sweeps) => Solver::Sweeps(Sweeps::new(graph, max_sweeps)),
                        None => Solver::Knuth(Box::new(Knuth::with_rule(graph, Counted::Inside(graph.basin.clone())))),
                    }));
                }
                second.as_mut().expect("second solver").work(graph, deadline)
            }
        }
    }

    /// The values (the fixed point once [`Solver::work`] returned true).
    pub fn values(&self) -> &[f64] {
        match self {
            Solver::Knuth(k) => &k.t,
            Solver::Sweeps(s) => &s.t,
            Solver::Bounded(k, s, _) => s.as_ref().map_or(&k.t, |s| &s.t),
            Solver::Vetoed(k, v, _) => v.as_ref().map_or(&k.t, |v| v.values()),
        }
    }

    /// Sweeps done (Knuth: one pass counts as one).
    pub fn sweeps(&self) -> usize {
        match self {
            Solver::Knuth(_) => 1,
            Solver::Sweeps(s) => s.sweeps,
            Solver::Bounded(_, s, _) => 1 + s.as_ref().map_or(0, |s| s.sweeps),
            Solver::Vetoed(_, v, _) => 1 + v.as_ref().map_or(0, |v| v.sweeps()),
        }
    }

    /// Takes the values out.
    pub fn into_values(self) -> Vec<f64> {
        match self {
            Solver::Knuth(k) => k.t,
            Solver::Sweeps(s) => s.t,
            Solver::Bounded(k, s, _) => s.map_or(k.t, |s| s.t),
            Solver::Vetoed(k, v, _) => v.map_or(k.t, |v| v.into_values()),
        }
    }
}

fn initial_values(graph: &Graph) -> Vec<f64> {
    graph.goal.iter().map(|&g| if g { 0.0 } else { f64::INFINITY }).collect()
}

/// The Bellman residual `max_i |B(T)_i − T_i|` (∞ if a node changes between finite and ∞).
/// Exactly 0 at the fixed point of a min rule; round-off for interpolation.
pub fn residual(graph: &Graph, t: &[f64]) -> f64 {
    residual_range(graph, t, 0, graph.len())
}

/// [`residual`] over the nodes `start..end`.
pub fn residual_range(graph: &Graph, t: &[f64], start: usize, end: usize) -> f64 {
    (start..end)
        .into_par_iter()
        .map(|i| {
            let v = graph.node_value(i, t);
            if v == t[i] {
                0.0
            } else {
                (v - t[i]).abs()
            }
        })
        .reduce(|| 0.0, f64::max)
}

/// Jacobi sweeps: `T ← B(T)` from `T = ∞` until nothing changes.
pub struct Sweeps {
    /// Current values.
    pub t: Vec<f64>,
    next: Vec<f64>,
    cursor: usize,
    /// Completed sweeps.
    pub sweeps: usize,
    max_sweeps: usize,
    tolerance: f64,
}

impl Sweeps {
    /// Starts from the upper bound `T = ∞` (0 on the goal).
    pub fn new(graph: &Graph, max_sweeps: usize) -> Self {
        Sweeps::from_values(graph, initial_values(graph), max_sweeps)
    }

    /// Starts from given values (an upper bound of the fixed point, so the sweeps descend).
    pub fn from_values(graph: &Graph, t: Vec<f64>, max_sweeps: usize) -> Self {
        let tolerance = if graph.interpolating { 1e-12 } else { 0.0 };
        Sweeps { next: t.clone(), t, cursor: 0, sweeps: 0, max_sweeps, tolerance }
    }

    /// One full sweep without deadline (used by benchmarks); returns whether anything changed.
    pub fn sweep(&mut self, graph: &Graph) -> bool {
        let t = &self.t;
        self.next.par_iter_mut().enumerate().for_each(|(i, v)| *v = graph.node_value(i, t));
        self.finish_sweep()
    }

    fn finish_sweep(&mut self) -> bool {
        self.cursor = 0;
        self.sweeps += 1;
        // Min rules settle exactly; interpolation converges geometrically, to round-off.
        let tol = self.tolerance;
        let changed = self
            .t
            .par_iter()
            .zip(self.next.par_iter())
            .any(|(a, b)| a != b && !(a.is_finite() && b.is_finite() && (a - b).abs() <= tol * (1.0 + a.abs())));
        std::mem::swap(&mut self.t, &mut self.next);
        changed
    }

    fn work(&mut self, graph: &Graph, deadline: Instant) -> bool {
        let n = graph.len();
        loop {
            if self.sweeps >= self.max_sweeps {
                return true;
            }
            let end = (self.cursor + SWEEP_CHUNK).min(n);
            let (t, start) = (&self.t, self.cursor);
            self.next[start..end].par_iter_mut().enumerate().for_each(|(k, v)| *v = graph.node_value(start + k, t));
            self.cursor = end;
            if end == n && !self.finish_sweep() {
                return true;
            }
            if Instant::now() >= deadline {
                return false;
            }
        }
    }
}

/// Knuth's algorithm on the AND/OR graph.
///
/// A guarded branch is the max over its candidates and resolves when the last of them settles:
/// the pass solves the guarded rule exactly. On an interpolating graph it solves the same
/// *max-vertex* rule (`κ + max_j T(y_j)`, a superior function), an upper bound of the stencil
/// rule with the same unreachable set, from which sweeps then descend.
///
/// Nodes are settled in increasing `T`. A branch's value is `min(hit cost, κ + T(y))` for the
/// first settled candidate y (later ones are larger). With steering margins a branch is ∞ until
/// its first candidate (the nearest) settles, at `max(κ + T(first), least κ + T(y) + m_y of the
/// candidates settled so far)`, and then takes each later candidate's `κ + T(y) + m_y`, each
/// at least `κ` above the settled value ([`super::graph::steered_value`]). A node's
/// tentative value combines its branches' current values; since every later candidate is at least the current settled value
/// and the operators are monotone, the smallest tentative value in the heap is final.
pub struct Knuth {
    /// Values: final for settled nodes, ∞ for the rest.
    pub t: Vec<f64>,
    settled: Vec<bool>,
    tentative: Vec<f64>,
    branch_value: Vec<f64>,
    branch_pending: Vec<u32>,
    reverse_offsets: Vec<usize>,
    reverse: Vec<u32>,
    /// The margin of each reverse entry's candidate in its branch, with steering margins
    /// (read in order beside `reverse`, where the branch's own list would be a cache miss),
    /// negative (sign bit set) for the branch's first candidate.
    reverse_margin: Vec<f32>,
    /// With steering margins, the least `κ + T(y) + m_y` of the candidates a branch settled
    /// before its first candidate (the branch is ∞ until then).
    early: Vec<f64>,
    fill: Vec<usize>,
    heap: BinaryHeap<Reverse<(u64, u32)>>,
    setup: Setup,
    counted: Counted,
}

/// Which candidates of a branch the pass waits for.
#[derive(Debug, Clone)]
pub enum Counted {
    /// Every candidate (the graph's own rule).
    All,
    /// The first candidate alone: the nearest visible sample, whose finiteness decides the
    /// capture basin of [`Graph::veto_nearest`].
    First,
    /// The candidates inside the capture basin (true entries), a branch whose first candidate
    /// is outside being dead: the values of [`Graph::veto_nearest`] once the basin is known.
    Inside(Vec<bool>),
}

impl Counted {
    /// The candidates of `list` (one branch's, hits excluded) that count, in order, with their
    /// positions in `list`. With `segment > 0` the branch is segments of that many candidates
    /// ([`Graph::segment`]), each with its own nearest first.
    fn select<'a>(&'a self, list: &'a [u32], segment: usize) -> impl Iterator<Item = (usize, u32)> + 'a {
        let step = if segment == 0 { list.len().max(1) } else { segment };
        let sampled = list.first().is_some_and(|&c| c & HIT == 0);
        let dead = match self {
            Counted::Inside(inside) => sampled && list.iter().step_by(step).any(|&c| !inside[c as usize]),
            _ => false,
        };
        let firsts_only = matches!(self, Counted::First);
        list.iter()
            .enumerate()
            .filter(move |&(k, &c)| c & HIT == 0 && !dead && (!firsts_only || k % step == 0))
            .map(|(k, &c)| (k, c))
            .filter(move |&(_, c)| match self {
                Counted::Inside(inside) => inside[c as usize],
                _ => true,
            })
    }
}

/// Where Knuth's set-up stands (it runs in chunks like everything else).
#[derive(Debug, Clone, Copy)]
enum Setup {
    Count(usize),
    Fill(usize),
    Seed(usize),
    Ready,
}

impl Knuth {
    /// Prepares the pass; the set-up itself (reverse adjacency, hit costs, seeding the heap
    /// with the goal and the nodes whose branches all hit it) is done in chunks by `work`.
    /// A graph vetoed by the nearest guard ([`Graph::veto_nearest`]) needs two passes
    /// ([`Solver::Vetoed`]); one pass of this one solves its "any veto" rule instead.
    pub fn new(graph: &Graph) -> Self {
        Knuth::with_rule(graph, Counted::All)
    }

    /// Prepares a pass that waits for the `counted` candidates of each branch only.
    pub fn with_rule(graph: &Graph, counted: Counted) -> Self {
        let n = graph.len();
        let branches = graph.offsets.len() - 1;
        Knuth {
            t: initial_values(graph),
            settled: vec![false; n],
            tentative: vec![f64::INFINITY; n],
            branch_value: vec![f64::INFINITY; branches],
            branch_pending: vec![0; branches],
            reverse_offsets: vec![0; n + 1],
            reverse: Vec::new(),
            reverse_margin: Vec::new(),
            early: Vec::new(),
            fill: Vec::new(),
            heap: BinaryHeap::new(),
            setup: Setup::Count(0),
            counted,
        }
    }

    /// Advances the set-up; returns true when the heap is ready.
    fn set_up(&mut self, graph: &Graph, deadline: Instant) -> bool {
        let n = graph.len();
        let branches = graph.offsets.len() - 1;
        loop {
            match self.setup {
                Setup::Count(start) => {
                    let end = chunk_end(graph, start, branches);
                    for b in start..end {
                        let list = &graph.candidates[graph.offsets[b] as usize..graph.offsets[b + 1] as usize];
                        for &c in list {
                            if c & HIT != 0 {
                                self.branch_value[b] = self.branch_value[b].min(graph.hits[(c & !HIT) as usize]);
                            }
                        }
                        for (_, c) in self.counted.select(list, graph.segment) {
                            self.reverse_offsets[c as usize + 1] += 1;
                            self.branch_pending[b] += 1;
                        }
                        // A min rule resolves on its first settled candidate; a stencil or a
                        // guarded branch, read as the max over its candidates (an upper bound),
                        // on its last; a branch with steering margins takes every candidate.
                        if !graph.resolves_on_last() && !graph.steered {
                            self.branch_pending[b] = self.branch_pending[b].min(1);
                        }
                    }
                    if end < branches {
                        self.setup = Setup::Count(end);
                    } else {
                        for i in 0..n {
                            self.reverse_offsets[i + 1] += self.reverse_offsets[i];
                        }
                        self.fill = self.reverse_offsets[..n].to_vec();
                        self.reverse = vec![0; self.reverse_offsets[n]];
                        if graph.steered {
                            self.reverse_margin = vec![0.0; self.reverse_offsets[n]];
                            self.early = vec![f64::INFINITY; branches];
                        }
                        self.setup = Setup::Fill(0);
                    }
                }
                Setup::Fill(start) => {
                    let end = chunk_end(graph, start, branches);
                    for b in start..end {
                        let start = graph.offsets[b] as usize;
                        let list = &graph.candidates[start..graph.offsets[b + 1] as usize];
                        for (k, c) in self.counted.select(list, graph.segment) {
                            let slot = self.fill[c as usize];
                            self.reverse[slot] = b as u32;
                            if graph.steered {
                                let m = graph.margins[start + k];
                                self.reverse_margin[slot] = if k == 0 { -m } else { m };
                            }
                            self.fill[c as usize] += 1;
                        }
                    }
                    self.setup = if end < branches { Setup::Fill(end) } else { Setup::Seed(0) };
                }
                Setup::Seed(start) => {
                    let end = (start + 4096).min(n);
                    for i in start..end {
                        let v = if graph.goal[i] { 0.0 } else { graph.combine(i, |b| self.branch_value[b]) };
                        if v.is_finite() {
                            self.tentative[i] = v;
                            self.heap.push(Reverse((v.to_bits(), i as u32)));
                        }
                    }
                    self.setup = if end < n { Setup::Seed(end) } else { Setup::Ready };
                    if end == n {
                        self.fill = Vec::new();
                    }
                }
                Setup::Ready => return true,
            }
            if Instant::now() >= deadline {
                return false;
            }
        }
    }

    fn work(&mut self, graph: &Graph, deadline: Instant) -> bool {
        if !self.set_up(graph, deadline) {
            return false;
        }
        let per_node = graph.branches_per_node();
        let mut pops = 0;
        while let Some(Reverse((bits, y))) = self.heap.pop() {
            let y = y as usize;
            let v = f64::from_bits(bits);
            if self.settled[y] || v > self.tentative[y] {
                continue;
            }
            self.settled[y] = true;
            self.t[y] = v;
            for r in self.reverse_offsets[y]..self.reverse_offsets[y + 1] {
                let b = self.reverse[r] as usize;
                // With margins every candidate counts once (a node settles once), so the
                // count, a cache miss per entry, is not needed.
                let candidate = if graph.steered {
                    let m = self.reverse_margin[r];
                    let candidate = graph.kappa + v + m.abs() as f64;
                    if m.is_sign_negative() {
                        // The first candidate: the branch opens at the nearest rule's value at least.
                        (graph.kappa + v).max(candidate.min(self.early[b]))
                    } else if self.branch_value[b] == f64::INFINITY {
                        // Before the first: kept, not yet a value of the branch.
                        self.early[b] = self.early[b].min(candidate);
                        continue;
                    } else {
                        candidate
                    }
                } else {
                    let pending = &mut self.branch_pending[b];
                    if *pending == 0 {
                        continue;
                    }
                    *pending -= 1;
                    if *pending > 0 {
                        continue;
                    }
                    graph.kappa_of(b) + v
                };
                if candidate < self.branch_value[b] {
                    self.branch_value[b] = candidate;
                    let i = b / per_node;
                    if !self.settled[i] {
                        // Only the group of b can have changed: combine it, then the node.
                        let g = (b % per_node) / graph.per_group;
                        let nv = graph.combine_group_change(i, g, &self.branch_value, self.tentative[i]);
                        if nv < self.tentative[i] {
                            self.tentative[i] = nv;
                            self.heap.push(Reverse((nv.to_bits(), i as u32)));
                        }
                    }
                }
            }
            pops += 1;
            if pops % KNUTH_CHUNK == 0 && Instant::now() >= deadline {
                return false;
            }
        }
        true
    }
}
