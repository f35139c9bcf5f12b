//! Disturbance fields (`UniformField`, `VortexField`, `GridField`), rollouts (`Rollout`), and
//! the conversion of a run's timing and native disturbance.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use safeplan_core::planner::Planner;
use safeplan_core::sim::fields::Field;
use safeplan_core::sim::rollout::RolloutDisturbance;
use safeplan_core::sim::{Rollout, SimSettings, SimTiming};
use safeplan_core::Error;

use crate::convert::{array, matrix, py_bool, py_float, py_float_sig, py_floats, shape_str, to_matrix, vector};
use crate::errors::{DimensionError, IntoPy};

/// Evaluates a field at `(m, 2)` positions.
fn eval<'py>(field: &Field, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (data, m, k) = matrix(points, "points", None)?;
    if k < 2 {
        return Err(DimensionError::new_err(format!("points must have shape (m, 2), got ({m}, {k})")));
    }
    let p = field.dim();
    let mut out = vec![0.0; m * p];
    for (row, o) in data.chunks(k).zip(out.chunks_mut(p)) {
        field.eval(row, o);
    }
    to_matrix(py, out, p)
}

/// The Python repr of a field, with its constructor's arguments (a grid's values by their shape).
fn field_repr(field: &Field) -> String {
    match field {
        Field::Uniform { value } => format!("UniformField(value={})", py_floats(value)),
        Field::Vortex { center, strength, core_radius } => {
            format!("VortexField(center={}, strength={}, core_radius={})", py_floats(center), py_float(*strength), py_float(*core_radius))
        }
        Field::Grid { lower, upper, shape, dim, .. } => format!(
            "GridField(lower={}, upper={}, values=<array of shape {}>)",
            py_floats(lower),
            py_floats(upper),
            shape_str(&[shape[0], shape[1], *dim])
        ),
    }
}

macro_rules! field_methods {
    ($ty:ident, { $($own:tt)* }) => {
        #[pymethods]
        impl $ty {
            $($own)*

            /// The disturbance at each position.
            ///
            /// Parameters
            /// ----------
            /// points : array_like, shape (m, k)
            ///     Positions, one per row, ``k >= 2``; the first two coordinates are used.
            ///
            /// Returns
            /// -------
            /// numpy.ndarray of float64, shape (m, dim)
            ///     ``d`` at each position.
            ///
            /// Raises
            /// ------
            /// DimensionError
            ///     ``points`` is not of shape ``(m, k)`` with ``k >= 2``.
            /// InvalidParameterError
            ///     ``points`` holds a value that is not a finite number.
            fn __call__<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                eval(&self.field, py, points)
            }

            /// ``sup |d|`` over the plane.
            ///
            /// Exact for :class:`UniformField` and :class:`VortexField` (the strength); for
            /// :class:`GridField` the largest norm at the grid nodes, which bounds the bilinear
            /// interpolant.
            #[getter]
            fn sup_norm(&self) -> f64 {
                self.field.sup_norm()
            }

            /// Dimension ``p`` of the disturbance (2 for :class:`VortexField`).
            #[getter]
            fn dim(&self) -> usize {
                self.field.dim()
            }

            fn __repr__(&self) -> String {
                field_repr(&self.field)
            }

            /// Pickle support: ``(_field_from_bytes, (saved bytes,))``.
            fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<crate::convert::Reduced<'py>> {
                let f = py.import("safeplan._core")?.getattr("_field_from_bytes")?;
                Ok((f, (safeplan_core::integrity::seal_value(FIELD_FORMAT, &self.field),).into_pyobject(py)?))
            }
        }
    };
}

/// A constant disturbance ``d(x) = value``, for simulation.
///
/// Parameters
/// ----------
/// value : array_like, shape (p,)
///     The disturbance, ``p`` the dynamics' ``disturbance_dim``.
///
/// Raises
/// ------
/// DimensionError
///     ``value`` is not one-dimensional.
/// InvalidParameterError
///     A value is not a finite number.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> sp.UniformField([0.1, 0.0])([[0.5, 0.5]])
/// array([[0.1, 0. ]])
#[pyclass(module = "safeplan._core", name = "UniformField", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyUniformField {
    pub(crate) field: Field,
}

