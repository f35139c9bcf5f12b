//! `HoldRule`: the core's rule of holding the last certified input, for controllers driven
//! from Python.

use numpy::PyArray1;
use pyo3::prelude::*;
use safeplan_core::sim::feedback::HoldRule;

use crate::convert::vector;

/// Holds the last certified input until the step it was certified for has elapsed.
#[pyclass(module = "safeplan._core", name = "HoldRule")]
#[derive(Default)]
pub struct PyHoldRule {
    rule: HoldRule,
}

#[pymethods]
impl PyHoldRule {
    #[new]
    fn new() -> Self {
        PyHoldRule::default()
    }

    /// The input to apply at `t` given the feedback's `control` there, its guaranteed time to
    /// goal `value` and the certifying game's step `step_secs`.
    fn apply<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        value: f64,
        control: &Bound<'py, PyAny>,
        step_secs: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let u = vector(control, "control", None)?;
        Ok(PyArray1::from_vec(py, self.rule.apply(t, value, u, step_secs)))
    }

    /// Forgets the held input.
    fn reset(&mut self) {
        self.rule.reset();
    }

    fn __repr__(&self) -> String {
        "HoldRule()".into()
    }
}
