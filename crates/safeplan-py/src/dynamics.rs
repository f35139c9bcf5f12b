//! The dynamics classes: `SingleIntegrator`, `LinearDynamics`, `Unicycle`, `DoubleIntegrator`.

use numpy::PyArray2;
use pyo3::prelude::*;
use safeplan_core::dynamics::Dynamics;
use safeplan_core::sets::ControlSet;

use crate::convert::{matrix, to_matrix, vector};
use crate::errors::{DimensionError, IntoPy, InvalidParameterError};
use crate::geometry::{region_of, shape_object};

/// Shared methods of the dynamics classes.
fn rate<'py>(
    d: &Dynamics,
    py: Python<'py>,
    states: &Bound<'py, PyAny>,
    controls: &Bound<'py, PyAny>,
    disturbances: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (n, m, p) = (d.state_dim(), d.control_dim(), d.disturbance_dim());
    let (x, rows, _) = matrix(states, "states", Some(n))?;
    let (u, urows, _) = matrix(controls, "controls", Some(m))?;
    if urows != rows {
        return Err(DimensionError::new_err(format!("controls must have shape ({rows}, {m}), got ({urows}, {m})")));
    }
    let dist = match disturbances {
        Some(obj) => {
            let (w, wrows, _) = matrix(obj, "disturbances", Some(p))?;
            if wrows != rows {
                return Err(DimensionError::new_err(format!("disturbances must have shape ({rows}, {p}), got ({wrows}, {p})")));
            }
            w
        }
        None => vec![0.0; rows * p],
    };
    let mut out = vec![0.0; rows * n];
    for k in 0..rows {
        d.rate(&x[k * n..(k + 1) * n], &u[k * m..(k + 1) * m], &dist[k * p..(k + 1) * p], &mut out[k * n..(k + 1) * n]);
    }
    to_matrix(py, out, n)
}

/// Implements the common `#[pymethods]` of a dynamics class.
macro_rules! dynamics_methods {
    ($ty:ident, { $($own:tt)* }) => {
        #[pymethods]
        impl $ty {
            $($own)*

            /// Dimension of the state.
            #[getter]
            fn state_dim(&self) -> usize {
                self.dynamics.state_dim()
            }

            /// Dimension of a control.
            #[getter]
            fn control_dim(&self) -> usize {
                self.dynamics.control_dim()
            }

            /// Dimension of the disturbance (columns of `E`).
            #[getter]
            fn disturbance_dim(&self) -> usize {
                self.dynamics.disturbance_dim()
            }

            /// `E`, through which the disturbance enters: `(state_dim, disturbance_dim)`.
            #[getter]
            fn disturbance_matrix<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                to_matrix(py, self.dynamics.disturbance_matrix(), self.dynamics.disturbance_dim())
            }

            /// The period of each state coordinate (`None` where it is not periodic).
            #[getter]
            fn periods(&self) -> Vec<Option<f64>> {
                self.dynamics.periods()
            }

            /// The largest disturbance the controls always overcome (`None` when not known in
            /// closed form, as for linear dynamics).
            #[getter]
            fn control_authority(&self) -> Option<f64> {
                self.dynamics.control_authority()
            }

            /// The name of the parameter that is the control authority (`None` with it).
            #[getter]
            fn control_authority_parameter(&self) -> Option<&'static str> {
                self.dynamics.control_authority_parameter()
            }

            /// The rate `g(x, u) + E d` at `(m, state_dim)` states and `(m, control_dim)`
            /// controls; `d = 0` when `disturbances` is omitted.
            #[pyo3(signature = (states, controls, disturbances = None))]
            fn rate<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>, controls: &Bound<'py, PyAny>, disturbances: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                rate(&self.dynamics, py, states, controls, disturbances)
            }

            fn __repr__(&self) -> String {
                repr(&self.dynamics)
            }

            fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (Vec<u8>,))> {
                let f = py.import("safeplan._core")?.getattr("_dynamics_from_bytes")?;
                Ok((f, (postcard::to_allocvec(&self.dynamics).expect("serialisable"),)))
            }
        }
    };
}

fn repr(d: &Dynamics) -> String {
    match d {
        Dynamics::SingleIntegrator { dim, max_speed } => {
            format!("SingleIntegrator(dim={dim}, max_speed={max_speed})")
        }
        Dynamics::Linear { n, m, .. } => format!("LinearDynamics(state_dim={n}, control_dim={m})"),
        Dynamics::Unicycle { speed, max_turn_rate } => format!("Unicycle(speed={speed}, max_turn_rate={max_turn_rate})"),
        Dynamics::DoubleIntegrator { dim, max_accel, max_speed } => {
            format!("DoubleIntegrator(dim={dim}, max_accel={max_accel}, max_speed={max_speed})")
        }
    }
}

/// `ẋ = u + d`, `|u| ≤ max_speed`.
#[pyclass(module = "safeplan._core", name = "SingleIntegrator", frozen, from_py_object)]
#[derive(Clone)]
pub struct PySingleIntegrator {
    pub(crate) dynamics: Dynamics,
}

dynamics_methods!(PySingleIntegrator, {
    #[new]
    #[pyo3(signature = (dim = 2, max_speed = 1.0))]
    fn new(dim: usize, max_speed: f64) -> PyResult<Self> {
        Ok(PySingleIntegrator { dynamics: Dynamics::single_integrator(dim, max_speed).py()? })
    }
});

