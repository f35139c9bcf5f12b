//! The dynamics classes: `SingleIntegrator`, `LinearDynamics`, `Unicycle`, `DoubleIntegrator`,
//! `ControlAffineDynamics`.

use numpy::PyArray2;
use pyo3::prelude::*;
use safeplan_core::dynamics::Dynamics;
use safeplan_core::sets::ControlSet;

use crate::convert::{array, matrix, py_float, py_floats, py_rows, to_matrix, vector};
use crate::errors::{DimensionError, IntoPy, InvalidParameterError};
use crate::geometry::{region_of, region_repr, shape_object};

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

/// Two arrays returned together.
type ArrayPair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// The flow residuals of `k` sensor intervals (`safeplan.residuals(method="flow")`): from row
/// `i` of `starts` (periodic coordinates unwrapped) with row `i` of `controls` held for
/// `dts[i]` to row `i` of `ends`. Returns `(middles, disturbances)`, `(k, state_dim)` and
/// `(k, disturbance_dim)`. The caller has checked the shapes and values.
fn flow_residuals<'py>(
    d: &Dynamics,
    py: Python<'py>,
    starts: &Bound<'py, PyAny>,
    controls: &Bound<'py, PyAny>,
    ends: &Bound<'py, PyAny>,
    dts: Vec<f64>,
) -> PyResult<ArrayPair<'py>> {
    let (n, m, p) = (d.state_dim(), d.control_dim(), d.disturbance_dim());
    let (x0, rows, _) = matrix(starts, "starts", Some(n))?;
    let (u, urows, _) = matrix(controls, "controls", Some(m))?;
    let (x1, erows, _) = matrix(ends, "ends", Some(n))?;
    if urows != rows || erows != rows || dts.len() != rows {
        return Err(DimensionError::new_err(format!("starts, controls, ends and dts must have {rows} rows")));
    }
    let (mut middles, mut disturbances) = (Vec::with_capacity(rows * n), Vec::with_capacity(rows * p));
    for k in 0..rows {
        let (middle, w) = safeplan_core::flow_residual::flow_residual(
            d,
            &x0[k * n..(k + 1) * n],
            &u[k * m..(k + 1) * m],
            &x1[k * n..(k + 1) * n],
            dts[k],
        );
        middles.extend(middle);
        disturbances.extend(w);
    }
    Ok((to_matrix(py, middles, n)?, to_matrix(py, disturbances, p)?))
}

