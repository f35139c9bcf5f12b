//! `Planner` and `SolveReport`: the anytime game solver, with the GIL released during work,
//! Ctrl-C answered between chunks of about 50 ms, and pickling through the core's saved form.

use std::time::{Duration, Instant};

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use safeplan_core::planner::{EpochParams, SolveReport};
use safeplan_core::planner::{OptionValue, Planner, PlannerSettings, Status, SAMPLES_WITHOUT_LIMIT};
use safeplan_core::sets::DisturbanceSet;
use safeplan_core::sim::rollout::rollout;

use crate::convert::{states, to_matrix};
use crate::disturbance::PyDisturbanceBoxes;
use crate::dynamics::{dynamics_object, dynamics_of};
use crate::errors::{IntoPy, InvalidParameterError};
use crate::geometry::{region_of, shape_object, PyWorld};
use crate::sim::{native_disturbance, sim_settings, PyRollout};
use pyo3::types::PyString;

/// Length of one piece of work between checks for Ctrl-C.
const SLICE: Duration = Duration::from_millis(50);
/// States evaluated between checks for Ctrl-C.
const QUERY_CHUNK: usize = 4096;
/// Least time between progress callbacks.
const CALLBACK_EVERY: Duration = Duration::from_millis(200);

/// What a call to `Planner.solve` achieved.
#[pyclass(module = "safeplan._core", name = "SolveReport", frozen, from_py_object)]
#[derive(Clone)]
pub struct PySolveReport {
    report: SolveReport,
}

#[pymethods]
impl PySolveReport {
    /// `"converged"`, `"time_limit"` or `"unreachable"`.
    #[getter]
    fn status(&self) -> &'static str {
        self.report.status.name()
    }

    /// Samples of the solution that queries use.
    #[getter]
    fn samples(&self) -> usize {
        self.report.samples
    }

    /// Completed epochs.
    #[getter]
    fn epochs(&self) -> usize {
        self.report.epochs
    }

    /// Value-iteration sweeps so far (a one-pass Knuth solve counts as one).
    #[getter]
    fn sweeps(&self) -> usize {
        self.report.sweeps
    }

    /// Bellman residual of the current solution (0 at the exact fixed point; inf before any).
    #[getter]
    fn residual(&self) -> f64 {
        self.report.residual
    }

    /// Seconds spent solving, over all calls.
    #[getter]
    fn seconds(&self) -> f64 {
        self.report.seconds
    }

    /// Bytes of the last epoch's successor graph.
    #[getter]
    fn graph_bytes(&self) -> usize {
        self.report.graph_bytes
    }

    /// `graph_bytes / samples` (0 before the first epoch).
    #[getter]
    fn bytes_per_sample(&self) -> f64 {
        self.report.bytes_per_sample
    }

    fn __repr__(&self) -> String {
        let r = &self.report;
        format!(
            "SolveReport(status='{}', samples={}, epochs={}, sweeps={}, residual={}, seconds={:.3})",
            r.status.name(),
            r.samples,
            r.epochs,
            r.sweeps,
            r.residual,
            r.seconds
        )
    }
}

/// A Python value as the core's option parser reads it.
fn option_value(value: &Bound<'_, PyAny>) -> OptionValue {
    if value.is_none() {
        OptionValue::Absent
    } else if let Ok(text) = value.cast::<PyString>() {
        OptionValue::Text(text.to_string_lossy().into_owned())
    } else if let Ok(i) = value.extract::<i64>() {
        OptionValue::Int(i)
    } else if let Ok(f) = value.extract::<f64>() {
        OptionValue::Float(f)
    } else {
        OptionValue::Other(value.get_type().name().map_or_else(|_| "?".into(), |n| n.to_string()))
    }
}

