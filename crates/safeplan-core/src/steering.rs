//! How long the robot needs, at most, to steer in a straight line between two nearby states
//! against every disturbance of the set: the margin the nearest rule adds to a sample's time
//! when the sample stands for a successor state that is not exactly on it.
//!
//! Only for systems whose control sets the velocity of the whole state (the single
//! integrator; linear dynamics without `A x`): there the velocities the robot can hold against
//! every admissible disturbance form a convex set `W` that does not depend on the state, and
//! steering along `Δ` takes `|Δ| / λ(Δ/|Δ|)`, with `λ(e)` the largest speed in direction `e`
//! inside `W`. That time is subadditive in `Δ` (`W` is convex), which is what makes values with
//! the margin upper bounds that decrease along a run (docs/design.md, "Steering margins").

use serde::{Deserialize, Serialize};

use crate::dynamics::Dynamics;
use crate::sets::ControlSet;

/// A disc of velocities (in state coordinates) that the robot can hold against every
/// disturbance of norm at most the set's bound: `|v − center| ≤ radius`, a subset of `W`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Steering {
    /// Centre of the disc: the drift plus the control set's centre, mapped.
    pub center: Vec<f64>,
    /// Radius (> 0): the control authority left over after the worst disturbance.
    pub radius: f64,
}

impl Steering {
    /// The disc for `dynamics` against disturbances of norm at most `disturbance_sup`, if the
    /// control sets the state's velocity and the disc holds the robot still (it contains the
    /// zero velocity): `None` for a drift the robot cannot stem, and for systems with
    /// state-dependent or partial control (the unicycle, the double integrator, `A ≠ 0`, tables
    /// of the user's functions), which then take the nearest sample's time without margin.
    pub fn for_dynamics(dynamics: &Dynamics, disturbance_sup: f64) -> Option<Steering> {
        let (center, radius) = match dynamics {
            Dynamics::SingleIntegrator { dim, max_speed } => (vec![0.0; *dim], max_speed - disturbance_sup),
            Dynamics::Linear { a, b, offset, e, n, m, p, control_set } => {
                if a.iter().any(|&v| v != 0.0) || m < n {
                    return None;
                }
                // The control set contains a ball of radius `reach` around `mid`; B maps it onto
                // an ellipsoid containing the ball of radius σ_min(B) · reach around B · mid, and
                // E maps the disturbances into the ball of radius σ_max(E) · sup.
                let (mid, reach) = match control_set {
                    ControlSet::Ball { center, radius } => (center.clone(), *radius),
                    ControlSet::Box { lower, upper } => {
                        let mid: Vec<f64> = lower.iter().zip(upper).map(|(l, h)| 0.5 * (l + h)).collect();
                        let reach = lower.iter().zip(upper).map(|(l, h)| 0.5 * (h - l)).fold(f64::INFINITY, f64::min);
                        (mid, reach)
                    }
                };
                let singular = |mat: &[f64], cols: usize| -> Vec<f64> {
                    faer::Mat::<f64>::from_fn(*n, cols, |i, j| mat[i * cols + j]).singular_values().unwrap_or_default()
                };
                let sb = singular(b, *m);
                let sigma_min = if sb.len() >= *n { sb.iter().copied().fold(f64::INFINITY, f64::min) } else { 0.0 };
                let sigma_e = singular(e, *p).into_iter().fold(0.0, f64::max);
                let center = (0..*n).map(|i| offset[i] + (0..*m).map(|j| b[i * m + j] * mid[j]).sum::<f64>()).collect();
                (center, sigma_min * reach - sigma_e * disturbance_sup)
            }
            _ => return None,
        };
        // Only where the robot can hold every state: with a drift beyond the authority left (a
        // current stronger than the control less the disturbance) it steers only downstream, most
        // of a successor's nearest samples are out of reach, and the rule lost the capture basin
        // (B3, a current of 0.9 against |u| ≤ 1, |d| ≤ 0.3: 93 % of the reachable states).
        let drift = center.iter().map(|c: &f64| c * c).sum::<f64>().sqrt();
        (radius.is_finite() && drift < radius).then_some(Steering { center, radius })
    }

