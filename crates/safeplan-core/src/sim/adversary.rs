//! The adversary suite: disturbances a certificate is judged against, each admissible for the
//! disturbance set it was built for (for a ball `|d| ≤ r`: `|d| ≤ r` at every time and state;
//! for a state-dependent box set: inside the box `D(x)` at the position).
//!
//! Members: constant fields at the set's extreme directions (a ball's circumscribed-polygon
//! vertex and edge-midpoint directions, a box's vertices), an obstacle-seeking field (full
//! norm toward the nearest point of the obstacles or of the workspace boundary), bang-bang
//! switching between two extreme directions, random piecewise-constant values (seeded), and the
//! planner's own gradient adversary (against `Eᵀ∇T`). [`suite`] builds them all from a planner.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::planner::Planner;
use crate::sets::DisturbanceSet;
use crate::world::World;

/// Default fraction of the set's extent an adversary uses (strictly inside the set).
pub const DEFAULT_SCALE: f64 = 0.99;

/// An extreme direction of a disturbance set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Aim {
    /// A unit direction of a ball set: the disturbance is `scale · r` times it.
    Direction(Vec<f64>),
    /// Vertex `j` of a box set `D(x)`: bit `i` of `j` picks the upper bound of component `i`;
    /// the disturbance is `c + scale · (vertex − c)`, `c` the box's centre.
    Vertex(usize),
}

/// What an adversary does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum AdversaryKind {
    /// One extreme direction at all times.
    Constant {
        /// The direction.
        aim: Aim,
    },
    /// Full extent toward the nearest point of the obstacles or of the workspace boundary.
    ObstacleSeeking,
    /// `first` during even periods `[2k T, (2k + 1) T)`, `second` during odd ones.
    BangBang {
        /// The direction of the even periods.
        first: Aim,
        /// The direction of the odd periods.
        second: Aim,
        /// The period `T` in seconds.
        period: f64,
    },
    /// A fresh admissible value every period, drawn from a generator seeded by `seed` and the
    /// period's index (so a run does not depend on the order of evaluation).
    Random {
        /// The seed.
        seed: u64,
        /// The period in seconds.
        period: f64,
        /// Draw on the set's boundary (a ball's sphere, a box's vertices) instead of uniformly
        /// inside it.
        boundary: bool,
    },
    /// Full extent along `Eᵀ∇T` of the planner's own time to goal (central differences over
    /// half a step's travel), re-aimed by the rollout at every control period.
    Gradient,
}

/// One admissible disturbance of a disturbance set.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Adversary {
    name: String,
    kind: AdversaryKind,
    scale: f64,
    set: DisturbanceSet,
    dim: usize,
    world: World,
}

impl PartialEq for Adversary {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
            && self.kind == other.kind
            && self.scale == other.scale
            && self.set == other.set
            && self.dim == other.dim
            && self.world.spec() == other.world.spec()
    }
}

/// Options of [`suite`].
#[derive(Debug, Clone, PartialEq)]
pub struct SuiteOptions {
    /// Fraction of the set's extent used, in `(0, 1]` (default [`DEFAULT_SCALE`]).
    pub scale: f64,
    /// Period of the switching and random members; `None`: the planner's step `h` for
    /// bang-bang, `h / 2` for the random members.
    pub period_secs: Option<f64>,
    /// Seeds of the random members (each gives one drawn inside the set and one on its
    /// boundary).
    pub seeds: Vec<u64>,
}

impl Default for SuiteOptions {
    fn default() -> Self {
        SuiteOptions { scale: DEFAULT_SCALE, period_secs: None, seeds: vec![0, 1, 2] }
    }
}

