//! Known dynamics `ẋ = g(x, u) + E d`: the rate, the control set, how the disturbance enters,
//! the constants the planner's epoch parameters need, and the motion over one step.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::control_affine::ControlAffine;
use crate::error::{ensure_finite, ensure_len, Error, Result};
use crate::sets::{norm, ControlSet};
use crate::world::World;

/// Most pieces a step's motion is checked in ([`Dynamics::stepper`]).
pub const MAX_SUBSTEPS: usize = 256;

/// The known part of the dynamics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Dynamics {
    /// `ẋ = u + d`, `|u| ≤ max_speed`, in 2-D or 3-D.
    SingleIntegrator {
        /// Dimension (2 or 3; the world's).
        dim: usize,
        /// Speed bound.
        max_speed: f64,
    },
    /// `ẋ = A x + B u + offset + E d`, `u` in a ball or box. The state is the position.
    Linear {
        /// `A`, row-major `n × n`.
        a: Vec<f64>,
        /// `B`, row-major `n × m`.
        b: Vec<f64>,
        /// Constant drift (a known current, say).
        offset: Vec<f64>,
        /// `E`, row-major `n × p`.
        e: Vec<f64>,
        /// State dimension n.
        n: usize,
        /// Control dimension m.
        m: usize,
        /// Disturbance dimension p.
        p: usize,
        /// The control set.
        control_set: ControlSet,
    },
    /// Planar unicycle at constant speed: state `(x, y, θ)`, `ẋ = v cos θ + d_x`,
    /// `ẏ = v sin θ + d_y`, `θ̇ = ω`, `|ω| ≤ max_turn_rate`; θ is periodic in `[−π, π)`.
    Unicycle {
        /// Forward speed v.
        speed: f64,
        /// Turn-rate bound.
        max_turn_rate: f64,
    },
    /// Double integrator: state `(p, v)`, `ṗ = v`, `v̇ = u + d`, `|u| ≤ max_accel`,
    /// `|v_i| ≤ max_speed` (part of the state box).
    DoubleIntegrator {
        /// Position dimension (2 or 3).
        dim: usize,
        /// Acceleration bound.
        max_accel: f64,
        /// Per-axis speed bound.
        max_speed: f64,
    },
    /// `ẋ = f(x) + G(x) u + E d` of the user's own, `f` and `G` tabulated on a grid over the
    /// state box ([`ControlAffine`]).
    ControlAffine(Box<ControlAffine>),
}

fn positive(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, format!("must be finite and positive, got {v}")))
    }
}

fn check_dim(dim: usize) -> Result<()> {
    if dim == 2 || dim == 3 {
        Ok(())
    } else {
        Err(Error::invalid("dim", format!("must be 2 or 3, got {dim}")))
    }
}

impl Dynamics {
    /// `ẋ = u + d`.
    ///
    /// # Errors
    /// `dim` not 2 or 3, or a non-positive speed.
    pub fn single_integrator(dim: usize, max_speed: f64) -> Result<Self> {
        check_dim(dim)?;
        positive("max_speed", max_speed)?;
        Ok(Dynamics::SingleIntegrator { dim, max_speed })
    }

    /// `ẋ = A x + B u + offset + E d` (`E = I` when `None`).
    ///
    /// # Errors
    /// Shapes that do not agree, non-finite entries, a state dimension other than 2 or 3.
    pub fn linear(
        a: Vec<f64>,
        n: usize,
        b: Vec<f64>,
        m: usize,
        offset: Vec<f64>,
        e: Option<(Vec<f64>, usize)>,
        control_set: ControlSet,
    ) -> Result<Self> {
        if n != 2 && n != 3 {
            return Err(Error::dims("A", "shape (2, 2) or (3, 3)", format!("({n}, {n})")));
        }
        ensure_len("A", &a, n * n)?;
        ensure_finite("A", &a)?;
        if b.len() != n * m || m == 0 {
            return Err(Error::dims("B", format!("shape ({n}, m) with m ≥ 1"), format!("{} values", b.len())));
        }
        ensure_finite("B", &b)?;
        ensure_len("offset", &offset, n)?;
        ensure_finite("offset", &offset)?;
        if control_set.dim() != m {
            return Err(Error::dims("control_set", format!("{m} coordinates (the columns of B)"), format!("{}", control_set.dim())));
        }
        let (e, p) = match e {
            Some((e, p)) => {
                if e.len() != n * p || p == 0 {
                    return Err(Error::dims("E", format!("shape ({n}, p) with p ≥ 1"), format!("{} values", e.len())));
                }
                ensure_finite("E", &e)?;
                (e, p)
            }
            None => ((0..n * n).map(|k| if k / n == k % n { 1.0 } else { 0.0 }).collect(), n),
        };
        Ok(Dynamics::Linear { a, b, offset, e, n, m, p, control_set })
    }

    /// The unicycle.
    ///
    /// # Errors
    /// Non-positive speed or turn rate.
    pub fn unicycle(speed: f64, max_turn_rate: f64) -> Result<Self> {
        positive("speed", speed)?;
        positive("max_turn_rate", max_turn_rate)?;
        Ok(Dynamics::Unicycle { speed, max_turn_rate })
    }

    /// The double integrator.
    ///
    /// # Errors
    /// `dim` not 2 or 3, non-positive bounds.
    pub fn double_integrator(dim: usize, max_accel: f64, max_speed: f64) -> Result<Self> {
        check_dim(dim)?;
        positive("max_accel", max_accel)?;
        positive("max_speed", max_speed)?;
        Ok(Dynamics::DoubleIntegrator { dim, max_accel, max_speed })
    }

