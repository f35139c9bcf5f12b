//! The bank of games and its decisions, and the pilot that flies them.

use serde::{Deserialize, Serialize};

use super::filter::SafetyFilter;
use crate::error::{Error, Result};
use crate::planner::{Planner, QueryScratch, Status};
use crate::sets::{norm, DisturbanceSet};
use crate::sim::feedback::HoldRule;

/// What a game plays against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GameKind {
    /// The conservative prior ball `|d| ≤ R`, trusted unconditionally.
    Prior,
    /// A ball `|d| ≤ r` learned on the visited states (the paper's mode).
    Ball,
    /// State-dependent learned sets (box ∩ prior ball where data cover, the ball beyond).
    Boxes,
}

impl GameKind {
    /// Lower-case name (`"prior"`, `"ball"`, `"boxes"`).
    pub fn name(self) -> &'static str {
        match self {
            GameKind::Prior => "prior",
            GameKind::Ball => "ball",
            GameKind::Boxes => "boxes",
        }
    }

    /// The kind named `name`.
    ///
    /// # Errors
    /// An unknown name.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "prior" => Ok(GameKind::Prior),
            "ball" => Ok(GameKind::Ball),
            "boxes" => Ok(GameKind::Boxes),
            _ => Err(Error::invalid("kind", format!("must be 'prior', 'ball' or 'boxes', got {name:?}"))),
        }
    }
}

/// What a run's safety and guaranteed time rest on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Guarantee {
    /// On `|d| ≤ R` alone: learned inputs pass the [`SafetyFilter`] over the prior game, and the
    /// guaranteed time is the prior's.
    #[default]
    Prior,
    /// On the learned sets at confidence `1 − α` (the paper's): the game in use is flown
    /// unfiltered, and the guaranteed time is its own.
    Confidence,
}

impl Guarantee {
    /// Lower-case name (`"prior"`, `"confidence"`).
    pub fn name(self) -> &'static str {
        match self {
            Guarantee::Prior => "prior",
            Guarantee::Confidence => "confidence",
        }
    }

    /// The guarantee named `name`.
    ///
    /// # Errors
    /// An unknown name.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "prior" => Ok(Guarantee::Prior),
            "confidence" => Ok(Guarantee::Confidence),
            _ => Err(Error::invalid("guarantee", format!("must be 'prior' or 'confidence', got {name:?}"))),
        }
    }
}

/// A bank's state without its sets ([`Bank::state`], [`Bank::restore`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BankState {
    games: Vec<SavedGame>,
    active: usize,
    max_samples: usize,
    tolerance: f64,
}

/// What [`BankState`] keeps of one game.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct SavedGame {
    kind: GameKind,
    status: Option<Status>,
    samples: usize,
    falsified: bool,
    retired: bool,
}

/// One game of the bank: what it plays against and how far it is solved.
#[derive(Debug, Clone, PartialEq)]
pub struct GameRecord {
    /// What it plays against.
    pub kind: GameKind,
    /// Its disturbance set.
    pub set: DisturbanceSet,
    /// `sup_x max_{d ∈ D(x)} |d|` ([`DisturbanceSet::bound`]; at most the prior `R`).
    pub bound: f64,
    /// The last solve's status (`None` before the first).
    pub status: Option<Status>,
    /// Samples of its last completed epoch.
    pub samples: usize,
    /// An observation left its set: it is never used again.
    pub falsified: bool,
    /// A coarse plan superseded by a refined copy: used until the copy converges.
    pub retired: bool,
    /// Insertion order (newer games are preferred at equal bound and time).
    pub order: usize,
}

impl GameRecord {
    /// Whether it has completed an epoch and is not falsified.
    pub fn usable(&self) -> bool {
        self.samples > 0 && !self.falsified
    }

    /// Whether it is solved at the full budget of `max_samples`.
    pub fn converged(&self, max_samples: usize) -> bool {
        matches!(self.status, Some(Status::Converged | Status::Unreachable)) && self.samples >= max_samples
    }

