//! The export layer's one error. Whatever its kind, a failed call is logged once through the
//! instance's logger and answered with Error (see `entry::with_instance`); the kind says
//! whose fault it was, for the message and for tests.

use std::fmt::Display;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExportError {
    /// The call is not allowed in the instance's state, or a parameter is fixed by now.
    #[error("{0}")]
    NotNow(String),
    /// An argument the standard does not allow: NULL, counts that disagree, an unknown value
    /// reference, a value of another type, a name that is not one of a choice's.
    #[error("{0}")]
    Argument(String),
    /// A value the model refuses, or the model's own failure.
    #[error("{0}")]
    Model(String),
    /// An FMU state that is not this FMU's, or bytes that are not one.
    #[error("{0}")]
    State(String),
}

impl ExportError {
    /// The model's own error, as the model words it.
    pub fn model(e: impl Display) -> Self {
        ExportError::Model(e.to_string())
    }
}

/// `Err(ExportError::$kind(format!(…)))`.
macro_rules! refuse {
    ($kind:ident, $($t:tt)*) => {
        Err($crate::error::ExportError::$kind(format!($($t)*)))
    };
}

pub(crate) use refuse;
