//! The closed-loop feedback of a planner, applied more often than its time step `h`.
//!
//! A finite value at the state where an input was chosen certifies that input for a whole step
//! against every disturbance of the set: the value at the step's end is at most the value at its
//! start less `h`. The states in between are not covered by that argument. Their lookahead can
//! find every input unreachable (the step's end state is certified through its samples, the
//! intermediate state's own successors are not), or certify an input only with a larger value
//! than the budget left: near obstacles the value between samples jumps (one world of the
//! learning campaigns: 0.94 s at a start, 2.1 s half a step later on the run), and adopting that
//! input gave up the claim (certified starts flown at 1.7 times their claim). So a new input is
//! taken only where its value is within the budget the held one left, its certified value less
//! the time since; else the held input runs until its step has elapsed, as the certificate
//! prescribes ([`HoldRule`], the one statement of this rule, which the Python controller uses
//! too).

use crate::error::Result;
use crate::planner::{Planner, QueryScratch};

/// Slack on the comparison of elapsed time with the step (round-off of summed periods).
const HOLD_SLACK: f64 = 1e-12;

/// Slack on the comparison of a new input's value with the held one's budget (round-off).
const BUDGET_SLACK: f64 = 1e-9;

/// The rule "hold the last certified input until its step has elapsed, unless a new input
/// certifies as much".
///
/// A held input's budget is a time of the game that certified it: when the values come from
/// another game (a controller that switches games), the held input is forgotten. A fallback
/// must not wait out the step of an input the data just refuted, and another game's times are
/// no budget.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HoldRule {
    certified: Option<Held>,
}

/// The last certified input and what it was certified with.
#[derive(Debug, Clone, PartialEq)]
struct Held {
    /// When it was chosen.
    since: f64,
    /// Its guaranteed time to goal there.
    value: f64,
    /// The step it was certified for.
    step: f64,
    /// The game whose times `value` is in.
    game: usize,
    input: Vec<f64>,
}

impl HoldRule {
    /// [`HoldRule::apply_in_game`] for a single game (game 0).
    pub fn apply(&mut self, t: f64, value: f64, input: Vec<f64>, step: f64) -> Vec<f64> {
        self.apply_in_game(0, t, value, input, step)
    }

    /// The input to apply at time `t`, given the feedback's `input` there with its guaranteed
    /// time to goal `value` in game `game`'s times and that game's time step `step`: `input`
    /// itself where `value` is finite and at most the held input's budget (its value less the
    /// time since it was chosen), or where the held input's step has elapsed, or where it was
    /// held for another game (it is then remembered); else the held input while its step has
    /// not elapsed; else `input`.
    pub fn apply_in_game(&mut self, game: usize, t: f64, value: f64, input: Vec<f64>, step: f64) -> Vec<f64> {
        let running = match &self.certified {
            Some(h) if h.game == game && t - h.since < h.step - HOLD_SLACK => Some((h.value - (t - h.since), &h.input)),
            _ => None,
        };
        match running {
            Some((budget, _)) if value <= budget + BUDGET_SLACK => {}
            Some((_, held)) => return held.clone(),
            None if value.is_finite() => {}
            None => {
                if self.certified.as_ref().is_some_and(|h| h.game != game) {
                    self.certified = None;
                }
                return input;
            }
        }
        self.certified = Some(Held { since: t, value, step, game, input: input.clone() });
        input
    }

    /// Forgets the held input (a new run starts, or the state left the held input's path).
    pub fn reset(&mut self) {
        self.certified = None;
    }
}

/// A planner's robust feedback in closed loop, with the [`HoldRule`], through the planner's
/// public single-state query ([`Planner::certified_input`]).
pub struct Feedback<'a> {
    planner: &'a Planner,
    rule: HoldRule,
    scratch: QueryScratch,
}

impl<'a> Feedback<'a> {
    /// The feedback of `planner`'s last completed solution.
    ///
    /// # Errors
    /// No solution yet.
    pub fn new(planner: &'a Planner) -> Result<Self> {
        planner.params().ok_or(crate::error::Error::NotSolved)?;
        Ok(Feedback { planner, rule: HoldRule::default(), scratch: QueryScratch::default() })
    }

    /// The input at time `t` and state `x`.
    ///
    /// # Errors
    /// `x` of the wrong length.
    pub fn control(&mut self, t: f64, x: &[f64]) -> Result<Vec<f64>> {
        let c = self.planner.certified_input(x, &mut self.scratch)?;
        Ok(self.rule.apply(t, c.value, c.input, c.step))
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

    #[test]
    fn a_new_input_is_taken_only_within_the_held_inputs_budget() {
        let mut rule = HoldRule::default();
        assert_eq!(rule.apply(0.0, 1.0, vec![1.0], 0.1), vec![1.0]);
        // Half a step later the budget is 0.95: a value above it keeps the held input.
        assert_eq!(rule.apply(0.05, 0.97, vec![2.0], 0.1), vec![1.0]);
        // One within it is taken, and its own budget counts from now.
        assert_eq!(rule.apply(0.06, 0.93, vec![3.0], 0.1), vec![3.0]);
        assert_eq!(rule.apply(0.1, 0.9, vec![4.0], 0.1), vec![3.0]);
        assert_eq!(rule.apply(0.12, 0.90, vec![5.0], 0.1), vec![3.0]);
        assert_eq!(rule.apply(0.12, 0.86, vec![5.0], 0.1), vec![5.0]);
        // Once the held input's step has elapsed any certified input is taken.
        assert_eq!(rule.apply(0.22, 2.0, vec![6.0], 0.1), vec![6.0]);
    }

    #[test]
    fn an_input_held_for_another_game_is_forgotten() {
        let mut rule = HoldRule::default();
        assert_eq!(rule.apply_in_game(1, 0.0, 1.0, vec![1.0], 0.1), vec![1.0]);
        // Game 2's value is above game 1's budget, but that budget is no budget in game 2.
        assert_eq!(rule.apply_in_game(2, 0.05, 1.5, vec![2.0], 0.1), vec![2.0]);
        // Now game 2's input is held against game 2's values...
        assert_eq!(rule.apply_in_game(2, 0.06, 1.6, vec![3.0], 0.1), vec![2.0]);
        // ...and a game without a certified input there drops it and runs its own input.
        assert_eq!(rule.apply_in_game(1, 0.07, f64::INFINITY, vec![4.0], 0.1), vec![4.0]);
        assert_eq!(rule.apply_in_game(2, 0.08, 1.6, vec![5.0], 0.1), vec![5.0]);
    }
}