    /// Whether the observed disturbance `d` at `position` lies in the set, up to `tol`: `|d| ≤
    /// r + tol` for a ball; for learned sets, inside the box at `position` widened by `tol`
    /// and `|d| ≤ R + tol`.
    pub fn admits(&self, position: &[f64], d: &[f64], tol: f64) -> bool {
        match &self.set {
            DisturbanceSet::Ball { radius, .. } => norm(d) <= radius + tol,
            DisturbanceSet::Grid(g) => {
                let mut lo = vec![0.0; g.dim];
                let mut hi = vec![0.0; g.dim];
                g.bounds(position, &mut lo, &mut hi);
                let in_box = (0..g.dim).all(|i| d[i] >= lo[i] - tol && d[i] <= hi[i] + tol);
                in_box && g.ball.is_none_or(|b| norm(d) <= b.radius + tol)
            }
        }
    }
}

/// A decision of the bank, as it happened.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The switching rule moved from game `from` to game `to`.
    Switch {
        /// The game left.
        from: usize,
        /// The game now in use.
        to: usize,
    },
    /// An observation at `position` of norm `observed` left game `game`'s set.
    Falsified {
        /// The game falsified.
        game: usize,
        /// `|d|` observed.
        observed: f64,
        /// Where.
        position: Vec<f64>,
    },
    /// An observation exceeded the prior bound itself (the prior is wrong).
    PriorViolated {
        /// `|d|` observed.
        observed: f64,
        /// Where.
        position: Vec<f64>,
    },
    /// The game in use was falsified: the bank moved to game `to`, which certifies the state if
    /// `covered` (otherwise no usable game does and the prior game is used as the best effort).
    Fallback {
        /// The falsified game.
        from: usize,
        /// The game now in use.
        to: usize,
        /// Whether `to` certifies the state.
        covered: bool,
    },
}

/// The switching rule's order of a game at a state: bound, retired, time there, newer first.
type Key = (f64, bool, f64, std::cmp::Reverse<usize>);

/// The bank of games: their records, the game in use, and the rules that choose between them.
///
/// Game 0 is the prior. Decisions that need a game's time to goal at a state take the
/// planners, indexed as the games: `None` for a planner that is unavailable (being solved
/// elsewhere), which then counts as certifying nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Bank {
    games: Vec<GameRecord>,
    active: usize,
    max_samples: usize,
    tolerance: f64,
    prior_bound: f64,
}

/// The time to goal of `planner` at `x` (∞ when unsolved or unavailable).
fn time_of(planner: Option<&Planner>, x: &[f64], scratch: &mut QueryScratch) -> Result<f64> {
    match planner {
        Some(p) if p.params().is_some() => Ok(p.certified_input(x, scratch)?.value),
        _ => Ok(f64::INFINITY),
    }
}

/// The planner of game `i`, which must be available.
fn needed<'a>(planners: &[Option<&'a Planner>], i: usize) -> Result<&'a Planner> {
    planners[i].ok_or_else(|| Error::invalid("planners", format!("the planner of game {i} is unavailable (being solved)")))
}

