//! `Adversary` and `adversaries`: the core's adversary suite for Python.

use numpy::PyArray2;
use pyo3::prelude::*;
use safeplan_core::sim::adversary::{suite, Adversary, AdversaryKind, SuiteOptions, DEFAULT_SCALE};

use crate::convert::{matrix, py_float, to_matrix};
use crate::errors::{DimensionError, IntoPy, InvalidParameterError};
use crate::planner::PyPlanner;
use safeplan_core::integrity::{open_value, seal_value};

/// One admissible disturbance of a planner's disturbance set, from :func:`adversaries`.
///
/// Every value it takes lies in the set it was built for: ``|d| <= scale * r`` for a ball
/// ``|d| <= r``; inside the box ``D(x)`` at the position (shrunk by ``scale`` about its
/// centre) for a :class:`DisturbanceBoxes` set. Pass it as the disturbance of
/// :meth:`Planner.rollout`, :func:`safeplan.simulate` or :func:`safeplan.monte_carlo`. It
/// pickles; the gradient member pickles its planner along.
///
/// Kinds (:attr:`kind`):
///
/// * ``"constant"``: one extreme direction everywhere (a ball's circumscribed-polygon vertex
///   or edge-midpoint direction, ``vertex-j`` / ``edge-j``; in other dimensions cube corners
///   and axes; a box's vertex ``j``, bit ``i`` of ``j`` picking the upper bound of
///   component ``i``).
/// * ``"obstacle_seeking"``: full extent toward the nearest point of the obstacles or of the
///   workspace boundary.
/// * ``"bang_bang"``: switching between two extreme directions (opposite, or perpendicular)
///   every period.
/// * ``"random"``: a fresh seeded value every period, uniform in the set or on its boundary.
/// * ``"gradient"``: full extent along ``E^T grad T`` of the planner's own time to goal,
///   re-aimed every control period (the ``"adversarial"`` disturbance, at ``scale``); in a
///   rollout it follows the planner being flown.
#[pyclass(module = "safeplan._core", name = "Adversary", frozen)]
pub struct PyAdversary {
    pub(crate) adversary: Adversary,
    /// The planner of a gradient member, for direct calls.
    planner: Option<Py<PyPlanner>>,
}

#[pymethods]
impl PyAdversary {
    /// The member's name, unique within a suite (``"vertex-0"``, ``"gradient"``, ...).
    #[getter]
    fn name(&self) -> &str {
        self.adversary.name()
    }

    /// The kind: ``"constant"``, ``"obstacle_seeking"``, ``"bang_bang"``, ``"random"`` or
    /// ``"gradient"``.
    #[getter]
    fn kind(&self) -> &'static str {
        self.adversary.kind_name()
    }

    /// Fraction of the set's extent used, in ``(0, 1]``.
    #[getter]
    fn scale(&self) -> f64 {
        self.adversary.scale()
    }

    /// Dimension ``p`` of the disturbance.
    #[getter]
    fn dim(&self) -> usize {
        self.adversary.dim()
    }

    /// The disturbance at time ``t`` at each position.
    ///
    /// Parameters
    /// ----------
    /// t : float
    ///     Time in seconds since the start of the run.
    /// positions : array_like, shape (m, k)
    ///     One per row; the first ``position_dim`` coordinates are used. The gradient member
    ///     needs whole states of its planner, ``k = state_dim``.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of float64, shape (m, dim)
    ///     The disturbance at each row.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``positions`` has fewer columns than the position dimension (the state dimension
    ///     for the gradient member).
    /// InvalidParameterError
    ///     ``positions`` holds a value that is not a finite number, or ``t`` is not finite.
    /// NotFittedError
    ///     The gradient member's planner has no solution.
    fn __call__<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::real)] t: f64,
        positions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        if !t.is_finite() {
            return Err(InvalidParameterError::new_err(format!("t must be finite, got {t}")));
        }
        let (data, m, k) = matrix(positions, "positions", None)?;
        let p = self.adversary.dim();
        let mut out = vec![0.0; m * p];
        if matches!(self.adversary.kind(), AdversaryKind::Gradient) {
            let planner = self.planner.as_ref().ok_or_else(|| InvalidParameterError::new_err("this gradient adversary has no planner"))?;
            let planner = planner.get().view();
            let n = planner.problem().state_dim();
            if k != n {
                return Err(DimensionError::new_err(format!("positions must have shape (m, {n}) (whole states), got ({m}, {k})")));
            }
            for (row, o) in data.chunks(k).zip(out.chunks_mut(p)) {
                self.adversary.gradient_at(&planner, row, o).py()?;
            }
        } else {
            let pd = self.adversary.position_dim();
            if k < pd {
                return Err(DimensionError::new_err(format!("positions must have shape (m, k) with k >= {pd}, got ({m}, {k})")));
            }
            for (row, o) in data.chunks(k).zip(out.chunks_mut(p)) {
                self.adversary.eval(t, row, o).py()?;
            }
        }
        to_matrix(py, out, p)
    }

    fn __repr__(&self) -> String {
        format!(
            "Adversary(name='{}', kind='{}', scale={})",
            self.adversary.name(),
            self.adversary.kind_name(),
            py_float(self.adversary.scale())
        )
    }

    /// Pickle support: ``(_adversary_from_bytes, (saved bytes, planner or None))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<crate::convert::Reduced<'py>> {
        let f = py.import("safeplan._core")?.getattr("_adversary_from_bytes")?;
        let bytes = seal_value(ADVERSARY_FORMAT, &self.adversary);
        let planner = self.planner.as_ref().map(|p| p.clone_ref(py));
        Ok((f, (bytes, planner).into_pyobject(py)?))
    }
}