/// Reads the keyword options into settings (the core parses each; unknown names are errors).
fn settings_from(options: Option<&Bound<'_, PyDict>>) -> PyResult<PlannerSettings> {
    let mut s = PlannerSettings::default();
    let Some(options) = options else { return Ok(s) };
    for (key, value) in options.iter() {
        let key: String = key.extract()?;
        s.set(&key, &option_value(&value)).py()?;
    }
    Ok(s)
}

/// The anytime solver of the time-optimal approach–evasion game.
#[pyclass(module = "safeplan._core", name = "Planner")]
pub struct PyPlanner {
    pub(crate) inner: Planner,
}

impl PyPlanner {
    fn evaluate<'py, T: Send>(
        &self,
        py: Python<'py>,
        obj: &Bound<'py, PyAny>,
        f: impl Fn(&Planner, &[f64]) -> safeplan_core::Result<Vec<T>> + Sync,
    ) -> PyResult<(Vec<T>, bool)> {
        let dim = self.inner.problem().state_dim();
        let (data, _, single) = states(obj, "states", dim)?;
        let mut out = Vec::with_capacity(data.len() / dim);
        for chunk in data.chunks(QUERY_CHUNK * dim) {
            let inner = &self.inner;
            out.extend(py.detach(|| f(inner, chunk)).py()?);
            py.check_signals()?;
        }
        if data.is_empty() {
            f(&self.inner, &[]).py()?;
        }
        Ok((out, single))
    }

    fn params(&self) -> Option<&EpochParams> {
        self.inner.params()
    }
}

fn scalar_or_array<'py>(py: Python<'py>, v: Vec<f64>, single: bool) -> PyResult<Bound<'py, PyAny>> {
    if single {
        Ok(v[0].into_pyobject(py)?.into_any())
    } else {
        Ok(PyArray1::from_vec(py, v).into_any())
    }
}

#[pymethods]
impl PyPlanner {
    #[new]
    #[pyo3(signature = (world, dynamics, goal, *, disturbance_bound = None, disturbance = None, seed = 0, **options))]
    fn new(
        world: PyRef<'_, PyWorld>,
        dynamics: &Bound<'_, PyAny>,
        goal: &Bound<'_, PyAny>,
        disturbance_bound: Option<f64>,
        disturbance: Option<PyRef<'_, PyDisturbanceBoxes>>,
        seed: u64,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let settings = settings_from(options)?;
        let dynamics = dynamics_of(dynamics)?;
        let goal = region_of(goal, "goal")?;
        let disturbance = match (disturbance_bound, disturbance) {
            (Some(_), Some(_)) => {
                return Err(InvalidParameterError::new_err("give disturbance_bound or disturbance, not both"));
            }
            (None, Some(boxes)) => DisturbanceSet::Grid(boxes.field.clone()),
            (r, None) => DisturbanceSet::Ball { radius: r.unwrap_or(0.0), directions: settings.disturbance_directions },
        };
        Ok(PyPlanner { inner: Planner::new(world.world.clone(), dynamics, goal, disturbance, settings, seed).py()? })
    }

    /// Grows the samples and solves; see the stub for the full contract.
    #[pyo3(signature = (max_samples = None, time_limit_secs = None, callback = None))]
    fn solve(
        &mut self,
        py: Python<'_>,
        max_samples: Option<usize>,
        time_limit_secs: Option<f64>,
        callback: Option<Bound<'_, PyAny>>,
    ) -> PyResult<PySolveReport> {
        if let Some(t) = time_limit_secs {
            if !(t.is_finite() && t >= 0.0) {
                return Err(InvalidParameterError::new_err(format!("time_limit_secs must be finite and ≥ 0, got {t}")));
            }
        }
        let max = match (max_samples, time_limit_secs) {
            (None, None) => return Err(InvalidParameterError::new_err("give max_samples, time_limit_secs or both")),
            (Some(0), _) => return Err(InvalidParameterError::new_err("max_samples must be positive")),
            (Some(n), _) => n,
            (None, Some(_)) => SAMPLES_WITHOUT_LIMIT,
        };
        if let Some(cb) = &callback {
            if !cb.is_callable() {
                return Err(InvalidParameterError::new_err("callback must be callable"));
            }
        }
        let end = time_limit_secs.map(|t| Instant::now() + Duration::from_secs_f64(t));
        let mut last_callback = Instant::now();
        loop {
            let slice = Instant::now() + SLICE;
            let slice = end.map_or(slice, |e| e.min(slice));
            let inner = &mut self.inner;
            let report = py.detach(|| inner.solve(max, Some(slice), &|| false)).py()?;
            let finished = report.status != Status::TimeLimit || end.is_some_and(|e| Instant::now() >= e);
            if let Some(cb) = &callback {
                if finished || last_callback.elapsed() >= CALLBACK_EVERY {
                    cb.call1((PySolveReport { report },))?;
                    last_callback = Instant::now();
                }
            }
            if finished {
                return Ok(PySolveReport { report });
            }
            py.check_signals()?;
        }
    }

