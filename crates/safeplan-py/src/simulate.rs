//! `simulate` and `rollouts`: closed-loop runs of a planner's feedback or of any Python
//! controller, against native or Python disturbance fields.

use std::cell::RefCell;

use numpy::PyArray1;
use pyo3::prelude::*;
use safeplan_core::planner::Planner;
use safeplan_core::sim::adversary::AdversaryKind;
use safeplan_core::sim::feedback::Feedback;
use safeplan_core::sim::rollout::{certify, rollout, rollouts as core_rollouts, RolloutDisturbance, Starts};
use safeplan_core::sim::{simulate as core_simulate, Rollout};
use safeplan_core::Error;

use crate::convert::{matrix, vector};
use crate::errors::{DimensionError, IntoPy, InvalidParameterError};
use crate::planner::PyPlanner;
use crate::sim::{native_disturbance, not_native, sim_settings, PyRollout};

/// Most starts simulated between checks for Ctrl-C in `rollouts`; chunks are sized to take
/// about [`ROLLOUT_SLICE_SECS`] (32 adversarial runs once took 2.3 s on two busy cores).
const ROLLOUT_CHUNK: usize = 32;
/// Starts certified between checks for Ctrl-C in `rollouts`.
const CERTIFY_CHUNK: usize = 128;
/// The target duration of a chunk of `rollouts`, seconds.
const ROLLOUT_SLICE_SECS: f64 = 0.05;

fn rollout_object(planner: &Planner, rollout: Rollout) -> PyRollout {
    let p = planner.problem();
    PyRollout { rollout, state_dim: p.state_dim(), control_dim: p.dynamics.control_dim(), guarantee: None }
}

