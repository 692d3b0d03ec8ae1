//! The FMI 3.0 co-simulation state machine (the standard's state diagram for co-simulation and
//! its table of callable functions), for an FMU without event mode, early return, clocks or
//! structural parameters, for the functions only this version has: which instance states each
//! may be called in. Those both versions have are one table, `stage::Common`. Every call on an
//! instance is checked against it once, where it enters (`entry::with_instance`). As in FMI
//! 2.0, what depends on the variable rather than the function — parameters are fixed after
//! initialisation, outputs exist once the model is built — is checked where variables are read
//! and written.
//!
//! Configuration Mode, Event Mode and Intermediate Update Mode are never entered, so their
//! functions fail in every state with the reason (see `shared::unsupported`).

use crate::stage::{Stage, ANY};
use Stage::*;

/// The functions called on an instance of this version.
pub type Function = crate::stage::Function<Own>;

/// The typed access FMI 3.0 has in place of FMI 2.0's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Own {
    /// fmi3Get<Type> of a type the FMU has (the name says which).
    Get(&'static str),
    /// fmi3Set<Type> of a type the FMU has.
    Set(&'static str),
}

impl crate::stage::OwnFunctions for Own {
    const VERSION: usize = crate::stage::FMI3;

    fn allowed(self) -> &'static [Stage] {
        match self {
            // Inputs until the end of Step Mode; parameters (variability fixed) only before
            // initialisation ends (checked per variable).
            Own::Set(_) => &[Instantiated, Initialization, Stepping],
            // Parameters can always be read; outputs once the model is built (per variable).
            Own::Get(_) => ANY,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Own::Get(name) | Own::Set(name) => name,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stage::{Call, Common};

    #[test]
    fn its_own_functions_follow_the_standard() {
        // Inputs are set until Step Mode ends; reads work after an error; a refusal names the
        // function and the state as FMI 3.0 does.
        let set = Function::Own(Own::Set("fmi3SetFloat64"));
        assert!(set.check(Error).is_err() && set.check(Terminated).is_err() && set.check(Stepping).is_ok());
        assert!(Function::Own(Own::Get("fmi3GetFloat64")).check(Error).is_ok());
        let e = Function::Common(Common::Terminate).check(Instantiated).unwrap_err();
        assert_eq!(e, crate::ExportError::NotNow("fmi3Terminate is not allowed in state `Instantiated`".into()));
    }
}
