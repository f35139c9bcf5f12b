//! The learning loop's decisions (docs/design.md, "Learning loop"): the bank of games, which
//! of them may be used where ([`Bank`]: admissibility of observations, falsification, the
//! switching rule, the fallback), the two guarantees a run can fly under ([`Guarantee`]), the
//! least-restrictive safety filter over the prior game ([`SafetyFilter`]) and the closed-loop
//! pilot that applies them at every control period ([`Pilot`]). The planners themselves are not
//! held here: every decision that needs a game's values takes the planners, indexed as the
//! bank's games, so a caller (the Python controller, which keeps the threads and the data) can
//! solve them elsewhere. The estimator-to-set rule is [`crate::learned_set`].

mod bank;
mod filter;

pub use bank::{Bank, BankState, Event, GameKind, GameRecord, Guarantee, Pilot};
pub use filter::SafetyFilter;