field_methods!(PyUniformField, {
    #[new]
    fn new(value: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(PyUniformField { field: Field::Uniform { value: vector(value, "value", None)? } })
    }
});

/// A counter-clockwise vortex ``d(x) = strength R90 (x - c) / max(|x - c|, core_radius)``.
///
/// ``|d| <= strength`` everywhere; inside ``core_radius`` the speed falls off linearly to
/// zero at the centre.
///
/// Parameters
/// ----------
/// center : array_like, shape (2,)
/// strength : float
///     Peak speed, ``>= 0``.
/// core_radius : float, default 0.1
///     ``> 0``.
///
/// Raises
/// ------
/// InvalidParameterError
///     Non-finite values, a negative strength or a non-positive core radius.
#[pyclass(module = "safeplan._core", name = "VortexField", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyVortexField {
    pub(crate) field: Field,
}

field_methods!(PyVortexField, {
    #[new]
    #[pyo3(signature = (center, strength, core_radius = 0.1))]
    fn new(
        center: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::real)] strength: f64,
        #[pyo3(from_py_with = crate::convert::real)] core_radius: f64,
    ) -> PyResult<Self> {
        let c = vector(center, "center", Some(2))?;
        Ok(PyVortexField { field: Field::vortex([c[0], c[1]], strength, core_radius).py()? })
    }
});

/// Disturbance values on a regular grid over ``[lower, upper]``.
///
/// Bilinear inside the grid, clamped to the nearest edge value outside it.
///
/// Parameters
/// ----------
/// lower, upper : array_like, shape (2,)
///     Corners of the grid.
/// values : array_like, shape (nx, ny, p)
///     ``values[i, j]`` is the disturbance at ``lower + (i, j) * (upper - lower) /
///     (nx - 1, ny - 1)``; ``nx, ny >= 2``.
///
/// Raises
/// ------
/// DimensionError
///     ``values`` is not 3-D or has fewer than two points along an axis.
/// InvalidParameterError
///     Non-finite values or ``lower >= upper`` on an axis.
#[pyclass(module = "safeplan._core", name = "GridField", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyGridField {
    pub(crate) field: Field,
}

field_methods!(PyGridField, {
    #[new]
    fn new(lower: &Bound<'_, PyAny>, upper: &Bound<'_, PyAny>, values: &Bound<'_, PyAny>) -> PyResult<Self> {
        let lo = vector(lower, "lower", Some(2))?;
        let hi = vector(upper, "upper", Some(2))?;
        let v = array(values, "values")?;
        if v.shape.len() != 3 {
            return Err(DimensionError::new_err(format!("values must have shape (nx, ny, p), got {}", shape_str(&v.shape))));
        }
        let field = Field::grid([lo[0], lo[1]], [hi[0], hi[1]], [v.shape[0], v.shape[1]], v.data, v.shape[2]).py()?;
        Ok(PyGridField { field })
    }
});

/// Reads a field object.
pub fn field_of(obj: &Bound<'_, PyAny>) -> Option<Field> {
    if let Ok(f) = obj.extract::<PyUniformField>() {
        return Some(f.field);
    }
    if let Ok(f) = obj.extract::<PyVortexField>() {
        return Some(f.field);
    }
    obj.extract::<PyGridField>().ok().map(|f| f.field)
}

/// The envelope of a pickled field (format tag and version; a CRC-32 at the end).
const FIELD_FORMAT: &[u8; 8] = b"spfield\x01";

/// Rebuild a field from the bytes of its ``__reduce__`` (unpickling).
///
/// Raises
/// ------
/// InvalidParameterError, DimensionError
///     ``data`` is not a field saved by this version of safeplan, is damaged (its checksum
///     does not match), or decodes to numbers its constructor refuses.
#[pyfunction]
pub fn _field_from_bytes(py: Python<'_>, data: Vec<u8>) -> PyResult<Py<PyAny>> {
    let field: Field = safeplan_core::integrity::open_value(FIELD_FORMAT, &data, "a field").py()?;
    // Bytes that decode are not yet a valid field: a damaged one could index out of its grid.
    let field = field.rebuilt().py()?;
    Ok(match field {
        Field::Uniform { .. } => Py::new(py, PyUniformField { field })?.into_any(),
        Field::Vortex { .. } => Py::new(py, PyVortexField { field })?.into_any(),
        Field::Grid { .. } => Py::new(py, PyGridField { field })?.into_any(),
    })
}