    /// The same dynamics through its constructor, which validates every field (for dynamics
    /// read from bytes).
    ///
    /// # Errors
    /// As the constructor of the variant.
    pub fn rebuilt(&self) -> Result<Self> {
        match self {
            Dynamics::SingleIntegrator { dim, max_speed } => Dynamics::single_integrator(*dim, *max_speed),
            Dynamics::Linear { a, b, offset, e, n, m, p, control_set } => {
                let region = match control_set {
                    ControlSet::Ball { center, radius } => crate::sets::Region::new_ball(center.clone(), *radius)?,
                    ControlSet::Box { lower, upper } => crate::sets::Region::new_box(lower.clone(), upper.clone())?,
                };
                let control_set = ControlSet::from_region(&region)?;
                Dynamics::linear(a.clone(), *n, b.clone(), *m, offset.clone(), Some((e.clone(), *p)), control_set)
            }
            Dynamics::Unicycle { speed, max_turn_rate } => Dynamics::unicycle(*speed, *max_turn_rate),
            Dynamics::DoubleIntegrator { dim, max_accel, max_speed } => Dynamics::double_integrator(*dim, *max_accel, *max_speed),
            Dynamics::ControlAffine(t) => {
                let region = match &t.control_set {
                    ControlSet::Ball { center, radius } => crate::sets::Region::new_ball(center.clone(), *radius)?,
                    ControlSet::Box { lower, upper } => crate::sets::Region::new_box(lower.clone(), upper.clone())?,
                };
                Ok(Dynamics::ControlAffine(Box::new(ControlAffine::new(
                    t.position_dim,
                    t.lower.clone(),
                    t.upper.clone(),
                    t.nodes.clone(),
                    t.f.clone(),
                    t.g.clone(),
                    t.m,
                    t.e.clone(),
                    t.e_nodes.clone(),
                    t.p,
                    ControlSet::from_region(&region)?,
                    t.angles.clone(),
                    t.declared_speed,
                    t.declared_lipschitz,
                )?)))
            }
        }
    }

    /// Dimension of the state.
    pub fn state_dim(&self) -> usize {
        match self {
            Dynamics::SingleIntegrator { dim, .. } => *dim,
            Dynamics::Linear { n, .. } => *n,
            Dynamics::Unicycle { .. } => 3,
            Dynamics::DoubleIntegrator { dim, .. } => 2 * dim,
            Dynamics::ControlAffine(t) => t.n,
        }
    }

    /// Dimension of the position part (the first coordinates of the state).
    pub fn position_dim(&self) -> usize {
        match self {
            Dynamics::SingleIntegrator { dim, .. } | Dynamics::DoubleIntegrator { dim, .. } => *dim,
            Dynamics::Linear { n, .. } => *n,
            Dynamics::Unicycle { .. } => 2,
            Dynamics::ControlAffine(t) => t.position_dim,
        }
    }

    /// Dimension of a control.
    pub fn control_dim(&self) -> usize {
        self.control_set().dim()
    }

    /// Dimension of the disturbance `d` (the columns of `E`).
    pub fn disturbance_dim(&self) -> usize {
        match self {
            Dynamics::SingleIntegrator { dim, .. } | Dynamics::DoubleIntegrator { dim, .. } => *dim,
            Dynamics::Linear { p, .. } => *p,
            Dynamics::Unicycle { .. } => 2,
            Dynamics::ControlAffine(t) => t.p,
        }
    }

