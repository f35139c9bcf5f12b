//! The successor rule: where one step of the game leads from a state under an input and a
//! disturbance, and which sampled values stand for it. Graph construction and the feedback at
//! arbitrary states both use this one function, so the solver and the controller never mix rules.

use super::interpolation::Stencils;
use super::simplex_stencil::SimplexStencil;
use super::spatial::SpatialIndex;
use crate::dynamics::Stepper;

use super::params::{EpochParams, Scheme};
use super::params::{PlannerSettings, STEERING_CANDIDATES};
use crate::problem::Problem;

/// The sample set of one epoch, with what the successor rule needs to query it.
pub struct SampleSet<'a> {
    /// States, row-major `n × state_dim`.
    pub states: &'a [f64],
    /// Position clearance of each sample.
    pub clearance: &'a [f64],
    /// Index over the states.
    pub index: &'a SpatialIndex,
    /// Delaunay stencils (interpolating schemes, 2-D states; other dimensions use the simplex
    /// of the nearest samples, [`SimplexStencil`]).
    pub stencils: Option<&'a Stencils>,
}

/// What one branch `(x, u, d)` of the Bellman step is worth, before the values are known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The motion collides or leaves the state box: worth `T = ∞`.
    Dead,
    /// The motion enters the goal after this time (exact hitting).
    Hit(f64),
    /// `κ + min T(y)` over the candidates written to the scratch list (for the guarded
    /// nearest rule the max over them, [`super::graph::Graph::guarded`]), or with weights
    /// `κ + Σ w T(y)` (interpolation) or `κ + min (T(y) + w)` (steering margins).
    Candidates,
}

/// Scratch buffers for [`branch`], one per thread.
#[derive(Default)]
pub struct Scratch {
    neighbours: Vec<(u32, f64)>,
    within: Vec<u32>,
    /// Candidates of the last [`Outcome::Candidates`].
    pub candidates: Vec<u32>,
    /// Their weights, for interpolating schemes (empty otherwise).
    pub weights: Vec<f64>,
    stencil: Vec<(u32, f64)>,
    simplex: SimplexStencil,
    relative: Vec<f64>,
    simplex_out: Vec<(usize, f64)>,
    /// Whether the nearest sample of the last [`Outcome::Candidates`] (or of a branch dead for
    /// want of a visible sample) was hidden by a wall, so that its candidate is a farther
    /// visible sample or none: such branches are recomputed whenever samples are added.
    pub hidden: bool,
    pub(crate) end: Vec<f64>,
    fan: Vec<f64>,
    hull: Vec<f64>,
    /// The motions of one input under every disturbance: `nd × substeps` states.
    pub paths: Vec<f64>,
    /// A sample and its cell probes, row-major.
    pub(crate) probes: Vec<f64>,
    /// The disturbance set's extreme points at each of them.
    pub(crate) probe_extremes: Vec<f64>,
}

