//! The FMI 2.0 co-simulation state machine (the standard's Fig. 5 and its table of callable
//! functions) for the functions only this version has: which instance states each may be
//! called in. Those both versions have are one table, `stage::Common`. Every call
//! on an instance is checked against it once, where it enters (`entry::with_instance`). What
//! depends on the variable rather than the function — parameters are fixed after
//! initialisation, outputs exist once the model is built — is checked where variables are
//! read and written.

use crate::stage::{Stage, ANY};
use Stage::*;

/// The functions called on an instance of this version.
pub type Function = crate::stage::Function<Own>;

/// The functions FMI 3.0 does not have: its typed Get and Set stand for the Real and Integer
/// access, its fmi3EnterInitializationMode takes the experiment's times, and it has no status
/// functions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Own {
    SetupExperiment,
    GetReal,
    GetInteger,
    SetReal,
    SetInteger,
    GetStatus,
    GetRealStatus,
    GetBooleanStatus,
}

impl crate::stage::OwnFunctions for Own {
    const VERSION: usize = crate::stage::FMI2;

    fn allowed(self) -> &'static [Stage] {
        match self {
            Own::SetupExperiment => &[Instantiated],
            // Inputs until the end of stepping; parameters only before initialisation ends
            // (checked per variable).
            Own::SetReal | Own::SetInteger => &[Instantiated, Initialization, Stepping],
            // Parameters can always be read; outputs once the model is built (per variable).
            Own::GetReal | Own::GetInteger => ANY,
            Own::GetStatus | Own::GetRealStatus | Own::GetBooleanStatus => ANY,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Own::SetupExperiment => "fmi2SetupExperiment",
            Own::GetReal => "fmi2GetReal",
            Own::GetInteger => "fmi2GetInteger",
            Own::SetReal => "fmi2SetReal",
            Own::SetInteger => "fmi2SetInteger",
            Own::GetStatus => "fmi2GetStatus",
            Own::GetRealStatus => "fmi2GetRealStatus",
            Own::GetBooleanStatus => "fmi2GetBooleanStatus",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stage::Call;

    #[test]
    fn its_own_functions_follow_the_standard() {
        // Only instantiated sets up; inputs are set until stepping ends; reads work after an
        // error; a refusal names the state as FMI 2.0 does.
        assert!(Function::Own(Own::SetupExperiment).check(Initialization).is_err());
        let set = Function::Own(Own::SetReal);
        assert!(set.check(Error).is_err() && set.check(Terminated).is_err() && set.check(Stepping).is_ok());
        assert!(Function::Own(Own::GetReal).check(Error).is_ok());
        let e = Function::Own(Own::SetupExperiment).check(Stepping).unwrap_err();
        assert_eq!(
            e,
            crate::ExportError::NotNow(
                "fmi2SetupExperiment is not allowed in state `stepping (slave initialized)`".into()
            )
        );
    }
}