    /// Short name for messages and `repr`.
    pub fn name(&self) -> &'static str {
        match self {
            Dynamics::SingleIntegrator { .. } => "SingleIntegrator",
            Dynamics::Linear { .. } => "LinearDynamics",
            Dynamics::Unicycle { .. } => "Unicycle",
            Dynamics::DoubleIntegrator { .. } => "DoubleIntegrator",
            Dynamics::ControlAffine(_) => "ControlAffineDynamics",
        }
    }

    /// The control set `U`.
    pub fn control_set(&self) -> ControlSet {
        match self {
            Dynamics::SingleIntegrator { dim, max_speed } => ControlSet::Ball { center: vec![0.0; *dim], radius: *max_speed },
            Dynamics::Linear { control_set, .. } => control_set.clone(),
            Dynamics::Unicycle { max_turn_rate, .. } => ControlSet::Box { lower: vec![-max_turn_rate], upper: vec![*max_turn_rate] },
            Dynamics::DoubleIntegrator { dim, max_accel, .. } => ControlSet::Ball { center: vec![0.0; *dim], radius: *max_accel },
            Dynamics::ControlAffine(t) => t.control_set.clone(),
        }
    }

    /// `E`, row-major `state_dim × disturbance_dim`.
    pub fn disturbance_matrix(&self) -> Vec<f64> {
        let (n, p) = (self.state_dim(), self.disturbance_dim());
        match self {
            Dynamics::Linear { e, .. } => e.clone(),
            Dynamics::ControlAffine(t) => t.e.clone(),
            Dynamics::DoubleIntegrator { dim, .. } => (0..n * p).map(|k| if k / p == dim + k % p { 1.0 } else { 0.0 }).collect(),
            _ => (0..n * p).map(|k| if k / p == k % p { 1.0 } else { 0.0 }).collect(),
        }
    }

    /// The known rate `g(x, u)`, written into `out`.
    pub fn known_rate(&self, x: &[f64], u: &[f64], out: &mut [f64]) {
        match self {
            Dynamics::SingleIntegrator { dim, .. } => out[..*dim].copy_from_slice(&u[..*dim]),
            Dynamics::Linear { a, b, offset, n, m, .. } => {
                for i in 0..*n {
                    let mut s = offset[i];
                    for j in 0..*n {
                        s += a[i * n + j] * x[j];
                    }
                    for j in 0..*m {
                        s += b[i * m + j] * u[j];
                    }
                    out[i] = s;
                }
            }
            Dynamics::Unicycle { speed, .. } => {
                out[0] = speed * x[2].cos();
                out[1] = speed * x[2].sin();
                out[2] = u[0];
            }
            Dynamics::DoubleIntegrator { dim, .. } => {
                out[..*dim].copy_from_slice(&x[*dim..2 * dim]);
                out[*dim..2 * dim].copy_from_slice(&u[..*dim]);
            }
            Dynamics::ControlAffine(t) => t.known_rate(x, u, out),
        }
    }

    /// The full rate `g(x, u) + E d`, written into `out`.
    pub fn rate(&self, x: &[f64], u: &[f64], d: &[f64], out: &mut [f64]) {
        if let Dynamics::ControlAffine(t) = self {
            // One cell lookup for f, G and E.
            return t.rate(x, u, d, out);
        }
        self.known_rate(x, u, out);
        let (n, p) = (self.state_dim(), self.disturbance_dim());
        match self {
            Dynamics::Linear { e, .. } => {
                for i in 0..n {
                    out[i] += (0..p).map(|j| e[i * p + j] * d[j]).sum::<f64>();
                }
            }
            Dynamics::DoubleIntegrator { dim, .. } => (0..*dim).for_each(|i| out[dim + i] += d[i]),
            _ => (0..p).for_each(|i| out[i] += d[i]),
        }
    }

    /// The period of each state coordinate (`None` where it is not periodic): the unicycle's
    /// heading wraps at `2π`. What differencing a trajectory must unwrap, and what the state
    /// box leaves unbounded.
    pub fn periods(&self) -> Vec<Option<f64>> {
        let mut period = vec![None; self.state_dim()];
        match self {
            Dynamics::Unicycle { .. } => period[2] = Some(std::f64::consts::TAU),
            Dynamics::ControlAffine(t) => {
                for (p, &angle) in period.iter_mut().zip(&t.angles) {
                    if angle {
                        *p = Some(std::f64::consts::TAU);
                    }
                }
            }
            _ => {}
        }
        period
    }

    /// The state box `X`: the workspace box for the position and the dynamics' own bounds for
    /// the other coordinates, with the period of each periodic coordinate.
    pub fn state_bounds(&self, world: &World) -> (Vec<f64>, Vec<f64>, Vec<Option<f64>>) {
        let mut lo = world.lower().to_vec();
        let mut hi = world.upper().to_vec();
        match self {
            Dynamics::Unicycle { .. } => {
                lo.push(-std::f64::consts::PI);
                hi.push(std::f64::consts::PI);
            }
            Dynamics::DoubleIntegrator { dim, max_speed, .. } => {
                for _ in 0..*dim {
                    lo.push(-max_speed);
                    hi.push(*max_speed);
                }
            }
            Dynamics::ControlAffine(t) => {
                lo.extend_from_slice(&t.lower[t.position_dim..]);
                hi.extend_from_slice(&t.upper[t.position_dim..]);
            }
            _ => {}
        }
        (lo, hi, self.periods())
    }

    /// Checks that the dynamics fit the world.
    ///
    /// # Errors
    /// A position dimension different from the world's.
    pub fn check_world(&self, world: &World) -> Result<()> {
        if self.position_dim() != world.dim() {
            return Err(Error::dims(
                "dynamics",
                format!("positions of the world's dimension {}", world.dim()),
                format!("{} with {}-D positions", self.name(), self.position_dim()),
            ));
        }
        if let Dynamics::ControlAffine(t) = self {
            // The table must cover the workspace: beyond it the interpolant is clamped, a model
            // the user never gave.
            let pd = t.position_dim;
            let slack = |i: usize| 1e-9 * (t.upper[i] - t.lower[i]);
            if (0..pd).any(|i| world.lower()[i] < t.lower[i] - slack(i) || world.upper()[i] > t.upper[i] + slack(i)) {
                return Err(Error::invalid(
                    "dynamics",
                    format!(
                        "the table's positions {:?}..{:?} do not cover the workspace {:?}..{:?}",
                        &t.lower[..pd],
                        &t.upper[..pd],
                        world.lower(),
                        world.upper()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Weights of the planner's state metric, one per state coordinate: a coordinate counts as
    /// `w` units of length per unit, where `w` is the ratio of the position's rate to that
    /// coordinate's rate under full control (positions 1; a unicycle's heading
    /// `speed / max_turn_rate`; a double integrator's velocities `max_speed / max_accel`). A
    /// nearest sample is then near in what it takes to get there, and the metric changes with
    /// the units of length exactly as positions do, so a problem posed in millimetres is solved
    /// as the same problem in metres.
    pub fn metric_weights(&self) -> Vec<f64> {
        match self {
            Dynamics::SingleIntegrator { dim, .. } => vec![1.0; *dim],
            Dynamics::Linear { n, .. } => vec![1.0; *n],
            Dynamics::ControlAffine(t) => t.metric_weights(),
            Dynamics::Unicycle { speed, max_turn_rate } => vec![1.0, 1.0, speed / max_turn_rate],
            Dynamics::DoubleIntegrator { dim, max_accel, max_speed } => {
                let mut w = vec![1.0; *dim];
                w.extend(std::iter::repeat_n(max_speed / max_accel, *dim));
                w
            }
        }
    }

    /// The speed of the position under full control, without drift or disturbance: with the
    /// workspace's size it sets the time scale of the planner's step, so that the step does not
    /// depend on the units of length. For linear dynamics the largest `|B u|` over the control
    /// set's first 256 nested inputs.
    pub fn nominal_speed(&self) -> f64 {
        match self {
            Dynamics::SingleIntegrator { max_speed, .. } | Dynamics::DoubleIntegrator { max_speed, .. } => *max_speed,
            Dynamics::Unicycle { speed, .. } => *speed,
            Dynamics::ControlAffine(t) => t.nominal_speed(),
            Dynamics::Linear { b, n, m, control_set, .. } => {
                let mut u = vec![0.0; *m];
                let mut best: f64 = 0.0;
                for k in 0..256 {
                    control_set.input(k, &mut u);
                    let bu: Vec<f64> = (0..*n).map(|i| (0..*m).map(|j| b[i * m + j] * u[j]).sum()).collect();
                    best = best.max(norm(&bu));
                }
                best
            }
        }
    }

    /// The largest disturbance the controls can always overcome, when known in closed form:
    /// a disturbance bound at or above it makes the goal unreachable from everywhere outside it.
    pub fn control_authority(&self) -> Option<f64> {
        match self {
            Dynamics::SingleIntegrator { max_speed, .. } => Some(*max_speed),
            Dynamics::Unicycle { speed, .. } => Some(*speed),
            Dynamics::DoubleIntegrator { max_accel, .. } => Some(*max_accel),
            Dynamics::Linear { .. } | Dynamics::ControlAffine(_) => None,
        }
    }

    /// The name of the parameter that is the control authority (`max_speed`, `speed`,
    /// `max_accel`), for messages that tell the user which value to change.
    pub fn control_authority_parameter(&self) -> Option<&'static str> {
        match self {
            Dynamics::SingleIntegrator { .. } => Some("max_speed"),
            Dynamics::Unicycle { .. } => Some("speed"),
            Dynamics::DoubleIntegrator { .. } => Some("max_accel"),
            Dynamics::Linear { .. } | Dynamics::ControlAffine(_) => None,
        }
    }

    /// An upper bound `M ≥ sup |f(x, u, d)|` over the state box, the controls and
    /// disturbances of norm at most `disturbance_sup`.
    pub fn speed_bound(&self, world: &World, disturbance_sup: f64) -> f64 {
        match self {
            Dynamics::SingleIntegrator { max_speed, .. } => max_speed + disturbance_sup,
            Dynamics::Unicycle { speed, max_turn_rate } => ((speed + disturbance_sup).powi(2) + max_turn_rate.powi(2)).sqrt(),
            Dynamics::DoubleIntegrator { dim, max_accel, max_speed } => {
                (*dim as f64 * max_speed * max_speed + (max_accel + disturbance_sup).powi(2)).sqrt()
            }
            Dynamics::Linear { a, b, offset, e, n, m, p, control_set } => {
                let (lo, hi, _) = self.state_bounds(world);
                let mut drift: f64 = 0.0;
                for corner in 0..(1usize << n) {
                    let x: Vec<f64> = (0..*n).map(|i| if (corner >> i) & 1 == 1 { hi[i] } else { lo[i] }).collect();
                    let ax: Vec<f64> = (0..*n).map(|i| offset[i] + (0..*n).map(|j| a[i * n + j] * x[j]).sum::<f64>()).collect();
                    drift = drift.max(norm(&ax));
                }
                let fro = |mat: &[f64]| mat.iter().map(|v| v * v).sum::<f64>().sqrt();
                let _ = (m, p);
                drift + fro(b) * control_set.max_norm() + fro(e) * disturbance_sup
            }
            Dynamics::ControlAffine(t) => t.speed_bound(disturbance_sup),
        }
    }

    /// How far the robot at state `x` still moves along the unit position direction `toward`
    /// before it can stop moving that way, under the best control and a disturbance of norm
    /// `disturbance_sup` pushing it on, and how long that manoeuvre takes: a double integrator
    /// approaching at `v_n = v · toward > 0` brakes over `v_n² / (2 (a − r))` in `v_n / (a − r)`;
    /// a unicycle, which cannot stop, turns away at its full rate until its heading's component
    /// along `toward` is `−r / v` (the disturbance then no longer gains), moving
    /// `(v/ω)(√(1 − (r/v)²) − sin β) + (r/ω)(β* − β)` in `(β* − β)/ω`, `β` the angle between
    /// heading and `toward`, `β* = π/2 + asin(r/v)`. Systems whose control sets the velocity
    /// (single integrator, linear) stop at once: `(0, 0)`. Infinite when the disturbance
    /// overcomes the control.
    ///
    /// For a plane of normal `toward` this is exact: closer to it than this, every control crosses
    /// it under the constant push `r · toward`. For any other obstacle it is conservative (the
    /// obstacle lies beyond the plane through its nearest point).
    pub fn stopping(&self, x: &[f64], toward: &[f64], disturbance_sup: f64) -> (f64, f64) {
        match self {
            // A table has no closed form: no pruning by stopping distance (it only saves work).
            Dynamics::SingleIntegrator { .. } | Dynamics::Linear { .. } | Dynamics::ControlAffine(_) => (0.0, 0.0),
            Dynamics::DoubleIntegrator { dim, max_accel, .. } => {
                let approach: f64 = (0..*dim).map(|i| x[dim + i] * toward[i]).sum();
                let brake = max_accel - disturbance_sup;
                match (approach > 0.0, brake > 0.0) {
                    (false, _) => (0.0, 0.0),
                    (true, false) => (f64::INFINITY, f64::INFINITY),
                    (true, true) => (approach * approach / (2.0 * brake), approach / brake),
                }
            }
            Dynamics::Unicycle { speed, max_turn_rate } => {
                let ratio = disturbance_sup / speed;
                if ratio >= 1.0 {
                    return (f64::INFINITY, f64::INFINITY);
                }
                let (sin, cos) = x[2].sin_cos();
                let cos_beta = (cos * toward[0] + sin * toward[1]).clamp(-1.0, 1.0);
                // β ≥ β* is cos β ≤ cos β* = −r/v: most states turn away already, no arc cosine.
                if cos_beta <= -ratio {
                    return (0.0, 0.0);
                }
                let beta = cos_beta.acos();
                let beta_safe = std::f64::consts::FRAC_PI_2 + ratio.asin();
                if beta >= beta_safe {
                    return (0.0, 0.0);
                }
                let radius = speed / max_turn_rate;
                let turn = beta_safe - beta;
                // sin β = √(1 − cos² β), β ∈ [0, π].
                let sin_beta = (1.0 - cos_beta * cos_beta).max(0.0).sqrt();
                (radius * ((1.0 - ratio * ratio).sqrt() - sin_beta) + disturbance_sup / max_turn_rate * turn, turn / max_turn_rate)
            }
        }
    }

    /// A bound on the position's speed inside the state box, under disturbances of norm at most
    /// `disturbance_sup`.
    pub fn position_speed_bound(&self, world: &World, disturbance_sup: f64) -> f64 {
        match self {
            Dynamics::SingleIntegrator { max_speed, .. } => max_speed + disturbance_sup,
            Dynamics::Unicycle { speed, .. } => speed + disturbance_sup,
            Dynamics::DoubleIntegrator { dim, max_speed, .. } => (*dim as f64).sqrt() * max_speed,
            Dynamics::Linear { .. } => self.speed_bound(world, disturbance_sup),
            Dynamics::ControlAffine(t) => t.position_speed_bound(disturbance_sup),
        }
    }

    /// The largest distance of [`Dynamics::stopping`] over the state box, for a quick test that no
    /// obstacle is near enough to matter.
    pub fn max_stopping_distance(&self, disturbance_sup: f64) -> f64 {
        match self {
            Dynamics::SingleIntegrator { .. } | Dynamics::Linear { .. } | Dynamics::ControlAffine(_) => 0.0,
            Dynamics::DoubleIntegrator { dim, max_speed, .. } => {
                let mut x = vec![*max_speed; 2 * dim];
                x[..*dim].fill(0.0);
                let toward = vec![1.0 / (*dim as f64).sqrt(); *dim];
                self.stopping(&x, &toward, disturbance_sup).0
            }
            Dynamics::Unicycle { .. } => self.stopping(&[0.0, 0.0, 0.0], &[1.0, 0.0], disturbance_sup).0,
        }
    }

    /// The Lipschitz constant in `x` of the rate under disturbances of norm at most
    /// `disturbance_sup`: [`Dynamics::lipschitz`], plus `ℓ_E · disturbance_sup` where `E`
    /// depends on the state.
    pub fn lipschitz_under(&self, disturbance_sup: f64) -> f64 {
        match self {
            Dynamics::ControlAffine(t) => t.lipschitz() + t.e_lipschitz() * disturbance_sup,
            _ => self.lipschitz(),
        }
    }

    /// `E(x)`, row-major `state_dim × disturbance_dim`: [`Dynamics::disturbance_matrix`]
    /// everywhere but for a table whose `E` depends on the state.
    pub fn disturbance_matrix_at(&self, x: &[f64]) -> Vec<f64> {
        match self {
            Dynamics::ControlAffine(t) => {
                let mut e = vec![0.0; t.n * t.p];
                t.disturbance_matrix_at(x, &mut e);
                e
            }
            _ => self.disturbance_matrix(),
        }
    }

    /// The Lipschitz constant `ℓ` of `f` in `x`.
    pub fn lipschitz(&self) -> f64 {
        match self {
            Dynamics::SingleIntegrator { .. } => 0.0,
            Dynamics::Unicycle { speed, .. } => *speed,
            Dynamics::DoubleIntegrator { .. } => 1.0,
            Dynamics::Linear { a, .. } => a.iter().map(|v| v * v).sum::<f64>().sqrt(),
            Dynamics::ControlAffine(t) => t.lipschitz(),
        }
    }

    /// A bound on the position's acceleration along a motion with the control and the
    /// disturbance held (`|d| ≤ disturbance_sup`, speeds at most `speed_bound`): a path whose
    /// acceleration is at most `a` strays at most `a τ² / 8` from the chord of a piece of `τ`
    /// seconds, so collision checks of the pieces are widened by that much and a curved motion
    /// (a unicycle's arc, a double integrator's parabola) cannot clip a corner its chords miss.
    /// Straight motions give 0.
    pub fn path_acceleration(&self, disturbance_sup: f64, speed_bound: f64) -> f64 {
        match self {
            Dynamics::SingleIntegrator { .. } => 0.0,
            Dynamics::Unicycle { speed, max_turn_rate } => speed * max_turn_rate,
            Dynamics::DoubleIntegrator { max_accel, .. } => max_accel + disturbance_sup,
            // ẍ = A ẋ for constant u and d.
            Dynamics::Linear { a, .. } => a.iter().map(|v| v * v).sum::<f64>().sqrt() * speed_bound,
            // ẍ = J ẋ for constant u and d, |J| ≤ ℓ + ℓ_E |d|.
            Dynamics::ControlAffine(t) => (t.lipschitz() + t.e_lipschitz() * disturbance_sup) * speed_bound,
        }
    }

    /// The planner's finite input set for `directions` inputs of the control set's nested
    /// sequence, row-major. A double integrator's ball of accelerations adds its centre and
    /// `directions / 4` inputs at half the radius: held for a whole step, full accelerations
    /// alone cannot keep a velocity, so in a velocity box most of them end the step outside it
    /// (the other dynamics keep their speed under full control, or have box control sets, whose
    /// sequence already holds the centre and interior points).
    pub fn input_set(&self, directions: usize) -> Vec<f64> {
        let control_set = self.control_set();
        let m = control_set.dim();
        let mut inputs = vec![0.0; directions * m];
        for (k, u) in inputs.chunks_mut(m).enumerate() {
            control_set.input(k, u);
        }
        if let (Dynamics::DoubleIntegrator { .. }, ControlSet::Ball { center, radius }) = (self, &control_set) {
            inputs.extend_from_slice(center);
            let mut u = vec![0.0; m];
            for k in 0..directions / 4 {
                control_set.input(k, &mut u);
                inputs.extend(u.iter().zip(center).map(|(v, c)| c + 0.5 * (v - c)));
            }
            debug_assert!(*radius > 0.0);
        }
        inputs
    }

    /// The motion over steps of length `h`, precomputed once per step length.
    pub fn stepper(&self, h: f64) -> Stepper {
        let substeps = match self {
            Dynamics::SingleIntegrator { .. } => 1,
            Dynamics::Linear { a, .. } => {
                if a.iter().all(|v| *v == 0.0) {
                    1
                } else {
                    4
                }
            }
            // At most MAX_SUBSTEPS pieces: each check is widened by the arc's deviation from its
            // chord (`a τ²/8`), so fewer pieces stay sound, only more conservative; without the
            // cap a huge turn rate asked for 2^64 pieces per branch.
            Dynamics::Unicycle { max_turn_rate, .. } => ((max_turn_rate * h / 0.2).ceil() as usize).clamp(1, MAX_SUBSTEPS),
            Dynamics::DoubleIntegrator { .. } => 4,
            Dynamics::ControlAffine(t) => t.substeps(h),
        };
        let tau = h / substeps as f64;
        let linear = match self {
            Dynamics::Linear { a, n, .. } => {
                // exp([[A, I], [0, 0]] τ) = [[Φ, Γ], [0, I]]: Φ = e^{Aτ}, Γ = ∫₀^τ e^{As} ds.
                let n = *n;
                let mut big = DMatrix::<f64>::zeros(2 * n, 2 * n);
                for i in 0..n {
                    for j in 0..n {
                        big[(i, j)] = a[i * n + j] * tau;
                    }
                    big[(i, n + i)] = tau;
                }
                let ex = big.exp();
                let phi = (0..n * n).map(|k| ex[(k / n, k % n)]).collect();
                let gamma = (0..n * n).map(|k| ex[(k / n, n + k % n)]).collect();
                Some((phi, gamma))
            }
            _ => None,
        };
        Stepper { dynamics: self.clone(), h, substeps, tau, linear }
    }
}

/// The motion of the dynamics over one step of length `h`, with the control and disturbance
/// held constant: exact for the linear systems and the unicycle, in `substeps` pieces whose end
/// states the caller checks for collision.
#[derive(Debug, Clone)]
pub struct Stepper {
    dynamics: Dynamics,
    /// Step length.
    pub h: f64,
    /// Pieces per step.
    pub substeps: usize,
    tau: f64,
    linear: Option<(Vec<f64>, Vec<f64>)>,
}

impl Stepper {
    /// Appends the states at the end of each piece (`substeps` states, the last one the state
    /// after `h`) to `path`.
    pub fn step(&self, x: &[f64], u: &[f64], d: &[f64], path: &mut Vec<f64>) {
        let n = self.dynamics.state_dim();
        let tau = self.tau;
        let mut cur_buf = [0.0; MAX_STATE];
        let mut next_buf = [0.0; MAX_STATE];
        let (mut cur, mut next) = (&mut cur_buf[..n], &mut next_buf[..n]);
        cur.copy_from_slice(&x[..n]);
        for _ in 0..self.substeps {
            match &self.dynamics {
                Dynamics::SingleIntegrator { dim, .. } => {
                    for i in 0..*dim {
                        next[i] = cur[i] + tau * (u[i] + d[i]);
                    }
                }
                Dynamics::Linear { b, offset, e, n, m, p, .. } => {
                    let (phi, gamma) = self.linear.as_ref().expect("linear stepper");
                    let mut w = [0.0; MAX_STATE];
                    for (i, wi) in w.iter_mut().enumerate().take(*n) {
                        *wi = offset[i]
                            + (0..*m).map(|j| b[i * m + j] * u[j]).sum::<f64>()
                            + (0..*p).map(|j| e[i * p + j] * d[j]).sum::<f64>();
                    }
                    for i in 0..*n {
                        next[i] = (0..*n).map(|j| phi[i * n + j] * cur[j] + gamma[i * n + j] * w[j]).sum();
                    }
                }
                Dynamics::Unicycle { speed, .. } => {
                    let (th, w) = (cur[2], u[0]);
                    if (w * tau).abs() < 1e-9 {
                        next[0] = cur[0] + tau * (speed * th.cos() + d[0]);
                        next[1] = cur[1] + tau * (speed * th.sin() + d[1]);
                    } else {
                        next[0] = cur[0] + speed / w * ((th + w * tau).sin() - th.sin()) + tau * d[0];
                        next[1] = cur[1] - speed / w * ((th + w * tau).cos() - th.cos()) + tau * d[1];
                    }
                    next[2] = wrap_angle(th + w * tau);
                }
                Dynamics::DoubleIntegrator { dim, .. } => {
                    for i in 0..*dim {
                        let acc = u[i] + d[i];
                        next[i] = cur[i] + tau * cur[dim + i] + 0.5 * tau * tau * acc;
                        next[dim + i] = cur[dim + i] + tau * acc;
                    }
                }
                Dynamics::ControlAffine(t) => t.midpoint(cur, u, d, tau, next),
            }
            path.extend_from_slice(next);
            std::mem::swap(&mut cur, &mut next);
        }
    }

    /// The motions under each of the disturbances `ds` (`p` coordinates each), appended one
    /// after another as [`Stepper::step`] appends one. Why: the unicycle's heading does not
    /// depend on the disturbance, so its sines and cosines, a tenth of a 3-D graph's build, are
    /// computed once for all the disturbances (the same numbers, in the same order).
    pub fn step_all(&self, x: &[f64], u: &[f64], ds: &[f64], p: usize, path: &mut Vec<f64>) {
        /// Pieces whose arcs are kept on the stack (a step of the default unicycle has 1–3).
        const SHARED_PIECES: usize = 16;
        let unicycle = match &self.dynamics {
            Dynamics::Unicycle { speed, .. } if self.substeps <= SHARED_PIECES => Some(*speed),
            _ => None,
        };
        let Some(speed) = unicycle else {
            for d in ds.chunks_exact(p) {
                self.step(x, u, d, path);
            }
            return;
        };
        let (tau, w) = (self.tau, u[0]);
        let straight = (w * tau).abs() < 1e-9;
        // Per piece: the heading's cosine and sine (straight), or the arc's displacement.
        let mut arcs = [(0.0, 0.0, 0.0); SHARED_PIECES];
        let mut th = x[2];
        for arc in arcs.iter_mut().take(self.substeps) {
            let (a, b) = if straight {
                (th.cos(), th.sin())
            } else {
                (speed / w * ((th + w * tau).sin() - th.sin()), -speed / w * ((th + w * tau).cos() - th.cos()))
            };
            th = wrap_angle(th + w * tau);
            *arc = (a, b, th);
        }
        for d in ds.chunks_exact(p) {
            let (mut px, mut py) = (x[0], x[1]);
            for &(a, b, th) in &arcs[..self.substeps] {
                if straight {
                    px += tau * (speed * a + d[0]);
                    py += tau * (speed * b + d[1]);
                } else {
                    px = px + a + tau * d[0];
                    py = py + b + tau * d[1];
                }
                path.extend_from_slice(&[px, py, th]);
            }
        }
    }
}

/// Largest state dimension of the built-in dynamics.
pub const MAX_STATE: usize = 6;

/// Wraps an angle into `[−π, π)`.
pub fn wrap_angle(a: f64) -> f64 {
    let t = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU);
    t - std::f64::consts::PI
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stepping_every_disturbance_at_once_gives_the_same_motions() {
        let dirs: Vec<f64> = (0..8).flat_map(|k| [0.1 * (k as f64 * 0.785).cos(), 0.1 * (k as f64 * 0.785).sin()]).collect();
        for (dynamics, h) in [
            (Dynamics::unicycle(1.0, 2.0).unwrap(), 0.2),
            (Dynamics::unicycle(1.0, 3.0).unwrap(), 0.5),
            (Dynamics::double_integrator(2, 1.0, 1.0).unwrap(), 0.3),
        ] {
            let stepper = dynamics.stepper(h);
            let n = dynamics.state_dim();
            let x: Vec<f64> = [0.3, 0.6, 3.1, -0.2, 0.0, 0.0][..n].to_vec();
            for u in [[0.0, 0.0], [1.7, -0.4], [-2.0, 0.5], [1e-12, 0.0]] {
                let u = &u[..dynamics.control_dim()];
                let (mut one, mut all) = (Vec::new(), Vec::new());
                for d in dirs.chunks_exact(2) {
                    stepper.step(&x, u, d, &mut one);
                }
                stepper.step_all(&x, u, &dirs, 2, &mut all);
                assert_eq!(one, all, "{dynamics:?} u = {u:?}");
            }
        }
    }

    /// RK4 on the full rate, the reference for the exact steppers.
    fn rk4(dynamics: &Dynamics, x: &[f64], u: &[f64], d: &[f64], h: f64, steps: usize) -> Vec<f64> {
        let mut out = vec![0.0; x.len()];
        crate::flow_residual::held_rk4(dynamics, x, u, d, h, steps, &mut out);
        out
    }

    fn check_against_rk4(dynamics: Dynamics, x: &[f64], u: &[f64], d: &[f64]) {
        let h = 0.3;
        let mut path = Vec::new();
        let stepper = dynamics.stepper(h);
        stepper.step(x, u, d, &mut path);
        let n = x.len();
        let exact = &path[path.len() - n..];
        let reference = rk4(&dynamics, x, u, d, h, 2000);
        for i in 0..n {
            assert!((exact[i] - reference[i]).abs() < 1e-9, "{}: coordinate {i}: {} vs {}", dynamics.name(), exact[i], reference[i]);
        }
    }

    #[test]
    fn exact_steps_match_rk4() {
        check_against_rk4(Dynamics::single_integrator(2, 1.0).unwrap(), &[0.1, 0.2], &[0.6, -0.8], &[0.1, 0.2]);
        check_against_rk4(Dynamics::unicycle(1.0, 2.0).unwrap(), &[0.1, 0.2, 0.3], &[1.5], &[0.1, -0.2]);
        check_against_rk4(Dynamics::double_integrator(2, 1.0, 1.0).unwrap(), &[0.1, 0.2, 0.3, -0.1], &[0.6, -0.8], &[0.1, 0.2]);
        let lin = Dynamics::linear(
            vec![-0.5, 1.0, -1.0, -0.2],
            2,
            vec![1.0, 0.0, 0.0, 1.0],
            2,
            vec![0.9, 0.0],
            None,
            ControlSet::Ball { center: vec![0.0, 0.0], radius: 1.0 },
        )
        .unwrap();
        check_against_rk4(lin, &[0.3, 0.4], &[0.0, 1.0], &[0.05, 0.0]);
    }

    #[test]
    fn disturbance_enters_through_e() {
        let di = Dynamics::double_integrator(2, 1.0, 1.0).unwrap();
        let e = di.disturbance_matrix();
        assert_eq!(e, vec![0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
        let mut out = [0.0; 4];
        di.rate(&[0.0, 0.0, 0.5, 0.0], &[0.0, 0.0], &[0.1, 0.2], &mut out);
        assert_eq!(out, [0.5, 0.0, 0.1, 0.2]);
    }

    #[test]
    fn bad_parameters_are_errors() {
        assert!(Dynamics::single_integrator(2, -1.0).is_err());
        assert!(Dynamics::single_integrator(4, 1.0).is_err());
        assert!(Dynamics::unicycle(1.0, f64::NAN).is_err());
        assert!(Dynamics::linear(
            vec![0.0; 3],
            2,
            vec![1.0; 2],
            1,
            vec![0.0; 2],
            None,
            ControlSet::Ball { center: vec![0.0], radius: 1.0 }
        )
        .is_err());
    }

    #[test]
    fn wrap_angle_is_in_range() {
        for k in -20..20 {
            let a = wrap_angle(k as f64 * 0.7);
            assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&a));
        }
    }

    /// Distance from `p` to the segment `a → b` (2-D).
    fn segment_distance(p: &[f64], a: &[f64], b: &[f64]) -> f64 {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
        ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
    }

    #[test]
    fn curved_pieces_stay_within_their_bulge_of_the_chord() {
        // Dense points of each piece (RK4) against the chord of the piece's ends.
        let r = 0.15;
        let cases = [
            (Dynamics::unicycle(1.0, 3.0).unwrap(), vec![0.5, 0.5, 0.3], vec![3.0], vec![0.1, -0.1]),
            (Dynamics::unicycle(2.0, 1.5).unwrap(), vec![0.5, 0.5, -2.0], vec![-1.5], vec![-0.15, 0.0]),
            // Acceleration across the velocity, the most a parabola bends.
            (Dynamics::double_integrator(2, 1.0, 1.0).unwrap(), vec![0.5, 0.5, 0.8, -0.9], vec![0.66, 0.59], vec![0.075, 0.066]),
        ];
        for (dynamics, x, u, d) in cases {
            let speed = 10.0; // any bound: only the linear case uses it
            let accel = dynamics.path_acceleration(r, speed);
            let h = 0.45;
            let stepper = dynamics.stepper(h);
            let tau = h / stepper.substeps as f64;
            let pad = accel * tau * tau / 8.0;
            let mut path = Vec::new();
            stepper.step(&x, &u, &d, &mut path);
            let n = x.len();
            let mut from = x.clone();
            let mut worst: f64 = 0.0;
            for k in 0..stepper.substeps {
                let to = &path[k * n..(k + 1) * n];
                for j in 1..64 {
                    let mid = rk4(&dynamics, &from, &u, &d, tau * j as f64 / 64.0, 200);
                    worst = worst.max(segment_distance(&mid[..2], &from[..2], &to[..2]));
                }
                from = to.to_vec();
            }
            assert!(worst > 0.2 * pad, "{}: the bound should be near the bulge ({worst} vs {pad})", dynamics.name());
            assert!(worst <= pad * (1.0 + 1e-9), "{}: the path strays {worst} from its chords, more than {pad}", dynamics.name());
        }
    }
}