/// Implements the common `#[pymethods]` of a dynamics class.
macro_rules! dynamics_methods {
    ($ty:ident, { $($own:tt)* }) => {
        #[pymethods]
        impl $ty {
            $($own)*

            /// Dimension of the state ``x``.
            ///
            /// ``dim`` for :class:`SingleIntegrator`, ``n`` for :class:`LinearDynamics`, 3 for
            /// :class:`Unicycle` ``(x, y, theta)`` and ``2 dim`` for :class:`DoubleIntegrator`
            /// (positions first).
            #[getter]
            fn state_dim(&self) -> usize {
                self.dynamics.state_dim()
            }

            /// Dimension of a control ``u``.
            ///
            /// ``dim`` for the integrators, ``m`` (the columns of ``B``) for :class:`LinearDynamics`
            /// and 1 (the turn rate) for :class:`Unicycle`.
            #[getter]
            fn control_dim(&self) -> usize {
                self.dynamics.control_dim()
            }

            /// Dimension of the disturbance ``d`` (the columns of ``E``).
            ///
            /// ``dim`` for the integrators, ``p`` for :class:`LinearDynamics` and 2 (a planar
            /// velocity) for :class:`Unicycle`.
            #[getter]
            fn disturbance_dim(&self) -> usize {
                self.dynamics.disturbance_dim()
            }

            /// ``E``, through which the disturbance enters, shape ``(state_dim, disturbance_dim)``.
            ///
            /// The identity for :class:`SingleIntegrator`, the given ``E`` (default the identity) for
            /// :class:`LinearDynamics`, ``[[1, 0], [0, 1], [0, 0]]`` for :class:`Unicycle` and
            /// ``[[0], [I]]`` for :class:`DoubleIntegrator`. A new array on every access.
            #[getter]
            fn disturbance_matrix<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                to_matrix(py, self.dynamics.disturbance_matrix(), self.dynamics.disturbance_dim())
            }

            /// The period of each state coordinate, ``None`` where it is not periodic.
            ///
            /// A unicycle's heading has the period ``2 pi``; the other coordinates of the built-in dynamics
            /// are not periodic.
            #[getter]
            fn periods(&self) -> Vec<Option<f64>> {
                self.dynamics.periods()
            }

            /// The largest disturbance norm the controls can always overcome.
            ///
            /// ``None`` where it is not known in closed form (linear dynamics). A disturbance bound at or
            /// above it makes the goal unreachable from every state outside it.
            #[getter]
            fn control_authority(&self) -> Option<f64> {
                self.dynamics.control_authority()
            }

            /// The name of the parameter that sets :attr:`control_authority`.
            ///
            /// For example ``"max_speed"`` for a single integrator; ``None`` where the control authority is
            /// ``None``.
            #[getter]
            fn control_authority_parameter(&self) -> Option<&'static str> {
                self.dynamics.control_authority_parameter()
            }

            /// The rate ``x' = g(x, u) + E d`` at a batch of states, controls and disturbances.
            ///
            /// Parameters
            /// ----------
            /// states : array_like, shape (m, state_dim)
            ///     States, one per row.
            /// controls : array_like, shape (m, control_dim)
            ///     One control per state. Controls are not clipped to the control set.
            /// disturbances : array_like, shape (m, disturbance_dim), optional
            ///     One disturbance per state; ``d = 0`` when omitted.
            ///
            /// Returns
            /// -------
            /// numpy.ndarray of float64, shape (m, state_dim)
            ///     The time derivative of each state.
            ///
            /// Raises
            /// ------
            /// DimensionError
            ///     An argument is not of its two-dimensional shape (a single state must be
            ///     passed as ``(1, state_dim)``), or the row counts differ.
            /// InvalidParameterError
            ///     A value is not a finite number.
            ///
            /// Examples
            /// --------
            /// >>> import safeplan as sp
            /// >>> sp.SingleIntegrator(dim=2).rate([[0.0, 0.0]], [[1.0, 0.0]], [[0.0, -0.3]])
            /// array([[ 1. , -0.3]])
            #[pyo3(signature = (states, controls, disturbances = None))]
            fn rate<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>, controls: &Bound<'py, PyAny>, disturbances: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                rate(&self.dynamics, py, states, controls, disturbances)
            }

            /// Flow residuals of sensor intervals, for ``safeplan.residuals(method="flow")``.
            fn _flow_residuals<'py>(&self, py: Python<'py>, starts: &Bound<'py, PyAny>, controls: &Bound<'py, PyAny>, ends: &Bound<'py, PyAny>, dts: Vec<f64>) -> PyResult<ArrayPair<'py>> {
                flow_residuals(&self.dynamics, py, starts, controls, ends, dts)
            }

            /// The control set, as a new :class:`Ball` or :class:`Box` of dimension ``control_dim``.
            ///
            /// The ball ``|u| <= max_speed`` (``max_accel``) of the integrators, the interval
            /// ``[-max_turn_rate, max_turn_rate]`` (a :class:`Box`) of :class:`Unicycle`, the given
            /// set of :class:`LinearDynamics`.
            #[getter]
            fn control_set(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
                let region = match self.dynamics.control_set() {
                    ControlSet::Ball { center, radius } => safeplan_core::sets::Region::Ball { center, radius },
                    ControlSet::Box { lower, upper } => safeplan_core::sets::Region::Box { lower, upper },
                };
                shape_object(py, &region)
            }

            fn __repr__(&self) -> String {
                repr(&self.dynamics)
            }

            /// Pickle support: ``(_dynamics_from_bytes, (saved bytes,))``.
            fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (Vec<u8>,))> {
                let f = py.import("safeplan._core")?.getattr("_dynamics_from_bytes")?;
                Ok((f, (safeplan_core::integrity::seal_value(DYNAMICS_FORMAT, &self.dynamics),)))
            }
        }
    };
}