/// One closed-loop run in ``planner``'s problem (the engine of :func:`safeplan.simulate`).
///
/// ``controller(t, state)`` replaces the planner's feedback when given. Native runs
/// release the GIL; Python callbacks hold it, and the first exception one raises ends the
/// run at once and propagates (no later callback is made).
///
/// Parameters
/// ----------
/// planner : Planner
///     Its problem (world, dynamics, goal), and its feedback unless ``controller`` is
///     given. Solved, except for a ``controller`` at a given ``control_period_secs`` (the
///     default period is half the planner's step; the run is then uncertified).
/// start : array_like, shape (state_dim,)
///     A free start state.
/// disturbance : None, str, Adversary, UniformField, VortexField, GridField or callable
///     The true disturbance: ``None`` is zero; ``"adversarial"`` and the gradient
///     :class:`Adversary` as in :meth:`Planner.rollout`, aimed at every control period
///     against ``planner``'s value whoever chooses the inputs; a callable
///     ``d(t, position)`` returning ``(disturbance_dim,)`` values is the slow path.
/// controller : callable, optional
///     ``controller(t, state) -> control`` of shape ``(control_dim,)``, called once per
///     control period; a control outside the dynamics' control set is clipped to it (the
///     nearest point of a ball, each coordinate clamped into a box), as an actuator
///     saturates, and the run records the clipped control. Without it the planner's
///     feedback is driven with the held-input rule of :meth:`Planner.rollout`, whatever
///     the disturbance.
/// dt_secs, control_period_secs, sensor_period_secs : float, optional
///     As in :meth:`Planner.rollout`.
/// max_time_secs : float, default 20.0
///     Time-out.
/// allow_uncertified : bool, default False
///     Drive the planner's feedback from a start it does not certify instead of raising
///     (no effect with ``controller``, which is never refused).
///
/// Returns
/// -------
/// Rollout
///     With the start's :attr:`Rollout.certified` and :attr:`Rollout.certified_time`.
///
/// Raises
/// ------
/// InvalidProblemError
///     The start is in collision or outside the state box.
/// UncertifiedStartError
///     The planner's feedback is driven from a start it does not certify and
///     ``allow_uncertified`` is false.
/// InvalidParameterError
///     Invalid periods or an unknown kind of disturbance or controller.
/// DimensionError
///     A start, control or disturbance of the wrong length.
/// NotFittedError
///     The planner has not been solved (a callable controller needs only its problem: the
///     run is then uncertified).
#[pyfunction]
#[pyo3(signature = (planner, start, disturbance = None, *, controller = None, dt_secs = None,
    control_period_secs = None, sensor_period_secs = None, max_time_secs = None, allow_uncertified = false))]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    planner: PyRef<'_, PyPlanner>,
    start: &Bound<'_, PyAny>,
    disturbance: Option<&Bound<'_, PyAny>>,
    controller: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::convert::optional_real)] dt_secs: Option<f64>,
    #[pyo3(from_py_with = crate::convert::optional_real)] control_period_secs: Option<f64>,
    #[pyo3(from_py_with = crate::convert::optional_real)] sensor_period_secs: Option<f64>,
    #[pyo3(from_py_with = crate::convert::optional_real)] max_time_secs: Option<f64>,
    allow_uncertified: bool,
) -> PyResult<PyRollout> {
    let view = planner.view();
    let inner = &*view;
    let problem = inner.problem();
    let start = vector(start, "start", Some(problem.state_dim()))?;
    let settings = sim_settings(inner, dt_secs, control_period_secs, sensor_period_secs, max_time_secs)?;
    let native = native_disturbance(disturbance, inner)?;
    let starts = if allow_uncertified || controller.is_some() { Starts::Any } else { Starts::Certified };
    if let (None, Some(d)) = (controller, &native) {
        let rollout = py.detach(|| rollout(inner, &start, d, &settings, starts)).py()?;
        return Ok(rollout_object(inner, rollout));
    }
    if let Some(RolloutDisturbance::Adversary(a)) = &native {
        if a.dim() != problem.dynamics.disturbance_dim() || a.position_dim() != problem.position_dim() {
            return Err(DimensionError::new_err("the adversary was built for a problem of other dimensions"));
        }
    }
    if let Some(c) = controller {
        if !c.is_callable() {
            return Err(InvalidParameterError::new_err("controller must be callable as controller(t, state) -> control"));
        }
    }
    if native.is_none() && !disturbance.is_some_and(|d| d.is_callable()) {
        return Err(InvalidParameterError::new_err(
            "disturbance must be None, 'adversarial', an Adversary, a UniformField, VortexField or GridField, or a callable d(t, position)",
        ));
    }
    let certified_time = certify(inner, &start, starts, None).py()?;
    // The planner's feedback applies the held-input rule of every native closed loop.
    let mut feedback = match controller {
        None => Some(Feedback::new(inner).py()?),
        Some(_) => None,
    };
    // Python callbacks: run with the GIL held; the first exception they raise ends the run.
    let failure: RefCell<Option<PyErr>> = RefCell::new(None);
    let keep = |e: PyErr| {
        failure.borrow_mut().get_or_insert(e);
        Error::invalid("callback", "raised an exception")
    };
    let m = problem.dynamics.control_dim();
    let p = problem.dynamics.disturbance_dim();
    let control_set = problem.dynamics.control_set();
    // The gradient adversary is re-aimed at every control period against `planner`'s value,
    // whoever chooses the inputs, and held until the next.
    let gradient = match &native {
        Some(RolloutDisturbance::Adversary(a)) if matches!(a.kind(), AdversaryKind::Gradient) => Some(a.as_ref()),
        _ => None,
    };
    let held = RefCell::new(vec![0.0; p]);
    let mut control = |t: f64, x: &[f64]| -> safeplan_core::Result<Vec<f64>> {
        if let Some(a) = gradient {
            a.gradient_at(inner, x, &mut held.borrow_mut())?;
        }
        match controller {
            None => feedback.as_mut().expect("built without a controller").control(t, x),
            Some(c) => {
                let u = c.call1((t, PyArray1::from_slice(py, x))).map_err(keep)?;
                let mut u = vector(&u, "controller(t, state)", Some(m)).map_err(keep)?;
                // An actuator saturates: inputs beyond the control set are clipped to it.
                control_set.clip(&mut u);
                Ok(u)
            }
        }
    };
    let mut field = |t: f64, pos: &[f64], d: &mut [f64]| -> safeplan_core::Result<()> {
        match (&native, disturbance) {
            (Some(RolloutDisturbance::Field(f)), _) => f.eval(pos, d),
            (Some(RolloutDisturbance::Adversary(_)), _) if gradient.is_some() => d.copy_from_slice(&held.borrow()),
            (Some(RolloutDisturbance::Adversary(a)), _) => a.eval(t, pos, d).unwrap_or_else(|_| d.iter_mut().for_each(|v| *v = 0.0)),
            (Some(RolloutDisturbance::Zero), _) => d.iter_mut().for_each(|v| *v = 0.0),
            (None, Some(f)) => {
                let value = f.call1((t, PyArray1::from_slice(py, pos))).and_then(|v| vector(&v, "disturbance(t, position)", Some(p)));
                d.copy_from_slice(&value.map_err(keep)?);
            }
            (None, None) => unreachable!("checked above"),
        }
        Ok(())
    };
    let result = core_simulate(problem, &start, &settings, &mut control, &mut field);
    if let Some(e) = failure.into_inner() {
        return Err(e);
    }
    let mut run = result.py()?;
    run.certified = certified_time.is_finite();
    run.certified_time = certified_time;
    Ok(rollout_object(inner, run))
}

