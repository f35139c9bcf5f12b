//! Closed-loop simulation: integrate `g + E d_true` with RK4 at a fine step, hold each control
//! for the control period, record the state at the sensor period, check every sub-step for
//! collision, and stop at the goal, on collision, on leaving the state box, or at a time-out.
//!
//! The closed loop's one home: the integrator here, the true disturbance fields
//! ([`fields`]), the adversary suite ([`adversary`]), a planner's feedback with its hold rule ([`feedback`]) and its rollouts
//! ([`rollout`]). It uses the planner through its public queries only.

pub mod adversary;
pub mod feedback;
pub mod fields;
pub mod rollout;

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};
use crate::problem::Problem;

/// The time-out of a rollout when the caller gives none, in seconds.
pub const DEFAULT_MAX_TIME_SECS: f64 = 20.0;

/// Settings of a rollout, every field given. There is no `Default`: the defaults depend on the
/// time step of the game that is driven, and [`SimTiming::settings`] is their one home.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimSettings {
    /// RK4 step.
    pub dt_secs: f64,
    /// How long each control is held.
    pub control_period_secs: f64,
    /// Sampling period of the recorded states.
    pub sensor_period_secs: f64,
    /// Time-out.
    pub max_time_secs: f64,
}

/// The timing of a run as a caller gives it: each field `None` takes its default, derived
/// from the time step `h` of the game whose feedback is driven ([`SimTiming::settings`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SimTiming {
    /// RK4 step (default a tenth of the control period).
    pub dt_secs: Option<f64>,
    /// How long each control is held (default `h / 2`: two looks per certified step).
    pub control_period_secs: Option<f64>,
    /// Sampling period of the recorded states (default the control period).
    pub sensor_period_secs: Option<f64>,
    /// Time-out (default [`DEFAULT_MAX_TIME_SECS`], 20 s).
    pub max_time_secs: Option<f64>,
}

impl SimTiming {
    /// The settings of a run of a feedback of time step `step`, defaults filled in, checked.
    ///
    /// # Errors
    /// As [`SimSettings::validate`].
    pub fn settings(&self, step: f64) -> Result<SimSettings> {
        let control = self.control_period_secs.unwrap_or(0.5 * step);
        let settings = SimSettings {
            dt_secs: self.dt_secs.unwrap_or(control / 10.0),
            control_period_secs: control,
            sensor_period_secs: self.sensor_period_secs.unwrap_or(control),
            max_time_secs: self.max_time_secs.unwrap_or(DEFAULT_MAX_TIME_SECS),
        };
        settings.validate()?;
        Ok(settings)
    }
}

impl SimSettings {
    /// Checks the fields.
    ///
    /// # Errors
    /// A non-positive or non-finite period, or a step larger than the periods.
    pub fn validate(&self) -> Result<()> {
        // The periods first: the step defaults to a fraction of the control period.
        for (name, v) in [
            ("control_period_secs", self.control_period_secs),
            ("sensor_period_secs", self.sensor_period_secs),
            ("max_time_secs", self.max_time_secs),
            ("dt_secs", self.dt_secs),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(name, format!("must be finite and positive, got {v}")));
            }
        }
        if self.dt_secs > self.control_period_secs.min(self.sensor_period_secs) {
            return Err(Error::invalid("dt_secs", "must not exceed the control and sensor periods"));
        }
        if self.max_time_secs / self.dt_secs > 5e7 {
            return Err(Error::invalid("dt_secs", "too many steps: raise dt_secs or lower max_time_secs"));
        }
        Ok(())
    }
}

/// RK4 steps between recorded states: `ratio` (the sensor period in steps) rounded to a
/// divisor of the control period's `per_control` steps when finer, to a multiple when coarser.
///
/// So every control update falls on a recorded state, or every record on a control update:
/// a residual over a finer record's interval sees one held control (`residuals` is exact for a
/// constant disturbance then); a record that straddled a control update mixed two controls
/// and gave residuals off by up to twice the control authority.
fn sensor_steps(ratio: f64, per_control: usize) -> usize {
    let ratio = ratio.max(1.0);
    if ratio >= per_control as f64 {
        return per_control * (ratio / per_control as f64).round().max(1.0) as usize;
    }
    (1..=per_control)
        .filter(|k| per_control % k == 0)
        .min_by(|a, b| (*a as f64 - ratio).abs().total_cmp(&(*b as f64 - ratio).abs()))
        .unwrap_or(1)
}

/// One closed-loop run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Rollout {
    /// Times of the recorded states.
    pub times: Vec<f64>,
    /// Recorded states, row-major.
    pub states: Vec<f64>,
    /// The control held from each recorded state on, row-major.
    pub controls: Vec<f64>,
    /// Whether the goal was reached.
    pub reached: bool,
    /// Whether the robot touched an obstacle.
    pub collided: bool,
    /// Whether the state left the state box (the workspace, or a speed bound).
    pub exited: bool,
    /// Time of goal entry (∞ if not reached).
    pub time_to_goal: f64,
    /// Least clearance seen along the run (every RK4 step).
    pub min_clearance: f64,
    /// Whether the planner certified the start (finite time to goal there); `false` for runs
    /// of another controller.
    pub certified: bool,
    /// The planner's time to goal at the start (∞ where it certifies none, and for runs of
    /// another controller unless the caller sets it).
    pub certified_time: f64,
}

