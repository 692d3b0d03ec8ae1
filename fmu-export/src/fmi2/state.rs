//! The FMI 2.0 co-simulation state machine in one table (the standard's Fig. 5 and its table
//! of callable functions): which instance states each function may be called in. Every call
//! on an instance is checked against it once, where it enters (`entry::with_instance`). What
//! depends on the variable rather than the function — parameters are fixed after
//! initialisation, outputs exist once the model is built — is checked where variables are
//! read and written.

use crate::stage::{Call, Stage, ANY};

/// A state as FMI 2.0 names it.
pub fn stage_name(stage: Stage) -> &'static str {
    match stage {
        Stage::Instantiated => "instantiated",
        Stage::Initialization => "initialization mode",
        Stage::Stepping => "stepping (slave initialized)",
        Stage::Terminated => "terminated",
        Stage::Error => "error",
    }
}

/// The functions called on an instance (fmi2Instantiate and fmi2FreeInstance have none yet
/// or any more, and take no state).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    SetReal,
    SetInteger,
    DoStep,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetStatus,
    GetRealStatus,
    GetBooleanStatus,
    /// A function with nothing to act on here, in any state: one this FMU does not implement,
    /// Boolean and String access (it has no such variables), the status kinds it lacks.
    Other(&'static str),
}

use Stage::*;

impl Call for Function {
    crate::stage::shared_functions!(
        "fmi2FreeInstance",
        ExitInitializationMode,
        Terminate,
        Reset,
        GetFMUstate,
        SetFMUstate,
        FreeFMUstate,
        SerializedFMUstateSize,
        SerializeFMUstate,
        DeSerializeFMUstate
    );

    fn stage_name(stage: Stage) -> &'static str {
        stage_name(stage)
    }

    fn allowed(self) -> &'static [Stage] {
        match self {
            Function::SetupExperiment | Function::EnterInitializationMode => &[Instantiated],
            Function::ExitInitializationMode => &[Initialization],
            Function::Terminate | Function::DoStep => &[Stepping],
            // Inputs until the end of stepping; parameters only before initialisation ends
            // (checked per variable).
            Function::SetReal | Function::SetInteger => &[Instantiated, Initialization, Stepping],
            // Parameters can always be read; outputs once the model is built (per variable).
            Function::GetReal | Function::GetInteger => ANY,
            Function::SetDebugLogging
            | Function::Reset
            | Function::GetFMUstate
            | Function::SetFMUstate
            | Function::FreeFMUstate
            | Function::SerializedFMUstateSize
            | Function::SerializeFMUstate
            | Function::DeSerializeFMUstate
            | Function::GetStatus
            | Function::GetRealStatus
            | Function::GetBooleanStatus
            | Function::Other(_) => ANY,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Function::SetDebugLogging => "fmi2SetDebugLogging",
            Function::SetupExperiment => "fmi2SetupExperiment",
            Function::EnterInitializationMode => "fmi2EnterInitializationMode",
            Function::ExitInitializationMode => "fmi2ExitInitializationMode",
            Function::Terminate => "fmi2Terminate",
            Function::Reset => "fmi2Reset",
            Function::GetReal => "fmi2GetReal",
            Function::GetInteger => "fmi2GetInteger",
            Function::SetReal => "fmi2SetReal",
            Function::SetInteger => "fmi2SetInteger",
            Function::DoStep => "fmi2DoStep",
            Function::GetFMUstate => "fmi2GetFMUstate",
            Function::SetFMUstate => "fmi2SetFMUstate",
            Function::FreeFMUstate => "fmi2FreeFMUstate",
            Function::SerializedFMUstateSize => "fmi2SerializedFMUstateSize",
            Function::SerializeFMUstate => "fmi2SerializeFMUstate",
            Function::DeSerializeFMUstate => "fmi2DeSerializeFMUstate",
            Function::GetStatus => "fmi2GetStatus",
            Function::GetRealStatus => "fmi2GetRealStatus",
            Function::GetBooleanStatus => "fmi2GetBooleanStatus",
            Function::Other(name) => name,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_follows_the_standard() {
        // Only stepping steps and terminates; only instantiated sets up and enters
        // initialisation; after an error only the functions that inspect or restore work.
        assert_eq!(Function::DoStep.allowed(), &[Stepping]);
        assert!(Function::EnterInitializationMode.check(Initialization).is_err());
        assert!(Function::SetReal.check(Error).is_err() && Function::SetReal.check(Terminated).is_err());
        for f in [
            Function::Reset,
            Function::SetFMUstate,
            Function::GetFMUstate,
            Function::GetReal,
            Function::SetDebugLogging,
        ] {
            assert!(f.check(Error).is_ok(), "{f:?}");
        }
        let e = Function::Terminate.check(Instantiated).unwrap_err();
        assert_eq!(e, crate::ExportError::NotNow("fmi2Terminate is not allowed in state `instantiated`".into()));
    }
}
