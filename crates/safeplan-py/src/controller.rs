//! `SafetyFilter`, `GameSet` and `Bank`: the learning loop's decisions of the core
//! (`safeplan_core::controller`), for the Python controller, which keeps the threads and the
//! data. The planners stay Python objects (they are solved from Python); the bank borrows them
//! for each decision.

use std::sync::Arc;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use safeplan_core::controller::{Bank, BankState, Event, GameKind, Guarantee, Pilot, SafetyFilter};
use safeplan_core::integrity::{open_value, seal_value};
use safeplan_core::planner::{Planner, Status};
use safeplan_core::sets::{norm, DisturbanceSet};

use crate::convert::{py_float_sig, states, to_matrix, vector};
use crate::errors::{IntoPy, InvalidParameterError};
use crate::planner::PyPlanner;

/// The core planner of a Python planner as of its last completed epoch (read while a solve
/// runs on another thread, never waited for).
fn borrow(_py: Python<'_>, planner: &Py<PyPlanner>) -> PyResult<Arc<Planner>> {
    Ok(planner.get().view())
}

fn core(planner: &Arc<Planner>) -> &Planner {
    planner
}

/// The least-restrictive safety filter over a prior game (Fisac et al. 2018).
///
/// A proposed input (a learned game's, a learning agent's) is applied only where, for every
/// extreme point of the prior's disturbance polytope (and, for a planar ball, the midpoints
/// of its sides), the motion under the input held for one control period stays free and
/// inside the state box over its whole swept hull, and ends in the goal or at a state the
/// prior certifies (a finite :meth:`Planner.time_to_goal`). Otherwise the prior's own
/// feedback is applied, with the held-input rule of :meth:`Planner.rollout`
/// (:class:`HoldRule`). So the state stays where the prior's certificate holds at every
/// control period, as far as the prior's own feedback does: safety rests on the prior's
/// bound ``|d| ≤ R`` alone, whatever the proposals.
///
/// After :meth:`reset` with a start, a proposal is also refused unless every end state's
/// prior time to goal fits in what is left of the prior's guaranteed time at the start
/// (``t + period + T(x') ≤ T(start)``): the run's guaranteed time is then the prior's.
///
/// Parameters
/// ----------
/// planner : Planner
///     The prior game (solved); the filter reads its last completed solution at each call.
/// control_period_secs : float, optional
///     How long each filtered input is held (default half the planner's step).
///
/// Raises
/// ------
/// NotFittedError
///     The planner has no solution yet.
/// InvalidParameterError
///     A period that is not finite and positive.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> world = sp.World(lower=[0, 0], upper=[1, 1],
/// ...                  obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
/// >>> prior = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0),
/// ...                    sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=0.3)
/// >>> _ = prior.solve(max_samples=2000)
/// >>> f = sp.SafetyFilter(prior)
/// >>> u, intervened = f.filter([0.37, 0.3], [1.0, 0.0])   # into the wall: replaced
/// >>> bool(intervened)
/// True
#[pyclass(module = "safeplan._core", name = "SafetyFilter")]
pub struct PySafetyFilter {
    planner: Py<PyPlanner>,
    filter: SafetyFilter,
}

#[pymethods]
impl PySafetyFilter {
    #[new]
    #[pyo3(signature = (planner, *, control_period_secs = None))]
    fn new(
        py: Python<'_>,
        planner: Py<PyPlanner>,
        #[pyo3(from_py_with = crate::convert::optional_real)] control_period_secs: Option<f64>,
    ) -> PyResult<Self> {
        let filter = {
            let p = borrow(py, &planner)?;
            SafetyFilter::new(core(&p), control_period_secs).py()?
        };
        Ok(PySafetyFilter { planner, filter })
    }

