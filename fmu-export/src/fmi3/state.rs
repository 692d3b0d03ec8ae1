//! The FMI 3.0 co-simulation state machine in one table (the standard's state diagram for
//! co-simulation and its table of callable functions), for an FMU without event mode, early
//! return, clocks or structural parameters: which instance states each function may be called
//! in. Every call on an instance is checked against it once, where it enters
//! (`entry::with_instance`). As in FMI 2.0, what depends on the variable rather than the
//! function — parameters are fixed after initialisation, outputs exist once the model is built
//! — is checked where variables are read and written.
//!
//! Configuration Mode, Event Mode and Intermediate Update Mode are never entered, so their
//! functions fail in every state with the reason (see `shared::unsupported`).

use crate::stage::{Call, Stage, ANY};

/// A state as FMI 3.0 names it.
pub fn stage_name(stage: Stage) -> &'static str {
    match stage {
        Stage::Instantiated => "Instantiated",
        Stage::Initialization => "Initialization Mode",
        Stage::Stepping => "Step Mode",
        Stage::Terminated => "Terminated",
        Stage::Error => "error (after a call returned fmi3Error)",
    }
}

/// The functions called on an instance (the instantiate functions and fmi3FreeInstance have
/// none yet or any more, and take no state).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    SetDebugLogging,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    /// fmi3Get<Type> of a type the FMU has (the name says which).
    Get(&'static str),
    /// fmi3Set<Type> of a type the FMU has.
    Set(&'static str),
    DoStep,
    GetFMUState,
    SetFMUState,
    FreeFMUState,
    SerializedFMUStateSize,
    SerializeFMUState,
    DeserializeFMUState,
    /// A function with nothing to act on here, in any state: one of an interface type or a
    /// capability the FMU does not have, or access to a type it has no variables of.
    Other(&'static str),
}

use Stage::*;

impl Call for Function {
    crate::stage::shared_functions!(
        "fmi3FreeInstance",
        ExitInitializationMode,
        Terminate,
        Reset,
        GetFMUState,
        SetFMUState,
        FreeFMUState,
        SerializedFMUStateSize,
        SerializeFMUState,
        DeserializeFMUState
    );

    fn stage_name(stage: Stage) -> &'static str {
        stage_name(stage)
    }

    fn allowed(self) -> &'static [Stage] {
        match self {
            Function::EnterInitializationMode => &[Instantiated],
            Function::ExitInitializationMode => &[Initialization],
            // Without event mode, Step Mode follows initialisation directly.
            Function::DoStep => &[Stepping],
            Function::Terminate => &[Stepping],
            // Inputs until the end of Step Mode; parameters (variability fixed) only before
            // initialisation ends (checked per variable).
            Function::Set(_) => &[Instantiated, Initialization, Stepping],
            // Parameters can always be read; outputs once the model is built (per variable).
            Function::Get(_) => ANY,
            Function::SetDebugLogging
            | Function::Reset
            | Function::GetFMUState
            | Function::SetFMUState
            | Function::FreeFMUState
            | Function::SerializedFMUStateSize
            | Function::SerializeFMUState
            | Function::DeserializeFMUState
            | Function::Other(_) => ANY,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Function::SetDebugLogging => "fmi3SetDebugLogging",
            Function::EnterInitializationMode => "fmi3EnterInitializationMode",
            Function::ExitInitializationMode => "fmi3ExitInitializationMode",
            Function::Terminate => "fmi3Terminate",
            Function::Reset => "fmi3Reset",
            Function::Get(name) | Function::Set(name) | Function::Other(name) => name,
            Function::DoStep => "fmi3DoStep",
            Function::GetFMUState => "fmi3GetFMUState",
            Function::SetFMUState => "fmi3SetFMUState",
            Function::FreeFMUState => "fmi3FreeFMUState",
            Function::SerializedFMUStateSize => "fmi3SerializedFMUStateSize",
            Function::SerializeFMUState => "fmi3SerializeFMUState",
            Function::DeserializeFMUState => "fmi3DeserializeFMUState",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_follows_the_standard() {
        // Only Step Mode steps and terminates (no event mode); only Instantiated enters
        // initialisation; after an error only the functions that inspect or restore work.
        assert_eq!(Function::DoStep.allowed(), &[Stepping]);
        assert!(Function::EnterInitializationMode.check(Initialization).is_err());
        let set = Function::Set("fmi3SetFloat64");
        assert!(set.check(Error).is_err() && set.check(Terminated).is_err() && set.check(Stepping).is_ok());
        for f in [Function::Reset, Function::SetFMUState, Function::GetFMUState, Function::Get("fmi3GetFloat64")] {
            assert!(f.check(Error).is_ok(), "{f:?}");
        }
        let e = Function::Terminate.check(Instantiated).unwrap_err();
        assert_eq!(e, crate::ExportError::NotNow("fmi3Terminate is not allowed in state `Instantiated`".into()));
    }
}