impl Adversary {
    /// A validated adversary against `set` (of disturbance dimension `dim`) in `world`.
    ///
    /// # Errors
    /// A scale outside `(0, 1]`, a non-positive or non-finite period, an aim of the wrong kind
    /// for the set (a direction for a box set, a vertex for a ball) or of the wrong length or
    /// index, or an obstacle-seeking adversary whose disturbance dimension is not the world's
    /// (the disturbance then does not move the position directly).
    pub fn new(name: impl Into<String>, kind: AdversaryKind, scale: f64, set: DisturbanceSet, dim: usize, world: World) -> Result<Self> {
        if !(scale.is_finite() && scale > 0.0 && scale <= 1.0) {
            return Err(Error::invalid("scale", format!("must be in (0, 1], got {scale}")));
        }
        if let DisturbanceSet::Grid(g) = &set {
            if g.dim != dim {
                return Err(Error::dims("disturbance set", format!("{dim} components"), format!("{}", g.dim)));
            }
        }
        let check_aim = |aim: &Aim| -> Result<()> {
            match (aim, &set) {
                (Aim::Direction(v), DisturbanceSet::Ball { .. }) => {
                    let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
                    if v.len() != dim {
                        Err(Error::dims("direction", format!("length {dim}"), format!("length {}", v.len())))
                    } else if (norm - 1.0).abs() >= 1e-9 || !norm.is_finite() {
                        Err(Error::invalid("direction", format!("must be a unit vector, got norm {norm}")))
                    } else {
                        Ok(())
                    }
                }
                (Aim::Vertex(j), DisturbanceSet::Grid(_)) if *j < (1usize << dim) => Ok(()),
                (Aim::Vertex(j), DisturbanceSet::Grid(_)) => Err(Error::invalid("vertex", format!("must be below 2^{dim}, got {j}"))),
                _ => Err(Error::invalid("aim", "a ball set takes directions, a box set vertices")),
            }
        };
        let check_period = |period: f64| -> Result<()> {
            if period.is_finite() && period > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid("period_secs", format!("must be finite and positive, got {period}")))
            }
        };
        match &kind {
            AdversaryKind::Constant { aim } => check_aim(aim)?,
            AdversaryKind::BangBang { first, second, period } => {
                check_aim(first)?;
                check_aim(second)?;
                check_period(*period)?;
            }
            AdversaryKind::Random { period, .. } => check_period(*period)?,
            AdversaryKind::ObstacleSeeking if dim != world.dim() => {
                return Err(Error::invalid(
                    "obstacle-seeking adversary",
                    format!("the disturbance has {dim} components but positions have {}", world.dim()),
                ));
            }
            AdversaryKind::ObstacleSeeking | AdversaryKind::Gradient => {}
        }
        Ok(Adversary { name: name.into(), kind, scale, set, dim, world })
    }

    /// The planner's gradient adversary at `scale` (1 for the full bound).
    ///
    /// # Errors
    /// As [`Adversary::new`].
    pub fn gradient(planner: &Planner, scale: f64) -> Result<Self> {
        let problem = planner.problem();
        Adversary::new(
            "gradient",
            AdversaryKind::Gradient,
            scale,
            problem.disturbance.clone(),
            problem.dynamics.disturbance_dim(),
            problem.world.clone(),
        )
    }

    /// Its name, unique within a [`suite`].
    pub fn name(&self) -> &str {
        &self.name
    }

    /// What it does.
    pub fn kind(&self) -> &AdversaryKind {
        &self.kind
    }

    /// The kind's short name: `"constant"`, `"obstacle_seeking"`, `"bang_bang"`, `"random"` or
    /// `"gradient"`.
    pub fn kind_name(&self) -> &'static str {
        match self.kind {
            AdversaryKind::Constant { .. } => "constant",
            AdversaryKind::ObstacleSeeking => "obstacle_seeking",
            AdversaryKind::BangBang { .. } => "bang_bang",
            AdversaryKind::Random { .. } => "random",
            AdversaryKind::Gradient => "gradient",
        }
    }

    /// Fraction of the set's extent used.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The disturbance set it is admissible for.
    pub fn set(&self) -> &DisturbanceSet {
        &self.set
    }

    /// Dimension of the disturbance.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Position dimension (of the world it was built in).
    pub fn position_dim(&self) -> usize {
        self.world.dim()
    }

    /// The disturbance at time `t` and position `position` (at least `position_dim` values),
    /// written into `out` (`dim` values).
    ///
    /// # Errors
    /// The gradient adversary, which needs the planner and the whole state
    /// ([`Adversary::gradient_at`]).
    pub fn eval(&self, t: f64, position: &[f64], out: &mut [f64]) -> Result<()> {
        match &self.kind {
            AdversaryKind::Constant { aim } => self.aim_at(aim, position, out),
            AdversaryKind::BangBang { first, second, period } => {
                let aim = if segment(t, *period) % 2 == 0 { first } else { second };
                self.aim_at(aim, position, out);
            }
            AdversaryKind::ObstacleSeeking => {
                let pd = self.world.dim();
                let (q, _) = self.world.nearest_obstacle_or_boundary(&position[..pd]);
                let direction: Vec<f64> = (0..pd).map(|a| q[a] - position[a]).collect();
                self.support(position, &direction, out);
            }
            AdversaryKind::Random { seed, period, boundary } => self.random(*seed, segment(t, *period), *boundary, position, out),
            AdversaryKind::Gradient => {
                return Err(Error::invalid("gradient adversary", "needs the planner and the whole state (gradient_at)"));
            }
        }
        Ok(())
    }

    /// The gradient disturbance at state `x` of `planner`: the point of the scaled set at the
    /// position furthest along `Eᵀ∇T` (the centre where the gradient vanishes), written into
    /// `out`. Whatever the adversary's kind, the rule is the gradient adversary's.
    ///
    /// # Errors
    /// `x` of the wrong length for the planner, or a planner of another disturbance dimension.
    pub fn gradient_at(&self, planner: &Planner, x: &[f64], out: &mut [f64]) -> Result<()> {
        let problem = planner.problem();
        if x.len() != problem.state_dim() {
            return Err(Error::dims("state", format!("length {}", problem.state_dim()), format!("length {}", x.len())));
        }
        if problem.dynamics.disturbance_dim() != self.dim {
            return Err(Error::dims("adversary", format!("{} components", problem.dynamics.disturbance_dim()), format!("{}", self.dim)));
        }
        let g = gradient_direction(planner, x)?;
        self.support(&x[..problem.position_dim()], &g, out);
        Ok(())
    }

    /// The point of the scaled set at `position` furthest along `direction` (the set's centre
    /// if `direction` is zero), written into `out`.
    pub fn support(&self, position: &[f64], direction: &[f64], out: &mut [f64]) {
        match &self.set {
            DisturbanceSet::Ball { radius, .. } => {
                let norm = direction.iter().map(|v| v * v).sum::<f64>().sqrt();
                let k = if norm > 0.0 && norm.is_finite() { self.scale * radius / norm } else { 0.0 };
                (0..self.dim).for_each(|i| out[i] = k * direction[i]);
            }
            DisturbanceSet::Grid(g) => {
                let (lo, hi) = self.bounds(g, position);
                for i in 0..self.dim {
                    let c = 0.5 * (lo[i] + hi[i]);
                    let half = 0.5 * (hi[i] - lo[i]);
                    let side = if direction[i] > 0.0 {
                        1.0
                    } else if direction[i] < 0.0 {
                        -1.0
                    } else {
                        0.0
                    };
                    out[i] = c + half * side;
                }
                self.scaled_into(g, position, &lo, &hi, out);
            }
        }
    }

    /// Moves a point of the box at `position` into the set (box ∩ prior ball, see
    /// [`crate::sets::GridBoxField::clip_into`]), then scales it about the box's centre.
    fn scaled_into(&self, g: &crate::sets::GridBoxField, position: &[f64], lo: &[f64], hi: &[f64], out: &mut [f64]) {
        g.clip_into(position, &mut out[..self.dim]);
        for i in 0..self.dim {
            let c = 0.5 * (lo[i] + hi[i]);
            out[i] = c + self.scale * (out[i] - c);
        }
    }

    fn bounds(&self, g: &crate::sets::GridBoxField, position: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut lo = vec![0.0; self.dim];
        let mut hi = vec![0.0; self.dim];
        g.bounds(position, &mut lo, &mut hi);
        (lo, hi)
    }

    fn aim_at(&self, aim: &Aim, position: &[f64], out: &mut [f64]) {
        match (aim, &self.set) {
            (Aim::Direction(v), DisturbanceSet::Ball { radius, .. }) => (0..self.dim).for_each(|i| out[i] = self.scale * radius * v[i]),
            (Aim::Vertex(j), DisturbanceSet::Grid(g)) => {
                let (lo, hi) = self.bounds(g, position);
                for i in 0..self.dim {
                    out[i] = if (j >> i) & 1 == 1 { hi[i] } else { lo[i] };
                }
                self.scaled_into(g, position, &lo, &hi, out);
            }
            // Excluded by the constructor.
            _ => out[..self.dim].iter_mut().for_each(|v| *v = 0.0),
        }
    }

    fn random(&self, seed: u64, segment: u64, boundary: bool, position: &[f64], out: &mut [f64]) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(segment);
        match &self.set {
            DisturbanceSet::Ball { radius, .. } => {
                // A uniform direction (normal deviates, Box–Muller), then a radius uniform in
                // volume unless on the boundary.
                let mut v = vec![0.0; self.dim];
                loop {
                    for value in v.iter_mut() {
                        let (u1, u2) = (1.0 - rng.random::<f64>(), rng.random::<f64>());
                        *value = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                    }
                    if v.iter().any(|a| *a != 0.0) {
                        break;
                    }
                }
                let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
                let r = if boundary { 1.0 } else { rng.random::<f64>().powf(1.0 / self.dim as f64) };
                (0..self.dim).for_each(|i| out[i] = self.scale * radius * r * v[i] / norm);
            }
            DisturbanceSet::Grid(g) => {
                let (lo, hi) = self.bounds(g, position);
                let vertex: usize = rng.random_range(0..(1usize << self.dim));
                for i in 0..self.dim {
                    let f = if boundary { f64::from(u8::from((vertex >> i) & 1 == 1)) } else { rng.random::<f64>() };
                    out[i] = lo[i] + f * (hi[i] - lo[i]);
                }
                self.scaled_into(g, position, &lo, &hi, out);
            }
        }
    }
}