    /// The input to apply, and whether the filter replaced the proposal.
    ///
    /// Parameters
    /// ----------
    /// state : array_like, shape (state_dim,)
    /// proposed_input : array_like, shape (control_dim,)
    ///     Clipped to the control set first (as an actuator saturates).
    /// t : float, optional
    ///     The time, seconds (default: the last call's plus the period; 0 at the first).
    ///     Times must not decrease.
    ///
    /// Returns
    /// -------
    /// input : numpy.ndarray of float64, shape (control_dim,)
    ///     The (clipped) proposal where it is admissible, else the prior's held feedback.
    /// intervened : bool
    ///     Whether ``input`` differs from the clipped proposal.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Wrong lengths.
    /// InvalidParameterError
    ///     Non-finite values, or ``t`` before the last call's.
    #[pyo3(signature = (state, proposed_input, t = None))]
    fn filter<'py>(
        &mut self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        proposed_input: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::optional_real)] t: Option<f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, bool)> {
        let x = vector(state, "state", None)?;
        let u = vector(proposed_input, "proposed_input", None)?;
        let p = borrow(py, &self.planner)?;
        let (applied, intervened) = self.filter.filter(core(&p), t, &x, &u).py()?;
        Ok((PyArray1::from_vec(py, applied), intervened))
    }

    /// Whether ``input`` would be applied at ``state`` and time ``t`` (no change to the filter).
    ///
    /// Parameters
    /// ----------
    /// state : array_like, shape (state_dim,)
    /// input : array_like, shape (control_dim,)
    /// t : float, default 0.0
    ///     The time, for the budget set by :meth:`reset`.
    ///
    /// Returns
    /// -------
    /// bool
    ///
    /// Raises
    /// ------
    /// DimensionError, InvalidParameterError
    ///     As :meth:`filter`.
    #[pyo3(signature = (state, input, t = 0.0))]
    fn admissible(
        &self,
        py: Python<'_>,
        state: &Bound<'_, PyAny>,
        input: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::real)] t: f64,
    ) -> PyResult<bool> {
        let x = vector(state, "state", None)?;
        let u = vector(input, "input", None)?;
        let p = borrow(py, &self.planner)?;
        self.filter.admissible(core(&p), t, &x, &u).py()
    }

    /// Starts a run: forgets the held input, the time and the counters; with a ``start``,
    /// sets the time budget to the prior's guaranteed time there.
    ///
    /// Parameters
    /// ----------
    /// start : array_like, shape (state_dim,), optional
    ///
    /// Returns
    /// -------
    /// float
    ///     The budget: the prior's time to goal at ``start`` (``inf`` without a start, or
    ///     where the prior certifies none: then only safety is filtered for).
    ///
    /// Raises
    /// ------
    /// DimensionError, InvalidParameterError
    ///     A start of the wrong length or not finite.
    #[pyo3(signature = (start = None))]
    fn reset(&mut self, py: Python<'_>, start: Option<&Bound<'_, PyAny>>) -> PyResult<f64> {
        let x = start.map(|s| vector(s, "start", None)).transpose()?;
        let p = borrow(py, &self.planner)?;
        self.filter.reset(core(&p), x.as_deref()).py()
    }

    /// The prior game.
    #[getter]
    fn planner(&self, py: Python<'_>) -> Py<PyPlanner> {
        self.planner.clone_ref(py)
    }

    /// How long each filtered input is held, seconds.
    #[getter]
    fn control_period_secs(&self) -> f64 {
        self.filter.period()
    }

    /// The time budget set by :meth:`reset` (``inf`` without one), seconds.
    #[getter]
    fn guaranteed_time(&self) -> f64 {
        self.filter.guaranteed_time()
    }

    /// Calls of :meth:`filter` since the last :meth:`reset`.
    #[getter]
    fn calls(&self) -> usize {
        self.filter.calls()
    }

    /// Calls since the last :meth:`reset` at which the proposal was replaced.
    #[getter]
    fn interventions(&self) -> usize {
        self.filter.interventions()
    }

    fn __repr__(&self) -> String {
        format!(
            "SafetyFilter(control_period_secs={}, calls={}, interventions={})",
            py_float_sig(self.filter.period(), 4),
            self.filter.calls(),
            self.filter.interventions()
        )
    }
}

