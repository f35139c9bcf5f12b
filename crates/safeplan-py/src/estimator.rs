//! `Lssvm`: the fitted LS-SVM disturbance model of the core, behind `safeplan.Estimator`
//! (which adds scikit-learn's conventions in Python). Work runs with the GIL released.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use safeplan_core::estimator::{Estimator, EstimatorSettings, FittedEstimator, IntervalVariance, PilotBandwidth};

use safeplan_core::learned_set::{self, Calibration, LearnedSetSettings};

use crate::convert::{matrix, to_matrix, vector, MatrixPair, Reduced};
use crate::disturbance::PyDisturbanceBoxes;
use crate::errors::IntoPy;

/// How often a running fit checks for Ctrl-C.
const SIGNAL_EVERY: Duration = Duration::from_millis(50);

/// Query points per piece of work between checks for Ctrl-C.
const QUERY_CHUNK: usize = 2048;

/// The native LS-SVM fit behind :class:`safeplan.Estimator` (use that instead).
///
/// All arrays are 2-D: points ``(m, p)`` in, values ``(m, q)`` out. The work runs with
/// the GIL released and answers Ctrl-C between chunks of 2048 points; ``fit`` runs on a
/// worker thread and answers Ctrl-C within about 50 ms, the worker stopping at its next
/// check (within one eigendecomposition) and its result dropped.
#[pyclass(module = "safeplan._core", name = "Lssvm", frozen)]
pub struct PyLssvm {
    inner: FittedEstimator,
}

// The signatures' default `min_samples = 30` is the core's.
const _: () = assert!(learned_set::MIN_SAMPLES == 30);

/// The set rule's settings from the keyword arguments of the `learned_*` methods.
fn set_settings(
    alpha: f64,
    coverage_radius: Option<f64>,
    lipschitz: Option<Vec<f64>>,
    calibrate: bool,
    min_samples: usize,
) -> PyResult<LearnedSetSettings> {
    let settings = LearnedSetSettings { alpha, coverage_radius, lipschitz, calibrate, min_samples, ..Default::default() };
    settings.validate().py()?;
    Ok(settings)
}

/// A calibration as a dict.
fn calibration_dict<'py>(py: Python<'py>, cal: &Calibration) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("coverage_radius", cal.coverage_radius)?;
    d.set_item("lipschitz", cal.lipschitz.clone())?;
    d.set_item("conformal", cal.conformal.clone())?;
    d.set_item("samples", cal.samples)?;
    d.set_item("refused", cal.refused.clone())?;
    d.set_item("suspect", cal.suspect.iter().filter(|s| **s).count())?;
    Ok(d)
}

fn range(value: Option<(f64, f64)>) -> Option<[f64; 2]> {
    value.map(|(a, b)| [a, b])
}

impl PyLssvm {
    /// Evaluates `f` on the points in chunks, releasing the GIL and answering Ctrl-C between them.
    fn chunked<'py, T: Send>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        f: impl Fn(&FittedEstimator, &[f64]) -> safeplan_core::Result<T> + Sync,
        mut gather: impl FnMut(T),
    ) -> PyResult<usize> {
        let p = self.inner.input_dim();
        let (data, m, _) = matrix(x, "X", Some(p))?;
        if m == 0 {
            gather(f(&self.inner, &[]).py()?);
        }
        for chunk in data.chunks(QUERY_CHUNK * p) {
            let inner = &self.inner;
            gather(py.detach(|| f(inner, chunk)).py()?);
            py.check_signals()?;
        }
        Ok(m)
    }

    fn values<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        f: impl Fn(&FittedEstimator, &[f64]) -> safeplan_core::Result<Vec<f64>> + Sync,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut out = Vec::new();
        self.chunked(py, x, f, |v| out.extend(v))?;
        to_matrix(py, out, self.inner.output_dim())
    }

    fn band<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        f: impl Fn(&FittedEstimator, &[f64]) -> safeplan_core::Result<(Vec<f64>, Vec<f64>)> + Sync,
    ) -> PyResult<MatrixPair<'py>> {
        let (mut lo, mut hi) = (Vec::new(), Vec::new());
        self.chunked(py, x, f, |(l, h)| {
            lo.extend(l);
            hi.extend(h);
        })?;
        let q = self.inner.output_dim();
        Ok((to_matrix(py, lo, q)?, to_matrix(py, hi, q)?))
    }
}

