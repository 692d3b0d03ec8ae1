//! FMI 3.0 co-simulation: the C entry points' bodies, `export_fmi3!`
//! and `modelDescription.xml`, from the same declarations as FMI 2.0.

#[cfg(feature = "c-api")]
pub mod api;
pub mod description;
#[cfg(feature = "c-api")]
mod export;
#[cfg(feature = "c-api")]
mod export_unsupported;
#[cfg(feature = "c-api")]
mod export_values;

#[cfg(feature = "c-api")]
pub use fmi_sys::fmi3 as sys;

use crate::ValueType;

/// The FMI 3.0 element of a value type (an Enumeration is read and set as an Int64).
pub fn type_of(t: ValueType) -> &'static str {
    match t {
        ValueType::Float64 => "Float64",
        ValueType::Int32 => "Int32",
        ValueType::UInt64 => "UInt64",
        ValueType::Enumeration => "Enumeration",
        ValueType::Boolean => "Boolean",
    }
}
