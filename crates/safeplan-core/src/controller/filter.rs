//! The least-restrictive safety filter over the prior game (Fisac et al., "A General Safety
//! Framework for Learning-Based Control", 2018): a proposed input (a learned game's, a learning
//! agent's) is applied only where every motion it can cause under the *prior* set `|d| ≤ R`
//! stays free and ends, one control period later, at a state the prior game certifies; the
//! prior's own held feedback otherwise.
//!
//! # The invariant
//!
//! At every control instant the state is either certified by the prior game (finite time to
//! goal: its lookahead certifies an input for a whole step `h`) or inside the step of a held
//! certified prior input ([`HoldRule`], the rule of [`crate::sim::rollout::rollout`]). A proposal
//! is *admissible* at `x` when, for every extreme point `d` of the prior's polytope at `x` (and,
//! for a planar ball, the midpoints of its sides, where the ball touches the polygon), the
//! motion under the proposal held for the control period is free and inside the state box
//! over its whole swept hull (every constant disturbance of the polytope, as the planner's
//! motion check), and its end state is in the goal or certified by the prior. Applying an
//! admissible proposal keeps the invariant (and forgets the held prior input: the state has left
//! that input's path); otherwise the prior's held feedback is applied, which keeps it by the
//! prior's own certificate. So the filter never leaves the prior game's capture basin, to the
//! same extent as the prior's feedback does not: the end states are checked at finitely many
//! disturbances, as the planner's branches are.
//!
//! With a time budget ([`SafetyFilter::reset`] at a start), a proposal is admissible only if
//! every end state's prior time to goal fits in what is left of the prior's guaranteed time
//! at the start: `t + period + T_p(x') ≤ T_p(start)`. The guaranteed time of a filtered run is
//! then the prior's.

use crate::error::{ensure_finite, ensure_len, Error, Result};
use crate::planner::{Planner, QueryScratch};
use crate::sets::DisturbanceSet;
use crate::sim::feedback::HoldRule;

/// Slack of the time budget's comparison (round-off of summed periods).
const BUDGET_SLACK: f64 = 1e-9;

/// The safety filter's state across one run: the prior's held input, the time, the budget.
///
/// The filter does not hold the prior planner: every call takes it, so that a caller (the
/// Python binding) can keep the planner elsewhere. Use one filter per run and the same prior
/// planner throughout.
///
/// # Example
/// ```
/// use safeplan_core::{controller::SafetyFilter, dynamics::Dynamics, planner::{Planner, PlannerSettings}, sets::{DisturbanceSet, Region}, world::World};
/// let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![], 0.0).unwrap();
/// let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
/// let dist = DisturbanceSet::Ball { radius: 0.3, directions: 8 };
/// let mut prior = Planner::new(world, Dynamics::single_integrator(2, 1.0).unwrap(), goal, dist, PlannerSettings::default(), 0).unwrap();
/// prior.solve(2000, None, &|| false).unwrap();
/// let mut filter = SafetyFilter::new(&prior, None).unwrap();
/// let budget = filter.reset(&prior, Some(&[0.2, 0.2])).unwrap();
/// assert!(budget.is_finite());
/// // Driving away from the goal at full speed is not admissible for long.
/// let (u, _) = filter.filter(&prior, None, &[0.2, 0.2], &[0.0, 1.0]).unwrap();
/// assert_eq!(u.len(), 2);
/// ```
#[derive(Debug, Clone)]
pub struct SafetyFilter {
    period: f64,
    hold: HoldRule,
    deadline: f64,
    last_t: Option<f64>,
    calls: usize,
    interventions: usize,
}

/// Reusable buffers of the admissibility check.
#[derive(Default)]
struct Buffers {
    points: Vec<f64>,
    paths: Vec<f64>,
    hull: Vec<f64>,
    end: Vec<f64>,
    query: QueryScratch,
}

impl SafetyFilter {
    /// A filter over `prior`'s last completed solution for proposals held for
    /// `control_period_secs` (default `h / 2`, the rollouts' default, `h` the prior's step).
    ///
    /// # Errors
    /// No solution yet; a period that is not finite and positive.
    pub fn new(prior: &Planner, control_period_secs: Option<f64>) -> Result<Self> {
        let step = prior.params().ok_or(Error::NotSolved)?.step;
        let period = control_period_secs.unwrap_or(0.5 * step);
        if !(period.is_finite() && period > 0.0) {
            return Err(Error::invalid("control_period_secs", format!("must be finite and positive, got {period}")));
        }
        Ok(SafetyFilter { period, hold: HoldRule::default(), deadline: f64::INFINITY, last_t: None, calls: 0, interventions: 0 })
    }

