//! The game being solved: world, dynamics, goal and disturbance set, validated together, with
//! the constants derived from them. It holds no solver settings: the same game is solved by
//! every scheme, and simulated without any planner.

use serde::{Deserialize, Serialize};

use crate::dynamics::{wrap_angle, Dynamics};
use crate::error::{Error, Result};
use crate::goal_box::GoalBox;
use crate::sets::{DisturbanceSet, Region};
use crate::steering::Steering;
use crate::world::{GoalRegion, World};

/// A validated time-optimal approach–evasion problem.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Problem {
    /// The workspace.
    pub world: World,
    /// The known dynamics.
    pub dynamics: Dynamics,
    /// The goal region on the position coordinates.
    pub goal: GoalRegion,
    /// Bounds the goal puts on the other coordinates (a speed, a heading), if any: the goal
    /// is then `goal × goal_box` ([`Problem::in_goal`]).
    pub goal_box: Option<GoalBox>,
    /// The disturbance set the game is played against.
    pub disturbance: DisturbanceSet,
    /// State box, lower corner.
    pub lower: Vec<f64>,
    /// State box, upper corner.
    pub upper: Vec<f64>,
    /// Period of each periodic state coordinate.
    pub periodic: Vec<Option<f64>>,
    /// `M ≥ sup |f|`.
    pub speed_bound: f64,
    /// `ℓ`, the Lipschitz constant of `f` in `x`.
    pub lipschitz: f64,
    /// Bound on the position's acceleration along a step ([`Dynamics::path_acceleration`]).
    pub path_accel: f64,
    /// Weights of the state metric ([`Dynamics::metric_weights`]).
    pub metric: Vec<f64>,
    /// The largest disturbance norm of the set ([`DisturbanceSet::bound`]).
    pub disturbance_norm: f64,
    /// The largest distance the robot may need to stop moving towards a surface
    /// ([`Dynamics::max_stopping_distance`]); 0 for systems that stop at once.
    pub max_stopping_distance: f64,
    /// A bound on the position's speed ([`Dynamics::position_speed_bound`]).
    pub position_speed_bound: f64,
    /// Characteristic length `L`: the workspace's largest side.
    pub length_scale: f64,
    /// Characteristic speed `v` ([`Dynamics::nominal_speed`]); `L / v` is the time scale of
    /// the step.
    pub speed_scale: f64,
    /// Velocities the robot holds against every disturbance of the set, where its control sets
    /// the state's velocity ([`Steering::for_dynamics`]): the nearest rule's steering margins.
    pub steering: Option<Steering>,
}

impl Problem {
    /// Validates and assembles a problem.
    ///
    /// # Errors
    /// Dynamics that do not fit the world; a goal of the wrong dimension, with numbers beyond
    /// [`crate::world::MAX_COORDINATE`], outside the workspace or inside obstacles; a disturbance set of the wrong dimension, or so
    /// large that the controls can nowhere overcome it.
    pub fn new(world: World, dynamics: Dynamics, goal: Region, disturbance: DisturbanceSet) -> Result<Self> {
        dynamics.check_world(&world)?;
        if goal.dim() != world.dim() {
            return Err(Error::dims(
                "goal",
                format!("{} position coordinates", world.dim()),
                format!("a {}-D {}", goal.dim(), goal.kind()),
            ));
        }
        crate::world::check_magnitude("goal", &goal)?;
        let goal = GoalRegion::new(goal)?;
        check_goal_reachable_region(&world, &goal)?;
        let p = dynamics.disturbance_dim();
        match &disturbance {
            DisturbanceSet::Ball { radius, .. } => {
                if !(radius.is_finite() && *radius >= 0.0) {
                    return Err(Error::invalid("disturbance_bound", format!("must be finite and ≥ 0, got {radius}")));
                }
            }
            DisturbanceSet::Grid(g) => {
                if g.dim != p || g.lower.len() != world.dim() {
                    return Err(Error::dims(
                        "disturbance set",
                        format!("boxes of dimension {p} over {}-D positions", world.dim()),
                        format!("dimension {} over {}-D positions", g.dim, g.lower.len()),
                    ));
                }
            }
        }
        let sup = disturbance.sup_norm(p);
        let true_sup = disturbance.bound();
        if let Some(authority) = dynamics.control_authority() {
            if true_sup >= authority {
                return Err(Error::InvalidProblem(format!(
                    "the disturbance bound {true_sup} is at least the control authority {authority} of {}: \
                     the disturbance can hold the robot still anywhere, so the goal cannot be guaranteed \
                     from any state outside it",
                    dynamics.name()
                )));
            }
        }
        let (lower, upper, periodic) = dynamics.state_bounds(&world);
        let speed_bound = dynamics.speed_bound(&world, sup);
        let lipschitz = dynamics.lipschitz_under(sup);
        let path_accel = dynamics.path_acceleration(sup, speed_bound);
        let metric = dynamics.metric_weights();
        let max_stopping_distance = dynamics.max_stopping_distance(true_sup);
        let position_speed_bound = dynamics.position_speed_bound(&world, sup);
        let length_scale = (0..world.dim()).map(|i| world.upper()[i] - world.lower()[i]).fold(0.0, f64::max);
        let nominal = dynamics.nominal_speed();
        let speed_scale = if nominal > 0.0 { nominal } else { speed_bound };
        let steering = Steering::for_dynamics(&dynamics, sup);
        Ok(Problem {
            world,
            dynamics,
            goal,
            goal_box: None,
            disturbance,
            lower,
            upper,
            periodic,
            speed_bound,
            lipschitz,
            path_accel,
            metric,
            disturbance_norm: true_sup,
            max_stopping_distance,
            position_speed_bound,
            length_scale,
            speed_scale,
            steering,
        })
    }