/// The envelope of a pickled adversary (format tag and version; a CRC-32 at the end).
const ADVERSARY_FORMAT: &[u8; 8] = b"spadvr\x00\x01";

/// Rebuild an adversary from the bytes of its ``__reduce__`` (unpickling).
///
/// Raises
/// ------
/// InvalidParameterError
///     ``data`` is not an adversary saved by this version of safeplan, or is damaged (its
///     checksum does not match).
#[pyfunction]
#[pyo3(signature = (data, planner = None))]
pub fn _adversary_from_bytes(data: Vec<u8>, planner: Option<Py<PyPlanner>>) -> PyResult<PyAdversary> {
    let adversary: Adversary = open_value(ADVERSARY_FORMAT, &data, "an adversary").py()?;
    Ok(PyAdversary { adversary, planner })
}

/// The adversary suite against a planner's disturbance set.
///
/// Every member is admissible for the planner's set (see :class:`Adversary`); together they
/// are what a certificate (a finite :meth:`Planner.time_to_goal`) is judged against: from a
/// certified start the feedback must reach the goal without collision under each of them.
/// The list is deterministic, in this order with unique names: the constant extreme
/// directions (``vertex-j`` and ``edge-j`` for a ball in the plane, ``corner-j`` and
/// ``axis-j`` in other dimensions, ``vertex-j`` of a box set), ``obstacle-seeking`` (only when
/// the disturbance has the position's dimension), ``bang-bang`` (opposite directions) and
/// ``bang-bang-perpendicular``, ``random-s`` and ``random-boundary-s`` for each seed ``s``,
/// and ``gradient``.
///
/// Parameters
/// ----------
/// planner : Planner
///     A solved planner.
/// scale : float, default 0.99, keyword-only
///     Fraction of the set's extent used, in ``(0, 1]``.
/// period_secs : float, optional, keyword-only
///     Period of the switching and random members; default the planner's step ``h`` for
///     bang-bang and ``h / 2`` for the random members.
/// seeds : sequence of int, default (0, 1, 2), keyword-only
///     Seeds of the random members, distinct.
///
/// Returns
/// -------
/// list of Adversary
///
/// Raises
/// ------
/// NotFittedError
///     The planner has not been solved.
/// InvalidParameterError
///     ``scale`` outside ``(0, 1]``, a non-positive period, or repeated seeds.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> suite = sp.adversaries(planner)  # doctest: +SKIP
/// >>> [a.name for a in suite][:2]  # doctest: +SKIP
/// ['vertex-0', 'vertex-1']
#[pyfunction]
#[pyo3(signature = (planner, *, scale = DEFAULT_SCALE, period_secs = None, seeds = vec![0, 1, 2]),
    text_signature = "(planner, *, scale=0.99, period_secs=None, seeds=(0, 1, 2))")]
pub fn adversaries(
    py: Python<'_>,
    planner: Bound<'_, PyPlanner>,
    #[pyo3(from_py_with = crate::convert::real)] scale: f64,
    #[pyo3(from_py_with = crate::convert::optional_real)] period_secs: Option<f64>,
    seeds: Vec<u64>,
) -> PyResult<Vec<PyAdversary>> {
    let members = suite(&planner.get().view(), &SuiteOptions { scale, period_secs, seeds }).py()?;
    let handle = planner.unbind();
    Ok(members
        .into_iter()
        .map(|adversary| {
            let planner = matches!(adversary.kind(), AdversaryKind::Gradient).then(|| handle.clone_ref(py));
            PyAdversary { adversary, planner }
        })
        .collect())
}
