//! Co-simulation master for the Delphin2 depth/pitch MPC study: the closed loop of docs/model.md §3,
//! scenarios, statistics, sweeps, the paper's figures, and the files they are written to.

#![forbid(unsafe_code)]

pub mod bench;
pub mod cli;
pub mod closed_loop;
pub mod interval;
pub mod margin;
pub mod network;
pub mod open_loop;
pub mod output;
pub mod paper;
pub mod plot;
pub mod predict;
mod profile;
pub mod scenario;
pub mod shard;
pub mod stats;
pub mod sweep;
pub mod tune;
pub mod via_fmu;

pub use closed_loop::{run_in_process, Row, SimError};
pub use scenario::{Scenario, ScenarioError};
pub use stats::{summarize, Summary};

/// Everything a command can fail with. Invalid input (exit status 2) is kept apart from
/// failures while running or writing (exit status 1).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Invalid(#[from] ScenarioError),
    #[error("invalid argument: {0}")]
    Argument(String),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{path}: {why}")]
    Io { path: String, why: String },
}

/// A flag's text that does not parse: clap prints it as the reason the value was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct FlagError(pub String);

// A flag's parser words its own message; `?` on one makes it the flag's error.
impl From<String> for FlagError {
    fn from(message: String) -> Self {
        FlagError(message)
    }
}

impl From<FlagError> for Error {
    fn from(e: FlagError) -> Self {
        Error::Argument(e.0)
    }
}

impl Error {
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Invalid(_) | Error::Argument(_) => 2,
            Error::Sim(_) | Error::Io { .. } => 1,
        }
    }
}