impl Bank {
    /// A bank holding the prior game `|d| ≤ prior_bound` (the set `prior`), solved to
    /// `max_samples`, falsifying games by observations outside their sets by more than
    /// `tolerance`.
    ///
    /// # Errors
    /// A prior that is not a ball, a negative or non-finite tolerance, `max_samples` of 0.
    pub fn new(prior: DisturbanceSet, max_samples: usize, tolerance: f64) -> Result<Self> {
        let DisturbanceSet::Ball { radius, .. } = prior else {
            return Err(Error::invalid("prior", "must be a ball |d| ≤ R"));
        };
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(Error::invalid("violation_tolerance", format!("must be finite and ≥ 0, got {tolerance}")));
        }
        if max_samples == 0 {
            return Err(Error::invalid("max_samples", "must be positive"));
        }
        let record = GameRecord {
            kind: GameKind::Prior,
            bound: radius,
            set: prior,
            status: None,
            samples: 0,
            falsified: false,
            retired: false,
            order: 0,
        };
        Ok(Bank { games: vec![record], active: 0, max_samples, tolerance, prior_bound: radius })
    }

    /// The games, in insertion order (game 0 is the prior).
    pub fn games(&self) -> &[GameRecord] {
        &self.games
    }

    /// The game in use.
    pub fn active(&self) -> usize {
        self.active
    }

    /// The sample budget of every game.
    pub fn max_samples(&self) -> usize {
        self.max_samples
    }

    /// The prior bound `R`.
    pub fn prior_bound(&self) -> f64 {
        self.prior_bound
    }

    /// Adds a game of `kind` against `set`; returns its index.
    ///
    /// # Errors
    /// A set looser than the prior (a bound above `R`), a prior game whose set is not the
    /// prior's, learned sets not intersected with the prior ball.
    pub fn add(&mut self, kind: GameKind, set: DisturbanceSet) -> Result<usize> {
        let bound = set.bound();
        let r = self.prior_bound;
        match (&kind, &set) {
            (GameKind::Prior, s) if *s != self.games[0].set => {
                return Err(Error::invalid("set", "a prior game must play the prior's set"));
            }
            (GameKind::Ball, DisturbanceSet::Ball { .. }) | (GameKind::Prior, _) => {}
            (GameKind::Boxes, DisturbanceSet::Grid(g)) if g.ball.is_some_and(|b| b.radius <= r * (1.0 + 1e-12)) => {}
            _ => return Err(Error::invalid("set", format!("a {} game needs its own kind of set, inside the prior ball", kind.name()))),
        }
        if bound.is_nan() || bound > r * (1.0 + 1e-12) {
            return Err(Error::invalid("set", format!("bound {bound} is looser than the prior {r}")));
        }
        let order = self.games.len();
        self.games.push(GameRecord { kind, set, bound, status: None, samples: 0, falsified: false, retired: false, order });
        Ok(order)
    }

    /// What a saved bank keeps besides the games' sets, which their planners hold.
    pub fn state(&self) -> BankState {
        BankState {
            games: self
                .games
                .iter()
                .map(|g| SavedGame { kind: g.kind, status: g.status, samples: g.samples, falsified: g.falsified, retired: g.retired })
                .collect(),
            active: self.active,
            max_samples: self.max_samples,
            tolerance: self.tolerance,
        }
    }

    /// The bank of [`Bank::state`] again, with `sets[i]` the set of game `i` (its planner's).
    /// Every game is added as [`Bank::add`] would add it, so a state that a bank cannot reach
    /// (a set looser than the prior, a game of the wrong kind of set) is refused.
    ///
    /// # Errors
    /// Not one set per game, a first game that is not the prior, an active game out of range,
    /// falsified, or never solved (unless it is the prior), or the errors of [`Bank::new`] and
    /// [`Bank::add`].
    pub fn restore(state: &BankState, sets: Vec<DisturbanceSet>) -> Result<Bank> {
        if sets.len() != state.games.len() || sets.is_empty() {
            return Err(Error::dims("sets", format!("{} (one per game)", state.games.len()), format!("{}", sets.len())));
        }
        if state.games[0].kind != GameKind::Prior {
            return Err(Error::invalid("games", "the first game must be the prior"));
        }
        let mut sets = sets.into_iter();
        let mut bank = Bank::new(sets.next().expect("checked non-empty"), state.max_samples, state.tolerance)?;
        for (g, set) in state.games[1..].iter().zip(sets) {
            bank.add(g.kind, set)?;
        }
        for (record, g) in bank.games.iter_mut().zip(&state.games) {
            record.status = g.status;
            record.samples = g.samples;
            record.falsified = g.falsified;
            record.retired = g.retired;
        }
        let active = bank.games.get(state.active).ok_or_else(|| Error::invalid("active", format!("game {} out of range", state.active)))?;
        if state.active != 0 && !active.usable() {
            return Err(Error::invalid("active", format!("game {} is falsified or unsolved", state.active)));
        }
        bank.active = state.active;
        Ok(bank)
    }

    fn game(&self, i: usize) -> Result<&GameRecord> {
        self.games.get(i).ok_or_else(|| Error::invalid("game", format!("index {i} out of range (the bank has {})", self.games.len())))
    }

    /// Records a solve of game `i`: its status and the samples of its last completed epoch.
    ///
    /// # Errors
    /// An index out of range.
    pub fn solved(&mut self, i: usize, status: Status, samples: usize) -> Result<()> {
        self.game(i)?;
        self.games[i].status = Some(status);
        self.games[i].samples = samples;
        Ok(())
    }

    /// Retires game `i` (a coarse plan whose refined copy will take over).
    ///
    /// # Errors
    /// An index out of range.
    pub fn retire(&mut self, i: usize) -> Result<()> {
        self.game(i)?;
        self.games[i].retired = true;
        Ok(())
    }

    /// Order of the games at a state, tightest first: by bound; at equal bound (learned sets
    /// have the prior's bound beyond the data) a current game before a retired coarse plan,
    /// then the smaller time at the state, then the newer game.
    fn key(&self, i: usize, time: f64) -> Key {
        let g = &self.games[i];
        (g.bound, g.retired, time, std::cmp::Reverse(g.order))
    }

    fn less(a: Key, b: Key) -> bool {
        a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.total_cmp(&b.2)).then(a.3.cmp(&b.3)).is_lt()
    }

    fn check_planners(&self, planners: &[Option<&Planner>]) -> Result<()> {
        if planners.len() != self.games.len() {
            return Err(Error::dims("planners", format!("{} (one per game)", self.games.len()), format!("{}", planners.len())));
        }
        Ok(())
    }

    /// The game the switching rule chooses at `x`, without switching: the tightest converged,
    /// unfalsified game that certifies `x`, if it is tighter than the game in use.
    ///
    /// # Errors
    /// Not one planner per game; a state of the wrong length.
    pub fn choose(&self, planners: &[Option<&Planner>], x: &[f64]) -> Result<usize> {
        self.check_planners(planners)?;
        let mut scratch = QueryScratch::default();
        let mut best = self.active;
        let mut best_key = self.key(best, time_of(planners[best], x, &mut scratch)?);
        for (i, g) in self.games.iter().enumerate() {
            if i == self.active || !g.usable() || !g.converged(self.max_samples) {
                continue;
            }
            let t = time_of(planners[i], x, &mut scratch)?;
            if !t.is_finite() {
                continue;
            }
            let k = self.key(i, t);
            if Self::less(k, best_key) {
                best = i;
                best_key = k;
            }
        }
        Ok(best)
    }

    /// Applies the switching rule at `x` ([`Bank::choose`]); returns the switch if any.
    ///
    /// # Errors
    /// As [`Bank::choose`].
    pub fn select(&mut self, planners: &[Option<&Planner>], x: &[f64]) -> Result<Option<Event>> {
        let to = self.choose(planners, x)?;
        if to == self.active {
            return Ok(None);
        }
        let from = std::mem::replace(&mut self.active, to);
        Ok(Some(Event::Switch { from, to }))
    }

    /// Uses game `i` (a start certified only by a more conservative game than the rule's).
    ///
    /// # Errors
    /// An index out of range, or a game that is not usable.
    pub fn activate(&mut self, i: usize) -> Result<Option<Event>> {
        if !self.game(i)?.usable() {
            return Err(Error::invalid("game", format!("game {i} is not usable (unsolved or falsified)")));
        }
        if i == self.active {
            return Ok(None);
        }
        let from = std::mem::replace(&mut self.active, i);
        Ok(Some(Event::Switch { from, to: i }))
    }

    /// The prior game a run under [`Guarantee::Prior`] rests on at `x`: the usable prior game
    /// with the most samples that certifies `x` (a current one before a retired one), or
    /// `None` where none does.
    ///
    /// # Errors
    /// As [`Bank::choose`].
    pub fn prior_basis(&self, planners: &[Option<&Planner>], x: &[f64]) -> Result<Option<usize>> {
        self.check_planners(planners)?;
        let mut scratch = QueryScratch::default();
        let mut best: Option<usize> = None;
        for (i, g) in self.games.iter().enumerate() {
            if g.kind != GameKind::Prior || !g.usable() || !time_of(planners[i], x, &mut scratch)?.is_finite() {
                continue;
            }
            let better = match best {
                None => true,
                Some(b) => {
                    let h = &self.games[b];
                    (g.samples, !g.retired, g.order) > (h.samples, !h.retired, h.order)
                }
            };
            if better {
                best = Some(i);
            }
        }
        Ok(best)
    }

    /// The usable games that certify `x` under `guarantee` (with [`Guarantee::Prior`] the prior
    /// games only), with their times there.
    ///
    /// # Errors
    /// As [`Bank::choose`].
    pub fn certifying(&self, planners: &[Option<&Planner>], x: &[f64], guarantee: Guarantee) -> Result<Vec<(usize, f64)>> {
        self.check_planners(planners)?;
        let mut scratch = QueryScratch::default();
        let mut out = Vec::new();
        for (i, g) in self.games.iter().enumerate() {
            if !g.usable() || (guarantee == Guarantee::Prior && g.kind != GameKind::Prior) {
                continue;
            }
            let t = time_of(planners[i], x, &mut scratch)?;
            if t.is_finite() {
                out.push((i, t));
            }
        }
        Ok(out)
    }

    /// The time the bank guarantees from `x` under `guarantee`, as a run from `x` would claim
    /// it ([`Pilot::start`]): with [`Guarantee::Prior`], the time of the prior game the rule
    /// would use at `x` if it certifies `x`, else of the prior basis; with [`Guarantee::Confidence`], the time of the game the switching
    /// rule would use at `x` (or, where it certifies none, of the most conservative usable
    /// game that does); ∞ where none certifies `x`.
    ///
    /// # Errors
    /// As [`Bank::choose`].
    pub fn guaranteed_time(&self, planners: &[Option<&Planner>], x: &[f64], guarantee: Guarantee) -> Result<f64> {
        let mut scratch = QueryScratch::default();
        match guarantee {
            Guarantee::Prior => {
                // As a run from x would: the prior game in use there if it certifies x, else
                // the prior basis.
                let i = self.choose(planners, x)?;
                if self.games[i].kind == GameKind::Prior {
                    let t = time_of(planners[i], x, &mut scratch)?;
                    if t.is_finite() {
                        return Ok(t);
                    }
                }
                match self.prior_basis(planners, x)? {
                    Some(b) => time_of(planners[b], x, &mut scratch),
                    None => Ok(f64::INFINITY),
                }
            }
            Guarantee::Confidence => {
                let i = self.choose(planners, x)?;
                let t = if self.games[i].usable() { time_of(planners[i], x, &mut scratch)? } else { f64::INFINITY };
                if t.is_finite() {
                    return Ok(t);
                }
                Ok(self.most_conservative_certifying(planners, x)?.map_or(f64::INFINITY, |(_, t)| t))
            }
        }
    }

    /// The most conservative usable game certifying `x` (largest bound, a prior game first).
    fn most_conservative_certifying(&self, planners: &[Option<&Planner>], x: &[f64]) -> Result<Option<(usize, f64)>> {
        let all = self.certifying(planners, x, Guarantee::Confidence)?;
        Ok(all.into_iter().max_by(|a, b| {
            let (ga, gb) = (&self.games[a.0], &self.games[b.0]);
            ga.bound
                .total_cmp(&gb.bound)
                .then((ga.kind == GameKind::Prior).cmp(&(gb.kind == GameKind::Prior)))
                .then(gb.order.cmp(&ga.order))
        }))
    }

    /// Checks an observed disturbance `d` at `position` (the robot at state `x`) against every
    /// learned game: each whose set it leaves by more than the tolerance is falsified; if the
    /// game in use is, the bank falls back ([`Bank::fall_back`]). Returns the events.
    ///
    /// # Errors
    /// Lengths that do not match the games; as [`Bank::choose`].
    pub fn observe(&mut self, planners: &[Option<&Planner>], x: &[f64], position: &[f64], d: &[f64]) -> Result<Vec<Event>> {
        self.check_planners(planners)?;
        let problem = planners.iter().flatten().next().ok_or_else(|| Error::invalid("planners", "every planner is unavailable"))?.problem();
        crate::error::ensure_len("position", position, problem.position_dim())?;
        crate::error::ensure_len("disturbance", d, problem.dynamics.disturbance_dim())?;
        crate::error::ensure_finite("disturbance", d)?;
        let mut events = Vec::new();
        let observed = norm(d);
        for i in 0..self.games.len() {
            let g = &self.games[i];
            if g.kind != GameKind::Prior && !g.falsified && !g.admits(position, d, self.tolerance) {
                self.games[i].falsified = true;
                events.push(Event::Falsified { game: i, observed, position: position.to_vec() });
            }
        }
        if observed > self.prior_bound + self.tolerance {
            events.push(Event::PriorViolated { observed, position: position.to_vec() });
        }
        if self.games[self.active].falsified {
            events.push(self.fall_back(planners, x)?);
        }
        Ok(events)
    }

    /// Leaves the game in use for the tightest usable game that certifies `x`, a converged one
    /// or a prior game (by [`Bank::choose`]'s order); where none certifies `x`, the prior game
    /// with the most samples, marked as not covering.
    ///
    /// # Errors
    /// As [`Bank::choose`].
    pub fn fall_back(&mut self, planners: &[Option<&Planner>], x: &[f64]) -> Result<Event> {
        self.check_planners(planners)?;
        let mut scratch = QueryScratch::default();
        let mut best: Option<(usize, Key)> = None;
        for (i, g) in self.games.iter().enumerate() {
            if !g.usable() || !(g.kind == GameKind::Prior || g.converged(self.max_samples)) {
                continue;
            }
            let t = time_of(planners[i], x, &mut scratch)?;
            if !t.is_finite() {
                continue;
            }
            let k = self.key(i, t);
            if best.is_none_or(|(_, b)| Self::less(k, b)) {
                best = Some((i, k));
            }
        }
        let from = self.active;
        let (to, covered) = match best {
            Some((i, _)) => (i, true),
            None => {
                let prior = (0..self.games.len())
                    .filter(|&i| self.games[i].kind == GameKind::Prior)
                    .max_by_key(|&i| (self.games[i].samples, !self.games[i].retired, self.games[i].order))
                    .unwrap_or(0);
                (prior, false)
            }
        };
        self.active = to;
        Ok(Event::Fallback { from, to, covered })
    }
}