/// `ẋ = A x + B u + offset + E d`, `u` in `control_set` (a `Ball` or `Box`).
#[pyclass(module = "safeplan._core", name = "LinearDynamics", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyLinearDynamics {
    pub(crate) dynamics: Dynamics,
}

dynamics_methods!(PyLinearDynamics, {
    #[new]
    #[pyo3(signature = (A, B, offset = None, control_set = None, E = None))]
    #[allow(non_snake_case)]
    fn new(
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        offset: Option<&Bound<'_, PyAny>>,
        control_set: Option<&Bound<'_, PyAny>>,
        E: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let (a, rows, cols) = matrix(A, "A", None)?;
        if rows != cols {
            return Err(DimensionError::new_err(format!("A must be square, got ({rows}, {cols})")));
        }
        let (b, brows, m) = matrix(B, "B", None)?;
        if brows != rows {
            return Err(DimensionError::new_err(format!("B must have {rows} rows like A, got {brows}")));
        }
        let offset = match offset {
            Some(o) => vector(o, "offset", Some(rows))?,
            None => vec![0.0; rows],
        };
        let control_set = match control_set {
            Some(c) => ControlSet::from_region(&region_of(c, "control_set")?).py()?,
            None => return Err(InvalidParameterError::new_err("control_set is required: a Ball or a Box of controls")),
        };
        let e = match E {
            Some(e) => {
                let (data, erows, p) = matrix(e, "E", None)?;
                if erows != rows {
                    return Err(DimensionError::new_err(format!("E must have {rows} rows like A, got {erows}")));
                }
                Some((data, p))
            }
            None => None,
        };
        Ok(PyLinearDynamics { dynamics: Dynamics::linear(a, rows, b, m, offset, e, control_set).py()? })
    }

    /// The control set.
    #[getter]
    fn control_set(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let region = match self.dynamics.control_set() {
            ControlSet::Ball { center, radius } => safeplan_core::sets::Region::Ball { center, radius },
            ControlSet::Box { lower, upper } => safeplan_core::sets::Region::Box { lower, upper },
        };
        shape_object(py, &region)
    }
});

/// Planar unicycle at constant speed: state `(x, y, θ)`, control the turn rate.
#[pyclass(module = "safeplan._core", name = "Unicycle", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyUnicycle {
    pub(crate) dynamics: Dynamics,
}

dynamics_methods!(PyUnicycle, {
    #[new]
    #[pyo3(signature = (speed = 1.0, max_turn_rate = 2.0))]
    fn new(speed: f64, max_turn_rate: f64) -> PyResult<Self> {
        Ok(PyUnicycle { dynamics: Dynamics::unicycle(speed, max_turn_rate).py()? })
    }
});

/// Double integrator: state `(p, v)`, control the acceleration.
#[pyclass(module = "safeplan._core", name = "DoubleIntegrator", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyDoubleIntegrator {
    pub(crate) dynamics: Dynamics,
}

dynamics_methods!(PyDoubleIntegrator, {
    #[new]
    #[pyo3(signature = (dim = 2, max_accel = 1.0, max_speed = 1.0))]
    fn new(dim: usize, max_accel: f64, max_speed: f64) -> PyResult<Self> {
        Ok(PyDoubleIntegrator { dynamics: Dynamics::double_integrator(dim, max_accel, max_speed).py()? })
    }
});

/// Reads any dynamics object.
pub fn dynamics_of(obj: &Bound<'_, PyAny>) -> PyResult<Dynamics> {
    if let Ok(d) = obj.extract::<PySingleIntegrator>() {
        return Ok(d.dynamics);
    }
    if let Ok(d) = obj.extract::<PyLinearDynamics>() {
        return Ok(d.dynamics);
    }
    if let Ok(d) = obj.extract::<PyUnicycle>() {
        return Ok(d.dynamics);
    }
    if let Ok(d) = obj.extract::<PyDoubleIntegrator>() {
        return Ok(d.dynamics);
    }
    Err(InvalidParameterError::new_err("dynamics must be a SingleIntegrator, LinearDynamics, Unicycle or DoubleIntegrator"))
}

/// The Python object of a dynamics value.
pub fn dynamics_object(py: Python<'_>, d: &Dynamics) -> PyResult<Py<PyAny>> {
    let dynamics = d.clone();
    Ok(match d {
        Dynamics::SingleIntegrator { .. } => Py::new(py, PySingleIntegrator { dynamics })?.into_any(),
        Dynamics::Linear { .. } => Py::new(py, PyLinearDynamics { dynamics })?.into_any(),
        Dynamics::Unicycle { .. } => Py::new(py, PyUnicycle { dynamics })?.into_any(),
        Dynamics::DoubleIntegrator { .. } => Py::new(py, PyDoubleIntegrator { dynamics })?.into_any(),
    })
}

/// Unpickles a dynamics object.
#[pyfunction]
pub fn _dynamics_from_bytes(py: Python<'_>, data: Vec<u8>) -> PyResult<Py<PyAny>> {
    let d: Dynamics =
        postcard::from_bytes(&data).map_err(|e| InvalidParameterError::new_err(format!("not a saved dynamics object: {e}")))?;
    dynamics_object(py, &d)
}
