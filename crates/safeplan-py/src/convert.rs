//! NumPy at the edge: any array-like of numbers in (copied once to float64), new arrays out.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyComplex, PyFloat, PyTuple};

use crate::errors::{DimensionError, InvalidParameterError};

/// A float64 array as flat row-major data and its shape.
pub struct Array {
    /// Values, row-major.
    pub data: Vec<f64>,
    /// Shape.
    pub shape: Vec<usize>,
}

/// A shape as Python writes a tuple: `(3,)`, `(2, 3)`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!("({})", shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// Reads any array-like of real numbers as float64, naming the argument in errors (complex
/// values are refused, not truncated to their real part).
pub fn array(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Array> {
    let py = obj.py();
    let np = py.import("numpy")?;
    // float64 conversion would keep the real part of complex numbers (with a mere warning).
    // Input numpy cannot read at all (ragged lists) fails in the conversion below instead.
    if np.call_method1("iscomplexobj", (obj,)).and_then(|r| r.is_truthy()).unwrap_or(false) {
        return Err(InvalidParameterError::new_err(format!("{name} must hold real numbers, got complex values")));
    }
    let converted = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|e| InvalidParameterError::new_err(format!("{name} must be an array of numbers: {}", e.value(py))))?;
    let arr: PyReadonlyArrayDyn<f64> =
        converted.extract().map_err(|_| InvalidParameterError::new_err(format!("{name} must be an array of numbers")))?;
    let shape = arr.shape().to_vec();
    let data: Vec<f64> = arr.as_array().iter().copied().collect();
    if let Some(bad) = data.iter().find(|v| !v.is_finite()) {
        return Err(InvalidParameterError::new_err(format!("{name} must be finite, got {bad}")));
    }
    Ok(Array { data, shape })
}

/// A real number given to a scalar argument (`#[pyo3(from_py_with = real)]`): what `f64`
/// extraction reads, except that complex numbers are refused, since NumPy's complex scalars would
/// otherwise convert to their real part with a mere warning. pyo3 adds the argument's name to the
/// error as a note.
pub fn real(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    // Floats (NumPy's float64 among them) first: this reads times once per control period.
    if let Ok(x) = obj.cast::<PyFloat>() {
        return Ok(x.value());
    }
    let py = obj.py();
    let numpy_complex = || -> PyResult<bool> {
        match obj.getattr_opt(intern!(py, "dtype"))? {
            Some(dtype) => Ok(dtype.getattr(intern!(py, "kind"))?.extract::<String>().is_ok_and(|kind| kind == "c")),
            None => Ok(false),
        }
    };
    if obj.is_instance_of::<PyComplex>() || numpy_complex().unwrap_or(false) {
        return Err(InvalidParameterError::new_err(format!("expected a real number, got the complex {}", obj.repr()?)));
    }
    obj.extract()
}

/// An optional real number (`None` or what [`real`] reads).
pub fn optional_real(obj: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    if obj.is_none() {
        Ok(None)
    } else {
        real(obj).map(Some)
    }
}

/// A vector of the given length.
pub fn vector(obj: &Bound<'_, PyAny>, name: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    let a = array(obj, name)?;
    if a.shape.len() != 1 || len.is_some_and(|l| a.shape[0] != l) {
        let want = len.map_or("shape (k,)".to_string(), |l| format!("shape ({l},)"));
        return Err(DimensionError::new_err(format!("{name} must have {want}, got {}", shape_str(&a.shape))));
    }
    Ok(a.data)
}

/// A matrix, with an optional required number of columns.
pub fn matrix(obj: &Bound<'_, PyAny>, name: &str, cols: Option<usize>) -> PyResult<(Vec<f64>, usize, usize)> {
    let a = array(obj, name)?;
    if a.shape.len() != 2 || cols.is_some_and(|c| a.shape[1] != c) {
        let want = cols.map_or("shape (m, k)".to_string(), |c| format!("shape (m, {c})"));
        return Err(DimensionError::new_err(format!("{name} must have {want}, got {}", shape_str(&a.shape))));
    }
    Ok((a.data, a.shape[0], a.shape[1]))
}

/// States: `(m, dim)`, or one state `(dim,)` (then `single` is true).
pub fn states(obj: &Bound<'_, PyAny>, name: &str, dim: usize) -> PyResult<(Vec<f64>, usize, bool)> {
    let a = array(obj, name)?;
    match a.shape.as_slice() {
        [d] if *d == dim => Ok((a.data, 1, true)),
        [m, d] if *d == dim => Ok((a.data, *m, false)),
        _ => Err(DimensionError::new_err(format!("{name} must have shape (m, {dim}) or ({dim},), got {}", shape_str(&a.shape)))),
    }
}

/// A new `(rows, cols)` array.
pub fn to_matrix<'py>(py: Python<'py>, data: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = data.len().checked_div(cols).unwrap_or(0);
    PyArray1::from_vec(py, data).reshape([rows, cols])
}

/// What `__reduce__` returns: a callable and its arguments.
pub type Reduced<'py> = (Bound<'py, PyAny>, Bound<'py, PyTuple>);

/// A pair of `(rows, cols)` arrays, e.g. the lower and upper ends of a band.
pub type MatrixPair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// A pair of vectors.
pub type VectorPair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// Python's `repr` of a float: the shortest digits that round-trip, positional for decimal
/// exponents in `[-4, 16)` and scientific otherwise (`1e-05`, `1e+16`), `inf`, `-inf`, `nan`.
pub fn py_float(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if x == 0.0 {
        return if x.is_sign_negative() { "-0.0".into() } else { "0.0".into() };
    }
    let sci = format!("{x:e}");
    let (mantissa, exponent) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exponent: i32 = exponent.parse().unwrap_or(0);
    if (-4..16).contains(&exponent) {
        let positional = format!("{x}");
        if positional.contains('.') {
            positional
        } else {
            format!("{positional}.0")
        }
    } else {
        let sign = if exponent < 0 { '-' } else { '+' };
        format!("{mantissa}e{sign}{:02}", exponent.unsigned_abs())
    }
}

/// [`py_float`] of `x` rounded to `digits` significant digits (for summaries in reprs).
pub fn py_float_sig(x: f64, digits: usize) -> String {
    if !x.is_finite() || x == 0.0 {
        return py_float(x);
    }
    py_float(format!("{:.*e}", digits.saturating_sub(1), x).parse().unwrap_or(x))
}

/// A list of floats as Python writes it: `[0.0, 1.5]`.
pub fn py_floats(values: &[f64]) -> String {
    format!("[{}]", values.iter().map(|&x| py_float(x)).collect::<Vec<_>>().join(", "))
}

/// A row-major `rows × cols` matrix as a Python list of lists.
pub fn py_rows(values: &[f64], cols: usize) -> String {
    if cols == 0 {
        return "[]".into();
    }
    format!("[{}]", values.chunks(cols).map(py_floats).collect::<Vec<_>>().join(", "))
}

/// A bool as Python writes it.
pub fn py_bool(b: bool) -> &'static str {
    if b {
        "True"
    } else {
        "False"
    }
}
