//! The closed-loop feedback of a planner, applied more often than its time step `h`.
//!
//! A finite value at the state where an input was chosen certifies that input for a whole step
//! against every disturbance of the set; the states in between need not be certified
//! themselves (their lookahead can find every input unreachable, when the step's end state is
//! certified through its samples but the intermediate state's own successors are not). Where
//! no input is certified, the last certified input is held until its step has elapsed, as the
//! certificate prescribes, instead of an arbitrary one ([`HoldRule`], the one statement of
//! this rule, which the Python controller uses too).

use crate::error::Result;
use crate::planner::{Planner, QueryScratch};

/// Slack on the comparison of elapsed time with the step (round-off of summed periods).
const HOLD_SLACK: f64 = 1e-12;

/// The rule "hold the last certified input until its step has elapsed".
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HoldRule {
    /// When the last certified input was chosen, the step it was certified for, and the input.
    certified: Option<(f64, f64, Vec<f64>)>,
}

impl HoldRule {
    /// The input to apply at time `t`, given the feedback's `input` there with its guaranteed
    /// time to goal `value` and the time step `step` of the game that certified it: `input`
    /// itself where `value` is finite (it is then remembered), the last certified input while
    /// its step has not elapsed, else `input`.
    pub fn apply(&mut self, t: f64, value: f64, input: Vec<f64>, step: f64) -> Vec<f64> {
        if value.is_finite() {
            self.certified = Some((t, step, input.clone()));
            return input;
        }
        match &self.certified {
            Some((since, step, held)) if t - since < step - HOLD_SLACK => held.clone(),
            _ => input,
        }
    }

    /// Forgets the held input (a new run starts).
    pub fn reset(&mut self) {
        self.certified = None;
    }
}

/// A planner's robust feedback in closed loop, with the [`HoldRule`], through the planner's
/// public single-state query ([`Planner::certified_input`]).
pub struct Feedback<'a> {
    planner: &'a Planner,
    step: f64,
    rule: HoldRule,
    scratch: QueryScratch,
}

impl<'a> Feedback<'a> {
    /// The feedback of `planner`'s last completed solution.
    ///
    /// # Errors
    /// No solution yet.
    pub fn new(planner: &'a Planner) -> Result<Self> {
        let step = planner.params().ok_or(crate::error::Error::NotSolved)?.step;
        Ok(Feedback { planner, step, rule: HoldRule::default(), scratch: QueryScratch::default() })
    }

    /// The input at time `t` and state `x`.
    ///
    /// # Errors
    /// `x` of the wrong length.
    pub fn control(&mut self, t: f64, x: &[f64]) -> Result<Vec<f64>> {
        let (value, u) = self.planner.certified_input(x, &mut self.scratch)?;
        Ok(self.rule.apply(t, value, u, self.step))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_until_the_step_has_elapsed() {
        let mut rule = HoldRule::default();
        assert_eq!(rule.apply(0.0, f64::INFINITY, vec![9.0], 0.1), vec![9.0]);
        assert_eq!(rule.apply(0.0, 1.0, vec![1.0], 0.1), vec![1.0]);
        assert_eq!(rule.apply(0.05, f64::INFINITY, vec![2.0], 0.1), vec![1.0]);
        assert_eq!(rule.apply(0.1, f64::INFINITY, vec![2.0], 0.1), vec![2.0]);
        rule.reset();
        assert_eq!(rule.apply(0.01, f64::INFINITY, vec![3.0], 0.1), vec![3.0]);
    }
}
