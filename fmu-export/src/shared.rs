//! The bodies of the C entry points whose rules FMI 2.0 and FMI 3.0 share — leaving
//! initialisation, terminating, resetting, the FMU-state functions and a capability the FMU
//! does not declare — generic over the version's function table `C` (its state table and its
//! names), so each is written once. Both export macros call them.
//!
//! # Safety
//!
//! Every `pub unsafe fn` here takes the arguments of the C function of its name in either
//! version (both versions' instance, FMU-state and status types are `void*`, `void*` and a C
//! enum): the instance is NULL or any pointer (only a live instance of this model, checked
//! against the registry, is dereferenced), and every other pointer is NULL (refused) or valid
//! for what the standard gives it.

use crate::entry::{self, with_instance, Handle, StateHandle, Status, OK};
use crate::error::refuse;
use crate::stage::Call;
use crate::Model;

/// exitInitializationMode: step mode follows (neither version's FMU has an event mode).
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn exit_initialization_mode<M: Model, C: Call>(c: Handle) -> Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, C>(c, C::EXIT_INITIALIZATION_MODE, |i| i.exit_initialization_mode().map(|_| OK)) }
}

/// terminate.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn terminate<M: Model, C: Call>(c: Handle) -> Status {
    // SAFETY: as for `exit_initialization_mode`.
    unsafe { with_instance::<M, C>(c, C::TERMINATE, |i| i.terminate().map(|_| OK)) }
}

/// reset: back to the state right after instantiation, with default values.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn reset<M: Model, C: Call>(c: Handle) -> Status {
    // SAFETY: as for `exit_initialization_mode`.
    unsafe {
        with_instance::<M, C>(c, C::RESET, |i| {
            i.reset();
            Ok(OK)
        })
    }
}

/// A function of a capability the FMU does not declare: an error with the reason, in any state.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn unsupported<M: Model, C: Call>(c: Handle, function: &'static str, why: &str) -> Status {
    // SAFETY: as for `exit_initialization_mode`.
    unsafe { with_instance::<M, C>(c, C::other(function), |_| refuse!(Argument, "not supported: {why}")) }
}

/// getFMUState.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn get_fmu_state<M: Model, C: Call>(c: Handle, state: *mut StateHandle) -> Status {
    // SAFETY: as for `exit_initialization_mode`; `state` is checked by `get_state`.
    unsafe { with_instance::<M, C>(c, C::GET_FMU_STATE, |i| entry::get_state(i, state)) }
}

/// setFMUState.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn set_fmu_state<M: Model, C: Call>(c: Handle, state: StateHandle) -> Status {
    // SAFETY: as for `exit_initialization_mode`; `state` is checked against the registry.
    unsafe { with_instance::<M, C>(c, C::SET_FMU_STATE, |i| entry::set_state(i, state)) }
}

/// freeFMUState.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn free_fmu_state<M: Model, C: Call>(c: Handle, state: *mut StateHandle) -> Status {
    // SAFETY: as for `exit_initialization_mode`; `state` is checked against the registry.
    unsafe { with_instance::<M, C>(c, C::FREE_FMU_STATE, |_| entry::free_state::<M>(state)) }
}

/// serializedFMUStateSize.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn serialized_fmu_state_size<M: Model, C: Call>(c: Handle, state: StateHandle, size: *mut usize) -> Status {
    // SAFETY: as for `exit_initialization_mode`; `state` is checked against the registry.
    unsafe { with_instance::<M, C>(c, C::SERIALIZED_FMU_STATE_SIZE, |_| entry::serialized_size::<M>(state, size)) }
}

/// serializeFMUState into `buffer` of `size` bytes.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn serialize_fmu_state<M: Model, C: Call>(
    c: Handle,
    state: StateHandle,
    buffer: *mut u8,
    size: usize,
) -> Status {
    // SAFETY: as for `exit_initialization_mode`; `state` is checked against the registry.
    unsafe { with_instance::<M, C>(c, C::SERIALIZE_FMU_STATE, |_| entry::serialize::<M>(state, buffer, size)) }
}

/// deserializeFMUState from `buffer` of `size` bytes.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn deserialize_fmu_state<M: Model, C: Call>(
    c: Handle,
    buffer: *const u8,
    size: usize,
    state: *mut StateHandle,
) -> Status {
    // SAFETY: as for `exit_initialization_mode`; the bytes are validated like the API's values.
    unsafe { with_instance::<M, C>(c, C::DESERIALIZE_FMU_STATE, |_| entry::deserialize::<M>(buffer, size, state)) }
}