/// The index of the period of length `period` holding time `t` (0 before time 0).
fn segment(t: f64, period: f64) -> u64 {
    let k = (t / period).floor();
    if k > 0.0 {
        k as u64
    } else {
        0
    }
}

/// `Eᵀ∇T` at `x` by central differences over half a step's travel (0 along coordinates where
/// a difference meets an infinite time).
///
/// # Errors
/// An unsolved planner.
pub fn gradient_direction(planner: &Planner, x: &[f64]) -> Result<Vec<f64>> {
    let problem = planner.problem();
    let n = problem.state_dim();
    let p = problem.dynamics.disturbance_dim();
    let e = problem.dynamics.disturbance_matrix_at(x);
    let step = planner.params().ok_or(Error::NotSolved)?.step;
    let delta = 0.5 * step * problem.speed_bound;
    let mut probes = Vec::with_capacity(2 * n * n);
    for i in 0..n {
        for sign in [1.0, -1.0] {
            let mut y = x.to_vec();
            y[i] += sign * delta;
            probes.extend(y);
        }
    }
    let t = planner.time_to_goal(&probes)?;
    let grad: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (t[2 * i], t[2 * i + 1]);
            if a.is_finite() && b.is_finite() {
                (a - b) / (2.0 * delta)
            } else {
                0.0
            }
        })
        .collect();
    Ok((0..p).map(|j| (0..n).map(|i| e[i * p + j] * grad[i]).sum()).collect())
}

