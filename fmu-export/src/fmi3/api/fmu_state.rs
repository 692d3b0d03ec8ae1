//! The FMU-state functions of the FMI 3.0 API: get, set, free, serialise and deserialise. The
//! module safety section of `api` applies.

use super::*;

/// The body of fmi3GetFMUState.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn get_fmu_state<M: Model>(c: fmi3Instance, state: *mut fmi3FMUState) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::GetFMUState, |i| entry::get_state(i, state)) }
}

/// The body of fmi3SetFMUState.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn set_fmu_state<M: Model>(c: fmi3Instance, state: fmi3FMUState) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::SetFMUState, |i| entry::set_state(i, state)) }
}

/// The body of fmi3FreeFMUState.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn free_fmu_state<M: Model>(c: fmi3Instance, state: *mut fmi3FMUState) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::FreeFMUState, |_| entry::free_state::<M>(state)) }
}

/// The body of fmi3SerializedFMUStateSize.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi3Instance,
    state: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::SerializedFMUStateSize, |_| entry::serialized_size::<M>(state, size)) }
}

/// The body of fmi3SerializeFMUState.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi3Instance,
    state: fmi3FMUState,
    buffer: *mut sys::fmi3Byte,
    size: usize,
) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::SerializeFMUState, |_| entry::serialize::<M>(state, buffer, size)) }
}

/// The body of fmi3DeserializeFMUState.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi3Instance,
    buffer: *const sys::fmi3Byte,
    size: usize,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::DeserializeFMUState, |_| entry::deserialize::<M>(buffer, size, state)) }
}