    /// The problem with a goal that also bounds the coordinates beyond the position
    /// (`lower`, `upper`: one value each, infinite for a free coordinate): the goal becomes the
    /// position region times that box.
    ///
    /// # Errors
    /// The errors of [`GoalBox::new`], or a box that misses the state box.
    pub fn with_goal_box(mut self, lower: Vec<f64>, upper: Vec<f64>) -> Result<Self> {
        let pd = self.position_dim();
        let periodic = self.periodic[pd..].iter().map(Option::is_some).collect();
        let b = GoalBox::new(lower, upper, periodic)?;
        for (i, (&lo, &hi)) in b.lower.iter().zip(&b.upper).enumerate() {
            if !b.periodic[i] && (hi < self.lower[pd + i] || lo > self.upper[pd + i]) {
                return Err(Error::InvalidProblem(format!(
                    "the goal's bounds [{lo}, {hi}] on state coordinate {} miss the state box [{}, {}]",
                    pd + i,
                    self.lower[pd + i],
                    self.upper[pd + i]
                )));
            }
        }
        self.goal_box = Some(b);
        Ok(self)
    }

    /// Whether the state `x` is in the goal: its position in the goal region and, with a goal
    /// box, its other coordinates in the box.
    pub fn in_goal(&self, x: &[f64]) -> bool {
        let pd = self.position_dim();
        self.goal.contains(&x[..pd]) && self.goal_box.as_ref().is_none_or(|b| b.contains(&x[pd..]))
    }

    /// Whether a state is in the goal with its position at least `depth` inside the region.
    pub fn in_goal_by(&self, x: &[f64], depth: f64) -> bool {
        let pd = self.position_dim();
        self.goal.signed_distance(&x[..pd]) <= -depth && self.goal_box.as_ref().is_none_or(|b| b.contains(&x[pd..]))
    }

    /// First fraction `s ∈ [0, 1]` of the piece from state `a` to state `b` at which the state
    /// is in the goal, its position at least `depth` inside the region (the chord's bulge; see
    /// [`GoalRegion::first_entry_by`]). With a goal box, the position's interval inside the
    /// (convex) region is intersected with the fractions at which the other coordinates, moving
    /// linearly along the piece, are in the box.
    pub fn goal_entry(&self, a: &[f64], b: &[f64], depth: f64) -> Option<f64> {
        let pd = self.position_dim();
        let (pa, pb) = (&a[..pd], &b[..pd]);
        let enter = self.goal.first_entry_by(pa, pb, depth)?;
        let Some(bx) = &self.goal_box else {
            return Some(enter);
        };
        // The region is convex: the chord is inside it on one interval, left where the
        // reversed chord enters.
        let leave = 1.0 - self.goal.first_entry_by(pb, pa, depth).unwrap_or(0.0);
        crate::goal_box::intersect(&[(enter, leave.max(enter))], &bx.inside(&a[pd..], &b[pd..])).first().map(|&(s, _)| s)
    }

    /// State dimension.
    pub fn state_dim(&self) -> usize {
        self.lower.len()
    }

    /// Position dimension.
    pub fn position_dim(&self) -> usize {
        self.world.dim()
    }

    /// How far a step's motion can stray from the chords between the ends of its pieces of
    /// `piece_secs` (see [`Dynamics::path_acceleration`]).
    pub fn path_pad(&self, piece_secs: f64) -> f64 {
        self.path_accel * piece_secs * piece_secs / 8.0
    }

    /// Whether a state is inside the state box (periodic coordinates always are).
    pub fn in_state_box(&self, x: &[f64]) -> bool {
        (0..self.state_dim()).all(|i| self.periodic[i].is_some() || (x[i] >= self.lower[i] && x[i] <= self.upper[i]))
    }

