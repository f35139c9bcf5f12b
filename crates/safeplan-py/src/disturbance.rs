//! `DisturbanceBoxes`: a state-dependent disturbance set `D(x) = [low(x), high(x)]` on a grid of
//! positions, the set the planner plays against when the disturbance has been learned.

use numpy::PyArray1;
use pyo3::prelude::*;
use safeplan_core::sets::GridBoxField;

use crate::convert::{array, py_float_sig, py_floats, shape_str, vector, Reduced, VectorPair};
use crate::errors::{DimensionError, IntoPy};

/// A state-dependent disturbance set ``D(x) = [low(x), high(x)]`` (a box per position).
///
/// Boxes are given at the nodes of a regular grid over ``[lower, upper]`` (the position
/// coordinates), interpolated multilinearly in between and clamped outside the grid. Pass
/// it to :class:`Planner` as ``disturbance=``; :meth:`Estimator.disturbance_field` builds
/// one from learned confidence boxes.
///
/// Parameters
/// ----------
/// lower, upper : array_like, shape (k,)
///     Corners of the grid, ``k`` the world's dimension.
/// low, high : array_like, shape (n_1, ..., n_k, p)
///     The box at each grid node, ``low <= high``; ``n_i >= 2``; ``p`` the dynamics'
///     ``disturbance_dim``.
///
/// Raises
/// ------
/// DimensionError
///     Shapes that do not match or fewer than two nodes along an axis.
/// InvalidParameterError
///     Non-finite values, ``low > high`` or ``lower >= upper`` on an axis.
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
                "low and high must have the same shape (n_1, …, n_{k}, P) for a {k}-D grid, got {} and {}",
                shape_str(&l.shape),
                shape_str(&h.shape)
            )));
        }
        let dim = l.shape[k];
        let field = GridBoxField::new(lo, hi, l.shape[..k].to_vec(), l.data, h.data, dim).py()?;
        Ok(PyDisturbanceBoxes { field })
    }

    /// The box ``(low, high)`` at one position.
    ///
    /// Multilinear interpolation of the node boxes, clamped outside the grid.
    ///
    /// Parameters
    /// ----------
    /// position : array_like, shape (k,)
    ///     A position, ``k`` the grid's dimension.
    ///
    /// Returns
    /// -------
    /// low, high : numpy.ndarray of float64, shape (p,)
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``position`` does not have ``k`` coordinates.
    /// InvalidParameterError
    ///     ``position`` holds a value that is not a finite number.
    fn bounds<'py>(&self, py: Python<'py>, position: &Bound<'py, PyAny>) -> PyResult<VectorPair<'py>> {
        let p = vector(position, "position", Some(self.field.lower.len()))?;
        let mut lo = vec![0.0; self.field.dim];
        let mut hi = vec![0.0; self.field.dim];
        self.field.bounds(&p, &mut lo, &mut hi);
        Ok((PyArray1::from_vec(py, lo), PyArray1::from_vec(py, hi)))
    }

    /// ``sup_x max_{d in D(x)} |d|``: the largest corner norm over the grid nodes.
    #[getter]
    fn sup_norm(&self) -> f64 {
        self.field.sup_norm()
    }

    /// Grid nodes per axis.
    #[getter]
    fn shape(&self) -> Vec<usize> {
        self.field.shape.clone()
    }

    /// Dimension ``p`` of the disturbance.
    #[getter]
    fn dim(&self) -> usize {
        self.field.dim
    }

    fn __repr__(&self) -> String {
        let f = &self.field;
        format!(
            "DisturbanceBoxes(lower={}, upper={}, shape={:?}, dim={}, sup_norm={})",
            py_floats(&f.lower),
            py_floats(&f.upper),
            f.shape,
            f.dim,
            py_float_sig(f.sup_norm(), 4)
        )
    }

    /// Pickle support: ``(DisturbanceBoxes, (lower, upper, low, high))``.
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
