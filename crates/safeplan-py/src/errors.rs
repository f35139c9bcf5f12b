//! The one place where core errors become Python exceptions (classes of `safeplan.exceptions`).

use pyo3::exceptions::{PyKeyboardInterrupt, PyMemoryError};
use pyo3::PyErr;
use safeplan_core::Error;

pyo3::import_exception!(safeplan.exceptions, DimensionError);
pyo3::import_exception!(safeplan.exceptions, InvalidParameterError);
pyo3::import_exception!(safeplan.exceptions, InvalidProblemError);
pyo3::import_exception!(safeplan.exceptions, NotFittedError);
pyo3::import_exception!(safeplan.exceptions, PlannerBusyError);
pyo3::import_exception!(safeplan.exceptions, SingularDataError);
pyo3::import_exception!(safeplan.exceptions, UncertifiedStartError);

/// Maps a core error to its Python exception, variant by variant.
pub fn to_py(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::DimensionMismatch { .. } => DimensionError::new_err(msg),
        Error::InvalidParameter { .. } | Error::UnknownOption { .. } | Error::Corrupt(_) => InvalidParameterError::new_err(msg),
        Error::InvalidProblem(_) | Error::StartInCollision { .. } => InvalidProblemError::new_err(msg),
        Error::NotSolved | Error::NotFitted => NotFittedError::new_err(msg),
        Error::Singular(_) => SingularDataError::new_err(msg),
        Error::UncertifiedStart { .. } => UncertifiedStartError::new_err(format!("{msg}; pass allow_uncertified=True to fly it anyway")),
        Error::ResourceLimit(_) => PyMemoryError::new_err(msg),
        Error::Interrupted => PyKeyboardInterrupt::new_err(msg),
    }
}

/// `Result` of the core into `PyResult`.
pub trait IntoPy<T> {
    /// Converts the error.
    fn py(self) -> pyo3::PyResult<T>;
}

impl<T> IntoPy<T> for safeplan_core::Result<T> {
    fn py(self) -> pyo3::PyResult<T> {
        self.map_err(to_py)
    }
}
