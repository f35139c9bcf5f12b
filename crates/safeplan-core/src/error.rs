//! The one error type of the core. Each variant is a user mistake or a resource limit; broken
//! invariants are bugs and are `debug_assert!`ed instead.

/// Everything that can go wrong in a call the user makes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// An array or vector has the wrong length or shape.
    #[error("{what} must have {expected}, got {got}")]
    DimensionMismatch {
        /// Which argument.
        what: String,
        /// The expected shape, in words ("length 2", "shape (n, 3)").
        expected: String,
        /// What came.
        got: String,
    },
    /// A parameter is out of its allowed range (NaN, inf, negative radius, inverted box, ...).
    #[error("invalid {name}: {reason}")]
    InvalidParameter {
        /// Which parameter.
        name: String,
        /// What is wrong and what is expected.
        reason: String,
    },
    /// A named option that does not exist (a misspelt setting).
    #[error("unknown option {name:?}; known options: {known}")]
    UnknownOption {
        /// The name given.
        name: String,
        /// The names that exist, comma-separated.
        known: String,
    },
    /// The problem is ill-posed: goal inside an obstacle, empty free space, unreachable goal...
    #[error("{0}")]
    InvalidProblem(String),
    /// A start state lies inside an obstacle or outside the workspace.
    #[error("start state {state:?} is in collision or outside the workspace")]
    StartInCollision {
        /// The offending state.
        state: Vec<f64>,
    },
    /// A closed loop of a planner's feedback was asked to start where the planner certifies
    /// nothing (infinite time to goal).
    #[error("{}", uncertified_message(state, *index))]
    UncertifiedStart {
        /// The offending start.
        state: Vec<f64>,
        /// Its row among several starts.
        index: Option<usize>,
    },
    /// A query needs a solution the planner does not have yet.
    #[error("the planner has no solution yet: call solve() first")]
    NotSolved,
    /// A query needs a fitted model.
    #[error("this estimator is not fitted yet: call fit() first")]
    NotFitted,
    /// A linear system is singular or not positive definite.
    #[error("{0}")]
    Singular(String),
    /// The problem is too large for the chosen representation.
    #[error("resource limit: {0}")]
    ResourceLimit(String),
    /// Long work was stopped by its caller (a cancellation check returned true) before it
    /// finished; nothing was changed.
    #[error("interrupted before the work finished")]
    Interrupted,
    /// A saved state could not be read back.
    #[error("could not restore saved state: {0}")]
    Corrupt(String),
}

/// Result with the core's error type.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidParameter { name: name.into(), reason: reason.into() }
    }

    /// Shorthand for [`Error::DimensionMismatch`].
    pub fn dims(what: impl Into<String>, expected: impl Into<String>, got: impl Into<String>) -> Self {
        Error::DimensionMismatch { what: what.into(), expected: expected.into(), got: got.into() }
    }
}

fn uncertified_message(state: &[f64], index: Option<usize>) -> String {
    let row = index.map_or(String::new(), |i| format!(" (row {i})"));
    format!("start {state:?}{row} is not certified by the planner: its time to goal is infinite")
}

/// Checks that every value is finite, naming the argument in the error.
pub fn ensure_finite(name: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::invalid(name, format!("all values must be finite, got {} at index {i}", values[i]))),
    }
}

/// Checks a vector's length, naming the argument in the error.
pub fn ensure_len(name: &str, values: &[f64], len: usize) -> Result<()> {
    if values.len() == len {
        Ok(())
    } else {
        Err(Error::dims(name, format!("length {len}"), format!("length {}", values.len())))
    }
}