/// The disturbance set of a game, queryable (read-only).
///
/// A ball ``|d| ≤ r`` (the prior's, or the paper's learned ball) or learned sets (a box per
/// position intersected with the prior ball, :class:`DisturbanceBoxes`).
#[pyclass(module = "safeplan._core", name = "GameSet", frozen)]
pub struct PyGameSet {
    set: DisturbanceSet,
    position_dim: usize,
    dim: usize,
}

impl PyGameSet {
    fn rows(&self, positions: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, usize, bool)> {
        states(positions, "positions", self.position_dim)
    }
}

#[pymethods]
impl PyGameSet {
    /// ``"ball"`` or ``"boxes"``.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.set {
            DisturbanceSet::Ball { .. } => "ball",
            DisturbanceSet::Grid(_) => "boxes",
        }
    }

    /// ``sup_x max_{d ∈ D(x)} |d|``: a ball's radius; for learned sets at most the
    /// prior ``R``.
    #[getter]
    fn bound(&self) -> f64 {
        self.set.bound()
    }

    /// Dimension ``p`` of the disturbance.
    #[getter]
    fn dim(&self) -> usize {
        self.dim
    }

    /// The smallest box holding the set at each position.
    ///
    /// Parameters
    /// ----------
    /// positions : array_like, shape (m, position_dim) or (position_dim,)
    ///
    /// Returns
    /// -------
    /// lo, hi : numpy.ndarray of float64, shape (m, p) or (p,)
    ///     ``[-r, r]`` per component for a ball; the learned box clipped to ``[-R, R]`` for
    ///     learned sets (the set itself is that box intersected with the ball ``|d| ≤ R``).
    ///
    /// Raises
    /// ------
    /// DimensionError, InvalidParameterError
    ///     Positions of the wrong shape or not finite.
    fn bounds<'py>(&self, py: Python<'py>, positions: &Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (data, _, single) = self.rows(positions)?;
        let p = self.dim;
        let (mut lo, mut hi) = (Vec::new(), Vec::new());
        let (mut l, mut h) = (vec![0.0; p], vec![0.0; p]);
        for x in data.chunks_exact(self.position_dim) {
            match &self.set {
                DisturbanceSet::Ball { radius, .. } => {
                    l.iter_mut().for_each(|v| *v = -radius);
                    h.iter_mut().for_each(|v| *v = *radius);
                }
                DisturbanceSet::Grid(g) => {
                    g.bounds(x, &mut l, &mut h);
                    if let Some(b) = g.ball {
                        l.iter_mut().for_each(|v| *v = v.clamp(-b.radius, b.radius));
                        h.iter_mut().for_each(|v| *v = v.clamp(-b.radius, b.radius));
                    }
                }
            }
            lo.extend_from_slice(&l);
            hi.extend_from_slice(&h);
        }
        if single {
            return Ok((PyArray1::from_vec(py, lo).into_any(), PyArray1::from_vec(py, hi).into_any()));
        }
        Ok((to_matrix(py, lo, p)?.into_any(), to_matrix(py, hi, p)?.into_any()))
    }

    /// Whether each disturbance lies in the set at its position (relative slack 1e-9).
    ///
    /// Parameters
    /// ----------
    /// positions : array_like, shape (m, position_dim) or (position_dim,)
    /// d : array_like, shape (m, p) or (p,)
    ///     One disturbance per position, or one for all.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of bool, shape (m,), or bool for one position
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Shapes that do not match.
    /// InvalidParameterError
    ///     Values that are not finite.
    fn contains<'py>(&self, py: Python<'py>, positions: &Bound<'py, PyAny>, d: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (data, m, single) = self.rows(positions)?;
        let (dd, k, _) = states(d, "d", self.dim)?;
        if k != m && k != 1 {
            return Err(crate::errors::DimensionError::new_err(format!("d must have 1 or {m} rows of {} values, got {k}", self.dim)));
        }
        let out: Vec<bool> = data
            .chunks_exact(self.position_dim)
            .enumerate()
            .map(|(i, x)| {
                let v = if k == 1 { &dd[..self.dim] } else { &dd[i * self.dim..(i + 1) * self.dim] };
                match &self.set {
                    DisturbanceSet::Ball { radius, .. } => norm(v) <= radius * (1.0 + 1e-9) + 1e-12,
                    DisturbanceSet::Grid(g) => g.contains(x, v),
                }
            })
            .collect();
        if single {
            return Ok(pyo3::types::PyBool::new(py, out[0]).to_owned().into_any());
        }
        Ok(PyArray1::from_vec(py, out).into_any())
    }

    fn __repr__(&self) -> String {
        format!("GameSet(kind='{}', bound={}, dim={})", self.kind(), py_float_sig(self.set.bound(), 4), self.dim)
    }
}

