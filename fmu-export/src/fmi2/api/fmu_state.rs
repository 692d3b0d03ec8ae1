//! The FMU-state functions of the FMI 2.0 API: get, set, free, serialise and deserialise. The
//! module safety section of `api` applies.

use super::*;

/// The body of the C entry point for `get_fmu_state`.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::GetFMUstate, |i| entry::get_state(i, state)) }
}

/// The body of the C entry point for `set_fmu_state`.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::SetFMUstate, |i| entry::set_state(i, state)) }
}

/// The body of the C entry point for `free_fmu_state`.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::FreeFMUstate, |_| entry::free_state::<M>(state)) }
}

/// The body of the C entry point for `serialized_fmu_state_size`.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::SerializedFMUstateSize, |_| entry::serialized_size::<M>(state, size)) }
}

/// The body of the C entry point for `serialize_fmu_state`.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    buffer: *mut sys::fmi2Byte,
    size: usize,
) -> fmi2Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe {
        with_instance::<M, _>(c, Function::SerializeFMUstate, |_| entry::serialize::<M>(state, buffer as *mut u8, size))
    }
}

/// The body of the C entry point for `deserialize_fmu_state`.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    buffer: *const sys::fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe {
        with_instance::<M, _>(c, Function::DeSerializeFMUstate, |_| {
            entry::deserialize::<M>(buffer as *const u8, size, state)
        })
    }
}
