//! Fixed-point solvers for one epoch's graph: Knuth's one-pass generalisation of Dijkstra's
//! algorithm and Jacobi value-iteration sweeps. Both start from `T = ∞` (an upper bound), so they
//! reach the same exact fixed point; both work in chunks so a caller can stop between them.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::time::Instant;

use rayon::prelude::*;

use super::graph::{Graph, HIT};

/// Nodes per parallel chunk of a sweep.
const SWEEP_CHUNK: usize = 16_384;
/// Heap pops between deadline checks.
const KNUTH_CHUNK: usize = 50_000;

/// A solver in progress.
pub enum Solver {
    /// Knuth's algorithm.
    Knuth(Box<Knuth>),
    /// Jacobi sweeps.
    Sweeps(Sweeps),
}

impl Solver {
    /// Works until done or past `deadline`; returns whether the fixed point is reached.
    pub fn work(&mut self, graph: &Graph, deadline: Instant) -> bool {
        match self {
            Solver::Knuth(k) => k.work(graph, deadline),
            Solver::Sweeps(s) => s.work(graph, deadline),
        }
    }

    /// The values (the fixed point once [`Solver::work`] returned true).
    pub fn values(&self) -> &[f64] {
        match self {
            Solver::Knuth(k) => &k.t,
            Solver::Sweeps(s) => &s.t,
        }
    }

    /// Sweeps done (Knuth: one pass counts as one).
    pub fn sweeps(&self) -> usize {
        match self {
            Solver::Knuth(_) => 1,
            Solver::Sweeps(s) => s.sweeps,
        }
    }

    /// Takes the values out.
    pub fn into_values(self) -> Vec<f64> {
        match self {
            Solver::Knuth(k) => k.t,
            Solver::Sweeps(s) => s.t,
        }
    }
}

fn initial_values(graph: &Graph) -> Vec<f64> {
    graph
        .goal
        .iter()
        .map(|&g| if g { 0.0 } else { f64::INFINITY })
        .collect()
}

/// The Bellman residual `max_i |B(T)_i − T_i|` (∞ if a node changes between finite and ∞).
pub fn residual(graph: &Graph, t: &[f64]) -> f64 {
    (0..graph.len())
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
}

impl Sweeps {
    /// Starts from the upper bound `T = ∞` (0 on the goal).
    pub fn new(graph: &Graph, max_sweeps: usize) -> Self {
        let t = initial_values(graph);
        Sweeps {
            next: t.clone(),
            t,
            cursor: 0,
            sweeps: 0,
            max_sweeps,
        }
    }

    /// One full sweep without deadline (used by benchmarks); returns whether anything changed.
    pub fn sweep(&mut self, graph: &Graph) -> bool {
        let t = &self.t;
        self.next
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = graph.node_value(i, t));
        self.finish_sweep()
    }

    fn finish_sweep(&mut self) -> bool {
        self.cursor = 0;
        self.sweeps += 1;
        let changed = self
            .t
            .par_iter()
            .zip(self.next.par_iter())
            .any(|(a, b)| a != b);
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
            self.next[start..end]
                .par_iter_mut()
                .enumerate()
                .for_each(|(k, v)| *v = graph.node_value(start + k, t));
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
/// Nodes are settled in increasing `T`. A branch's value is `min(hit cost, κ + T(y))` for the
/// first settled candidate y (later ones are larger). A node's tentative value combines its
/// branches' current values; since every later candidate is at least the current settled value
/// and the operators are monotone, the smallest tentative value in the heap is final.
pub struct Knuth {
    /// Values: final for settled nodes, ∞ for the rest.
    pub t: Vec<f64>,
    settled: Vec<bool>,
    tentative: Vec<f64>,
    branch_value: Vec<f64>,
    branch_resolved: Vec<bool>,
    reverse_offsets: Vec<usize>,
    reverse: Vec<u32>,
    heap: BinaryHeap<Reverse<(u64, u32)>>,
}

impl Knuth {
    /// Prepares the pass: reverse adjacency, hit costs, the heap seeded with the goal and with
    /// nodes whose branches all hit the goal.
    pub fn new(graph: &Graph) -> Self {
        let n = graph.len();
        let branches = graph.offsets.len() - 1;
        let mut counts = vec![0usize; n + 1];
        for &c in &graph.candidates {
            if c & HIT == 0 {
                counts[c as usize + 1] += 1;
            }
        }
        for i in 0..n {
            counts[i + 1] += counts[i];
        }
        let mut fill = counts.clone();
        let mut reverse = vec![0u32; counts[n]];
        let mut branch_value = vec![f64::INFINITY; branches];
        for b in 0..branches {
            for &c in &graph.candidates[graph.offsets[b] as usize..graph.offsets[b + 1] as usize] {
                if c & HIT != 0 {
                    branch_value[b] = branch_value[b].min(graph.hits[(c & !HIT) as usize]);
                } else {
                    reverse[fill[c as usize]] = b as u32;
                    fill[c as usize] += 1;
                }
            }
        }
        let mut k = Knuth {
            t: initial_values(graph),
            settled: vec![false; n],
            tentative: vec![f64::INFINITY; n],
            branch_value,
            branch_resolved: vec![false; branches],
            reverse_offsets: counts,
            reverse,
            heap: BinaryHeap::new(),
        };
        for i in 0..n {
            let v = if graph.goal[i] {
                0.0
            } else {
                graph.combine(i, |b| k.branch_value[b])
            };
            if v.is_finite() {
                k.tentative[i] = v;
                k.heap.push(Reverse((v.to_bits(), i as u32)));
            }
        }
        k
    }

    fn work(&mut self, graph: &Graph, deadline: Instant) -> bool {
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
            let candidate = graph.kappa + v;
            for r in self.reverse_offsets[y]..self.reverse_offsets[y + 1] {
                let b = self.reverse[r] as usize;
                if self.branch_resolved[b] {
                    continue;
                }
                self.branch_resolved[b] = true;
                if candidate < self.branch_value[b] {
                    self.branch_value[b] = candidate;
                    let i = b / per_node;
                    if !self.settled[i] {
                        let nv = graph.combine(i, |bb| self.branch_value[bb]);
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
