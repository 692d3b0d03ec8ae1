//! The master side of FMI: load any FMI 2.0 or FMI 3.0 co-simulation FMU with the `fmi`
//! crate, instantiate it, and read and write its variables by name. This is the one place FMUs are
//! imported; `cosim --via-fmu` and the Zenoh nodes both use it.
//!
//! Nothing here knows a particular model. [`Binding`] connects an FMU to the Rust structs of a
//! model crate through that model's own declaration table (`fmu_export::Model::variables`),
//! so a host never repeats the variables' names.
//!
//! - `archive`: what an FMU file holds (its description, this host's binary) without the importer;
//! - `library`: [`FmuLibrary`], an FMU unpacked and its binary bound once;
//! - `instance`: [`FmuInstance`], one running instance and its calls;
//! - `binding`: [`Binding`], a model crate's structs moved through an instance by its table;
//! - `log`: what FMUs say through their logger, kept for the error that follows.

mod archive;
mod binding;
mod instance;
mod library;
mod log;

pub use binding::{named_by, Binding, Ports};
pub use instance::FmuInstance;
pub use library::FmuLibrary;

/// Why a call of this crate failed. Each message is complete (it names the FMU, the instance
/// or the variable); the kind says whose the fault is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HostError {
    /// The FMU file cannot be read, or is not an FMU this host can load.
    #[error("{0}")]
    Load(String),
    /// An FMI function returned an error status (the FMU's own words attached when it logged any).
    #[error("{0}")]
    Call(String),
    /// A variable the FMU lacks or declares with another type, or a value it cannot take.
    #[error("{0}")]
    Variable(String),
}

/// What a variable holds, in either version: FMI 2.0 Real / FMI 3.0 Float64, FMI 2.0 Integer
/// / FMI 3.0 Int32, Enumeration (FMI 2.0 sets it as an Integer, FMI 3.0 as an Int64), FMI 3.0
/// UInt64 and Boolean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Real,
    Integer,
    Enumeration,
    UInt64,
    Boolean,
}

/// A value to set on an FMU variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i64),
    UInt64(u64),
}

/// The FMI version of an FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    V2,
    V3,
}

impl std::fmt::Display for FmiVersion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FmiVersion::V2 => "FMI 2.0",
            FmiVersion::V3 => "FMI 3.0",
        })
    }
}