/// The bank of games of :class:`~safeplan.AnytimeController`, with the core's decisions:
/// admissibility of observations, falsification, the switching rule, the fallback, the
/// guarantees and the filtered closed loop. Used by the controller; not needed otherwise.
///
/// Parameters
/// ----------
/// prior : Planner
///     The prior game (a ball ``|d| ≤ R``), game 0.
/// max_samples : int
///     The sample budget at which a game has converged.
/// violation_tolerance : float
///     Slack on observations before a game counts as falsified.
///
/// Raises
/// ------
/// InvalidParameterError
///     A prior that is not a ball, a negative tolerance, ``max_samples`` of 0.
#[pyclass(module = "safeplan._core", name = "Bank")]
pub struct PyBank {
    bank: Bank,
    planners: Vec<Py<PyPlanner>>,
    pilot: Option<Pilot>,
    state_dim: usize,
    position_dim: usize,
    disturbance_dim: usize,
}

impl PyBank {
    // A planner being solved on another thread is read as of its last completed epoch (the
    // anytime contract): what it certified then, it still certifies.
    fn with<'py, T>(&self, _py: Python<'py>, f: impl FnOnce(&Bank, &[Option<&Planner>]) -> safeplan_core::Result<T>) -> PyResult<T> {
        let refs: Vec<Arc<Planner>> = self.planners.iter().map(|p| p.get().view()).collect();
        let planners: Vec<Option<&Planner>> = refs.iter().map(|r| Some(core(r))).collect();
        f(&self.bank, &planners).py()
    }

    fn with_mut<'py, T>(
        &mut self,
        _py: Python<'py>,
        f: impl FnOnce(&mut Bank, &mut Option<Pilot>, &[Option<&Planner>]) -> safeplan_core::Result<T>,
    ) -> PyResult<T> {
        let refs: Vec<Arc<Planner>> = self.planners.iter().map(|p| p.get().view()).collect();
        let planners: Vec<Option<&Planner>> = refs.iter().map(|r| Some(core(r))).collect();
        f(&mut self.bank, &mut self.pilot, &planners).py()
    }

    fn state(&self, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(obj, "state", Some(self.state_dim))
    }

    fn event<'py>(&self, py: Python<'py>, e: &Event) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let games = self.bank.games();
        match e {
            Event::Switch { from, to } => {
                d.set_item("event", "switch")?;
                d.set_item("from", games[*from].bound)?;
                d.set_item("to", games[*to].bound)?;
                d.set_item("from_game", from)?;
                d.set_item("to_game", to)?;
                d.set_item("samples", games[*to].samples)?;
            }
            Event::Falsified { game, observed, position } => {
                d.set_item("event", "falsified")?;
                d.set_item("game", game)?;
                d.set_item("bound", games[*game].bound)?;
                d.set_item("observed", observed)?;
                d.set_item("position", position.clone())?;
            }
            Event::PriorViolated { observed, position } => {
                d.set_item("event", "prior_violated")?;
                d.set_item("observed", observed)?;
                d.set_item("position", position.clone())?;
            }
            Event::Fallback { from, to, covered } => {
                d.set_item("event", "fallback")?;
                d.set_item("from", games[*from].bound)?;
                d.set_item("to", games[*to].bound)?;
                d.set_item("from_game", from)?;
                d.set_item("to_game", to)?;
                d.set_item("covered", covered)?;
            }
        }
        Ok(d)
    }

    fn events<'py>(&self, py: Python<'py>, events: &[Event]) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for e in events {
            out.append(self.event(py, e)?)?;
        }
        Ok(out)
    }

    fn index(&self, i: usize) -> PyResult<usize> {
        if i >= self.planners.len() {
            return Err(crate::errors::InvalidParameterError::new_err(format!(
                "game {i} out of range (the bank has {})",
                self.planners.len()
            )));
        }
        Ok(i)
    }
}