/// One closed-loop run, from :meth:`Planner.rollout`.
#[pyclass(module = "safeplan._core", name = "Rollout", frozen)]
pub struct PyRollout {
    pub(crate) rollout: Rollout,
    pub(crate) state_dim: usize,
    pub(crate) control_dim: usize,
    /// The guarantee of a run of the learning loop (`None`: a planner's own certificate).
    pub(crate) guarantee: Option<&'static str>,
}

#[pymethods]
impl PyRollout {
    /// Times of the recorded states, shape ``(k,)``; the last is the end of the run.
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.rollout.times)
    }

    /// Recorded states, shape ``(k, state_dim)``.
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(py, self.rollout.states.clone(), self.state_dim)
    }

    /// The control held from each recorded state on, shape ``(k, control_dim)``.
    #[getter]
    fn controls<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(py, self.rollout.controls.clone(), self.control_dim)
    }

    /// Whether the goal was reached.
    #[getter]
    fn reached(&self) -> bool {
        self.rollout.reached
    }

    /// Whether the robot touched an obstacle.
    #[getter]
    fn collided(&self) -> bool {
        self.rollout.collided
    }

    /// Whether the state left the state box (workspace or speed bounds).
    #[getter]
    fn exited(&self) -> bool {
        self.rollout.exited
    }

    /// Time of goal entry in seconds; ``inf`` if not reached.
    #[getter]
    fn time_to_goal(&self) -> f64 {
        self.rollout.time_to_goal
    }

    /// Least clearance to the obstacles along the run (every RK4 step).
    #[getter]
    fn min_clearance(&self) -> f64 {
        self.rollout.min_clearance
    }

    /// Whether the planner certified the start (a finite ``time_to_goal`` there).
    ///
    /// ``False`` only for runs flown with ``allow_uncertified=True``, or of a controller
    /// other than the planner's feedback from an uncertified start.
    #[getter]
    fn certified(&self) -> bool {
        self.rollout.certified
    }

    /// The planner's ``time_to_goal`` at the start in seconds; ``inf`` if it certifies none.
    ///
    /// For a run of :meth:`AnytimeController.drive`, the time it guaranteed under
    /// :attr:`guarantee`. A reached run with ``time_to_goal`` above it is a failed claim.
    #[getter]
    fn certified_time(&self) -> f64 {
        self.rollout.certified_time
    }

    /// The guarantee the run flew under: ``"prior"`` or ``"confidence"`` for runs of
    /// :meth:`AnytimeController.drive`, ``None`` for runs of a planner's own feedback
    /// (whose certificate is the planner's).
    #[getter]
    fn guarantee(&self) -> Option<&'static str> {
        self.guarantee
    }

    /// A copy recording the guarantee it flew under and the time that guarantee claimed
    /// (what :meth:`AnytimeController.drive` returns).
    ///
    /// Parameters
    /// ----------
    /// guarantee : {"prior", "confidence"}
    /// guaranteed_time : float
    ///     Seconds (``inf`` for an uncertified start).
    ///
    /// Returns
    /// -------
    /// Rollout
    ///     With :attr:`certified` ``guaranteed_time < inf``.
    ///
    /// Raises
    /// ------
    /// InvalidParameterError
    ///     An unknown guarantee, or a time that is NaN or negative.
    fn _flown_under(&self, guarantee: &str, #[pyo3(from_py_with = crate::convert::real)] guaranteed_time: f64) -> PyResult<PyRollout> {
        let name = safeplan_core::controller::Guarantee::parse(guarantee).py()?.name();
        if guaranteed_time.is_nan() || guaranteed_time < 0.0 {
            return Err(crate::errors::InvalidParameterError::new_err(format!("guaranteed_time must be ≥ 0, got {guaranteed_time}")));
        }
        let mut rollout = self.rollout.clone();
        rollout.certified = guaranteed_time.is_finite();
        rollout.certified_time = guaranteed_time;
        Ok(PyRollout { rollout, state_dim: self.state_dim, control_dim: self.control_dim, guarantee: Some(name) })
    }

    fn __repr__(&self) -> String {
        let r = &self.rollout;
        format!(
            "Rollout(reached={}, collided={}, exited={}, time_to_goal={}, min_clearance={}, certified={}{}, states={})",
            py_bool(r.reached),
            py_bool(r.collided),
            py_bool(r.exited),
            py_float_sig(r.time_to_goal, 4),
            py_float_sig(r.min_clearance, 4),
            py_bool(r.certified),
            self.guarantee.map(|g| format!(", guarantee='{g}'")).unwrap_or_default(),
            shape_str(&[r.times.len(), self.state_dim])
        )
    }

    /// Pickle support: ``(_rollout_from_bytes, (saved bytes,))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<crate::convert::Reduced<'py>> {
        let f = py.import("safeplan._core")?.getattr("_rollout_from_bytes")?;
        let saved = (&self.rollout, self.state_dim, self.control_dim, self.guarantee);
        Ok((f, (safeplan_core::integrity::seal_value(ROLLOUT_FORMAT, &saved),).into_pyobject(py)?))
    }
}