/// Runs of the planner's feedback from many starts, in parallel on all cores.
///
/// The GIL is released and Ctrl-C answered between slices of about 0.05 s of work (at most
/// 32 starts each); the result is in the order of the starts and does not depend on the
/// number of threads.
///
/// Parameters
/// ----------
/// planner : Planner
///     A solved planner.
/// starts : array_like, shape (m, state_dim)
///     Free start states, one per row.
/// disturbance : None, "adversarial", Adversary, UniformField, VortexField or GridField
///     The true disturbance, native only (see :meth:`Planner.rollout`).
/// dt_secs, control_period_secs, sensor_period_secs : float, optional
///     As in :meth:`Planner.rollout`.
/// max_time_secs : float, default 20.0
///     Time-out of each run.
/// allow_uncertified : bool, default False
///     Fly starts the planner does not certify instead of raising.
///
/// Returns
/// -------
/// list of Rollout
///
/// Raises
/// ------
/// InvalidProblemError
///     A start is in collision or outside the state box.
/// UncertifiedStartError
///     A start is not certified and ``allow_uncertified`` is false; the message names the
///     first such row. Every start is checked before any is flown.
/// InvalidParameterError
///     Invalid periods or a disturbance that is not native.
/// DimensionError
///     ``starts`` is not of shape ``(m, state_dim)``.
/// NotFittedError
///     The planner has not been solved.
#[pyfunction]
#[pyo3(signature = (planner, starts, disturbance = None, *, dt_secs = None, control_period_secs = None,
    sensor_period_secs = None, max_time_secs = None, allow_uncertified = false))]
#[allow(clippy::too_many_arguments)]
pub fn rollouts(
    py: Python<'_>,
    planner: PyRef<'_, PyPlanner>,
    starts: &Bound<'_, PyAny>,
    disturbance: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::convert::optional_real)] dt_secs: Option<f64>,
    #[pyo3(from_py_with = crate::convert::optional_real)] control_period_secs: Option<f64>,
    #[pyo3(from_py_with = crate::convert::optional_real)] sensor_period_secs: Option<f64>,
    #[pyo3(from_py_with = crate::convert::optional_real)] max_time_secs: Option<f64>,
    allow_uncertified: bool,
) -> PyResult<Vec<PyRollout>> {
    let view = planner.view();
    let inner = &*view;
    let n = inner.problem().state_dim();
    let (data, _, _) = matrix(starts, "starts", Some(n))?;
    let settings = sim_settings(inner, dt_secs, control_period_secs, sensor_period_secs, max_time_secs)?;
    let d = native_disturbance(disturbance, inner)?.ok_or_else(not_native)?;
    let allow = if allow_uncertified { Starts::Any } else { Starts::Certified };
    // Every start is checked before any is flown, so the error names the first bad row; in
    // chunks with the GIL released, answering Ctrl-C in between (4000 checks took 4 s on two
    // busy cores).
    for (c, chunk) in data.chunks(CERTIFY_CHUNK * n).enumerate() {
        py.detach(|| chunk.chunks(n).enumerate().try_for_each(|(j, x)| certify(inner, x, allow, Some(c * CERTIFY_CHUNK + j)).map(drop)))
            .py()?;
        py.check_signals()?;
    }
    let m = data.len() / n;
    let mut out = Vec::with_capacity(m);
    let mut size = 1;
    while out.len() < m {
        let first = out.len();
        let chunk = &data[first * n..(first + size).min(m) * n];
        let started = std::time::Instant::now();
        let runs = py.detach(|| core_rollouts(inner, chunk, &d, &settings, Starts::Any)).py()?;
        let secs = started.elapsed().as_secs_f64().max(1e-6);
        size = ((size as f64 * ROLLOUT_SLICE_SECS / secs) as usize).clamp(1, ROLLOUT_CHUNK);
        out.extend(runs.into_iter().map(|r| rollout_object(inner, r)));
        py.check_signals()?;
    }
    Ok(out)
}