fn status_of(name: &str) -> PyResult<Status> {
    match name {
        "converged" => Ok(Status::Converged),
        "time_limit" => Ok(Status::TimeLimit),
        "unreachable" => Ok(Status::Unreachable),
        _ => Err(crate::errors::InvalidParameterError::new_err(format!(
            "status must be 'converged', 'time_limit' or 'unreachable', got {name:?}"
        ))),
    }
}

fn guarantee_of(name: &str) -> PyResult<Guarantee> {
    Guarantee::parse(name).py()
}

#[pymethods]
impl PyBank {
    #[new]
    #[pyo3(signature = (prior, *, max_samples, violation_tolerance))]
    fn new(
        py: Python<'_>,
        prior: Py<PyPlanner>,
        max_samples: usize,
        #[pyo3(from_py_with = crate::convert::real)] violation_tolerance: f64,
    ) -> PyResult<Self> {
        let (set, state_dim, position_dim, disturbance_dim) = {
            let p = borrow(py, &prior)?;
            let problem = p.problem();
            (problem.disturbance.clone(), problem.state_dim(), problem.position_dim(), problem.dynamics.disturbance_dim())
        };
        let bank = Bank::new(set, max_samples, violation_tolerance).py()?;
        Ok(PyBank { bank, planners: vec![prior], pilot: None, state_dim, position_dim, disturbance_dim })
    }

    /// Adds a game; returns its index.
    ///
    /// Parameters
    /// ----------
    /// kind : {"prior", "ball", "boxes"}
    /// planner : Planner
    ///     Its planner (derived from a game of the bank); the game's set is the planner's.
    ///
    /// Returns
    /// -------
    /// int
    ///
    /// Raises
    /// ------
    /// InvalidParameterError
    ///     An unknown kind, a set of another kind, or looser than the prior.
    fn add(&mut self, py: Python<'_>, kind: &str, planner: Py<PyPlanner>) -> PyResult<usize> {
        let kind = GameKind::parse(kind).py()?;
        let set = borrow(py, &planner)?.problem().disturbance.clone();
        let i = self.bank.add(kind, set).py()?;
        self.planners.push(planner);
        Ok(i)
    }

    /// Records a solve of game ``i``: its status and completed samples.
    ///
    /// Raises
    /// ------
    /// InvalidParameterError
    ///     An index out of range or an unknown status.
    fn solved(&mut self, i: usize, status: &str, samples: usize) -> PyResult<()> {
        self.bank.solved(i, status_of(status)?, samples).py()
    }

    /// Retires game ``i`` (a coarse plan superseded by a refined copy).
    ///
    /// Raises
    /// ------
    /// InvalidParameterError
    ///     An index out of range.
    fn retire(&mut self, i: usize) -> PyResult<()> {
        self.bank.retire(i).py()
    }

    /// Game ``i``'s planner.
    ///
    /// Raises
    /// ------
    /// InvalidParameterError
    ///     An index out of range.
    fn planner(&self, py: Python<'_>, i: usize) -> PyResult<Py<PyPlanner>> {
        Ok(self.planners[self.index(i)?].clone_ref(py))
    }

    /// Game ``i``'s disturbance set.
    ///
    /// Raises
    /// ------
    /// InvalidParameterError
    ///     An index out of range.
    fn game_set(&self, i: usize) -> PyResult<PyGameSet> {
        let i = self.index(i)?;
        Ok(PyGameSet { set: self.bank.games()[i].set.clone(), position_dim: self.position_dim, dim: self.disturbance_dim })
    }