/// The Python repr of a dynamics value, with its constructor's arguments.
pub fn repr(d: &Dynamics) -> String {
    match d {
        Dynamics::SingleIntegrator { dim, max_speed } => {
            format!("SingleIntegrator(dim={dim}, max_speed={})", py_float(*max_speed))
        }
        Dynamics::Linear { a, b, offset, e, n, m, p, .. } => {
            let control_set = match d.control_set() {
                ControlSet::Ball { center, radius } => safeplan_core::sets::Region::Ball { center, radius },
                ControlSet::Box { lower, upper } => safeplan_core::sets::Region::Box { lower, upper },
            };
            format!(
                "LinearDynamics(A={}, B={}, offset={}, control_set={}, E={})",
                py_rows(a, *n),
                py_rows(b, *m),
                py_floats(offset),
                region_repr(&control_set),
                py_rows(e, *p)
            )
        }
        Dynamics::Unicycle { speed, max_turn_rate } => {
            format!("Unicycle(speed={}, max_turn_rate={})", py_float(*speed), py_float(*max_turn_rate))
        }
        Dynamics::DoubleIntegrator { dim, max_accel, max_speed } => {
            format!("DoubleIntegrator(dim={dim}, max_accel={}, max_speed={})", py_float(*max_accel), py_float(*max_speed))
        }
        Dynamics::ControlAffine(t) => format!(
            "ControlAffineDynamics(state_dim={}, control_dim={}, disturbance_dim={}, position_dim={}, nodes={:?})",
            t.n, t.m, t.p, t.position_dim, t.nodes
        ),
    }
}

/// Single integrator ``x' = u + d`` with ``|u| <= max_speed``, in 2-D or 3-D.
///
/// The state is the position (``state_dim = dim``), the control the velocity
/// (``control_dim = dim``, the ball ``|u| <= max_speed``) and the disturbance a velocity
/// added to it (``disturbance_dim = dim``, ``E`` the identity).
///
/// Parameters
/// ----------
/// dim : int, default 2
///     Dimension of the position, 2 or 3 (the world's).
/// max_speed : float, default 1.0
///     Bound on the control's Euclidean norm, finite and ``> 0`` (length/s). A
///     planner's ``disturbance_bound`` must be below it.
///
/// Raises
/// ------
/// InvalidParameterError
///     ``dim`` is not 2 or 3, or ``max_speed`` is not finite and positive.
/// OverflowError
///     ``dim`` is negative.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> dyn = sp.SingleIntegrator(dim=2, max_speed=1.0)
/// >>> dyn.rate([[0.0, 0.0]], [[1.0, 0.0]], [[0.0, -0.3]])
/// array([[ 1. , -0.3]])
#[pyclass(module = "safeplan._core", name = "SingleIntegrator", frozen, from_py_object)]
#[derive(Clone)]
pub struct PySingleIntegrator {
    pub(crate) dynamics: Dynamics,
}

dynamics_methods!(PySingleIntegrator, {
    #[new]
    #[pyo3(signature = (dim = 2, max_speed = 1.0))]
    fn new(dim: usize, #[pyo3(from_py_with = crate::convert::real)] max_speed: f64) -> PyResult<Self> {
        Ok(PySingleIntegrator { dynamics: Dynamics::single_integrator(dim, max_speed).py()? })
    }
});