/// The true disturbance of a rollout: `(t, position, d)` writes `d`; an error ends the run at
/// once and is what [`simulate`] returns.
pub type DisturbanceFn<'a> = dyn FnMut(f64, &[f64], &mut [f64]) -> Result<()> + 'a;

/// The controller of a rollout: `(t, state)` gives the control.
pub type ControllerFn<'a> = dyn FnMut(f64, &[f64]) -> Result<Vec<f64>> + 'a;

/// Simulates from `start`: `controller(t, x)` gives the control (held for the control
/// period), `disturbance(t, x, d)` the true disturbance at the RK4 stages.
///
/// # Errors
/// A start in collision or outside the state box, invalid settings, or the first error of the
/// controller or the disturbance (the run stops there).
pub fn simulate(
    problem: &Problem,
    start: &[f64],
    settings: &SimSettings,
    controller: &mut ControllerFn,
    disturbance: &mut DisturbanceFn,
) -> Result<Rollout> {
    settings.validate()?;
    let n = problem.state_dim();
    let pd = problem.position_dim();
    let p = problem.dynamics.disturbance_dim();
    if start.len() != n {
        return Err(Error::dims("start", format!("length {n}"), format!("length {}", start.len())));
    }
    ensure_finite("start", start)?;
    if !problem.is_free(start) {
        return Err(Error::StartInCollision { state: start.to_vec() });
    }
    let mut x = start.to_vec();
    problem.wrap(&mut x);
    let mut out = Rollout {
        time_to_goal: f64::INFINITY,
        certified_time: f64::INFINITY,
        min_clearance: problem.world.clearance(&x[..pd]),
        ..Default::default()
    };
    if problem.in_goal(&x) {
        out.reached = true;
        out.time_to_goal = 0.0;
        out.times.push(0.0);
        out.states.extend_from_slice(&x);
        out.controls.extend(controller(0.0, &x)?);
        return Ok(out);
    }
    let steps_per_control = (settings.control_period_secs / settings.dt_secs).round().max(1.0) as usize;
    let steps_per_sensor = sensor_steps(settings.sensor_period_secs / settings.dt_secs, steps_per_control);
    let dt = settings.control_period_secs / steps_per_control as f64;
    let total = (settings.max_time_secs / dt).ceil() as usize;
    let mut u = Vec::new();
    let mut d = vec![0.0; p];
    let mut rate = |t: f64, y: &[f64], u: &[f64], k: &mut [f64]| -> Result<()> {
        disturbance(t, &y[..pd], &mut d)?;
        problem.dynamics.rate(y, u, &d, k);
        Ok(())
    };
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut y = vec![0.0; n];
    let mut next = vec![0.0; n];
    for step in 0..total {
        let t = step as f64 * dt;
        if step % steps_per_control == 0 {
            u = controller(t, &x)?;
        }
        if step % steps_per_sensor == 0 {
            out.times.push(t);
            out.states.extend_from_slice(&x);
            out.controls.extend_from_slice(&u);
        }
        rate(t, &x, &u, &mut k1)?;
        (0..n).for_each(|i| y[i] = x[i] + 0.5 * dt * k1[i]);
        rate(t + 0.5 * dt, &y, &u, &mut k2)?;
        (0..n).for_each(|i| y[i] = x[i] + 0.5 * dt * k2[i]);
        rate(t + 0.5 * dt, &y, &u, &mut k3)?;
        (0..n).for_each(|i| y[i] = x[i] + dt * k3[i]);
        rate(t + dt, &y, &u, &mut k4)?;
        (0..n).for_each(|i| next[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        let (from, to) = (&x[..pd], &next[..pd]);
        if let Some(s) = problem.goal_entry(&x, &next, 0.0) {
            let hit: Vec<f64> = (0..pd).map(|i| from[i] + s * (to[i] - from[i])).collect();
            if problem.world.motion_free(from, &hit) {
                out.reached = true;
                out.time_to_goal = t + s * dt;
                let state: Vec<f64> = (0..n).map(|i| x[i] + s * (next[i] - x[i])).collect();
                out.times.push(out.time_to_goal);
                out.states.extend_from_slice(&state);
                out.controls.extend_from_slice(&u);
                return Ok(out);
            }
        }
        if !problem.in_state_box(&next) {
            out.exited = true;
        } else if !problem.world.motion_free(from, to) {
            out.collided = true;
        }
        out.min_clearance = out.min_clearance.min(problem.world.clearance(to));
        std::mem::swap(&mut x, &mut next);
        problem.wrap(&mut x);
        if out.exited || out.collided {
            out.times.push(t + dt);
            out.states.extend_from_slice(&x);
            out.controls.extend_from_slice(&u);
            return Ok(out);
        }
    }
    out.times.push(total as f64 * dt);
    out.states.extend_from_slice(&x);
    out.controls.extend_from_slice(&u);
    Ok(out)
}
