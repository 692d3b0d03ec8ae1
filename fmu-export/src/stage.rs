//! The instance states both FMI versions share. Each version's state table (`fmi2::state`,
//! `fmi3::state`) says which of its functions may be called in which of these, and names them
//! as its standard does.

use crate::error::ExportError;
use serde::{Deserialize, Serialize};

/// The instance states of co-simulation without event mode. `Stepping` is FMI 2.0's
/// slaveInitialized (stepComplete; this FMU never leaves a step pending) and FMI 3.0's Step
/// Mode. FMI 3.0's Configuration, Event and Intermediate Update modes are never entered: the
/// models have no structural parameters, no event mode and no early return.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Stage {
    Instantiated,
    Initialization,
    Stepping,
    Terminated,
    Error,
}

pub const ANY: &[Stage] =
    &[Stage::Instantiated, Stage::Initialization, Stage::Stepping, Stage::Terminated, Stage::Error];

/// A function of one version's API, checked against that version's state table where it
/// enters.
pub trait Call: Copy {
    /// The C name, for log lines.
    fn name(self) -> &'static str;
    /// The states the function may be called in.
    fn allowed(self) -> &'static [Stage];
    /// The state's name as the version's standard says it.
    fn stage_name(stage: Stage) -> &'static str;

    /// The functions both versions have, for the entry points they share (`crate::shared`).
    const SET_DEBUG_LOGGING: Self;
    /// freeInstance's C name (it takes no state, so it has no entry in the table).
    const FREE_INSTANCE: &'static str;
    const EXIT_INITIALIZATION_MODE: Self;
    const TERMINATE: Self;
    const RESET: Self;
    const GET_FMU_STATE: Self;
    const SET_FMU_STATE: Self;
    const FREE_FMU_STATE: Self;
    const SERIALIZED_FMU_STATE_SIZE: Self;
    const SERIALIZE_FMU_STATE: Self;
    const DESERIALIZE_FMU_STATE: Self;
    /// A function with nothing to act on here, by its C name.
    fn other(name: &'static str) -> Self;

    /// Refuses the call in a state the table does not allow.
    #[inline]
    fn check(self, stage: Stage) -> Result<(), ExportError> {
        if self.allowed().contains(&stage) {
            Ok(())
        } else {
            Err(not_now(self.name(), Self::stage_name(stage)))
        }
    }
}

/// The [`Call`] constants of the functions both versions have, given as the version's own
/// `Function` variants, in the order of the trait.
macro_rules! shared_functions {
    ($free_instance:literal, $exit:ident, $terminate:ident, $reset:ident, $get:ident, $set:ident, $free:ident, $size:ident, $serialize:ident, $deserialize:ident) => {
        const SET_DEBUG_LOGGING: Self = Function::SetDebugLogging;
        const FREE_INSTANCE: &'static str = $free_instance;
        const EXIT_INITIALIZATION_MODE: Self = Function::$exit;
        const TERMINATE: Self = Function::$terminate;
        const RESET: Self = Function::$reset;
        const GET_FMU_STATE: Self = Function::$get;
        const SET_FMU_STATE: Self = Function::$set;
        const FREE_FMU_STATE: Self = Function::$free;
        const SERIALIZED_FMU_STATE_SIZE: Self = Function::$size;
        const SERIALIZE_FMU_STATE: Self = Function::$serialize;
        const DESERIALIZE_FMU_STATE: Self = Function::$deserialize;
        fn other(name: &'static str) -> Self {
            Function::Other(name)
        }
    };
}
pub(crate) use shared_functions;

/// The refusal of a call in a state its table does not allow, apart from the check every call
/// makes.
#[cold]
fn not_now(function: &str, stage: &str) -> ExportError {
    ExportError::NotNow(format!("{function} is not allowed in state `{stage}`"))
}
