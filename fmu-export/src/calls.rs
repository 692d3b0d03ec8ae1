//! The state machine of an instance as one table: each function a master calls on an instance,
//! its C name in each version, and the states that allow it, as a mask. A call is checked
//! against it once, where it enters (`entry::with_instance`). What depends on the variable
//! rather than the function (parameters are fixed after initialisation, outputs exist once the
//! model is built) is checked where variables are read and written.
//!
//! Both versions share the states: co-simulation without event mode, so FMI 3.0's Step Mode is
//! FMI 2.0's stepping, and Configuration, Event and Intermediate Update Mode are never entered
//! (the models have no structural parameters, no event mode and no early return).

use serde::{Deserialize, Serialize};

use crate::error::ExportError;

/// The state of an instance. `Stepping` is FMI 2.0's slaveInitialized (stepComplete: this FMU
/// never leaves a step pending) and FMI 3.0's Step Mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum InstanceState {
    Instantiated,
    Initialization,
    Stepping,
    Terminated,
    Error,
}

/// The FMI version of an instance's API.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    Fmi2,
    Fmi3,
}

impl InstanceState {
    /// Its name as the version's standard says it.
    pub fn name(self, version: Version) -> &'static str {
        let [fmi2, fmi3] = match self {
            Self::Instantiated => ["instantiated", "Instantiated"],
            Self::Initialization => ["initialization mode", "Initialization Mode"],
            Self::Stepping => ["stepping (slave initialized)", "Step Mode"],
            Self::Terminated => ["terminated", "Terminated"],
            Self::Error => ["error", "error (after a call returned fmi3Error)"],
        };
        match version {
            Version::Fmi2 => fmi2,
            Version::Fmi3 => fmi3,
        }
    }
}

// The masks of states: a bit a state.
pub const INSTANTIATED: u8 = 1 << InstanceState::Instantiated as u8;
pub const INITIALIZATION: u8 = 1 << InstanceState::Initialization as u8;
pub const STEPPING: u8 = 1 << InstanceState::Stepping as u8;
pub const TERMINATED: u8 = 1 << InstanceState::Terminated as u8;
pub const ERROR: u8 = 1 << InstanceState::Error as u8;
pub const ANY: u8 = INSTANTIATED | INITIALIZATION | STEPPING | TERMINATED | ERROR;
/// Inputs may be set until stepping ends, parameters only before initialisation ends (checked
/// per variable).
pub const SETTING: u8 = INSTANTIATED | INITIALIZATION | STEPPING;

/// A function called on an instance: its C name, the states that allow it, its version.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Call {
    pub name: &'static str,
    allowed: u8,
    pub version: Version,
}

impl Call {
    pub const fn new(version: Version, name: &'static str, allowed: u8) -> Self {
        Self { name, allowed, version }
    }

    /// Refuses the call in a state the table does not allow.
    #[inline]
    pub fn check(self, state: InstanceState) -> Result<(), ExportError> {
        if self.allowed & (1 << state as u8) != 0 {
            Ok(())
        } else {
            Err(not_now(self.name, state.name(self.version)))
        }
    }
}

/// The refusal of a call in a state the table does not allow, apart from the check every call
/// makes.
#[cold]
fn not_now(function: &str, state: &str) -> ExportError {
    ExportError::NotNow(format!("{function} is not allowed in state `{state}`"))
}

/// A version's API: its version and the calls both versions have, in its names. The bodies both
/// versions share (`crate::shared`) take it as a type.
pub trait Api {
    const VERSION: Version;
    const SHARED: SharedCalls;
}

/// FMI 2.0's API.
pub struct Fmi2;
/// FMI 3.0's API.
pub struct Fmi3;

/// The table of the calls both versions have: (FMI 2.0 name, FMI 3.0 name, states).
macro_rules! shared_calls {
    ($($call:ident: $fmi2:literal, $fmi3:literal, $allowed:expr;)*) => {
        /// The calls both versions have, in one version's names.
        pub struct SharedCalls {
            $(pub $call: Call,)*
        }
        impl Api for Fmi2 {
            const VERSION: Version = Version::Fmi2;
            const SHARED: SharedCalls = SharedCalls { $($call: Call::new(Version::Fmi2, $fmi2, $allowed),)* };
        }
        impl Api for Fmi3 {
            const VERSION: Version = Version::Fmi3;
            const SHARED: SharedCalls = SharedCalls { $($call: Call::new(Version::Fmi3, $fmi3, $allowed),)* };
        }
    };
}