#[pymethods]
impl PyLssvm {
    /// Fit; see :meth:`safeplan.Estimator.fit` for the parameters and errors.
    #[staticmethod]
    #[pyo3(signature = (x, y, *, regularization = None, bandwidth = None, heteroscedastic = None,
        share_hyperparameters = None, interval_variance = None, pilot = None,
        regularization_range = None, bandwidth_range = None))]
    #[allow(clippy::too_many_arguments)]
    fn fit(
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::optional_real)] regularization: Option<f64>,
        #[pyo3(from_py_with = crate::convert::optional_real)] bandwidth: Option<f64>,
        heteroscedastic: Option<bool>,
        share_hyperparameters: Option<bool>,
        interval_variance: Option<&str>,
        pilot: Option<&str>,
        regularization_range: Option<(f64, f64)>,
        bandwidth_range: Option<(f64, f64)>,
    ) -> PyResult<Self> {
        let defaults = EstimatorSettings::default();
        let settings = EstimatorSettings {
            regularization,
            bandwidth,
            heteroscedastic: heteroscedastic.unwrap_or(defaults.heteroscedastic),
            share_hyperparameters: share_hyperparameters.unwrap_or(defaults.share_hyperparameters),
            interval_variance: interval_variance.map_or(Ok(defaults.interval_variance), IntervalVariance::parse).py()?,
            pilot_bandwidth: pilot.map_or(Ok(defaults.pilot_bandwidth), PilotBandwidth::parse).py()?,
            regularization_range: range(regularization_range).unwrap_or(defaults.regularization_range),
            bandwidth_range: range(bandwidth_range),
        };
        let (xd, n, p) = matrix(x, "X", None)?;
        let (yd, ny, q) = matrix(y, "y", None)?;
        if ny != n {
            return Err(crate::errors::DimensionError::new_err(format!("X and y must have the same number of samples, got {n} and {ny}")));
        }
        let inner = fit_interruptibly(py, xd, n, p, yd, q, settings)?;
        Ok(PyLssvm { inner })
    }

    /// The defaults of the fit's options, by the name :class:`safeplan.Estimator` gives them.
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``heteroscedastic``, ``share_hyperparameters``, ``interval_variance``, ``pilot``,
    ///     ``regularization_range`` and ``bandwidth_range`` (``None``: from the data).
    #[staticmethod]
    fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = EstimatorSettings::default();
        let out = PyDict::new(py);
        out.set_item("heteroscedastic", d.heteroscedastic)?;
        out.set_item("share_hyperparameters", d.share_hyperparameters)?;
        out.set_item("interval_variance", d.interval_variance.name())?;
        out.set_item("pilot", d.pilot_bandwidth.name())?;
        out.set_item("regularization_range", (d.regularization_range[0], d.regularization_range[1]))?;
        out.set_item("bandwidth_range", d.bandwidth_range.map(|r| (r[0], r[1])))?;
        Ok(out)
    }

    /// ``d̂(x)``, shape ``(m, q)``.
    fn predict<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.values(py, x, |e, c| e.predict(c))
    }

    /// The estimated smoothing bias, shape ``(m, q)``.
    fn bias_correction<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.values(py, x, |e, c| e.bias_correction(c))
    }

    /// The noise variance ``σ̂²(x)``, shape ``(m, q)``.
    fn noise_variance<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.values(py, x, |e, c| e.noise_variance(c))
    }

    /// The standard error of the interval centre, shape ``(m, q)``.
    fn standard_error<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.values(py, x, |e, c| e.standard_error(c))
    }

    /// Distance to the nearest training input, shape ``(m, 1)``.
    fn nearest_data_distance<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut out = Vec::new();
        self.chunked(py, x, |e, c| e.nearest_data_distance(c), |v| out.extend(v))?;
        to_matrix(py, out, 1)
    }

    /// Bias-corrected confidence band ``(lower, upper)``, each ``(m, q)``.
    #[pyo3(signature = (x, alpha, simultaneous))]
    fn confidence_interval<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::real)] alpha: f64,
        simultaneous: bool,
    ) -> PyResult<MatrixPair<'py>> {
        if simultaneous {
            // The Šidák level counts every point, so the whole batch is one piece of work.
            let p = self.inner.input_dim();
            let (data, _, _) = matrix(x, "X", Some(p))?;
            let inner = &self.inner;
            let (lo, hi) = py.detach(|| inner.confidence_interval(&data, alpha, true)).py()?;
            let q = self.inner.output_dim();
            return Ok((to_matrix(py, lo, q)?, to_matrix(py, hi, q)?));
        }
        self.band(py, x, |e, c| e.confidence_interval(c, alpha, false))
    }

    /// Prediction band ``(lower, upper)``, each ``(m, q)``.
    fn prediction_interval<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::real)] alpha: f64,
    ) -> PyResult<MatrixPair<'py>> {
        self.band(py, x, |e, c| e.prediction_interval(c, alpha))
    }

    /// Smoother rows ``l(x)`` of one output, shape ``(m, n)``.
    fn smoother_rows<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>, output: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.inner.input_dim();
        let (data, _, _) = matrix(x, "X", Some(p))?;
        let inner = &self.inner;
        let rows = py.detach(|| inner.smoother_rows(&data, output)).py()?;
        to_matrix(py, rows, self.inner.n_samples())
    }

    /// The learned-set rule's calibration (see :meth:`safeplan.Estimator.set_calibration`).
    #[pyo3(signature = (*, alpha, coverage_radius = None, lipschitz = None, calibrate = true, min_samples = 30))]
    fn set_calibration<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::real)] alpha: f64,
        #[pyo3(from_py_with = crate::convert::optional_real)] coverage_radius: Option<f64>,
        lipschitz: Option<Vec<f64>>,
        calibrate: bool,
        min_samples: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = set_settings(alpha, coverage_radius, lipschitz, calibrate, min_samples)?;
        let inner = &self.inner;
        let cal = py.detach(|| learned_set::calibrate(inner, &settings)).py()?;
        calibration_dict(py, &cal)
    }

    /// Learned sets at points: ``(low, high, covered, calibration)`` (see
    /// :meth:`safeplan.Estimator.disturbance_boxes`).
    #[pyo3(signature = (x, prior_bound, *, alpha, coverage_radius = None, lipschitz = None, calibrate = true, min_samples = 30))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn learned_sets<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::real)] prior_bound: f64,
        #[pyo3(from_py_with = crate::convert::real)] alpha: f64,
        #[pyo3(from_py_with = crate::convert::optional_real)] coverage_radius: Option<f64>,
        lipschitz: Option<Vec<f64>>,
        calibrate: bool,
        min_samples: usize,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Vec<bool>, Bound<'py, PyDict>)> {
        let settings = set_settings(alpha, coverage_radius, lipschitz, calibrate, min_samples)?;
        let (data, _, _) = matrix(x, "X", Some(self.inner.input_dim()))?;
        let inner = &self.inner;
        let (sets, cal) = py
            .detach(|| {
                let cal = learned_set::calibrate(inner, &settings)?;
                learned_set::node_sets(inner, &cal, &data, prior_bound, alpha).map(|s| (s, cal))
            })
            .py()?;
        let q = self.inner.output_dim();
        Ok((to_matrix(py, sets.low, q)?, to_matrix(py, sets.high, q)?, sets.covered, calibration_dict(py, &cal)?))
    }

    /// The learned set on a grid: ``(boxes, covered, calibration)`` (see
    /// :meth:`safeplan.Estimator.disturbance_field`).
    #[pyo3(signature = (lower, upper, shape, prior_bound, *, alpha, coverage_radius = None, lipschitz = None, calibrate = true, min_samples = 30))]
    #[allow(clippy::too_many_arguments)]
    fn learned_field<'py>(
        &self,
        py: Python<'py>,
        lower: &Bound<'py, PyAny>,
        upper: &Bound<'py, PyAny>,
        shape: Vec<usize>,
        #[pyo3(from_py_with = crate::convert::real)] prior_bound: f64,
        #[pyo3(from_py_with = crate::convert::real)] alpha: f64,
        #[pyo3(from_py_with = crate::convert::optional_real)] coverage_radius: Option<f64>,
        lipschitz: Option<Vec<f64>>,
        calibrate: bool,
        min_samples: usize,
    ) -> PyResult<(PyDisturbanceBoxes, Vec<bool>, Bound<'py, PyDict>)> {
        let settings = set_settings(alpha, coverage_radius, lipschitz, calibrate, min_samples)?;
        let k = self.inner.input_dim();
        let lo = vector(lower, "lower", Some(k))?;
        let hi = vector(upper, "upper", Some(k))?;
        let inner = &self.inner;
        // The planner's polygon for the ball is set from its own settings when the set is used.
        let set = py.detach(|| learned_set::learned_field(inner, &lo, &hi, &shape, prior_bound, 8, &settings)).py()?;
        let cal = calibration_dict(py, &set.calibration)?;
        Ok((PyDisturbanceBoxes { field: set.field }, set.covered, cal))
    }

    /// Closed-form leave-one-out residuals, shape ``(n, q)``.
    fn loo_residuals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(py, self.inner.loo_residuals(), self.inner.output_dim())
    }

    /// The fit at the training inputs, shape ``(n, q)``.
    fn fitted_values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(py, self.inner.fitted_values(), self.inner.output_dim())
    }

    /// Support values ``α``, shape ``(n, q)``.
    fn dual_coef<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(py, self.inner.alpha(), self.inner.output_dim())
    }

    /// Intercept ``b`` of each output.
    fn intercept(&self) -> Vec<f64> {
        self.inner.bias()
    }

    /// ``γ`` of each output.
    fn regularization(&self) -> Vec<f64> {
        self.inner.regularization()
    }

    /// ``σ`` of each output.
    fn bandwidth(&self) -> Vec<f64> {
        self.inner.bandwidth()
    }

    /// Per output: ``main``, ``pilot``, ``variance`` (``(γ, σ)`` or None), ``loo_score``.
    fn hyperparameters<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner
            .hyperparameters()
            .into_iter()
            .map(|h| {
                let d = PyDict::new(py);
                d.set_item("main", h.main)?;
                d.set_item("pilot", h.pilot)?;
                d.set_item("variance", h.variance)?;
                d.set_item("loo_score", h.loo_score)?;
                Ok(d)
            })
            .collect()
    }

    /// Training inputs, shape ``(n, p)``.
    fn training_inputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(py, self.inner.training_inputs().to_vec(), self.inner.input_dim())
    }

    /// The fit's dimensions ``(n, p, q)``: samples, inputs, outputs.
    #[getter]
    fn shape(&self) -> (usize, usize, usize) {
        (self.inner.n_samples(), self.inner.input_dim(), self.inner.output_dim())
    }

    /// Pickle support: ``(_lssvm_from_bytes, (saved bytes,))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        let f = py.import("safeplan._core")?.getattr("_lssvm_from_bytes")?;
        let args = PyTuple::new(py, [self.inner.to_bytes()])?;
        Ok((f, args))
    }

    fn __repr__(&self) -> String {
        format!("Lssvm(n={}, p={}, q={})", self.inner.n_samples(), self.inner.input_dim(), self.inner.output_dim())
    }
}