const ROLLOUT_FORMAT: &[u8; 8] = b"sproll\x00\x01";

/// Rebuild a :class:`Rollout` from the bytes of its ``__reduce__`` (unpickling).
///
/// Raises
/// ------
/// InvalidParameterError
///     ``data`` is not a rollout saved by this version of safeplan, is damaged (its
///     checksum does not match), or decodes to arrays of inconsistent shapes or an unknown
///     guarantee.
#[pyfunction]
pub fn _rollout_from_bytes(data: Vec<u8>) -> PyResult<PyRollout> {
    let (rollout, state_dim, control_dim, guarantee): (Rollout, usize, usize, Option<String>) =
        safeplan_core::integrity::open_value(ROLLOUT_FORMAT, &data, "a rollout").py()?;
    let k = rollout.times.len();
    let consistent = state_dim > 0
        && control_dim > 0
        && k > 0
        && k.checked_mul(state_dim) == Some(rollout.states.len())
        && k.checked_mul(control_dim) == Some(rollout.controls.len());
    let guarantee = match guarantee.as_deref() {
        None => None,
        Some("prior") => Some("prior"),
        Some("confidence") => Some("confidence"),
        Some(_) => return Err(Error::Corrupt("a rollout with an unknown guarantee".into())).py(),
    };
    if !consistent {
        return Err(Error::Corrupt("a rollout whose arrays do not match their shapes".into())).py();
    }
    Ok(PyRollout { rollout, state_dim, control_dim, guarantee })
}

/// The timing of a run of `planner`'s feedback, the core's defaults for what is not given.
pub fn sim_settings(
    planner: &Planner,
    dt_secs: Option<f64>,
    control_period_secs: Option<f64>,
    sensor_period_secs: Option<f64>,
    max_time_secs: Option<f64>,
) -> PyResult<SimSettings> {
    let h = match planner.params() {
        Some(p) => p.step,
        // The step only sets the default control period: an unsolved planner's problem can be
        // flown by another controller at a given period.
        None if control_period_secs.is_some() => 0.0,
        None => return Err(crate::errors::to_py(Error::NotSolved)),
    };
    SimTiming { dt_secs, control_period_secs, sensor_period_secs, max_time_secs }.settings(h).py()
}

/// A native disturbance: `None`, `"adversarial"` (the planner's gradient adversary at its
/// full bound), an [`crate::adversary::PyAdversary`] or a field object; `Ok(None)` for
/// anything else.
pub fn native_disturbance(obj: Option<&Bound<'_, PyAny>>, planner: &Planner) -> PyResult<Option<RolloutDisturbance>> {
    Ok(match obj {
        None => Some(RolloutDisturbance::Zero),
        Some(o) if o.extract::<String>().is_ok_and(|s| s == "adversarial") => Some(RolloutDisturbance::adversarial(planner).py()?),
        Some(o) => match o.cast::<crate::adversary::PyAdversary>() {
            Ok(a) => Some(RolloutDisturbance::Adversary(Box::new(a.get().adversary.clone()))),
            Err(_) => field_of(o).map(RolloutDisturbance::Field),
        },
    })
}

/// The error for a disturbance that is not native.
pub fn not_native() -> PyErr {
    crate::errors::InvalidParameterError::new_err(
        "disturbance must be None, 'adversarial', an Adversary, or a UniformField, VortexField or GridField",
    )
}