/// One closed-loop run of the bank: at every control period the switching rule, the game in
/// use's feedback with the [`HoldRule`], and under [`Guarantee::Prior`] the [`SafetyFilter`]
/// over the run's prior basis (the prior game in use at the start if it certifies the start,
/// else [`Bank::prior_basis`]) whenever the game in use is another game.
#[derive(Debug, Clone)]
pub struct Pilot {
    guarantee: Guarantee,
    hold: HoldRule,
    filter: Option<(usize, SafetyFilter)>,
    guaranteed_time: f64,
    interventions: usize,
    events: Vec<Event>,
}

impl Pilot {
    /// Starts a run from `start` under `guarantee`, proposals held for `control_period_secs`
    /// (default half the step of the game that certifies the start): applies the switching
    /// rule at the start and, where the game it chooses does not certify the start, uses the
    /// most conservative game that does (under [`Guarantee::Prior`], the prior basis).
    ///
    /// # Errors
    /// [`Error::UncertifiedStart`] if no usable game certifies `start` under `guarantee`; not
    /// one planner per game; a bad start or period.
    pub fn start(
        bank: &mut Bank,
        planners: &[Option<&Planner>],
        start: &[f64],
        guarantee: Guarantee,
        control_period_secs: Option<f64>,
    ) -> Result<Self> {
        let mut events: Vec<Event> = bank.select(planners, start)?.into_iter().collect();
        let mut scratch = QueryScratch::default();
        let (filter, guaranteed_time) = match guarantee {
            Guarantee::Prior => {
                // The prior game in use if it certifies the start, else the best prior that does.
                let active = bank.active();
                let basis = if bank.games()[active].kind == GameKind::Prior && time_of(planners[active], start, &mut scratch)?.is_finite() {
                    active
                } else {
                    let basis =
                        bank.prior_basis(planners, start)?.ok_or_else(|| Error::UncertifiedStart { state: start.to_vec(), index: None })?;
                    if bank.games()[active].kind == GameKind::Prior {
                        events.extend(bank.activate(basis)?);
                    }
                    basis
                };
                let prior = needed(planners, basis)?;
                let mut filter = SafetyFilter::new(prior, control_period_secs)?;
                let t = filter.reset(prior, Some(start))?;
                (Some((basis, filter)), t)
            }
            Guarantee::Confidence => {
                let active = bank.active();
                let mut t = time_of(planners[active], start, &mut scratch)?;
                if !t.is_finite() {
                    let (i, ti) = bank
                        .most_conservative_certifying(planners, start)?
                        .ok_or_else(|| Error::UncertifiedStart { state: start.to_vec(), index: None })?;
                    events.extend(bank.activate(i)?);
                    t = ti;
                }
                (None, t)
            }
        };
        Ok(Pilot { guarantee, hold: HoldRule::default(), filter, guaranteed_time, interventions: 0, events })
    }