    /// How long each proposal is held, seconds.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The prior's guaranteed time to goal at the start of the run (the budget), ∞ without one.
    pub fn guaranteed_time(&self) -> f64 {
        self.deadline
    }

    /// Calls of [`SafetyFilter::filter`] since the last reset.
    pub fn calls(&self) -> usize {
        self.calls
    }

    /// Calls since the last reset where the filter replaced the proposal.
    pub fn interventions(&self) -> usize {
        self.interventions
    }

    /// Starts a run: forgets the held input and the time; with a `start`, sets the time budget
    /// to the prior's guaranteed time there and returns it (∞ without a start, or where the
    /// prior certifies none: then only safety is filtered for).
    ///
    /// # Errors
    /// A start of the wrong length or not finite.
    pub fn reset(&mut self, prior: &Planner, start: Option<&[f64]>) -> Result<f64> {
        self.hold.reset();
        self.last_t = None;
        self.calls = 0;
        self.interventions = 0;
        self.deadline = match start {
            Some(x) => {
                ensure_len("start", x, prior.problem().state_dim())?;
                ensure_finite("start", x)?;
                prior.time_to_goal(x)?[0]
            }
            None => f64::INFINITY,
        };
        Ok(self.deadline)
    }

    /// The input to apply at time `t` (default: the last call's time plus the period, 0 at the
    /// first call) and state `x`, given the `proposed` input (clipped to the control set first,
    /// as an actuator saturates), and whether the filter replaced it.
    ///
    /// # Errors
    /// Wrong lengths, non-finite values, time running backwards, an unsolved prior.
    pub fn filter(&mut self, prior: &Planner, t: Option<f64>, x: &[f64], proposed: &[f64]) -> Result<(Vec<f64>, bool)> {
        let problem = prior.problem();
        ensure_len("state", x, problem.state_dim())?;
        ensure_len("proposed input", proposed, problem.dynamics.control_dim())?;
        ensure_finite("state", x)?;
        ensure_finite("proposed input", proposed)?;
        let t = match (t, self.last_t) {
            (Some(t), Some(last)) if t < last => {
                return Err(Error::invalid("t", format!("must not decrease: {t} after {last}")));
            }
            (Some(t), _) => t,
            (None, Some(last)) => last + self.period,
            (None, None) => 0.0,
        };
        if !t.is_finite() {
            return Err(Error::invalid("t", format!("must be finite, got {t}")));
        }
        self.last_t = Some(t);
        self.calls += 1;
        let mut u = proposed.to_vec();
        problem.dynamics.control_set().clip(&mut u);
        let mut buffers = Buffers::default();
        if self.check(prior, t, x, &u, &mut buffers)? {
            self.hold.reset();
            return Ok((u, false));
        }
        let c = prior.certified_input(x, &mut buffers.query)?;
        let applied = self.hold.apply(t, c.value, c.input, c.step);
        let intervened = applied != u;
        if intervened {
            self.interventions += 1;
        }
        Ok((applied, intervened))
    }

    /// Whether `input` (clipped to the control set) is admissible at time `t` (for the budget)
    /// and state `x`: the check of [`SafetyFilter::filter`], without changing the filter.
    ///
    /// # Errors
    /// As [`SafetyFilter::filter`].
    pub fn admissible(&self, prior: &Planner, t: f64, x: &[f64], input: &[f64]) -> Result<bool> {
        let problem = prior.problem();
        ensure_len("state", x, problem.state_dim())?;
        ensure_len("input", input, problem.dynamics.control_dim())?;
        ensure_finite("state", x)?;
        ensure_finite("input", input)?;
        let mut u = input.to_vec();
        problem.dynamics.control_set().clip(&mut u);
        self.check(prior, t, x, &u, &mut Buffers::default())
    }