/// The extreme directions of a ball in `p` dimensions: in the plane, the `k` vertex directions
/// of the circumscribed regular polygon (angles `2πj/k`, those of the game's extreme points)
/// and its `k` edge-midpoint directions; otherwise the `2^p` cube-corner directions and the
/// `2p` axis directions. Named `vertex-j`, `edge-j` (or `corner-j`, `axis-j`).
fn ball_directions(p: usize, k: usize) -> Vec<(String, Vec<f64>)> {
    let mut out = Vec::new();
    if p == 2 {
        for (label, offset) in [("vertex", 0.0), ("edge", 0.5)] {
            for j in 0..k {
                let a = std::f64::consts::TAU * (j as f64 + offset) / k as f64;
                out.push((format!("{label}-{j}"), vec![a.cos(), a.sin()]));
            }
        }
    } else {
        let s = 1.0 / (p as f64).sqrt();
        for c in 0..(1usize << p) {
            out.push((format!("corner-{c}"), (0..p).map(|i| if (c >> i) & 1 == 1 { s } else { -s }).collect()));
        }
        for a in 0..2 * p {
            let mut v = vec![0.0; p];
            v[a / 2] = if a % 2 == 0 { 1.0 } else { -1.0 };
            out.push((format!("axis-{a}"), v));
        }
    }
    out
}

