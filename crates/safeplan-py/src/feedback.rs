//! `HoldRule`: the core's rule of holding the last certified input, for controllers driven
//! from Python.

use numpy::PyArray1;
use pyo3::prelude::*;
use safeplan_core::sim::feedback::HoldRule;

use crate::convert::vector;

/// The rule of a closed loop applied more often than its game's step.
///
/// A finite time to goal at the state where an input was chosen certifies that input for a
/// whole step ``h`` against every disturbance of the set; the states in between need not be
/// certified themselves, or only for more time than the held input has left. The rule: apply
/// the feedback's input where its time to goal is within the held input's budget (its own time
/// less the time since it was chosen) or the held input's step has elapsed, and remember it;
/// else hold the last certified input until its step has elapsed. So the guaranteed time never
/// rises along a run. A budget is a time of the game that certified the input: values of
/// another game (``game``) drop the held input. It is the rule :meth:`Planner.rollout` and
/// :func:`safeplan.monte_carlo` apply, for controllers driven from Python
/// (:meth:`safeplan.AnytimeController.drive` uses it).
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> rule = sp.HoldRule()
/// >>> rule.apply(0.0, 1.2, [1.0, 0.0], 0.3)
/// array([1., 0.])
/// >>> rule.apply(0.1, float("inf"), [0.0, 1.0], 0.3)
/// array([1., 0.])
/// >>> rule.apply(0.2, 1.1, [0.0, 1.0], 0.3)
/// array([1., 0.])
/// >>> rule.apply(0.2, 0.9, [0.0, 1.0], 0.3)
/// array([0., 1.])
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

    /// The input to apply at time ``t``.
    ///
    /// Parameters
    /// ----------
    /// t : float
    ///     The time, s.
    /// value : float
    ///     The guaranteed time to goal of ``control`` at the state (``inf`` where no input is
    ///     certified there).
    /// control : array_like, shape (control_dim,)
    ///     The feedback's input at the state.
    /// step_secs : float
    ///     The step ``h`` of the game that certified the inputs.
    /// game : int, default 0
    ///     Which game ``value`` and ``control`` come from, for a controller that switches
    ///     games: an input held for another game is dropped.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of float64, shape (control_dim,)
    ///     ``control`` where ``value`` is finite and at most the held input's budget, or the held
    ///     input's step has elapsed, or it was held for another game (then remembered); else the
    ///     held input while its step has not elapsed; else ``control``.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``control`` is not a vector.
    /// InvalidParameterError
    ///     ``control`` holds a non-finite value.
    #[pyo3(signature = (t, value, control, step_secs, game = 0))]
    fn apply<'py>(
        &mut self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::real)] t: f64,
        #[pyo3(from_py_with = crate::convert::real)] value: f64,
        control: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::real)] step_secs: f64,
        game: usize,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let u = vector(control, "control", None)?;
        Ok(PyArray1::from_vec(py, self.rule.apply_in_game(game, t, value, u, step_secs)))
    }

    /// Forget the held input (before a new run).
    fn reset(&mut self) {
        self.rule.reset();
    }

    fn __repr__(&self) -> String {
        "HoldRule()".into()
    }
}
