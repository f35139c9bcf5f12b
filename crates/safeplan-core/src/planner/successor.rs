//! The successor rule: where one step of the game leads from a state under an input and a
//! disturbance, and which sampled values stand for it. Graph construction and the feedback at
//! arbitrary states both use this one function, so the solver and the controller never mix rules.

use crate::dynamics::Stepper;
use crate::spatial::SpatialIndex;

use super::params::{EpochParams, Scheme};
use super::problem::Problem;

/// The sample set of one epoch, with what the successor rule needs to query it.
pub struct SampleSet<'a> {
    /// States, row-major `n × state_dim`.
    pub states: &'a [f64],
    /// Position clearance of each sample.
    pub clearance: &'a [f64],
    /// Index over the states.
    pub index: &'a SpatialIndex,
}

/// What one branch `(x, u, d)` of the Bellman step is worth, before the values are known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The motion collides or leaves the state box: worth `T = ∞`.
    Dead,
    /// The motion enters the goal after this time (exact hitting).
    Hit(f64),
    /// `κ + min T(y)` over the candidates written to the scratch list.
    Candidates,
}

/// Scratch buffers for [`branch`], one per thread.
#[derive(Default)]
pub struct Scratch {
    path: Vec<f64>,
    neighbours: Vec<(u32, f64)>,
    within: Vec<u32>,
    /// Candidates of the last [`Outcome::Candidates`].
    pub candidates: Vec<u32>,
    end: Vec<f64>,
}

/// Evaluates one branch from state `x` with input `u` and disturbance `d`.
pub fn branch(
    problem: &Problem,
    params: &EpochParams,
    stepper: &Stepper,
    samples: &SampleSet,
    x: &[f64],
    u: &[f64],
    d: &[f64],
    s: &mut Scratch,
) -> Outcome {
    let n = problem.state_dim();
    let pd = problem.position_dim();
    let exact_hitting = problem.settings.scheme == Scheme::Nearest;
    s.path.clear();
    stepper.step(x, u, d, &mut s.path);
    let pieces = stepper.substeps;
    let mut prev_clear = None;
    for k in 0..pieces {
        let from = if k == 0 {
            &x[..pd]
        } else {
            &s.path[(k - 1) * n..(k - 1) * n + pd]
        };
        let state = &s.path[k * n..(k + 1) * n];
        let to = &state[..pd];
        if exact_hitting {
            if let Some(frac) = problem.goal.first_entry(from, to) {
                // Collision before the hit is collision.
                let hit: Vec<f64> = (0..pd)
                    .map(|i| from[i] + frac * (to[i] - from[i]))
                    .collect();
                if frac == 0.0 || problem.world.motion_free_with(from, &hit, prev_clear, None) {
                    return Outcome::Hit((k as f64 + frac) / pieces as f64 * stepper.h);
                }
                return Outcome::Dead;
            }
        }
        if !problem.in_state_box(state) {
            return Outcome::Dead;
        }
        let clear_to = problem.world.clearance(to);
        if !problem
            .world
            .motion_free_with(from, to, prev_clear, Some(clear_to))
        {
            return Outcome::Dead;
        }
        prev_clear = Some(clear_to);
    }
    s.end.clear();
    s.end
        .extend_from_slice(&s.path[(pieces - 1) * n..pieces * n]);
    problem.wrap(&mut s.end);
    let end_pos = &s.end[..pd];
    let end_clear = prev_clear.unwrap_or_else(|| problem.world.clearance(end_pos));
    // Ball or stencil members must be visible from the successor point.
    let visible = |y: u32| {
        let yi = y as usize;
        let ypos = &samples.states[yi * n..yi * n + pd];
        problem
            .world
            .motion_free_with(end_pos, ypos, Some(end_clear), Some(samples.clearance[yi]))
    };
    s.candidates.clear();
    match problem.settings.scheme {
        Scheme::Igame => {
            s.within.clear();
            samples
                .index
                .within(&s.end, params.ball_radius, &mut s.within);
            s.candidates
                .extend(s.within.iter().copied().filter(|&y| visible(y)));
        }
        Scheme::Nearest => {
            // The nearest sample, or if a wall hides it the nearest visible of the next few.
            let (y, _) = samples.index.nearest(&s.end);
            if visible(y) {
                s.candidates.push(y);
            } else {
                samples.index.nearest_k(&s.end, 4, &mut s.neighbours);
                if let Some(&(y, _)) = s.neighbours.iter().find(|(y, _)| visible(*y)) {
                    s.candidates.push(y);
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