/// Linear dynamics ``x' = A x + B u + offset + E d``, ``u`` in ``control_set``.
///
/// The state is the position, of dimension ``n`` (2 or 3, the world's).
///
/// Parameters
/// ----------
/// A : array_like, shape (n, n)
///     State matrix, ``n`` 2 or 3.
/// B : array_like, shape (n, m)
///     Input matrix, ``m >= 1``.
/// offset : array_like, shape (n,), optional
///     Constant known drift (a current, say); zeros when omitted.
/// control_set : Ball or Box
///     The controls, of dimension ``m``; a ball needs a positive radius. Required,
///     although it is a keyword with a ``None`` default.
/// E : array_like, shape (n, p), optional
///     How the disturbance enters, ``p >= 1``; the identity (``p = n``) when omitted.
///
/// Raises
/// ------
/// DimensionError
///     ``A`` is not square or not 2x2 or 3x3; ``B``, ``offset`` or ``E`` do not have
///     ``n`` rows; ``control_set`` does not have ``m`` coordinates.
/// InvalidParameterError
///     A value is not a finite number; ``control_set`` is missing, not a Ball or Box,
///     or a ball of radius 0.
///
/// Notes
/// -----
/// Unlike the other dynamics, these have no closed-form bound of the control
/// authority, so :class:`Planner` does not reject a disturbance bound too large to
/// overcome; the solution then shows how little, if anything, can be guaranteed.
///
/// Examples
/// --------
/// >>> import numpy as np
/// >>> import safeplan as sp
/// >>> current = sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2), offset=[0.2, 0.0],
/// ...                             control_set=sp.Ball(center=[0, 0], radius=1.0))
/// >>> current.rate([[0.5, 0.5]], [[0.0, 1.0]])
/// array([[0.2, 1. ]])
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
});

/// Planar unicycle at constant forward speed, steered by its turn rate.
///
/// The state is ``(x, y, theta)``, with ``x' = speed cos(theta) + d_x``,
/// ``y' = speed sin(theta) + d_y`` and ``theta' = omega``, ``|omega| <= max_turn_rate``.
/// The control is ``(omega,)`` (``control_dim = 1``), the disturbance a planar
/// velocity (``disturbance_dim = 2``). The heading is periodic: planners wrap it into
/// ``[-pi, pi)``. Needs a 2-D world.
///
/// Parameters
/// ----------
/// speed : float, default 1.0
///     Forward speed, finite and ``> 0`` (length/s). A planner's
///     ``disturbance_bound`` must be below it.
/// max_turn_rate : float, default 2.0
///     Bound on ``|omega|``, finite and ``> 0`` (rad/s).
///
/// Raises
/// ------
/// InvalidParameterError
///     ``speed`` or ``max_turn_rate`` is not finite and positive.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> car = sp.Unicycle(speed=1.0, max_turn_rate=2.0)
/// >>> car.rate([[0.0, 0.0, 0.0]], [[0.5]])
/// array([[1. , 0. , 0.5]])
#[pyclass(module = "safeplan._core", name = "Unicycle", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyUnicycle {
    pub(crate) dynamics: Dynamics,
}

dynamics_methods!(PyUnicycle, {
    #[new]
    #[pyo3(signature = (speed = 1.0, max_turn_rate = 2.0))]
    fn new(
        #[pyo3(from_py_with = crate::convert::real)] speed: f64,
        #[pyo3(from_py_with = crate::convert::real)] max_turn_rate: f64,
    ) -> PyResult<Self> {
        Ok(PyUnicycle { dynamics: Dynamics::unicycle(speed, max_turn_rate).py()? })
    }
});

/// Double integrator ``p' = v``, ``v' = u + d``, ``|u| <= max_accel``, in 2-D or 3-D.
///
/// The state is ``(p, v)`` (``state_dim = 2 dim``), the control the acceleration
/// (``control_dim = dim``, the ball ``|u| <= max_accel``) and the disturbance an
/// acceleration added to it (``disturbance_dim = dim``). Each velocity component is
/// bounded by ``max_speed``: states with ``|v_i| > max_speed`` lie outside the state
/// box, which a planner treats like a collision.
///
/// Parameters
/// ----------
/// dim : int, default 2
///     Dimension of the position, 2 or 3 (the world's).
/// max_accel : float, default 1.0
///     Bound on the control's Euclidean norm, finite and ``> 0`` (length/s²). A
///     planner's ``disturbance_bound`` must be below it.
/// max_speed : float, default 1.0
///     Bound on each velocity component, finite and ``> 0`` (length/s).
///
/// Raises
/// ------
/// InvalidParameterError
///     ``dim`` is not 2 or 3, or a bound is not finite and positive.
/// OverflowError
///     ``dim`` is negative.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> dyn = sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0)
/// >>> dyn.rate([[0.0, 0.0, 0.5, 0.0]], [[0.0, 1.0]])
/// array([[0.5, 0. , 0. , 1. ]])
#[pyclass(module = "safeplan._core", name = "DoubleIntegrator", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyDoubleIntegrator {
    pub(crate) dynamics: Dynamics,
}

