//! Python bindings of safeplan: conversion and glue only; the algorithms live in safeplan-core.

mod adversary;
mod controller;
mod convert;
mod disturbance;
mod dynamics;
mod errors;
mod estimator;
mod feedback;
mod geometry;
mod planner;
mod sim;
mod simulate;

use pyo3::prelude::*;

/// The native module of safeplan, compiled from Rust (crates/safeplan-py).
///
/// Import the classes from :mod:`safeplan`, which re-exports them. Conventions shared by
/// every class:
///
/// * Array-like inputs (lists, tuples, NumPy arrays of any dtype and layout) are converted
///   once to float64. Every value must be finite: NaN or infinity raises
///   :class:`~safeplan.exceptions.InvalidParameterError`; a wrong shape raises
///   :class:`~safeplan.exceptions.DimensionError`, and the message gives the expected and
///   the received shape.
/// * Outputs are new arrays (float64 or bool) that the caller owns; properties return a new
///   array on every access.
/// * Lengths are in the world's unit (metres, say), times in seconds, angles in radians.
/// * World, shapes and dynamics are immutable. They and :class:`Planner` pickle (through
///   ``__reduce__``); :class:`SolveReport` does not. No class can be subclassed.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<geometry::PyWorld>()?;
    m.add_class::<geometry::PyBox>()?;
    m.add_class::<geometry::PyBall>()?;
    m.add_class::<geometry::PyPolygon>()?;
    m.add_class::<geometry::PyPolyhedron>()?;
    m.add_class::<dynamics::PySingleIntegrator>()?;
    m.add_class::<dynamics::PyLinearDynamics>()?;
    m.add_class::<dynamics::PyUnicycle>()?;
    m.add_class::<dynamics::PyDoubleIntegrator>()?;
    m.add_class::<dynamics::PyControlAffineDynamics>()?;
    m.add_class::<planner::PyPlanner>()?;
    m.add_class::<planner::PySolveReport>()?;
    m.add_class::<sim::PyUniformField>()?;
    m.add_class::<sim::PyVortexField>()?;
    m.add_class::<sim::PyGridField>()?;
    m.add_class::<sim::PyRollout>()?;
    m.add_class::<adversary::PyAdversary>()?;
    m.add_class::<feedback::PyHoldRule>()?;
    m.add_class::<disturbance::PyDisturbanceBoxes>()?;
    m.add_class::<controller::PySafetyFilter>()?;
    m.add_class::<controller::PyGameSet>()?;
    m.add_class::<controller::PyBank>()?;
    m.add_class::<estimator::PyLssvm>()?;
    m.add_function(wrap_pyfunction!(estimator::_lssvm_from_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::rollouts, m)?)?;
    m.add_function(wrap_pyfunction!(sim::_field_from_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(adversary::adversaries, m)?)?;
    m.add_function(wrap_pyfunction!(adversary::_adversary_from_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(controller::_bank_from_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::_dynamics_from_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(sim::_rollout_from_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(planner::_solve_report_from_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(planner::_planner_from_bytes, m)?)?;
    Ok(())
}