/// Whether the motion from `x` under input `u` stays free for *every* disturbance of the
/// polytope whose extreme points are `disturbances`, not just at its vertices: the motion is
/// affine in the (constant) disturbance, so over one piece of the step the positions sweep
/// the convex hull of the vertex motions' positions at the piece's two ends.
///
/// `pad` widens every check by how far a curved motion strays from the chords of its pieces.
///
/// With `goal_cut` (exact goal hitting) the sweep stops at the first time, within a piece, at
/// which every vertex motion's chord is inside the goal by the bulge: the goal is convex and
/// positions (and the goal box's coordinates) are affine in the disturbance at a given time, so
/// every motion of the polytope has entered the goal by then, and what it does afterwards does
/// not matter. Without the cut a state just short of the goal, heading at it, lost every input
/// whose step would have carried it on out of the workspace; cut at piece ends only, it lost
/// them where the step is one piece (the single integrator), and in a world whose large step
/// (`h` = 0.14) put the goal at the workspace's edge its values beside the goal were 0.3 s for
/// a hundredth of a second's travel, and flown runs from certified starts were late.
#[allow(clippy::too_many_arguments)]
pub fn swept_free(
    problem: &Problem,
    x: &[f64],
    paths: &[f64],
    nd: usize,
    pieces: usize,
    free_radius: f64,
    pad: f64,
    goal_cut: bool,
    s: &mut Scratch,
) -> bool {
    let n = problem.state_dim();
    let pd = problem.position_dim();
    let mut swept = pieces;
    // The fraction of the last swept piece at which every vertex motion is in the goal.
    let mut cut = 1.0;
    if goal_cut {
        let piece = |d: usize, k: usize| &paths[(d * pieces + k) * n..(d * pieces + k + 1) * n];
        let start = |d: usize, k: usize| if k == 0 { &x[..n] } else { piece(d, k - 1) };
        if let Some((k, f)) = (0..pieces).find_map(|k| {
            let (mut enter, mut leave) = (0.0f64, 1.0f64);
            for d in 0..nd {
                let (a, b) = (start(d, k), piece(d, k));
                // The goal is convex: a chord is inside it on one interval.
                let e = problem.goal_entry(a, b, pad)?;
                let l = 1.0 - problem.goal_entry(b, a, pad)?;
                enter = enter.max(e);
                leave = leave.min(l);
            }
            (enter <= leave).then_some((k, enter))
        }) {
            swept = k + 1;
            cut = f;
        }
    }
    s.fan.clear();
    for d in 0..nd {
        for k in 0..swept {
            let at = (d * pieces + k) * n;
            if k + 1 == swept && cut < 1.0 {
                // Positions are affine in the disturbance at a given time, and the goal is
                // convex: at this fraction of the piece every motion of the set is in it.
                let from = if k == 0 { &x[..pd] } else { &paths[at - n..at - n + pd] };
                s.fan.extend((0..pd).map(|i| from[i] + cut * (paths[at + i] - from[i])));
            } else {
                s.fan.extend_from_slice(&paths[at..at + pd]);
            }
        }
    }
    let pieces = swept;
    let origin = &x[..pd];
    let reach = s.fan.chunks_exact(pd).map(|q| crate::sets::dist(q, origin)).fold(0.0, f64::max);
    if free_radius > reach + pad {
        // Everything swept lies in a free ball around x; the workspace box is convex, and the
        // hulls of the pieces (the first from x) lie in it if their points do, by the bulge.
        return problem.world.in_bounds_by(origin, pad) && s.fan.chunks_exact(pd).all(|q| problem.world.in_bounds_by(q, pad));
    }
    for k in 0..pieces {
        s.hull.clear();
        if k == 0 {
            s.hull.extend_from_slice(origin);
        }
        for d in 0..nd {
            let base = (d * pieces + k) * pd;
            if k > 0 {
                s.hull.extend_from_slice(&s.fan[base - pd..base]);
            }
            s.hull.extend_from_slice(&s.fan[base..base + pd]);
        }
        if !problem.world.hull_free_padded(&s.hull, pad) {
            return false;
        }
    }
    true
}