    /// The games in insertion order, as dicts: ``kind``, ``bound``, ``samples``, ``status``
    /// (``"pending"`` before the first solve), ``converged``, ``falsified``, ``retired``,
    /// ``active``.
    #[getter]
    fn games<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for (i, g) in self.bank.games().iter().enumerate() {
            let d = PyDict::new(py);
            d.set_item("bound", g.bound)?;
            d.set_item("kind", g.kind.name())?;
            d.set_item("samples", g.samples)?;
            d.set_item("status", g.status.map_or("pending", |s| s.name()))?;
            d.set_item("converged", g.converged(self.bank.max_samples()))?;
            d.set_item("falsified", g.falsified)?;
            d.set_item("retired", g.retired)?;
            d.set_item("active", i == self.bank.active())?;
            out.append(d)?;
        }
        Ok(out)
    }

    /// The index of the game in use.
    #[getter]
    fn active(&self) -> usize {
        self.bank.active()
    }

    /// Applies the switching rule at ``state``; returns its events (a switch, or none).
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     A state of the wrong length.
    fn select<'py>(&mut self, py: Python<'py>, state: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyList>> {
        let x = self.state(state)?;
        let e = self.with_mut(py, |b, _, p| b.select(p, &x))?;
        self.events(py, &e.into_iter().collect::<Vec<_>>())
    }

    /// Uses game ``i`` from now on; returns its events.
    ///
    /// Raises
    /// ------
    /// InvalidParameterError
    ///     An index out of range or a game that is not usable.
    fn activate<'py>(&mut self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyList>> {
        let e = self.bank.activate(i).py()?;
        self.events(py, &e.into_iter().collect::<Vec<_>>())
    }

    /// The usable games certifying ``state`` under ``guarantee``: ``(index, time_to_goal)``.
    ///
    /// Raises
    /// ------
    /// DimensionError, InvalidParameterError, RuntimeError
    ///     A bad state or guarantee.
    fn certifying(&self, py: Python<'_>, state: &Bound<'_, PyAny>, guarantee: &str) -> PyResult<Vec<(usize, f64)>> {
        let x = self.state(state)?;
        let g = guarantee_of(guarantee)?;
        self.with(py, |b, p| b.certifying(p, &x, g))
    }

    /// The time the bank guarantees from ``state`` under ``guarantee``, seconds.
    ///
    /// Raises
    /// ------
    /// DimensionError, InvalidParameterError, RuntimeError
    ///     A bad state or guarantee.
    fn guaranteed_time(&self, py: Python<'_>, state: &Bound<'_, PyAny>, guarantee: &str) -> PyResult<f64> {
        let x = self.state(state)?;
        let g = guarantee_of(guarantee)?;
        self.with(py, |b, p| b.guaranteed_time(p, &x, g))
    }

    /// Checks an observed disturbance ``d`` at ``position`` (the robot at ``state``) against
    /// the bank; returns the events (falsified games, a fallback).
    ///
    /// Raises
    /// ------
    /// DimensionError, InvalidParameterError, RuntimeError
    ///     Wrong lengths; values not finite.
    fn observe<'py>(
        &mut self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        position: &Bound<'py, PyAny>,
        d: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyList>> {
        let x = self.state(state)?;
        let pos = vector(position, "position", Some(self.position_dim))?;
        let v = vector(d, "d", Some(self.disturbance_dim))?;
        let events = self.with_mut(py, |b, _, p| b.observe(p, &x, &pos, &v))?;
        self.events(py, &events)
    }

    /// Starts a closed-loop run from ``start`` under ``guarantee``; returns the time guaranteed.
    ///
    /// Raises
    /// ------
    /// UncertifiedStartError
    ///     No usable game certifies ``start`` under ``guarantee``.
    /// DimensionError, InvalidParameterError, RuntimeError
    ///     As :meth:`certifying`; a bad period.
    #[pyo3(signature = (start, guarantee, control_period_secs = None))]
    fn start_run(
        &mut self,
        py: Python<'_>,
        start: &Bound<'_, PyAny>,
        guarantee: &str,
        #[pyo3(from_py_with = crate::convert::optional_real)] control_period_secs: Option<f64>,
    ) -> PyResult<f64> {
        let x = self.state(start)?;
        let g = guarantee_of(guarantee)?;
        self.with_mut(py, |b, pilot, p| {
            let run = Pilot::start(b, p, &x, g, control_period_secs)?;
            let t = run.guaranteed_time();
            *pilot = Some(run);
            Ok(t)
        })
    }

    /// The input of the run at time ``t`` and ``state``, and whether the filter intervened.
    ///
    /// Raises
    /// ------
    /// NotFittedError
    ///     No run started.
    /// DimensionError, RuntimeError
    ///     A state of the wrong length.
    fn run_control<'py>(
        &mut self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::real)] t: f64,
        state: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, bool)> {
        let x = self.state(state)?;
        let (u, intervened) = self.with_mut(py, |b, pilot, p| match pilot {
            Some(run) => run.control(b, p, t, &x),
            None => Err(safeplan_core::Error::NotSolved),
        })?;
        Ok((PyArray1::from_vec(py, u), intervened))
    }

    /// The run's events since the last call (switches and the fallbacks of observations).
    fn run_events<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let events = self.pilot.as_mut().map(|p| p.take_events()).unwrap_or_default();
        self.events(py, &events)
    }

    /// The run's control periods at which the filter replaced the game's input.
    #[getter]
    fn run_interventions(&self) -> usize {
        self.pilot.as_ref().map_or(0, |p| p.interventions())
    }

    /// The prior game the run's filter rests on (``None`` under ``"confidence"`` or
    /// before a run).
    #[getter]
    fn run_basis(&self) -> Option<usize> {
        self.pilot.as_ref().and_then(|p| p.basis())
    }

    fn __repr__(&self) -> String {
        format!("Bank(games={}, active={})", self.planners.len(), self.bank.active())
    }

    /// Pickle support: ``(_bank_from_bytes, (saved bytes, planners))``. The games' sets are
    /// their planners'; a run in progress (``start_run``) is not kept.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<crate::convert::Reduced<'py>> {
        let f = py.import("safeplan._core")?.getattr("_bank_from_bytes")?;
        let bytes = seal_value(BANK_FORMAT, &self.bank.state());
        let planners: Vec<Py<PyPlanner>> = self.planners.iter().map(|p| p.clone_ref(py)).collect();
        Ok((f, (bytes, planners).into_pyobject(py)?))
    }
}