    /// The guarantee flown under.
    pub fn guarantee(&self) -> Guarantee {
        self.guarantee
    }

    /// The time guaranteed at the start, seconds.
    pub fn guaranteed_time(&self) -> f64 {
        self.guaranteed_time
    }

    /// The prior game the filter rests on (with [`Guarantee::Prior`]).
    pub fn basis(&self) -> Option<usize> {
        self.filter.as_ref().map(|(b, _)| *b)
    }

    /// Control periods at which the filter replaced the game in use's input.
    pub fn interventions(&self) -> usize {
        self.interventions
    }

    /// Takes the events since the last call.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// Records events of the bank that happened during the run (observations).
    pub fn record(&mut self, events: impl IntoIterator<Item = Event>) {
        self.events.extend(events);
    }

    /// The input at time `t` and state `x`, and whether the filter replaced the game's input.
    ///
    /// # Errors
    /// Not one planner per game; a state of the wrong length; an unsolved game in use.
    pub fn control(&mut self, bank: &mut Bank, planners: &[Option<&Planner>], t: f64, x: &[f64]) -> Result<(Vec<f64>, bool)> {
        self.events.extend(bank.select(planners, x)?);
        let active = bank.active();
        let planner = needed(planners, active)?;
        let c = planner.certified_input(x, &mut QueryScratch::default())?;
        let u = self.hold.apply_in_game(active, t, c.value, c.input, c.step);
        match &mut self.filter {
            Some((basis, filter)) if active != *basis => {
                let (applied, intervened) = filter.filter(needed(planners, *basis)?, Some(t), x, &u)?;
                if intervened {
                    // The state leaves the held input's path.
                    self.hold.reset();
                    self.interventions += 1;
                }
                Ok((applied, intervened))
            }
            _ => Ok((u, false)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::planner::PlannerSettings;
    use crate::sets::{GridBoxField, Region};
    use crate::world::World;

    fn ball(r: f64) -> DisturbanceSet {
        DisturbanceSet::Ball { radius: r, directions: 8 }
    }

    fn solved(r: f64, samples: usize) -> Planner {
        let world =
            World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.0).unwrap();
        let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
        let mut p =
            Planner::new(world, Dynamics::single_integrator(2, 1.0).unwrap(), goal, ball(r), PlannerSettings::default(), 0).unwrap();
        p.solve(samples, None, &|| false).unwrap();
        p
    }

    #[test]
    fn admissibility_of_balls_and_learned_sets() {
        let g = GameRecord {
            kind: GameKind::Ball,
            set: ball(0.2),
            bound: 0.2,
            status: None,
            samples: 1,
            falsified: false,
            retired: false,
            order: 1,
        };
        assert!(g.admits(&[0.0, 0.0], &[0.2, 0.0], 0.0));
        assert!(!g.admits(&[0.0, 0.0], &[0.2, 0.05], 0.0));
        assert!(g.admits(&[0.0, 0.0], &[0.2, 0.05], 0.01));
        let field = GridBoxField::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![2, 2], [0.1, -0.1].repeat(4), [0.4, 0.1].repeat(4), 2)
            .unwrap()
            .with_ball(0.3, 8)
            .unwrap();
        let g = GameRecord { kind: GameKind::Boxes, set: DisturbanceSet::Grid(field), ..g };
        assert!(g.admits(&[0.5, 0.5], &[0.2, 0.0], 0.0));
        assert!(!g.admits(&[0.5, 0.5], &[0.0, 0.0], 0.0), "outside the box");
        assert!(!g.admits(&[0.5, 0.5], &[0.35, 0.0], 0.0), "inside the box, outside the prior ball");
    }

    #[test]
    fn a_restored_bank_equals_the_saved_one_and_unreachable_states_are_refused() {
        let mut bank = Bank::new(ball(0.3), 2000, 0.01).unwrap();
        bank.solved(0, Status::Converged, 2000).unwrap();
        let i = bank.add(GameKind::Ball, ball(0.1)).unwrap();
        bank.solved(i, Status::Converged, 2000).unwrap();
        let j = bank.add(GameKind::Ball, ball(0.05)).unwrap();
        bank.solved(j, Status::TimeLimit, 500).unwrap();
        bank.games[j].falsified = true;
        bank.retire(0).unwrap();
        bank.active = i;
        let sets = || bank.games.iter().map(|g| g.set.clone()).collect::<Vec<_>>();
        let state: BankState = postcard::from_bytes(&postcard::to_allocvec(&bank.state()).unwrap()).unwrap();
        assert_eq!(Bank::restore(&state, sets()).unwrap(), bank);
        // A set looser than the prior, a missing set, a falsified or unknown active game.
        let mut loose = sets();
        loose[1] = ball(0.4);
        assert!(Bank::restore(&state, loose).is_err());
        assert!(Bank::restore(&state, sets()[..2].to_vec()).is_err());
        for active in [j, 7] {
            let mut bad = state.clone();
            bad.active = active;
            assert!(Bank::restore(&bad, sets()).is_err(), "active {active}");
        }
    }

    #[test]
    fn learned_sets_looser_than_the_prior_are_refused() {
        let mut bank = Bank::new(ball(0.3), 2000, 0.01).unwrap();
        assert!(bank.add(GameKind::Ball, ball(0.35)).is_err());
        assert!(bank.add(GameKind::Prior, ball(0.2)).is_err());
        let unclipped = GridBoxField::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![2, 2], vec![-0.1; 8], vec![0.1; 8], 2).unwrap();
        assert!(bank.add(GameKind::Boxes, DisturbanceSet::Grid(unclipped)).is_err());
        assert_eq!(bank.add(GameKind::Ball, ball(0.1)).unwrap(), 1);
    }