/// Runs the core's fit on a worker thread and answers Ctrl-C every [`SIGNAL_EVERY`] while it
/// runs: the first signal returns `KeyboardInterrupt` at once and tells the worker to stop at its
/// next check (between eigendecompositions and factorisations), whose result is then dropped.
fn fit_interruptibly(
    py: Python<'_>,
    x: Vec<f64>,
    n: usize,
    p: usize,
    y: Vec<f64>,
    q: usize,
    settings: EstimatorSettings,
) -> PyResult<FittedEstimator> {
    let stop = Arc::new(AtomicBool::new(false));
    let (sender, receiver) = mpsc::channel();
    let flag = Arc::clone(&stop);
    std::thread::Builder::new()
        .name("safeplan-fit".into())
        .spawn(move || {
            let stopped = || flag.load(Ordering::Relaxed);
            // The receiver is gone when the caller was interrupted: nothing to deliver.
            let _ = sender.send(Estimator::fit_with_stop(&x, n, p, &y, q, &settings, &stopped));
        })
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("could not start the fit's thread: {e}")))?;
    let mut receiver = receiver;
    loop {
        // The receiver is not `Sync`: it travels into the GIL-free wait and back.
        let (got, back) = py.detach(move || (receiver.recv_timeout(SIGNAL_EVERY), receiver));
        receiver = back;
        match got {
            Ok(result) => return result.py(),
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(pyo3::exceptions::PyRuntimeError::new_err("the fit's thread ended without a result (a bug: please report it)"));
            }
        }
    }
}

/// Rebuild an LS-SVM from the bytes of its ``__reduce__`` (unpickling). The bytes leave out
/// the smoother matrices, which are refactored here from the training inputs (the two
/// factorisations of a fit at fixed hyperparameters), with the GIL released.
///
/// Raises
/// ------
/// InvalidParameterError
///     ``bytes`` is not an estimator saved by this version of safeplan, is damaged (its
///     checksum does not match) or is inconsistent (arrays, numbers or a fit that a fit
///     cannot have produced).
#[pyfunction]
pub fn _lssvm_from_bytes(py: Python<'_>, bytes: Vec<u8>) -> PyResult<PyLssvm> {
    Ok(PyLssvm { inner: py.detach(|| FittedEstimator::from_bytes(&bytes)).py()? })
}