shared_calls! {
    set_debug_logging: "fmi2SetDebugLogging", "fmi3SetDebugLogging", ANY;
    // Here for its name (the log line of a free): it takes no state, so it is never checked.
    free_instance: "fmi2FreeInstance", "fmi3FreeInstance", ANY;
    enter_initialization_mode: "fmi2EnterInitializationMode", "fmi3EnterInitializationMode", INSTANTIATED;
    exit_initialization_mode: "fmi2ExitInitializationMode", "fmi3ExitInitializationMode", INITIALIZATION;
    do_step: "fmi2DoStep", "fmi3DoStep", STEPPING;
    terminate: "fmi2Terminate", "fmi3Terminate", STEPPING;
    // After an error only the functions that inspect or restore work, and these do.
    reset: "fmi2Reset", "fmi3Reset", ANY;
    get_fmu_state: "fmi2GetFMUstate", "fmi3GetFMUState", ANY;
    set_fmu_state: "fmi2SetFMUstate", "fmi3SetFMUState", ANY;
    free_fmu_state: "fmi2FreeFMUstate", "fmi3FreeFMUState", ANY;
    serialized_fmu_state_size: "fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize", ANY;
    serialize_fmu_state: "fmi2SerializeFMUstate", "fmi3SerializeFMUState", ANY;
    deserialize_fmu_state: "fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState", ANY;
}

/// The calls both versions have, in `version`'s names.
pub fn shared(version: Version) -> SharedCalls {
    match version {
        Version::Fmi2 => Fmi2::SHARED,
        Version::Fmi3 => Fmi3::SHARED,
    }
}

/// The calls only FMI 2.0 has (FMI 3.0's typed Get and Set stand for the Real and Integer
/// access, its fmi3EnterInitializationMode takes the experiment's times, and it has no status
/// functions). Parameters can always be read, outputs once the model is built (per variable).
pub mod fmi2 {
    use super::{Call, Version::Fmi2, ANY, INSTANTIATED, SETTING};
    pub const SETUP_EXPERIMENT: Call = Call::new(Fmi2, "fmi2SetupExperiment", INSTANTIATED);
    pub const GET_REAL: Call = Call::new(Fmi2, "fmi2GetReal", ANY);
    pub const GET_INTEGER: Call = Call::new(Fmi2, "fmi2GetInteger", ANY);
    pub const SET_REAL: Call = Call::new(Fmi2, "fmi2SetReal", SETTING);
    pub const SET_INTEGER: Call = Call::new(Fmi2, "fmi2SetInteger", SETTING);
    pub const GET_STATUS: Call = Call::new(Fmi2, "fmi2GetStatus", ANY);
    pub const GET_REAL_STATUS: Call = Call::new(Fmi2, "fmi2GetRealStatus", ANY);
    pub const GET_BOOLEAN_STATUS: Call = Call::new(Fmi2, "fmi2GetBooleanStatus", ANY);
}

/// FMI 3.0's typed access, by the function's name: fmi3Get<Type> in any state, fmi3Set<Type>
/// until stepping ends.
pub mod fmi3 {
    use super::{Call, Version::Fmi3, ANY, SETTING};
    pub const fn get(name: &'static str) -> Call {
        Call::new(Fmi3, name, ANY)
    }
    pub const fn set(name: &'static str) -> Call {
        Call::new(Fmi3, name, SETTING)
    }
}

/// A function with nothing to act on here (a function this FMU does not implement, a
/// capability or a variable type it lacks), allowed in any state: it fails with its reason.
pub const fn other(version: Version, name: &'static str) -> Call {
    Call::new(version, name, ANY)
}

#[cfg(test)]
mod tests {
    use super::InstanceState::*;
    use super::*;

    #[test]
    fn the_table_follows_both_standards() {
        // Only stepping steps and terminates (FMI 3.0 without event mode alike); only
        // instantiated enters initialisation or sets up; inputs are set until stepping ends;
        // after an error only the functions that inspect or restore work; each version names a
        // function and a state its own way.
        let v2 = Fmi2::SHARED;
        assert!(v2.do_step.check(Stepping).is_ok() && v2.do_step.check(Initialization).is_err());
        assert!(v2.enter_initialization_mode.check(Initialization).is_err());
        for c in [v2.reset, v2.set_fmu_state, v2.get_fmu_state, v2.set_debug_logging] {
            assert!(c.check(Error).is_ok(), "{c:?}");
        }
        let e = v2.terminate.check(Instantiated).unwrap_err();
        assert_eq!(e, ExportError::NotNow("fmi2Terminate is not allowed in state `instantiated`".into()));
        assert_eq!(
            (Fmi2::SHARED.get_fmu_state.name, Fmi3::SHARED.get_fmu_state.name),
            ("fmi2GetFMUstate", "fmi3GetFMUState")
        );
        assert!(fmi2::SETUP_EXPERIMENT.check(Initialization).is_err());
        let set = fmi2::SET_REAL;
        assert!(set.check(Error).is_err() && set.check(Terminated).is_err() && set.check(Stepping).is_ok());
        assert!(fmi2::GET_REAL.check(Error).is_ok());
        let e = fmi2::SETUP_EXPERIMENT.check(Stepping).unwrap_err();
        assert_eq!(
            e,
            ExportError::NotNow("fmi2SetupExperiment is not allowed in state `stepping (slave initialized)`".into())
        );
        let e = fmi3::set("fmi3SetFloat64").check(Terminated).unwrap_err();
        assert_eq!(e, ExportError::NotNow("fmi3SetFloat64 is not allowed in state `Terminated`".into()));
    }
}