/// The whole suite against `planner`'s disturbance set, in a fixed order with unique names:
/// the constant extreme directions, obstacle-seeking (only when the disturbance has the
/// position's dimension), bang-bang between opposite and between perpendicular extreme
/// directions, random piecewise-constant values for each seed (inside the set and on its
/// boundary), and the gradient adversary.
///
/// # Errors
/// An unsolved planner (the default periods need its step), invalid options.
pub fn suite(planner: &Planner, options: &SuiteOptions) -> Result<Vec<Adversary>> {
    let problem = planner.problem();
    let step = planner.params().ok_or(Error::NotSolved)?.step;
    let p = problem.dynamics.disturbance_dim();
    let set = &problem.disturbance;
    let world = &problem.world;
    let scale = options.scale;
    let make = |name: String, kind: AdversaryKind| Adversary::new(name, kind, scale, set.clone(), p, world.clone());
    let mut out = Vec::new();
    let (opposite, perpendicular) = match set {
        DisturbanceSet::Ball { directions, .. } => {
            for (name, v) in ball_directions(p, *directions) {
                out.push(make(name, AdversaryKind::Constant { aim: Aim::Direction(v) })?);
            }
            let axis = |i: usize, sign: f64| {
                let mut v = vec![0.0; p];
                v[i] = sign;
                Aim::Direction(v)
            };
            (Some((axis(0, 1.0), axis(0, -1.0))), (p >= 2).then(|| (axis(0, 1.0), axis(1, 1.0))))
        }
        DisturbanceSet::Grid(_) => {
            for j in 0..(1usize << p) {
                out.push(make(format!("vertex-{j}"), AdversaryKind::Constant { aim: Aim::Vertex(j) })?);
            }
            let all = (1usize << p) - 1;
            (Some((Aim::Vertex(0), Aim::Vertex(all))), (p >= 2).then_some((Aim::Vertex(1), Aim::Vertex(2))))
        }
    };
    if p == world.dim() {
        out.push(make("obstacle-seeking".into(), AdversaryKind::ObstacleSeeking)?);
    }
    let switch = options.period_secs.unwrap_or(step);
    if let Some((first, second)) = opposite {
        out.push(make("bang-bang".into(), AdversaryKind::BangBang { first, second, period: switch })?);
    }
    if let Some((first, second)) = perpendicular {
        out.push(make("bang-bang-perpendicular".into(), AdversaryKind::BangBang { first, second, period: switch })?);
    }
    let period = options.period_secs.unwrap_or(0.5 * step);
    for &seed in &options.seeds {
        out.push(make(format!("random-{seed}"), AdversaryKind::Random { seed, period, boundary: false })?);
        out.push(make(format!("random-boundary-{seed}"), AdversaryKind::Random { seed, period, boundary: true })?);
    }
    out.push(make("gradient".into(), AdversaryKind::Gradient)?);
    let mut names: Vec<&str> = out.iter().map(|a| a.name()).collect();
    names.sort_unstable();
    if names.windows(2).any(|w| w[0] == w[1]) {
        return Err(Error::invalid("seeds", "must be distinct"));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::planner::PlannerSettings;
    use crate::sets::{GridBoxField, Region};

    fn b2_world() -> World {
        World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.0).unwrap()
    }

    fn solved(set: DisturbanceSet) -> Planner {
        let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
        let settings = PlannerSettings { initial_samples: 1000, ..Default::default() };
        let mut p = Planner::new(b2_world(), Dynamics::single_integrator(2, 1.0).unwrap(), goal, set, settings, 0).unwrap();
        p.solve(1000, None, &|| false).unwrap();
        p
    }

    fn boxes() -> DisturbanceSet {
        // D(x) = [-0.1 - 0.1 x, 0.05 + 0.1 y] per component, bilinear over [0, 1]^2.
        let mut low = Vec::new();
        let mut high = Vec::new();
        for i in 0..2 {
            for j in 0..2 {
                for _ in 0..2 {
                    low.push(-0.1 - 0.1 * i as f64);
                    high.push(0.05 + 0.1 * j as f64);
                }
            }
        }
        DisturbanceSet::Grid(GridBoxField::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![2, 2], low, high, 2).unwrap())
    }

    fn admissible(set: &DisturbanceSet, x: &[f64], d: &[f64]) -> bool {
        match set {
            DisturbanceSet::Ball { radius, .. } => d.iter().map(|v| v * v).sum::<f64>().sqrt() <= radius * (1.0 + 1e-12),
            DisturbanceSet::Grid(g) => g.contains(x, d),
        }
    }

    #[test]
    fn every_member_is_admissible() {
        for set in [DisturbanceSet::Ball { radius: 0.3, directions: 8 }, boxes()] {
            let planner = solved(set.clone());
            let members = suite(&planner, &SuiteOptions::default()).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            for a in &members {
                for _ in 0..300 {
                    let t = 5.0 * rng.random::<f64>();
                    let x = [rng.random::<f64>(), rng.random::<f64>()];
                    let mut d = [0.0; 2];
                    if matches!(a.kind(), AdversaryKind::Gradient) {
                        a.gradient_at(&planner, &x, &mut d).unwrap();
                    } else {
                        a.eval(t, &x, &mut d).unwrap();
                    }
                    assert!(admissible(&set, &x, &d), "{} at t = {t}, x = {x:?}: d = {d:?}", a.name());
                }
            }
        }
    }

    #[test]
    fn suite_is_deterministic_with_unique_names() {
        let planner = solved(DisturbanceSet::Ball { radius: 0.3, directions: 8 });
        let a = suite(&planner, &SuiteOptions::default()).unwrap();
        let b = suite(&planner, &SuiteOptions::default()).unwrap();
        assert_eq!(a, b);
        // 8 vertex and 8 edge directions, obstacle-seeking, two bang-bangs, 6 random, gradient.
        assert_eq!(a.len(), 8 + 8 + 1 + 2 + 6 + 1);
        let mut names: Vec<&str> = a.iter().map(|m| m.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), a.len());
        assert!(suite(&planner, &SuiteOptions { seeds: vec![1, 1], ..Default::default() }).is_err());
    }

    /// The nearest point of a box, a disc or a convex polygon (counter-clockwise), by hand.
    fn brute_nearest(region: &Region, p: [f64; 2]) -> [f64; 2] {
        match region {
            Region::Box { lower, upper } => [p[0].clamp(lower[0], upper[0]), p[1].clamp(lower[1], upper[1])],
            Region::Ball { center, radius } => {
                let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                let r = dx.hypot(dy);
                if r <= *radius {
                    p
                } else {
                    [center[0] + radius * dx / r, center[1] + radius * dy / r]
                }
            }
            Region::Polygon { vertices } => {
                let k = vertices.len();
                let inside = (0..k).all(|i| {
                    let (a, b) = (vertices[i], vertices[(i + 1) % k]);
                    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0.0
                });
                if inside {
                    return p;
                }
                let mut best = (f64::INFINITY, p);
                for i in 0..k {
                    let (a, b) = (vertices[i], vertices[(i + 1) % k]);
                    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                    let s = (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
                    let q = [a[0] + s * ex, a[1] + s * ey];
                    let d = (q[0] - p[0]).hypot(q[1] - p[1]);
                    if d < best.0 {
                        best = (d, q);
                    }
                }
                best.1
            }
            _ => unreachable!("2-D shapes only"),
        }
    }

    #[test]
    fn nearest_obstacle_or_boundary_matches_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..40 {
            let mut shapes = Vec::new();
            for s in 0..3 {
                let (cx, cy) = (0.2 + 0.6 * rng.random::<f64>(), 0.2 + 0.6 * rng.random::<f64>());
                let r = 0.03 + 0.08 * rng.random::<f64>();
                shapes.push(match s {
                    0 => Region::new_box(vec![cx - r, cy - 0.5 * r], vec![cx + r, cy + 0.5 * r]).unwrap(),
                    1 => Region::new_ball(vec![cx, cy], r).unwrap(),
                    _ => Region::new_polygon(vec![[cx - r, cy - r], [cx + r, cy - 0.5 * r], [cx, cy + r]]).unwrap(),
                });
            }
            let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], shapes.clone(), 0.0).unwrap();
            for _ in 0..50 {
                let p = [rng.random::<f64>(), rng.random::<f64>()];
                let mut best = (f64::INFINITY, p);
                for s in &shapes {
                    let q = brute_nearest(s, p);
                    let d = (q[0] - p[0]).hypot(q[1] - p[1]);
                    if d < best.0 {
                        best = (d, q);
                    }
                }
                for q in [[0.0, p[1]], [1.0, p[1]], [p[0], 0.0], [p[0], 1.0]] {
                    let d = (q[0] - p[0]).hypot(q[1] - p[1]);
                    if d < best.0 {
                        best = (d, q);
                    }
                }
                let (q, d) = world.nearest_obstacle_or_boundary(&p);
                assert!((d - best.0).abs() < 1e-9, "distance {d} against {} at {p:?}", best.0);
                assert!((q[0] - best.1[0]).hypot(q[1] - best.1[1]) < 1e-6, "point {q:?} against {:?}", best.1);
            }
        }
    }

    #[test]
    fn obstacle_seeking_pushes_toward_the_nearest_point() {
        let set = DisturbanceSet::Ball { radius: 0.3, directions: 8 };
        let a = Adversary::new("seek", AdversaryKind::ObstacleSeeking, 0.99, set, 2, b2_world()).unwrap();
        let mut d = [0.0; 2];
        // Left of the wall [0.4, 0.6] x [-0.1, 0.7], nearer to it than to the boundary.
        a.eval(0.0, &[0.3, 0.3], &mut d).unwrap();
        assert!((d[0] - 0.297).abs() < 1e-12 && d[1].abs() < 1e-12, "{d:?}");
        // Near the top edge, far from the wall.
        a.eval(0.0, &[0.1, 0.95], &mut d).unwrap();
        assert!(d[0].abs() < 1e-12 && (d[1] - 0.297).abs() < 1e-12, "{d:?}");
        // A disturbance that is not over the positions cannot seek obstacles.
        let wide = DisturbanceSet::Ball { radius: 0.3, directions: 8 };
        assert!(Adversary::new("seek", AdversaryKind::ObstacleSeeking, 0.99, wide, 1, b2_world()).is_err());
    }

    #[test]
    fn bang_bang_alternates_at_its_period() {
        let set = DisturbanceSet::Ball { radius: 0.2, directions: 8 };
        let kind = AdversaryKind::BangBang { first: Aim::Direction(vec![1.0, 0.0]), second: Aim::Direction(vec![-1.0, 0.0]), period: 0.1 };
        let a = Adversary::new("bb", kind, 1.0, set, 2, b2_world()).unwrap();
        let mut d = [0.0; 2];
        for (t, sign) in [(0.0, 1.0), (0.05, 1.0), (0.0999, 1.0), (0.1001, -1.0), (0.19, -1.0), (0.2001, 1.0), (0.35, -1.0)] {
            a.eval(t, &[0.5, 0.9], &mut d).unwrap();
            assert_eq!(d, [sign * 0.2, 0.0], "t = {t}");
        }
    }

    #[test]
    fn piecewise_constant_is_reproducible_by_seed() {
        for set in [DisturbanceSet::Ball { radius: 0.3, directions: 8 }, boxes()] {
            let make = |seed| {
                Adversary::new("r", AdversaryKind::Random { seed, period: 0.05, boundary: false }, 0.99, set.clone(), 2, b2_world())
                    .unwrap()
            };
            let (a, b, c) = (make(4), make(4), make(5));
            let sample = |adv: &Adversary| -> Vec<f64> {
                (0..40)
                    .flat_map(|k| {
                        let mut d = [0.0; 2];
                        adv.eval(0.013 * k as f64, &[0.3, 0.3], &mut d).unwrap();
                        d
                    })
                    .collect()
            };
            assert_eq!(sample(&a), sample(&b));
            assert_ne!(sample(&a), sample(&c));
            // Constant within a period, fresh in the next.
            let (mut d1, mut d2, mut d3) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            a.eval(0.051, &[0.3, 0.3], &mut d1).unwrap();
            a.eval(0.099, &[0.3, 0.3], &mut d2).unwrap();
            a.eval(0.101, &[0.3, 0.3], &mut d3).unwrap();
            assert_eq!(d1, d2);
            assert_ne!(d1, d3);
        }
    }
}
