//! `DisturbanceBoxes`: a state-dependent disturbance set `D(x) = [low(x), high(x)]` on a grid of
//! positions, optionally intersected with the prior ball, the set the planner plays against when
//! the disturbance has been learned.

use numpy::PyArray1;
use pyo3::prelude::*;
use safeplan_core::sets::{DisturbanceSet, GridBoxField};

use crate::convert::{array, py_float_sig, py_floats, shape_str, vector, Reduced, VectorPair};
use crate::errors::{DimensionError, IntoPy};

/// A state-dependent disturbance set ``D(x) = [low(x), high(x)] ∩ {|d| <= R}``.
///
/// Boxes are given at the nodes of a regular grid over ``[lower, upper]`` (the position
/// coordinates), interpolated multilinearly in between and clamped outside the grid, and,
/// with ``prior_bound=R``, intersected with the prior ball at every position: the set is
/// then never looser than the prior, and the planner's robust max runs over the vertices of
/// the intersection (in the plane, the box clipped by the polygon that stands for the ball
/// in the prior's game), not over the box's corners. Pass it to :class:`Planner` as
/// ``disturbance=``; :meth:`Estimator.disturbance_field` builds one from learned sets.
///
/// Parameters
/// ----------
/// lower, upper : array_like, shape (k,)
///     Corners of the grid, ``k`` the world's dimension.
/// low, high : array_like, shape (n_1, ..., n_k, p)
///     The box at each grid node, ``low <= high``; ``n_i >= 2``; ``p`` the dynamics'
///     ``disturbance_dim``.
/// prior_bound : float, optional
///     The prior ``R``: intersect every box with ``|d| <= R``.
///
/// Raises
/// ------
/// DimensionError
///     Shapes that do not match or fewer than two nodes along an axis.
/// InvalidParameterError
///     Non-finite values, ``low > high``, ``lower >= upper`` on an axis, a negative
///     ``prior_bound``, or a node box that misses the prior ball.
#[pyclass(module = "safeplan._core", name = "DisturbanceBoxes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyDisturbanceBoxes {
    pub(crate) field: GridBoxField,
}

impl PyDisturbanceBoxes {
    /// The set for a planner whose ball polygon has `directions` sides.
    pub(crate) fn set_for(&self, directions: usize) -> DisturbanceSet {
        let mut field = self.field.clone();
        if let Some(b) = field.ball.as_mut() {
            b.directions = directions;
        }
        DisturbanceSet::Grid(field)
    }
}

#[pymethods]
impl PyDisturbanceBoxes {
    #[new]
    #[pyo3(signature = (lower, upper, low, high, prior_bound = None))]
    fn new(
        lower: &Bound<'_, PyAny>,
        upper: &Bound<'_, PyAny>,
        low: &Bound<'_, PyAny>,
        high: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::optional_real)] prior_bound: Option<f64>,
    ) -> PyResult<Self> {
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
        let mut field = GridBoxField::new(lo, hi, l.shape[..k].to_vec(), l.data, h.data, dim).py()?;
        if let Some(r) = prior_bound {
            field = field.with_ball(r, 8).py()?;
        }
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

    /// Whether ``d`` lies in the set at ``position`` (box and ball, relative slack 1e-9).
    ///
    /// Parameters
    /// ----------
    /// position : array_like, shape (k,)
    ///     A position, ``k`` the grid's dimension.
    /// d : array_like, shape (p,)
    ///     A disturbance.
    ///
    /// Returns
    /// -------
    /// bool
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``position`` or ``d`` of the wrong length.
    /// InvalidParameterError
    ///     A value that is not a finite number.
    fn contains(&self, position: &Bound<'_, PyAny>, d: &Bound<'_, PyAny>) -> PyResult<bool> {
        let p = vector(position, "position", Some(self.field.lower.len()))?;
        let v = vector(d, "d", Some(self.field.dim))?;
        Ok(self.field.contains(&p, &v))
    }

    /// ``sup_x max_{d in D(x)} |d|``: the largest corner norm over the grid nodes, at most
    /// :attr:`prior_bound`.
    #[getter]
    fn sup_norm(&self) -> f64 {
        self.field.sup_norm()
    }

    /// The prior ``R`` the boxes are intersected with (``None``: the boxes alone).
    #[getter]
    fn prior_bound(&self) -> Option<f64> {
        self.field.ball.map(|b| b.radius)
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
            "DisturbanceBoxes(lower={}, upper={}, shape={:?}, dim={}, sup_norm={}{})",
            py_floats(&f.lower),
            py_floats(&f.upper),
            f.shape,
            f.dim,
            py_float_sig(f.sup_norm(), 4),
            f.ball.map(|b| format!(", prior_bound={}", py_float_sig(b.radius, 4))).unwrap_or_default()
        )
    }

    /// Pickle support: ``(DisturbanceBoxes, (lower, upper, low, high, prior_bound))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        let f = &self.field;
        let cls = py.import("safeplan._core")?.getattr("DisturbanceBoxes")?;
        let np = py.import("numpy")?;
        let mut shape = f.shape.clone();
        shape.push(f.dim);
        let low = np.call_method1("reshape", (PyArray1::from_slice(py, &f.low), shape.clone()))?;
        let high = np.call_method1("reshape", (PyArray1::from_slice(py, &f.high), shape))?;
        let args = (f.lower.clone(), f.upper.clone(), low, high, f.ball.map(|b| b.radius)).into_pyobject(py)?;
        Ok((cls, args))
    }
}
