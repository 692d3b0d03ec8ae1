//! The bridge's one error: its kind, decided where the error arises, gives the exit status
//! (2 for invalid input, before anything runs; 1 for a failure while running).

use std::fmt::Display;

#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// Invalid input: a flag, a system file, a parameter, a study to merge.
    #[error("{0}")]
    Invalid(String),
    /// A failure while running: a node, the network, a process, a file written.
    #[error("{0}")]
    Failed(String),
    #[error(transparent)]
    Fmu(#[from] fmu_host::HostError),
    #[error(transparent)]
    Cosim(#[from] cosim::Error),
}

impl BridgeError {
    /// The process's exit status for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            BridgeError::Invalid(_) => 2,
            // A file or a parameter the FMU cannot take is the input's fault.
            BridgeError::Fmu(fmu_host::HostError::Load(_) | fmu_host::HostError::Variable(_)) => 2,
            BridgeError::Cosim(e) => e.exit_code() as u8,
            BridgeError::Failed(_) | BridgeError::Fmu(_) => 1,
        }
    }
}

/// An error of some other library met while running.
pub fn as_failed(e: impl Display) -> BridgeError {
    BridgeError::Failed(e.to_string())
}

/// `BridgeError::Invalid` with a formatted message.
macro_rules! invalid {
    ($($t:tt)*) => {
        $crate::error::BridgeError::Invalid(format!($($t)*))
    };
}

/// `BridgeError::Failed` with a formatted message.
macro_rules! failed {
    ($($t:tt)*) => {
        $crate::error::BridgeError::Failed(format!($($t)*))
    };
}

pub(crate) use {failed, invalid};