/// The envelope of a pickled bank (format tag and version; a CRC-32 at the end).
const BANK_FORMAT: &[u8; 8] = b"spbank\x00\x01";

/// Rebuild a bank from the bytes of its ``__reduce__`` and its games' planners (unpickling).
///
/// Raises
/// ------
/// InvalidParameterError
///     ``data`` is not a bank saved by this version of safeplan, is damaged (its checksum
///     does not match), or describes a bank its planners cannot form (a set looser than the
///     prior, not one planner per game, an active game that is falsified or unsolved).
#[pyfunction]
pub fn _bank_from_bytes(py: Python<'_>, data: Vec<u8>, planners: Vec<Py<PyPlanner>>) -> PyResult<PyBank> {
    let state: BankState = open_value(BANK_FORMAT, &data, "a bank").py()?;
    let first = planners.first().ok_or_else(|| InvalidParameterError::new_err("a bank needs its prior game's planner"))?;
    let (state_dim, position_dim, disturbance_dim) = {
        let p = borrow(py, first)?;
        let problem = p.problem();
        (problem.state_dim(), problem.position_dim(), problem.dynamics.disturbance_dim())
    };
    let mut sets = Vec::with_capacity(planners.len());
    for p in &planners {
        let p = borrow(py, p)?;
        if p.problem().state_dim() != state_dim {
            return Err(InvalidParameterError::new_err("the planners of a bank must share their state dimension"));
        }
        sets.push(p.problem().disturbance.clone());
    }
    let bank = Bank::restore(&state, sets).py()?;
    Ok(PyBank { bank, planners, pilot: None, state_dim, position_dim, disturbance_dim })
}