    fn check(&self, prior: &Planner, t: f64, x: &[f64], u: &[f64], b: &mut Buffers) -> Result<bool> {
        let problem = prior.problem();
        let n = problem.state_dim();
        let pd = problem.position_dim();
        let p = problem.dynamics.disturbance_dim();
        if !problem.is_free(x) {
            return Ok(false);
        }
        disturbances(&problem.disturbance, &x[..pd], p, &mut b.points);
        let nd = b.points.len() / p;
        let stepper = problem.dynamics.stepper(self.period);
        let pieces = stepper.substeps;
        let pad = problem.path_pad(self.period / pieces as f64);
        b.paths.clear();
        for d in b.points.chunks_exact(p) {
            stepper.step(x, u, d, &mut b.paths);
        }
        // Every piece's states inside the state box, and the hull of each piece's ends over
        // all disturbances free: the motion is affine in a constant disturbance.
        if !b.paths.chunks_exact(n).all(|s| problem.in_state_box(s)) {
            return Ok(false);
        }
        for k in 0..pieces {
            b.hull.clear();
            for d in 0..nd {
                if k == 0 {
                    b.hull.extend_from_slice(&x[..pd]);
                } else {
                    let at = (d * pieces + k - 1) * n;
                    b.hull.extend_from_slice(&b.paths[at..at + pd]);
                }
                let at = (d * pieces + k) * n;
                b.hull.extend_from_slice(&b.paths[at..at + pd]);
            }
            if !problem.world.hull_free_padded(&b.hull, pad) {
                return Ok(false);
            }
        }
        let left = self.deadline - t - self.period + BUDGET_SLACK;
        for d in 0..nd {
            let at = (d * pieces + pieces - 1) * n;
            b.end.clear();
            b.end.extend_from_slice(&b.paths[at..at + n]);
            problem.wrap(&mut b.end);
            if problem.in_goal(&b.end) {
                continue;
            }
            let value = prior.certified_input(&b.end, &mut b.query)?.value;
            if !(value.is_finite() && value <= left) {
                return Ok(false);
            }
        }
        Ok(true)
    }
}

/// The disturbances an admissibility check moves under: the extreme points of the prior's
/// polytope at `position` (its centre last), and for a planar ball also the midpoints of the
/// polygon's sides, the points where it touches the ball (more end states checked where the
/// capture basin is not convex).
fn disturbances(set: &DisturbanceSet, position: &[f64], p: usize, out: &mut Vec<f64>) {
    set.extreme_points(position, p, out);
    if let DisturbanceSet::Ball { radius, directions } = set {
        if p == 2 && *radius > 0.0 {
            let k = *directions;
            for j in 0..k {
                let a = std::f64::consts::TAU * (j as f64 + 0.5) / k as f64;
                out.push(radius * a.cos());
                out.push(radius * a.sin());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::planner::PlannerSettings;
    use crate::sets::Region;
    use crate::world::World;

    fn prior() -> Planner {
        let world =
            World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.0).unwrap();
        let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
        let dist = DisturbanceSet::Ball { radius: 0.3, directions: 8 };
        let mut p = Planner::new(world, Dynamics::single_integrator(2, 1.0).unwrap(), goal, dist, PlannerSettings::default(), 0).unwrap();
        p.solve(2000, None, &|| false).unwrap();
        p
    }

    #[test]
    fn refuses_a_proposal_into_the_wall_and_keeps_a_safe_one() {
        let p = prior();
        let mut f = SafetyFilter::new(&p, None).unwrap();
        f.reset(&p, None).unwrap();
        // Next to the wall's left face, heading into it.
        let x = [0.37, 0.3];
        assert!(!f.admissible(&p, 0.0, &x, &[1.0, 0.0]).unwrap());
        let (u, intervened) = f.filter(&p, Some(0.0), &x, &[1.0, 0.0]).unwrap();
        assert!(intervened && u != vec![1.0, 0.0]);
        // Upwards along the wall, towards the gap above it, stays in the basin.
        assert!(f.admissible(&p, 0.0, &x, &[0.0, 1.0]).unwrap());
        assert_eq!(f.interventions(), 1);
    }

    #[test]
    fn the_budget_refuses_detours() {
        let p = prior();
        let mut f = SafetyFilter::new(&p, None).unwrap();
        let x = [0.1, 0.1];
        let t0 = f.reset(&p, Some(&x)).unwrap();
        assert!(t0.is_finite());
        // Moving away from the goal is safe here but cannot keep the prior's time.
        assert!(!f.admissible(&p, 0.0, &x, &[-0.7, -0.7]).unwrap());
        f.reset(&p, None).unwrap();
        assert!(f.admissible(&p, 0.0, &x, &[-0.1, -0.1]).unwrap());
    }

    #[test]
    fn bad_input_is_an_error() {
        let p = prior();
        let mut f = SafetyFilter::new(&p, None).unwrap();
        assert!(matches!(f.filter(&p, None, &[0.1], &[0.0, 0.0]), Err(Error::DimensionMismatch { .. })));
        assert!(matches!(f.filter(&p, None, &[0.1, 0.1], &[f64::NAN, 0.0]), Err(Error::InvalidParameter { .. })));
        f.filter(&p, Some(1.0), &[0.1, 0.1], &[0.0, 0.0]).unwrap();
        assert!(matches!(f.filter(&p, Some(0.5), &[0.1, 0.1], &[0.0, 0.0]), Err(Error::InvalidParameter { .. })));
        assert!(SafetyFilter::new(&p, Some(0.0)).is_err());
    }
}
