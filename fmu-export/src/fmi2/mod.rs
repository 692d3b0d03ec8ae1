//! FMI 2.0 co-simulation: the C entry points' bodies, `export_fmi2!`
//! and `modelDescription.xml`.

#[cfg(feature = "c-api")]
pub mod api;
pub mod description;
#[cfg(feature = "c-api")]
mod export;

#[cfg(feature = "c-api")]
pub use fmi_sys::fmi2 as sys;

use crate::ValueType;

/// The FMI 2.0 element of a value type: FMI 2.0 has no 64-bit or unsigned integers, so the
/// seed is an Integer, and the flags are Integers (0, 1) as the FMUs have always had them.
pub fn type_of(t: ValueType) -> &'static str {
    match t {
        ValueType::Float64 => "Real",
        ValueType::Int32 | ValueType::UInt64 | ValueType::Boolean => "Integer",
        ValueType::Enumeration => "Enumeration",
    }
}