dynamics_methods!(PyDoubleIntegrator, {
    #[new]
    #[pyo3(signature = (dim = 2, max_accel = 1.0, max_speed = 1.0))]
    fn new(
        dim: usize,
        #[pyo3(from_py_with = crate::convert::real)] max_accel: f64,
        #[pyo3(from_py_with = crate::convert::real)] max_speed: f64,
    ) -> PyResult<Self> {
        Ok(PyDoubleIntegrator { dynamics: Dynamics::double_integrator(dim, max_accel, max_speed).py()? })
    }
});

/// Control-affine dynamics ``x' = f(x) + G(x) u + E d`` given as tables of ``f`` and ``G``.
///
/// Build one from functions with :func:`safeplan.control_affine`, which evaluates them in one
/// batch on the grid and checks the table against them; this class holds the table. ``f`` and
/// ``G`` are interpolated multilinearly between the nodes of a regular grid over the state box
/// (clamped outside it; angles wrapped first), ``E`` is constant, and the planner steps the
/// interpolant with the midpoint rule. Every constant the planner needs (the
/// bound on ``|x'|``, the Lipschitz constant, the metric weights) is computed exactly for the
/// interpolant from its nodes; a declared ``max_speed`` or ``lipschitz`` below the table's own
/// is an error, above it is used.
///
/// Parameters
/// ----------
/// position_dim : int
///     The first ``position_dim`` coordinates are the position, 2 or 3 (the world's).
/// state_lower, state_upper : array_like, shape (n,)
///     The table's box over the whole state, ``n <= 6``; its positions must cover the
///     world's box, and its other coordinates are the planner's state box. An angle's box is
///     ``[-pi, pi]``.
/// f_values : array_like, shape (k_1, ..., k_n, n)
///     ``f`` at the grid nodes ``np.linspace(state_lower[i], state_upper[i], k_i)``,
///     ``k_i >= 2``, in NumPy's C order (``np.meshgrid(..., indexing="ij")``).
/// G_values : array_like, shape (k_1, ..., k_n, n, m)
///     ``G`` at the same nodes, ``m <= 6``.
/// E : array_like, shape (n, p) or (k_1, ..., k_n, n, p)
///     How the disturbance enters: constant, or its values at the nodes (then
///     :attr:`disturbance_matrix` is ``E`` at the box's centre, and residuals need
///     ``method="flow"``).
/// control_set : Ball or Box
///     The controls, of dimension ``m``.
/// angles : sequence of int, optional
///     Indices of the coordinates that are angles (period ``2 pi``, wrapped into
///     ``[-pi, pi)``); not positions.
/// max_speed, lipschitz : float, optional
///     Declared bounds on ``|f + G u|`` and on its Lipschitz constant in ``x``.
///
/// Raises
/// ------
/// DimensionError
///     The arrays' shapes do not agree.
/// InvalidParameterError
///     Non-finite values, an empty box, fewer than two nodes on an axis, more than
///     4 000 000 nodes, an angle whose box is not ``[-pi, pi]``, or a declared constant
///     below the table's own.
///
/// Examples
/// --------
/// >>> import numpy as np
/// >>> import safeplan as sp
/// >>> th = np.linspace(-np.pi, np.pi, 65)
/// >>> f = np.zeros((2, 2, 65, 3)); f[..., 0] = np.cos(th); f[..., 1] = np.sin(th)
/// >>> G = np.zeros((2, 2, 65, 3, 1)); G[..., 2, 0] = 1.0
/// >>> car = sp.ControlAffineDynamics(2, [0, 0, -np.pi], [1, 1, np.pi], f, G,
/// ...                                E=np.eye(3)[:, :2], control_set=sp.Box([-2.0], [2.0]),
/// ...                                angles=[2])
/// >>> car.rate([[0.0, 0.0, 0.0]], [[0.5]])
/// array([[1. , 0. , 0.5]])
#[pyclass(module = "safeplan._core", name = "ControlAffineDynamics", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyControlAffineDynamics {
    pub(crate) dynamics: Dynamics,
}