    /// Guaranteed time to goal at `states`; inf outside the capture basin.
    fn time_to_goal<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (v, single) = self.evaluate(py, states, |p, s| p.time_to_goal(s))?;
        scalar_or_array(py, v, single)
    }

    /// Kruzkov value `1 − exp(−T)` at `states`.
    fn value<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (v, single) = self.evaluate(py, states, |p, s| p.time_to_goal(s))?;
        scalar_or_array(py, v.into_iter().map(|t| -(-t).exp_m1()).collect(), single)
    }

    /// Whether `states` lie in the capture basin (finite guaranteed time).
    fn in_kernel<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (v, single) = self.evaluate(py, states, |p, s| p.time_to_goal(s))?;
        if single {
            return Ok(pyo3::types::PyBool::new(py, v[0].is_finite()).to_owned().into_any());
        }
        Ok(PyArray1::from_vec(py, v.into_iter().map(f64::is_finite).collect::<Vec<bool>>()).into_any())
    }

    /// The robust feedback at `states`: `(m, control_dim)`, or `(control_dim,)` for one state.
    fn control<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let m = self.inner.problem().dynamics.control_dim();
        let (v, single) = self.evaluate(py, states, |p, s| p.control(s))?;
        if single {
            return Ok(PyArray1::from_vec(py, v).into_any());
        }
        Ok(to_matrix(py, v, m)?.into_any())
    }

    /// Drives the robust feedback from `start` in closed loop against a true disturbance.
    #[pyo3(signature = (start, disturbance = None, *, dt_secs = None, control_period_secs = None, sensor_period_secs = None, max_time_secs = None))]
    fn rollout(
        &self,
        py: Python<'_>,
        start: &Bound<'_, PyAny>,
        disturbance: Option<&Bound<'_, PyAny>>,
        dt_secs: Option<f64>,
        control_period_secs: Option<f64>,
        sensor_period_secs: Option<f64>,
        max_time_secs: Option<f64>,
    ) -> PyResult<PyRollout> {
        let dim = self.inner.problem().state_dim();
        let start = crate::convert::vector(start, "start", Some(dim))?;
        let settings = sim_settings(&self.inner, dt_secs, control_period_secs, sensor_period_secs, max_time_secs)?;
        let disturbance = native_disturbance(disturbance, self.disturbance_bound()).ok_or_else(|| {
            InvalidParameterError::new_err("disturbance must be None, 'adversarial', or a UniformField, VortexField or GridField")
        })?;
        let inner = &self.inner;
        let rollout = py.detach(|| rollout(inner, &start, &disturbance, &settings)).py()?;
        Ok(PyRollout { rollout, state_dim: dim, control_dim: self.inner.problem().dynamics.control_dim() })
    }

    /// A planner for the same problem and samples against a smaller disturbance set.
    #[pyo3(signature = (*, disturbance_bound = None, disturbance = None))]
    fn derive(&self, disturbance_bound: Option<f64>, disturbance: Option<PyRef<'_, PyDisturbanceBoxes>>) -> PyResult<Self> {
        let directions = self.inner.settings().disturbance_directions;
        let set = match (disturbance_bound, disturbance) {
            (Some(r), None) => DisturbanceSet::Ball { radius: r, directions },
            (None, Some(boxes)) => DisturbanceSet::Grid(boxes.field.clone()),
            _ => return Err(InvalidParameterError::new_err("give exactly one of disturbance_bound and disturbance")),
        };
        Ok(PyPlanner { inner: self.inner.derive(set).py()? })
    }

    /// Samples of the current solution, `(n, state_dim)`.
    #[getter]
    fn samples<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(py, self.inner.samples().to_vec(), self.inner.problem().state_dim())
    }

    /// Times to goal at the samples, `(n,)`.
    #[getter]
    fn sample_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.sample_times())
    }

    /// The current input set `U_n`, `(k, control_dim)`.
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(py, self.inner.inputs().to_vec(), self.inner.problem().dynamics.control_dim())
    }

    /// Time step h of the current solution (None before the first epoch).
    #[getter]
    fn step_secs(&self) -> Option<f64> {
        self.params().map(|p| p.step)
    }

    /// Dispersion upper bound ζ of the current samples.
    #[getter]
    fn dispersion(&self) -> Option<f64> {
        self.params().map(|p| p.dispersion)
    }

    /// Ball radius ε of the iGame successor rule.
    #[getter]
    fn ball_radius(&self) -> Option<f64> {
        self.params().map(|p| p.ball_radius)
    }

    /// The step cost κ.
    #[getter]
    fn kappa(&self) -> Option<f64> {
        self.params().map(|p| p.kappa)
    }

    /// The successor scheme, `"igame"`, `"nearest"` or `"barycentric"`.
    #[getter]
    fn scheme(&self) -> &'static str {
        self.inner.settings().scheme.name()
    }

    /// The nearest rule's guard in use (1 for the other schemes).
    #[getter]
    fn nearest_candidates(&self) -> usize {
        self.inner.settings().guard()
    }

    /// The seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed()
    }

    /// The disturbance bound r.
    #[getter]
    pub(crate) fn disturbance_bound(&self) -> f64 {
        self.inner.problem().disturbance.bound()
    }

    /// Dimension of the state.
    #[getter]
    fn state_dim(&self) -> usize {
        self.inner.problem().state_dim()
    }

    /// Dimension of a control.
    #[getter]
    fn control_dim(&self) -> usize {
        self.inner.problem().dynamics.control_dim()
    }

    /// The world.
    #[getter]
    fn world(&self) -> PyWorld {
        PyWorld { world: self.inner.problem().world.clone() }
    }

    /// The goal region.
    #[getter]
    fn goal(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        shape_object(py, self.inner.problem().goal.region())
    }

    /// The dynamics.
    #[getter]
    fn dynamics(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        dynamics_object(py, &self.inner.problem().dynamics)
    }

    /// The report of the current state, with the status of the last `solve`.
    #[getter]
    fn report(&self) -> PySolveReport {
        PySolveReport { report: self.inner.report() }
    }

    fn __repr__(&self) -> String {
        let p = self.inner.problem();
        format!(
            "Planner({}, scheme='{}', disturbance_bound={}, samples={})",
            p.dynamics.name(),
            self.inner.settings().scheme.name(),
            self.disturbance_bound(),
            self.inner.samples().len() / p.state_dim()
        )
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let f = py.import("safeplan._core")?.getattr("_planner_from_bytes")?;
        let bytes = pyo3::types::PyBytes::new(py, &self.inner.to_bytes());
        Ok((f, PyTuple::new(py, [bytes])?))
    }
}

/// Unpickles a planner.
#[pyfunction]
pub fn _planner_from_bytes(data: &[u8]) -> PyResult<PyPlanner> {
    Ok(PyPlanner { inner: Planner::from_bytes(data).py()? })
}
