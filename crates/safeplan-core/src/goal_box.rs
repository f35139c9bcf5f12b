//! Bounds on the state coordinates beyond the position that the goal asks for: a speed at
//! the goal (a double integrator asked to stop there), a heading (a unicycle arriving along a
//! direction). The goal is then the position region times this box.
//!
//! Along one piece of a step these coordinates move linearly in time for every built-in
//! system (a double integrator's velocity under a held input and disturbance, a unicycle's
//! heading under a held turn rate), so the fractions of a piece at which they lie in the box
//! form intervals computed exactly here.

use serde::{Deserialize, Serialize};

use crate::dynamics::wrap_angle;
use crate::error::{Error, Result};

/// Closed bounds `lower ≤ x_i ≤ upper` on the coordinates `position_dim..state_dim`; infinite
/// bounds leave a coordinate free. A periodic coordinate (an angle in `[−π, π)`) takes bounds
/// in `[−π, π]` with `lower ≤ upper`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalBox {
    /// Lower bounds, one per coordinate beyond the position.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
    /// Which of them are angles.
    pub periodic: Vec<bool>,
}

impl GoalBox {
    /// A validated box for `periodic.len()` coordinates.
    ///
    /// # Errors
    /// Bounds of another length, NaN, `lower > upper`, or bounds of an angle outside `[−π, π]`.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>, periodic: Vec<bool>) -> Result<Self> {
        let k = periodic.len();
        if k == 0 {
            return Err(Error::invalid("goal bounds", "the state has no coordinates beyond the position: give the goal as a region only"));
        }
        for (name, v) in [("goal_lower", &lower), ("goal_upper", &upper)] {
            if v.len() != k {
                return Err(Error::dims(name, format!("{k} values (the state coordinates beyond the position)"), format!("{}", v.len())));
            }
        }
        for i in 0..k {
            let (lo, hi) = (lower[i], upper[i]);
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(Error::invalid("goal bounds", format!("coordinate {i}: need lower ≤ upper, got [{lo}, {hi}]")));
            }
            let pi = std::f64::consts::PI;
            if periodic[i] && (lo < -pi || hi > pi) {
                return Err(Error::invalid(
                    "goal bounds",
                    format!("coordinate {i} is an angle in [−π, π): its bounds must lie in [−π, π], got [{lo}, {hi}]"),
                ));
            }
        }
        Ok(GoalBox { lower, upper, periodic })
    }

    /// Whether the coordinates `extra` (beyond the position) are in the box.
    pub fn contains(&self, extra: &[f64]) -> bool {
        extra.iter().enumerate().all(|(i, &v)| {
            let v = if self.periodic[i] { wrap_angle(v) } else { v };
            v >= self.lower[i] && v <= self.upper[i]
        })
    }

    /// The fractions `s ∈ [0, 1]` of a piece from `a` to `b` (the coordinates beyond the
    /// position at its ends; they move linearly, an angle the short way round) at which every
    /// coordinate is in the box, as sorted disjoint closed intervals.
    pub fn inside(&self, a: &[f64], b: &[f64]) -> Vec<(f64, f64)> {
        let mut set = vec![(0.0, 1.0)];
        for i in 0..a.len() {
            let (lo, hi) = (self.lower[i], self.upper[i]);
            if lo == f64::NEG_INFINITY && hi == f64::INFINITY {
                continue;
            }
            let mine = if self.periodic[i] {
                let start = wrap_angle(a[i]);
                let delta = wrap_angle(b[i] - a[i]);
                let mut out = Vec::new();
                for k in [-1.0, 0.0, 1.0] {
                    let shift = 2.0 * std::f64::consts::PI * k;
                    out.extend(linear_interval(start, delta, lo + shift, hi + shift));
                }
                out.sort_by(|x, y| x.0.total_cmp(&y.0));
                out
            } else {
                linear_interval(a[i], b[i] - a[i], lo, hi).into_iter().collect()
            };
            set = intersect(&set, &mine);
            if set.is_empty() {
                break;
            }
        }
        set
    }
}

/// `{s ∈ [0, 1] : lo ≤ start + s·delta ≤ hi}`.
fn linear_interval(start: f64, delta: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
    if delta == 0.0 {
        return (start >= lo && start <= hi).then_some((0.0, 1.0));
    }
    let (mut s0, mut s1) = ((lo - start) / delta, (hi - start) / delta);
    if s0 > s1 {
        std::mem::swap(&mut s0, &mut s1);
    }
    let (s0, s1) = (s0.max(0.0), s1.min(1.0));
    (s0 <= s1).then_some((s0, s1))
}

/// The intersection of two sorted lists of disjoint closed intervals.
pub(crate) fn intersect(a: &[(f64, f64)], b: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for &(a0, a1) in a {
        for &(b0, b1) in b {
            let (lo, hi) = (a0.max(b0), a1.min(b1));
            if lo <= hi {
                out.push((lo, hi));
            }
        }
    }
    out.sort_by(|x, y| x.0.total_cmp(&y.0));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_of_linear_and_periodic_coordinates() {
        let speed = GoalBox::new(vec![-0.1, -0.1], vec![0.1, 0.1], vec![false, false]).unwrap();
        // v_x from 0.3 to −0.1 (in the box from s = 0.5), v_y 0 throughout.
        let set = speed.inside(&[0.3, 0.0], &[-0.1, 0.0]);
        assert_eq!(set.len(), 1);
        assert!((set[0].0 - 0.5).abs() < 1e-12 && set[0].1 == 1.0);
        assert!(speed.inside(&[0.3, 0.0], &[0.2, 0.0]).is_empty());
        assert!(speed.contains(&[0.05, -0.1]) && !speed.contains(&[0.05, -0.11]));
        // A heading box around π, crossed the short way from 3.0 to −3.0 (through ±π).
        let heading = GoalBox::new(vec![3.1], vec![std::f64::consts::PI], vec![true]).unwrap();
        let set = heading.inside(&[3.0], &[-3.0]);
        assert_eq!(set.len(), 1, "{set:?}");
        let delta = wrap_angle(-3.0 - 3.0);
        assert!((set[0].0 - 0.1 / delta).abs() < 1e-9, "{set:?}");
        assert!(heading.contains(&[3.12]) && !heading.contains(&[0.0]));
        // Free coordinates are always inside.
        let free = GoalBox::new(vec![f64::NEG_INFINITY], vec![f64::INFINITY], vec![false]).unwrap();
        assert_eq!(free.inside(&[5.0], &[-5.0]), vec![(0.0, 1.0)]);
    }

    #[test]
    fn bad_bounds_are_refused() {
        assert!(GoalBox::new(vec![0.2], vec![0.1], vec![false]).is_err());
        assert!(GoalBox::new(vec![f64::NAN], vec![0.1], vec![false]).is_err());
        assert!(GoalBox::new(vec![0.0], vec![4.0], vec![true]).is_err());
        assert!(GoalBox::new(vec![0.0, 0.0], vec![1.0], vec![false, false]).is_err());
        assert!(GoalBox::new(vec![], vec![], vec![]).is_err());
    }
}