    #[test]
    fn switches_only_to_converged_covering_games_and_falls_back_only_to_covering_ones() {
        let prior = solved(0.3, 2000);
        let tight = prior.derive(ball(0.1)).unwrap();
        let mut tight = tight;
        let report = tight.solve(2000, None, &|| false).unwrap();
        let mut bank = Bank::new(ball(0.3), 2000, 0.01).unwrap();
        bank.solved(0, Status::Converged, 2000).unwrap();
        let i = bank.add(GameKind::Ball, ball(0.1)).unwrap();
        let planners = [Some(&prior), Some(&tight)];
        let x = [0.1, 0.1];
        // Not yet recorded as solved: never switched to.
        assert_eq!(bank.select(&planners, &x).unwrap(), None);
        bank.solved(i, report.status, report.samples).unwrap();
        assert_eq!(bank.select(&planners, &x).unwrap(), Some(Event::Switch { from: 0, to: 1 }));
        // An observation inside the prior but outside the tight ball falsifies it.
        let events = bank.observe(&planners, &x, &x[..2], &[0.2, 0.0]).unwrap();
        assert!(matches!(events[0], Event::Falsified { game: 1, .. }));
        assert_eq!(events[1], Event::Fallback { from: 1, to: 0, covered: true });
        assert!(bank.games()[1].falsified && bank.active() == 0);
        // A state outside the prior's capture basin: the fallback says it is not covered.
        let outside = [0.59, 0.05]; // under the wall's right foot... in the wall: not free
        assert!(!prior.time_to_goal(&outside).unwrap()[0].is_finite());
        bank.games[1].falsified = false;
        bank.active = 1;
        assert_eq!(bank.fall_back(&planners, &outside).unwrap(), Event::Fallback { from: 1, to: 0, covered: false });
    }
}