/// Evaluates one branch from state `x` whose motion (the states after each piece of the
/// step, from [`Stepper::step`]) is `path`.
pub fn branch(
    problem: &Problem,
    settings: &PlannerSettings,
    params: &EpochParams,
    stepper: &Stepper,
    samples: &SampleSet,
    x: &[f64],
    path: &[f64],
    free_radius: f64,
    s: &mut Scratch,
) -> Outcome {
    let n = problem.state_dim();
    let pd = problem.position_dim();
    let exact_hitting = settings.scheme.exact_hitting();
    let pieces = stepper.substeps;
    let pad = problem.path_pad(stepper.h / pieces as f64);
    s.hidden = false;
    // Clearance of x: a ball of this radius around it is free, and clearance is 1-Lipschitz,
    // so points inside need no collision query.
    let origin = &x[..pd];
    let mut prev_clear = Some(free_radius);
    for k in 0..pieces {
        let from = if k == 0 { &x[..pd] } else { &path[(k - 1) * n..(k - 1) * n + pd] };
        let state = &path[k * n..(k + 1) * n];
        let to = &state[..pd];
        if exact_hitting {
            let before = if k == 0 { &x[..n] } else { &path[(k - 1) * n..k * n] };
            if let Some(frac) = problem.goal_entry(before, state, pad) {
                // Collision, or leaving the state box (a speed bound), before the hit is death.
                let at_hit: Vec<f64> = (0..n).map(|i| before[i] + frac * (state[i] - before[i])).collect();
                let hit = &at_hit[..pd];
                if !problem.in_state_box(&at_hit) {
                    return Outcome::Dead;
                }
                if frac == 0.0 || problem.world.motion_free_padded(from, hit, prev_clear, None, pad) {
                    return Outcome::Hit((k as f64 + frac) / pieces as f64 * stepper.h);
                }
                return Outcome::Dead;
            }
        }
        if !problem.in_state_box(state) {
            return Outcome::Dead;
        }
        let inner = free_radius - crate::sets::dist(to, origin);
        // Both ends of the chord inside the box shrunk by the bulge: the curved piece is inside
        // the (convex) box. The first piece starts at x, which nothing else has checked.
        if inner > pad && problem.world.in_bounds_by(to, pad) && (k > 0 || problem.world.in_bounds_by(from, pad)) {
            prev_clear = Some(inner);
            continue;
        }
        let clear_to = problem.world.clearance(to);
        if !problem.world.motion_free_padded(from, to, prev_clear, Some(clear_to), pad) {
            return Outcome::Dead;
        }
        prev_clear = Some(clear_to);
    }
    s.end.clear();
    s.end.extend_from_slice(&path[(pieces - 1) * n..pieces * n]);
    problem.wrap(&mut s.end);
    let end_clear = prev_clear.unwrap_or_else(|| problem.world.clearance(&s.end[..pd]));
    if problem.cannot_stop_clear_by(&s.end, end_clear) {
        return Outcome::Dead;
    }
    targets(problem, settings, params, samples, end_clear, None, s)
}

/// Writes the end state of a motion `path` (the states after each piece of the step), wrapped,
/// to the scratch's end state, as [`branch`] does.
pub fn free_end(problem: &Problem, path: &[f64], pieces: usize, s: &mut Scratch) {
    let n = problem.state_dim();
    s.end.clear();
    s.end.extend_from_slice(&path[(pieces - 1) * n..pieces * n]);
    problem.wrap(&mut s.end);
}

/// The position clearance at the end of a motion from `x` (clearance `free_radius`) that is
/// known to be free and to miss the goal (a branch whose outcome was [`Outcome::Candidates`], or
/// dead for want of a visible sample), computed exactly as [`branch`] computes it, so that
/// [`targets`] gives the same candidates, without the collision checks.
pub fn end_clearance(problem: &Problem, x: &[f64], path: &[f64], pieces: usize, free_radius: f64) -> f64 {
    let n = problem.state_dim();
    let pd = problem.position_dim();
    let to = &path[(pieces - 1) * n..(pieces - 1) * n + pd];
    let inner = free_radius - crate::sets::dist(to, &x[..pd]);
    if inner > 0.0 {
        inner
    } else {
        problem.world.clearance(to)
    }
}

/// Candidates of the simplex stencil in other dimensions than 2: the nearest samples per
/// dimension of the state (`8 d`: measured enough for interior points of a dense set to lie in
/// their hull, in 2-D to 4-D).
const SIMPLEX_CANDIDATES_PER_DIM: usize = 8;

/// The stencil of `s.end` on the simplex of its nearest samples that contains it (periodic
/// coordinates taken as the nearest image), written to `s.stencil`; false if there is none.
fn knn_simplex(problem: &Problem, samples: &SampleSet, s: &mut Scratch) -> bool {
    let n = problem.state_dim();
    samples.index.nearest_k(&s.end, SIMPLEX_CANDIDATES_PER_DIM * n, &mut s.neighbours);
    s.relative.clear();
    for &(y, _) in &s.neighbours {
        let state = &samples.states[y as usize * n..(y as usize + 1) * n];
        for i in 0..n {
            let diff = state[i] - s.end[i];
            s.relative.push(if problem.periodic[i].is_some() { crate::dynamics::wrap_angle(diff) } else { diff });
        }
    }
    s.stencil.clear();
    if !s.simplex.solve(&s.relative, n, &mut s.simplex_out) {
        return false;
    }
    s.stencil.extend(s.simplex_out.iter().map(|&(j, w)| (s.neighbours[j].0, w)));
    true
}

