//! The export layer's one error. Whatever its kind, a failed call is logged once through the
//! instance's logger and answered with Error (see `entry::with_instance`); the kind says
//! whose fault it was, for the message and for tests.

use std::fmt::Display;

// The status codes, for the C API.
#[cfg(feature = "c-api")]
pub use status::*;

#[cfg(feature = "c-api")]
mod status {
    /// A status of either version: fmi2Status and fmi3Status are both C enums (`c_uint`) that
    /// agree on OK, Warning, Discard, Error and Fatal.
    pub type Status = std::os::raw::c_uint;
    pub const OK: Status = 0;
    pub const WARNING: Status = 1;
    pub const DISCARD: Status = 2;
    pub const ERROR: Status = 3;
    pub const FATAL: Status = 4;
    // The headers agree.
    const _: () = {
        use fmi_sys::{fmi2, fmi3};
        assert!(fmi2::fmi2Status_fmi2OK == OK && fmi3::fmi3Status_fmi3OK == OK);
        assert!(fmi2::fmi2Status_fmi2Warning == WARNING && fmi3::fmi3Status_fmi3Warning == WARNING);
        assert!(fmi2::fmi2Status_fmi2Discard == DISCARD && fmi3::fmi3Status_fmi3Discard == DISCARD);
        assert!(fmi2::fmi2Status_fmi2Error == ERROR && fmi3::fmi3Status_fmi3Error == ERROR);
        assert!(fmi2::fmi2Status_fmi2Fatal == FATAL && fmi3::fmi3Status_fmi3Fatal == FATAL);
    };
}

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
    /// The model's own error, as the model words it (built out of line, as `refuse!` builds
    /// its errors).
    #[cold]
    #[inline(never)]
    pub fn model(e: impl Display) -> Self {
        ExportError::Model(e.to_string())
    }
}

/// `Err(ExportError::$kind(format!(…)))`, the error built out of line by [`cold`].
macro_rules! refuse {
    ($kind:ident, $($t:tt)*) => {
        Err($crate::error::cold(|| $crate::error::ExportError::$kind(format!($($t)*))))
    };
}

/// Makes a refusal's error out of line: its formatting stays out of the hot functions that
/// check and refuse (every entry point), which are then smaller and faster when nothing fails.
#[cold]
#[inline(never)]
pub(crate) fn cold<T>(make: impl FnOnce() -> T) -> T {
    make()
}

pub(crate) use refuse;