dynamics_methods!(PyControlAffineDynamics, {
    #[new]
    #[pyo3(signature = (position_dim, state_lower, state_upper, f_values, G_values, E, control_set, angles = None, max_speed = None, lipschitz = None))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        position_dim: usize,
        state_lower: &Bound<'_, PyAny>,
        state_upper: &Bound<'_, PyAny>,
        f_values: &Bound<'_, PyAny>,
        G_values: &Bound<'_, PyAny>,
        E: &Bound<'_, PyAny>,
        control_set: &Bound<'_, PyAny>,
        angles: Option<Vec<usize>>,
        #[pyo3(from_py_with = crate::convert::optional_real)] max_speed: Option<f64>,
        #[pyo3(from_py_with = crate::convert::optional_real)] lipschitz: Option<f64>,
    ) -> PyResult<Self> {
        let lower = vector(state_lower, "state_lower", None)?;
        let n = lower.len();
        let upper = vector(state_upper, "state_upper", Some(n))?;
        let f = array(f_values, "f_values")?;
        if f.shape.len() != n + 1 || f.shape[n] != n {
            return Err(DimensionError::new_err(format!(
                "f_values must have shape (k_1, ..., k_{n}, {n}), got {}",
                crate::convert::shape_str(&f.shape)
            )));
        }
        let nodes = f.shape[..n].to_vec();
        let g = array(G_values, "G_values")?;
        if g.shape.len() != n + 2 || g.shape[..n] != nodes[..] || g.shape[n] != n {
            let want = nodes.iter().map(|k| k.to_string()).chain([n.to_string(), "m".into()]).collect::<Vec<_>>().join(", ");
            return Err(DimensionError::new_err(format!("G_values must have shape ({want}), got {}", crate::convert::shape_str(&g.shape))));
        }
        let m = g.shape[n + 1];
        let ev = array(E, "E")?;
        let (e, e_nodes, p) = if ev.shape.len() == 2 && ev.shape[0] == n {
            let p = ev.shape[1];
            (ev.data, None, p)
        } else if ev.shape.len() == n + 2 && ev.shape[..n] == nodes[..] && ev.shape[n] == n {
            let p = ev.shape[n + 1];
            (vec![0.0; n * p], Some(ev.data), p)
        } else {
            let table = nodes.iter().map(|k| k.to_string()).chain([n.to_string(), "p".into()]).collect::<Vec<_>>().join(", ");
            return Err(DimensionError::new_err(format!(
                "E must have shape ({n}, p) or ({table}), got {}",
                crate::convert::shape_str(&ev.shape)
            )));
        };
        let control_set = ControlSet::from_region(&region_of(control_set, "control_set")?).py()?;
        let angles = angles.unwrap_or_default();
        if let Some(&bad) = angles.iter().find(|&&i| i >= n) {
            return Err(InvalidParameterError::new_err(format!("angles must be indices below {n}, got {bad}")));
        }
        let flags = (0..n).map(|i| angles.contains(&i)).collect();
        let table = safeplan_core::control_affine::ControlAffine::new(
            position_dim,
            lower,
            upper,
            nodes,
            f.data,
            g.data,
            m,
            e,
            e_nodes,
            p,
            control_set,
            flags,
            max_speed,
            lipschitz,
        )
        .py()?;
        Ok(PyControlAffineDynamics { dynamics: Dynamics::ControlAffine(Box::new(table)) })
    }

    /// Grid nodes per state coordinate.
    #[getter]
    fn nodes(&self) -> Vec<usize> {
        match &self.dynamics {
            Dynamics::ControlAffine(t) => t.nodes.clone(),
            _ => unreachable!("a ControlAffineDynamics holds a table"),
        }
    }

    /// The table's box, ``(state_lower, state_upper)``, new arrays.
    #[getter]
    fn state_box<'py>(&self, py: Python<'py>) -> (Bound<'py, numpy::PyArray1<f64>>, Bound<'py, numpy::PyArray1<f64>>) {
        match &self.dynamics {
            Dynamics::ControlAffine(t) => (numpy::PyArray1::from_slice(py, &t.lower), numpy::PyArray1::from_slice(py, &t.upper)),
            _ => unreachable!("a ControlAffineDynamics holds a table"),
        }
    }

    /// Whether ``E`` depends on the state (given as a table).
    #[getter]
    fn disturbance_varies(&self) -> bool {
        matches!(&self.dynamics, Dynamics::ControlAffine(t) if t.e_nodes.is_some())
    }

    /// The constants the planner uses: ``max_speed`` (``sup |f + G u|``), ``lipschitz``
    /// and ``metric_weights``, each the declared value where larger than the table's own.
    #[getter]
    fn constants(&self, py: Python<'_>) -> PyResult<Py<pyo3::types::PyDict>> {
        let Dynamics::ControlAffine(t) = &self.dynamics else { unreachable!("a ControlAffineDynamics holds a table") };
        let d = pyo3::types::PyDict::new(py);
        d.set_item("max_speed", t.speed_bound(0.0))?;
        d.set_item("lipschitz", t.lipschitz())?;
        d.set_item("metric_weights", t.metric_weights())?;
        Ok(d.unbind())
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
    if let Ok(d) = obj.extract::<PyControlAffineDynamics>() {
        return Ok(d.dynamics);
    }
    Err(InvalidParameterError::new_err(
        "dynamics must be a SingleIntegrator, LinearDynamics, Unicycle, DoubleIntegrator or ControlAffineDynamics",
    ))
}

