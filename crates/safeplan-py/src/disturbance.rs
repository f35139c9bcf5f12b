//! `DisturbanceBoxes`: a state-dependent disturbance set `D(x) = [low(x), high(x)]` on a grid of
//! positions, the set the planner plays against when the disturbance has been learned.

use numpy::PyArray1;
use pyo3::prelude::*;
use safeplan_core::sets::GridBoxField;

use crate::convert::{array, vector, Reduced, VectorPair};
use crate::errors::{DimensionError, IntoPy};

/// Boxes `[low, high]` of shape `(n_1, …, n_k, P)` at the nodes of a regular grid over
/// `[lower, upper]` (k position coordinates), multilinear in between and clamped outside.
#[pyclass(module = "safeplan._core", name = "DisturbanceBoxes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyDisturbanceBoxes {
    pub(crate) field: GridBoxField,
}

#[pymethods]
impl PyDisturbanceBoxes {
    #[new]
    fn new(lower: &Bound<'_, PyAny>, upper: &Bound<'_, PyAny>, low: &Bound<'_, PyAny>, high: &Bound<'_, PyAny>) -> PyResult<Self> {
        let lo = vector(lower, "lower", None)?;
        let hi = vector(upper, "upper", Some(lo.len()))?;
        let l = array(low, "low")?;
        let h = array(high, "high")?;
        let k = lo.len();
        if l.shape.len() != k + 1 || h.shape != l.shape {
            return Err(DimensionError::new_err(format!(
                "low and high must have the same shape (n_1, …, n_{k}, P) for a {k}-D grid, got {:?} and {:?}",
                l.shape, h.shape
            )));
        }
        let dim = l.shape[k];
        let field = GridBoxField::new(lo, hi, l.shape[..k].to_vec(), l.data, h.data, dim).py()?;
        Ok(PyDisturbanceBoxes { field })
    }

    /// The box at one position: `(low, high)`, each `(P,)`.
    fn bounds<'py>(&self, py: Python<'py>, position: &Bound<'py, PyAny>) -> PyResult<VectorPair<'py>> {
        let p = vector(position, "position", Some(self.field.lower.len()))?;
        let mut lo = vec![0.0; self.field.dim];
        let mut hi = vec![0.0; self.field.dim];
        self.field.bounds(&p, &mut lo, &mut hi);
        Ok((PyArray1::from_vec(py, lo), PyArray1::from_vec(py, hi)))
    }

    /// `sup_x max_{d ∈ D(x)} |d|`.
    #[getter]
    fn sup_norm(&self) -> f64 {
        self.field.sup_norm()
    }

    /// Grid points per axis.
    #[getter]
    fn shape(&self) -> Vec<usize> {
        self.field.shape.clone()
    }

    /// Dimension P of the disturbance.
    #[getter]
    fn dim(&self) -> usize {
        self.field.dim
    }

    fn __repr__(&self) -> String {
        format!("DisturbanceBoxes(shape={:?}, dim={}, sup_norm={:.4})", self.field.shape, self.field.dim, self.field.sup_norm())
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        let f = &self.field;
        let cls = py.import("safeplan._core")?.getattr("DisturbanceBoxes")?;
        let np = py.import("numpy")?;
        let mut shape = f.shape.clone();
        shape.push(f.dim);
        let low = np.call_method1("reshape", (PyArray1::from_slice(py, &f.low), shape.clone()))?;
        let high = np.call_method1("reshape", (PyArray1::from_slice(py, &f.high), shape))?;
        let args = (f.lower.clone(), f.upper.clone(), low, high).into_pyobject(py)?;
        Ok((cls, args))
    }
}