    /// Checks a problem read from bytes: its parts validated again (the dynamics through their
    /// constructors, [`Problem::new`] for the rest) must give back the same problem, derived
    /// constants included.
    ///
    /// # Errors
    /// [`Error::Corrupt`] naming what fails.
    pub fn check_rebuilds(&self) -> Result<()> {
        let corrupt = |e: Error| Error::Corrupt(format!("inconsistent problem: {e}"));
        let dynamics = self.dynamics.rebuilt().map_err(corrupt)?;
        let disturbance = match &self.disturbance {
            DisturbanceSet::Grid(g) => {
                let boxes =
                    crate::sets::GridBoxField::new(g.lower.clone(), g.upper.clone(), g.shape.clone(), g.low.clone(), g.high.clone(), g.dim)
                        .map_err(corrupt)?;
                // Learned sets are intersected with the prior ball: rebuilt with it.
                DisturbanceSet::Grid(match g.ball {
                    Some(b) => boxes.with_ball(b.radius, b.directions).map_err(corrupt)?,
                    None => boxes,
                })
            }
            ball => ball.clone(),
        };
        let mut rebuilt = Problem::new(self.world.clone(), dynamics, self.goal.region().clone(), disturbance).map_err(corrupt)?;
        if let Some(b) = &self.goal_box {
            rebuilt = rebuilt.with_goal_box(b.lower.clone(), b.upper.clone()).map_err(corrupt)?;
        }
        if postcard::to_allocvec(&rebuilt).ok() != postcard::to_allocvec(self).ok() {
            return Err(Error::Corrupt("inconsistent problem: its derived constants do not follow from its parts".into()));
        }
        Ok(())
    }

    /// Whether a state is free: inside the state box with a free position.
    pub fn is_free(&self, x: &[f64]) -> bool {
        self.in_state_box(x) && self.world.is_free(&x[..self.position_dim()])
    }

    /// Whether the robot at the free state `x` is lost: it approaches an obstacle or the
    /// workspace's edge closer than it can stop moving towards it ([`Dynamics::stopping`]
    /// against the set's largest disturbance), and the goal is farther than it can travel
    /// during that manoeuvre (entering the goal first ends the game). Every control then ends in
    /// collision or outside under a constant push, for a flat surface exactly and for a curved
    /// one conservatively. The planner treats such successors as lost, which the values of
    /// nearest samples a dispersion away need not reveal.
    pub fn cannot_stop(&self, x: &[f64]) -> bool {
        self.cannot_stop_clear_by(x, 0.0)
    }

    /// [`Problem::cannot_stop`] given a lower bound of `x`'s clearance (which the successor rule
    /// knows from its collision checks): when it exceeds every stopping distance, no obstacle is
    /// projected on.
    pub fn cannot_stop_clear_by(&self, x: &[f64], clearance_at_least: f64) -> bool {
        if self.max_stopping_distance <= 0.0 {
            return false;
        }
        let pd = self.position_dim();
        let p = &x[..pd];
        let mut goal_gap = None;
        let near_obstacles = clearance_at_least < self.max_stopping_distance;
        self.world.any_barrier(p, self.max_stopping_distance, near_obstacles, |toward, clearance| {
            let (distance, secs) = self.dynamics.stopping(x, toward, self.disturbance_norm);
            clearance < distance && *goal_gap.get_or_insert_with(|| self.goal.distance(p)) > self.position_speed_bound * secs
        })
    }

    /// Wraps the periodic coordinates of `x` into their range.
    pub fn wrap(&self, x: &mut [f64]) {
        for (i, p) in self.periodic.iter().enumerate() {
            if p.is_some() {
                x[i] = wrap_angle(x[i]);
            }
        }
    }
}

/// The goal must meet the free workspace.
fn check_goal_reachable_region(world: &World, goal: &GoalRegion) -> Result<()> {
    let dim = world.dim();
    let (glo, ghi): (Vec<f64>, Vec<f64>) = match goal.region() {
        Region::Ball { center, radius } => (center.iter().map(|c| c - radius).collect(), center.iter().map(|c| c + radius).collect()),
        Region::Box { lower, upper } => (lower.clone(), upper.clone()),
        Region::Polygon { vertices } => (
            (0..2).map(|a| vertices.iter().map(|v| v[a]).fold(f64::INFINITY, f64::min)).collect(),
            (0..2).map(|a| vertices.iter().map(|v| v[a]).fold(f64::NEG_INFINITY, f64::max)).collect(),
        ),
        Region::Polyhedron { vertices } => (
            (0..3).map(|a| vertices.iter().map(|v| v[a]).fold(f64::INFINITY, f64::min)).collect(),
            (0..3).map(|a| vertices.iter().map(|v| v[a]).fold(f64::NEG_INFINITY, f64::max)).collect(),
        ),
    };
    let lo: Vec<f64> = (0..dim).map(|a| glo[a].max(world.lower()[a])).collect();
    let hi: Vec<f64> = (0..dim).map(|a| ghi[a].min(world.upper()[a])).collect();
    if (0..dim).any(|a| lo[a] > hi[a]) {
        return Err(Error::InvalidProblem(format!("the goal {:?} lies outside the workspace", goal.region())));
    }
    let per_axis: usize = if dim == 2 { 101 } else { 31 };
    let total = per_axis.pow(dim as u32);
    let mut p = vec![0.0; dim];
    let found = (0..total).any(|k| {
        let mut r = k;
        for a in 0..dim {
            let t = (r % per_axis) as f64 / (per_axis - 1) as f64;
            r /= per_axis;
            p[a] = lo[a] + t * (hi[a] - lo[a]);
        }
        goal.contains(&p) && world.is_free(&p)
    });
    if !found {
        return Err(Error::InvalidProblem(format!(
            "the goal {:?} has no free point: it lies inside obstacles (with the robot radius) or outside the workspace",
            goal.region()
        )));
    }
    Ok(())
}