/// The candidates standing for the successor state in `s`'s end state (position clearance
/// `end_clear`) under the scheme's rule: written to the scratch, with [`Scratch::hidden`].
/// `nearest`, if given, is the end state's nearest sample (as the index would find it).
pub fn targets(
    problem: &Problem,
    settings: &PlannerSettings,
    params: &EpochParams,
    samples: &SampleSet,
    end_clear: f64,
    nearest: Option<u32>,
    s: &mut Scratch,
) -> Outcome {
    let n = problem.state_dim();
    let pd = problem.position_dim();
    let mut end_buf = [0.0; 3];
    end_buf[..pd].copy_from_slice(&s.end[..pd]);
    let end_pos = &end_buf[..pd];
    s.hidden = false;
    // Ball or stencil members must be visible from the successor point.
    let visible = |y: u32| {
        let yi = y as usize;
        let ypos = &samples.states[yi * n..yi * n + pd];
        problem.world.motion_free_with(end_pos, ypos, Some(end_clear), Some(samples.clearance[yi]))
    };
    s.candidates.clear();
    s.weights.clear();
    let nearest_visible = |s: &mut Scratch| {
        // The nearest sample, or if a wall hides it the nearest visible of the next few.
        let y = nearest.unwrap_or_else(|| samples.index.nearest(&s.end).0);
        if visible(y) {
            s.candidates.push(y);
        } else {
            s.hidden = true;
            samples.index.nearest_k(&s.end, 4, &mut s.neighbours);
            if let Some(&(y, _)) = s.neighbours.iter().find(|(y, _)| visible(*y)) {
                s.candidates.push(y);
            }
        }
    };
    match settings.scheme {
        Scheme::Igame => {
            s.within.clear();
            samples.index.within(&s.end, params.ball_radius, &mut s.within);
            s.candidates.extend(s.within.iter().copied().filter(|&y| visible(y)));
        }
        Scheme::Nearest if settings.guarded() => {
            // The k nearest samples, nearest first; those visible from the successor point
            // guard it, the first of them giving its value.
            samples.index.nearest_k(&s.end, settings.guard(), &mut s.neighbours);
            for k in 0..s.neighbours.len() {
                let y = s.neighbours[k].0;
                if visible(y) {
                    s.candidates.push(y);
                } else {
                    s.hidden = true;
                }
            }
        }
        Scheme::Nearest if settings.steers() => {
            // The nearest visible samples, each with the time to steer to it: the successor is
            // worth the least of `T(y) + margin` (a sample it cannot steer to does not count).
            let steering = problem.steering.as_ref().expect("steering settings are resolved against the problem");
            samples.index.nearest_k(&s.end, STEERING_CANDIDATES, &mut s.neighbours);
            for k in 0..s.neighbours.len() {
                let y = s.neighbours[k].0;
                if !visible(y) {
                    continue;
                }
                let yi = y as usize;
                let margin = steering.time(&s.end[..n], &samples.states[yi * n..(yi + 1) * n]);
                if margin.is_finite() {
                    s.candidates.push(y);
                    s.weights.push(margin);
                }
            }
        }
        Scheme::Nearest => nearest_visible(s),
        Scheme::Barycentric => {
            let inside = match samples.stencils {
                Some(stencils) => stencils.stencil(&s.end, &mut s.stencil),
                None => knn_simplex(problem, samples, s),
            };
            if inside && s.stencil.iter().all(|&(y, _)| visible(y)) {
                for &(y, w) in &s.stencil {
                    s.candidates.push(y);
                    s.weights.push(w);
                }
            } else {
                // Outside the hull or with a vertex behind a wall: the nearest visible sample.
                nearest_visible(s);
                if !s.candidates.is_empty() {
                    s.weights.push(1.0);
                }
            }
        }
    }
    if s.candidates.is_empty() {
        Outcome::Dead
    } else {
        Outcome::Candidates
    }
}
