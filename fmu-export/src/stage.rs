//! The instance states both FMI versions share and each version's names for them; the functions
//! both versions have (`Common`: the states that allow each, and both C names); and the generic
//! `Function<O>` a call is checked as, where `O` is a version's own functions (`fmi2::state`,
//! `fmi3::state`: their states and names).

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

/// The column of each version in the tables both share ([`Stage::names`], [`Common::names`]).
pub const FMI2: usize = 0;
pub const FMI3: usize = 1;

impl Stage {
    /// Its name as each standard says it: FMI 2.0's, FMI 3.0's.
    pub fn names(self) -> [&'static str; 2] {
        match self {
            Stage::Instantiated => ["instantiated", "Instantiated"],
            Stage::Initialization => ["initialization mode", "Initialization Mode"],
            Stage::Stepping => ["stepping (slave initialized)", "Step Mode"],
            Stage::Terminated => ["terminated", "Terminated"],
            Stage::Error => ["error", "error (after a call returned fmi3Error)"],
        }
    }
}

pub const ANY: &[Stage] =
    &[Stage::Instantiated, Stage::Initialization, Stage::Stepping, Stage::Terminated, Stage::Error];

/// The functions both versions have. The same states allow each in both (FMI 3.0's Step Mode
/// is FMI 2.0's stepping: without event mode it follows initialisation directly); only the C
/// name differs, and for the FMU-state functions its spelling too.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Common {
    SetDebugLogging,
    /// Here for its name (the log line of a free): it takes no state, so no call is ever
    /// checked against it.
    FreeInstance,
    EnterInitializationMode,
    ExitInitializationMode,
    DoStep,
    Terminate,
    Reset,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeserializeFmuState,
}

use Stage::*;

impl Common {
    /// The states it may be called in.
    pub fn allowed(self) -> &'static [Stage] {
        match self {
            Common::EnterInitializationMode => &[Instantiated],
            Common::ExitInitializationMode => &[Initialization],
            Common::DoStep | Common::Terminate => &[Stepping],
            // After an error only the functions that inspect or restore work, and these do.
            Common::SetDebugLogging
            | Common::FreeInstance
            | Common::Reset
            | Common::GetFmuState
            | Common::SetFmuState
            | Common::FreeFmuState
            | Common::SerializedFmuStateSize
            | Common::SerializeFmuState
            | Common::DeserializeFmuState => ANY,
        }
    }

    /// Its C name in FMI 2.0 and in FMI 3.0.
    pub fn names(self) -> [&'static str; 2] {
        match self {
            Common::SetDebugLogging => ["fmi2SetDebugLogging", "fmi3SetDebugLogging"],
            Common::FreeInstance => ["fmi2FreeInstance", "fmi3FreeInstance"],
            Common::EnterInitializationMode => ["fmi2EnterInitializationMode", "fmi3EnterInitializationMode"],
            Common::ExitInitializationMode => ["fmi2ExitInitializationMode", "fmi3ExitInitializationMode"],
            Common::DoStep => ["fmi2DoStep", "fmi3DoStep"],
            Common::Terminate => ["fmi2Terminate", "fmi3Terminate"],
            Common::Reset => ["fmi2Reset", "fmi3Reset"],
            Common::GetFmuState => ["fmi2GetFMUstate", "fmi3GetFMUState"],
            Common::SetFmuState => ["fmi2SetFMUstate", "fmi3SetFMUState"],
            Common::FreeFmuState => ["fmi2FreeFMUstate", "fmi3FreeFMUState"],
            Common::SerializedFmuStateSize => ["fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"],
            Common::SerializeFmuState => ["fmi2SerializeFMUstate", "fmi3SerializeFMUState"],
            Common::DeserializeFmuState => ["fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"],
        }
    }
}

/// A function called on an instance of one version: one both versions have, one of the
/// version's own (`O`), or one with nothing to act on here, in any state (a function this FMU
/// does not implement, a capability or a variable type it lacks), by its C name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function<O> {
    Common(Common),
    Own(O),
    Other(&'static str),
}

/// A version's own functions, with the states that allow each and its C name.
pub trait OwnFunctions: Copy {
    /// The version's column in the tables both share: [`FMI2`] or [`FMI3`].
    const VERSION: usize;
    fn allowed(self) -> &'static [Stage];
    fn name(self) -> &'static str;
}

/// A function of one version's API, checked against that version's state table where it
/// enters.
pub trait Call: Copy {
    /// The C name, for log lines.
    fn name(self) -> &'static str;
    /// The states the function may be called in.
    fn allowed(self) -> &'static [Stage];
    /// The state's name as the version's standard says it.
    fn stage_name(stage: Stage) -> &'static str;
    /// A function both versions have, for the entry points they share (`crate::shared`).
    fn common(function: Common) -> Self;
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

impl<O: OwnFunctions> Call for Function<O> {
    fn name(self) -> &'static str {
        match self {
            Function::Common(c) => c.names()[O::VERSION],
            Function::Own(o) => o.name(),
            Function::Other(name) => name,
        }
    }

    fn allowed(self) -> &'static [Stage] {
        match self {
            Function::Common(c) => c.allowed(),
            Function::Own(o) => o.allowed(),
            Function::Other(_) => ANY,
        }
    }

    fn stage_name(stage: Stage) -> &'static str {
        stage.names()[O::VERSION]
    }

    fn common(function: Common) -> Self {
        Function::Common(function)
    }

    fn other(name: &'static str) -> Self {
        Function::Other(name)
    }
}

/// The refusal of a call in a state its table does not allow, apart from the check every call
/// makes.
#[cold]
fn not_now(function: &str, stage: &str) -> ExportError {
    ExportError::NotNow(format!("{function} is not allowed in state `{stage}`"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shared_table_follows_both_standards() {
        // Only stepping steps and terminates (FMI 3.0 without event mode alike); only
        // instantiated enters initialisation; after an error only the functions that inspect
        // or restore work; each version names a function and a state its own way.
        type V2 = Function<crate::fmi2::state::Own>;
        assert_eq!(Common::DoStep.allowed(), &[Stepping]);
        assert!(V2::Common(Common::EnterInitializationMode).check(Initialization).is_err());
        for c in [Common::Reset, Common::SetFmuState, Common::GetFmuState, Common::SetDebugLogging] {
            assert!(V2::Common(c).check(Error).is_ok(), "{c:?}");
        }
        let e = V2::Common(Common::Terminate).check(Instantiated).unwrap_err();
        assert_eq!(e, ExportError::NotNow("fmi2Terminate is not allowed in state `instantiated`".into()));
        assert_eq!(Common::GetFmuState.names(), ["fmi2GetFMUstate", "fmi3GetFMUState"]);
    }
}