/// The Python object of a dynamics value.
pub fn dynamics_object(py: Python<'_>, d: &Dynamics) -> PyResult<Py<PyAny>> {
    let dynamics = d.clone();
    Ok(match d {
        Dynamics::SingleIntegrator { .. } => Py::new(py, PySingleIntegrator { dynamics })?.into_any(),
        Dynamics::Linear { .. } => Py::new(py, PyLinearDynamics { dynamics })?.into_any(),
        Dynamics::Unicycle { .. } => Py::new(py, PyUnicycle { dynamics })?.into_any(),
        Dynamics::DoubleIntegrator { .. } => Py::new(py, PyDoubleIntegrator { dynamics })?.into_any(),
        Dynamics::ControlAffine(_) => Py::new(py, PyControlAffineDynamics { dynamics })?.into_any(),
    })
}

/// The envelope of a pickled dynamics object (format tag and version; a CRC-32 at the end).
const DYNAMICS_FORMAT: &[u8; 8] = b"spdyna\x00\x01";

/// Rebuild a dynamics object from the bytes of its ``__reduce__`` (unpickling).
///
/// Raises
/// ------
/// InvalidParameterError, DimensionError
///     ``data`` is not a dynamics object saved by this version of safeplan, is damaged
///     (its checksum does not match), or decodes to numbers its constructor refuses.
#[pyfunction]
pub fn _dynamics_from_bytes(py: Python<'_>, data: Vec<u8>) -> PyResult<Py<PyAny>> {
    let d: Dynamics = safeplan_core::integrity::open_value(DYNAMICS_FORMAT, &data, "a dynamics object").py()?;
    // Bytes that decode are not yet valid dynamics (a negative speed, mismatched matrices).
    let d = d.rebuilt().py()?;
    dynamics_object(py, &d)
}