    /// An upper bound on the time to steer from `from` to `to` in a straight line against every
    /// disturbance: `|Δ| / λ`, with `λ` the largest speed along `Δ` inside the disc; `∞` if the
    /// disc holds no velocity in that direction (a current stronger than the control, against it).
    pub fn time(&self, from: &[f64], to: &[f64]) -> f64 {
        let mut len2 = 0.0;
        let mut ce = 0.0;
        let mut cc = 0.0;
        for i in 0..self.center.len() {
            let d = to[i] - from[i];
            len2 += d * d;
            ce += self.center[i] * d;
            cc += self.center[i] * self.center[i];
        }
        if len2 == 0.0 {
            return 0.0;
        }
        let len = len2.sqrt();
        let ce = ce / len;
        // |λ e − c| = ρ: λ = c·e + sqrt(ρ² − |c|² + (c·e)²), the larger root.
        let disc = self.radius * self.radius - cc + ce * ce;
        if disc < 0.0 {
            return f64::INFINITY;
        }
        let speed = ce + disc.sqrt();
        if speed > 0.0 {
            len / speed
        } else {
            f64::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_integrator_steers_at_its_speed_less_the_disturbance() {
        let s = Steering::for_dynamics(&Dynamics::single_integrator(2, 1.0).unwrap(), 0.25).unwrap();
        assert!((s.time(&[0.0, 0.0], &[0.3, 0.4]) - 0.5 / 0.75).abs() < 1e-12);
        assert!(Steering::for_dynamics(&Dynamics::single_integrator(2, 1.0).unwrap(), 1.0).is_none());
    }

    #[test]
    fn a_current_speeds_steering_along_it_and_slows_it_against_it() {
        let ball = ControlSet::Ball { center: vec![0.0, 0.0], radius: 1.0 };
        let dynamics = Dynamics::linear(vec![0.0; 4], 2, vec![1.0, 0.0, 0.0, 1.0], 2, vec![0.7, 0.0], None, ball).unwrap();
        let s = Steering::for_dynamics(&dynamics, 0.1).unwrap();
        assert!((s.radius - 0.9).abs() < 1e-12);
        // A current the robot cannot stem leaves it no steering (it could only drift downstream).
        assert!(Steering::for_dynamics(&dynamics, 0.3).is_none());
        assert!((s.time(&[0.0, 0.0], &[1.0, 0.0]) - 1.0 / 1.6).abs() < 1e-12);
        assert!((s.time(&[0.0, 0.0], &[-1.0, 0.0]) - 1.0 / 0.2).abs() < 1e-12);
        // Across the current: |λ e − c| = ρ with e ⟂ c gives λ = sqrt(ρ² − c²).
        assert!((s.time(&[0.0, 0.0], &[0.0, 1.0]) - 1.0 / (0.81f64 - 0.49).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn steering_times_are_subadditive() {
        let s = Steering { center: vec![0.5, -0.2], radius: 0.6 };
        let mut rng = 12345u64;
        let mut next = || {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..1000 {
            let (a, b, c) = ([next(), next()], [next(), next()], [next(), next()]);
            let (ab, bc, ac) = (s.time(&a, &b), s.time(&b, &c), s.time(&a, &c));
            assert!(ac <= ab + bc + 1e-12, "{ac} > {ab} + {bc}");
        }
    }

    #[test]
    fn systems_that_do_not_set_their_velocity_have_no_steering() {
        assert!(Steering::for_dynamics(&Dynamics::unicycle(1.0, 2.0).unwrap(), 0.1).is_none());
        assert!(Steering::for_dynamics(&Dynamics::double_integrator(2, 1.0, 1.0).unwrap(), 0.1).is_none());
    }
}
