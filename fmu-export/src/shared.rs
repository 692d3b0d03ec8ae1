//! The bodies of the C entry points whose rules FMI 2.0 and FMI 3.0 share, generic over the
//! version's API `V` (its calls and their names, `calls::Api`), so each is written once:
//! freeing an instance, debug logging, leaving initialisation, terminating, resetting, a
//! capability the FMU does not declare, and the FMU-state functions with the registry of the
//! states they hand out. Both export macros call them.
//!
//! # Safety
//!
//! Every `pub unsafe fn` here takes the arguments of the C function of its name in either
//! version (both versions' instance, FMU-state and status types are `void*`, `void*` and a C
//! enum; the export macros convert a Boolean to `bool` and a byte pointer to `u8`): the
//! instance is NULL or any pointer (only a live instance of this model, checked against the
//! registry, is dereferenced), and every other pointer is NULL (refused) or valid for what the
//! standard gives it.

use std::any::TypeId;
use std::collections::HashMap;
use std::ffi::c_char;
use std::hash::BuildHasherDefault;
use std::sync::{Mutex, MutexGuard, OnceLock};

use crate::calls::{self, Api};
use crate::entry::{self, guarded, slice, slice_mut, string, with_instance, AddressHasher, Handle, StateHandle};
use crate::error::{refuse, ExportError, Status, OK};
use crate::instance::{Core, Instance};
use crate::Model;

/// freeInstance, with the FMU states the instance still holds (the standard: it frees every
/// resource the FMU's functions allocated); a NULL or dead instance is ignored with a line on
/// stderr.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn free_instance<M: Model, V: Api>(c: Handle) {
    let function = V::SHARED.free_instance.name;
    guarded((), || match entry::unregister_instance::<M>(c) {
        Some(instance) => {
            instance.trace(function);
            free_states_of::<M>(c);
        }
        None => {
            let why = if c.is_null() { "a NULL instance" } else { "an instance that is not live (freed twice?)" };
            eprintln!("{}: {function} called with {why}; ignored", M::INFO.model_identifier);
        }
    })
}

crate::entry::entry_points! {
    /// setDebugLogging: `on` for the `n` categories named (all of them when `n` is 0);
    /// `categories` holds `n` C strings.
    set_debug_logging<M: Model, V: Api>(
        on: bool, n: usize, categories: *const *const c_char
    ) in V::SHARED.set_debug_logging => |i| {
        let names: Vec<&str> = slice(categories, n, "categories")?
            .iter()
            .map(|&p| string(p).ok_or_else(|| ExportError::Argument("a category is NULL or not UTF-8".into())))
            .collect::<Result<_, _>>()?;
        i.set_debug_logging(on, &names).map(|_| OK)
    };
    /// exitInitializationMode: step mode follows (neither version's FMU has an event mode).
    exit_initialization_mode<M: Model, V: Api>(

    ) in V::SHARED.exit_initialization_mode => |i| i.exit_initialization_mode().map(|_| OK);
    /// terminate.
    terminate<M: Model, V: Api>() in V::SHARED.terminate => |i| i.terminate().map(|_| OK);
    /// reset: back to the state right after instantiation, with default values.
    reset<M: Model, V: Api>() in V::SHARED.reset => |i| {
        i.reset();
        Ok(OK)
    };
    /// getFMUState.
    get_fmu_state<M: Model, V: Api>(
        state: *mut StateHandle
    ) in V::SHARED.get_fmu_state => |i| get_state(i, state);
    /// setFMUState.
    set_fmu_state<M: Model, V: Api>(state: StateHandle) in V::SHARED.set_fmu_state => |i| set_state(i, state);
    /// freeFMUState.
    free_fmu_state<M: Model, V: Api>(
        state: *mut StateHandle
    ) in V::SHARED.free_fmu_state => |_| free_state::<M>(state);
    /// serializedFMUStateSize.
    serialized_fmu_state_size<M: Model, V: Api>(
        state: StateHandle, size: *mut usize
    ) in V::SHARED.serialized_fmu_state_size => |_| serialized_size::<M>(state, size);
    /// serializeFMUState into `buffer` of `size` bytes.
    serialize_fmu_state<M: Model, V: Api>(
        state: StateHandle, buffer: *mut u8, size: usize
    ) in V::SHARED.serialize_fmu_state => |_| serialize::<M>(state, buffer, size);
    /// deserializeFMUState from `buffer` of `size` bytes.
    deserialize_fmu_state<M: Model, V: Api>(
        buffer: *const u8, size: usize, state: *mut StateHandle
    ) in V::SHARED.deserialize_fmu_state =>
        |i| deserialize::<M>(i, buffer, size, state);
}

/// A function of a capability the FMU does not declare: an error with the reason, in any state.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn unsupported<M: Model, V: Api>(c: Handle, function: &'static str, why: &str) -> Status {
    // SAFETY: as for `exit_initialization_mode`.
    unsafe { with_instance::<M>(c, calls::other(V::VERSION, function), |_| refuse!(Argument, "not supported: {why}")) }
}

// The FMU states behind those functions: a registry of live ones, as of instances, so a NULL,
// foreign or freed state is refused, and a state is a copy of an instance's core. A state's
// handle is not the core's address, which the allocator gives to the next state once it is
// freed: it is the address of one byte of `HANDLE_SPACE`, this library's own, taken in turn.
// So no other library or allocation has it, and it comes back only after `HANDLES` others: a
// stale handle is refused, and said to be freed. Each state belongs to the instance that last
// wrote it (by get or deserialize) and is freed with it. Another live instance of the same
// model may set it (a master may branch runs from one state).

/// A live FMU state: its model, its owner (an instance's address) and its core, a
/// `Box<Core<M>>` held as its address.
#[derive(Clone, Copy)]
struct Held {
    model: TypeId,
    owner: usize,
    core: usize,
}

/// The live states by handle, and how many handles were handed out.
struct States {
    live: HashMap<usize, Held, BuildHasherDefault<AddressHasher>>,
    handed_out: usize,
}

/// How many handles there are before one comes back.
const HANDLES: usize = 1 << 22;

/// The bytes whose addresses are the handles; never read or written. Atomics, so the space is
/// writable memory the loader zero-fills on demand (`.bss`): it costs no file size and no
/// memory until touched, and it is never touched.
static HANDLE_SPACE: [std::sync::atomic::AtomicU8; HANDLES] = [const { std::sync::atomic::AtomicU8::new(0) }; HANDLES];

static STATES: OnceLock<Mutex<States>> = OnceLock::new();

/// The registry of states, locked (a poisoned lock still holds a consistent map: no code that
/// holds it can leave it half-changed).
fn states() -> MutexGuard<'static, States> {
    let lock = STATES.get_or_init(|| Mutex::new(States { live: HashMap::default(), handed_out: 0 }));
    lock.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl States {
    /// The next handle that no live state has (after `HANDLES` of them they come round); None
    /// when every handle is live.
    fn hand_out(&mut self) -> Option<usize> {
        for _ in 0..HANDLES {
            let handle = HANDLE_SPACE[self.handed_out % HANDLES].as_ptr() as usize;
            self.handed_out += 1;
            if !self.live.contains_key(&handle) {
                return Some(handle);
            }
        }
        None
    }

    /// Why `state` is not a live state of `M`.
    fn refusal(&self, state: StateHandle) -> ExportError {
        let (h, first) = (state as usize, HANDLE_SPACE.as_ptr() as usize);
        let made_here = (first..first + HANDLES).contains(&h) && (h - first < self.handed_out);
        ExportError::State(match self.live.get(&h) {
            Some(_) => "the FMU state is another model's (this FMU made it for another model)".into(),
            None if made_here => "the FMU state is freed (by freeFMUState, or with the instance that held it)".into(),
            None => "the FMU state was not made by this FMU's get or deserialize function".into(),
        })
    }
}

/// Runs `f` on the live state `state` of `M`, under the registry's lock (so no other thread
/// frees it meanwhile).
fn with_state<M: Model, T>(state: StateHandle, f: impl FnOnce(&mut Core<M>, &mut Held) -> T) -> Result<T, ExportError> {
    if state.is_null() {
        return refuse!(Argument, "the FMU state is NULL");
    }
    let mut registry = states();
    match registry.live.get_mut(&(state as usize)) {
        Some(held) if held.model == TypeId::of::<M>() => {
            // SAFETY: a live entry of model `M` holds a `Box<Core<M>>` from `register_state`,
            // freed only when its entry leaves the registry, which this lock prevents.
            let core = unsafe { &mut *(held.core as *mut Core<M>) };
            Ok(f(core, held))
        }
        _ => Err(registry.refusal(state)),
    }
}

/// A new state holding `core`, owned by `owner`.
fn register_state<M: Model>(core: Core<M>, owner: &Instance<M>) -> Result<StateHandle, ExportError> {
    let mut registry = states();
    let Some(handle) = registry.hand_out() else {
        return refuse!(State, "{HANDLES} FMU states are live: free some before getting another");
    };
    let core = Box::into_raw(Box::new(core)) as usize;
    registry.live.insert(handle, Held { model: TypeId::of::<M>(), owner: owner as *const Instance<M> as usize, core });
    Ok(handle as StateHandle)
}

/// Frees the cores of `held`, each a `Box<Core<M>>` that has left the registry.
fn drop_cores<M: Model>(held: Vec<Held>) {
    for h in held {
        // SAFETY: each came from `register_state::<M>` and left the registry: freed once.
        drop(unsafe { Box::from_raw(h.core as *mut Core<M>) });
    }
}

/// Frees the states that instance `c` still holds (it was just freed). They leave the
/// registry under the lock; their memory goes after it.
fn free_states_of<M: Model>(c: Handle) {
    let (model, owner) = (TypeId::of::<M>(), c as usize);
    let mut orphans = Vec::new();
    states().live.retain(|_, held| {
        let orphan = held.model == model && held.owner == owner;
        if orphan {
            orphans.push(*held);
        }
        !orphan
    });
    drop_cores::<M>(orphans);
}

/// How many states of `M` are live: what a test counts to see that states do not leak.
#[cfg(test)]
pub(crate) fn live_states<M: Model>() -> usize {
    states().live.values().filter(|held| held.model == TypeId::of::<M>()).count()
}

/// get FMU state: a copy of the instance's core, into the state passed in if it is one of
/// ours (the standard lets the master hand one back for reuse), else into a new one.
///
/// # Safety
///
/// `state` is NULL (refused) or valid for reading and writing one pointer.
unsafe fn get_state<M: Model>(i: &mut Instance<M>, state: *mut StateHandle) -> Result<Status, ExportError> {
    if state.is_null() {
        return refuse!(Argument, "the FMU state argument is NULL");
    }
    // SAFETY: the pointer was checked non-NULL above and is valid for reading and writing, as the standard requires.
    let existing = unsafe { *state };
    if existing.is_null() {
        // SAFETY: the pointer was checked non-NULL above and is valid for writing, as the standard requires.
        unsafe { *state = register_state(i.core.clone(), i)? };
    } else {
        let owner = &*i as *const Instance<M> as usize;
        with_state::<M, _>(existing, |core, held| {
            *core = i.core.clone();
            held.owner = owner;
        })?;
    }
    Ok(OK)
}

/// set FMU state: the instance continues from a saved core.
fn set_state<M: Model>(i: &mut Instance<M>, state: StateHandle) -> Result<Status, ExportError> {
    i.core = with_state::<M, _>(state, |core, _| core.clone())?;
    Ok(OK)
}

/// free FMU state; a NULL state is nothing to free.
///
/// # Safety
///
/// `state` is NULL (refused) or valid for reading and writing one pointer.
unsafe fn free_state<M: Model>(state: *mut StateHandle) -> Result<Status, ExportError> {
    if state.is_null() {
        return refuse!(Argument, "the FMU state argument is NULL");
    }
    // SAFETY: the pointer was checked non-NULL above and is valid for reading and writing, as the standard requires.
    let s = unsafe { *state };
    if !s.is_null() {
        let freed = {
            let mut registry = states();
            match registry.live.get(&(s as usize)) {
                Some(held) if held.model == TypeId::of::<M>() => registry.live.remove(&(s as usize)),
                _ => return Err(registry.refusal(s)),
            }
        };
        drop_cores::<M>(freed.into_iter().collect());
        // SAFETY: the pointer was checked non-NULL above and is valid for writing, as the standard requires.
        unsafe { *state = std::ptr::null_mut() };
    }
    Ok(OK)
}

/// The size of a state's serialisation.
///
/// # Safety
///
/// `size` is NULL (refused) or valid for writing; `state` is any pointer (checked).
unsafe fn serialized_size<M: Model>(state: StateHandle, size: *mut usize) -> Result<Status, ExportError> {
    if size.is_null() {
        return refuse!(Argument, "size is NULL");
    }
    let bytes = with_state::<M, _>(state, |core, _| core.serialize())??;
    // SAFETY: the pointer was checked non-NULL above and is valid for writing, as the standard requires.
    unsafe { *size = bytes.len() };
    Ok(OK)
}

/// Serialises a state into `buffer` of exactly `size` bytes.
///
/// # Safety
///
/// `buffer` is NULL (refused) or valid for writing `size` bytes; `state` is checked.
unsafe fn serialize<M: Model>(state: StateHandle, buffer: *mut u8, size: usize) -> Result<Status, ExportError> {
    let bytes = with_state::<M, _>(state, |core, _| core.serialize())??;
    if bytes.len() != size {
        return refuse!(
            Argument,
            "size = {size}, but the state serialises to {} bytes (ask for the serialised size first)",
            bytes.len()
        );
    }
    // SAFETY: the pointer and count are the caller's, valid as the standard requires (# Safety).
    unsafe { slice_mut(buffer, size, "serializedState")? }.copy_from_slice(&bytes);
    Ok(OK)
}

/// Rebuilds a state from its serialisation, validated like the API validates values, into the
/// state passed in if it is one of ours, else into a new one.
///
/// # Safety
///
/// `buffer` is NULL (refused unless `size` is 0) or valid for reading `size` bytes; `state` is
/// NULL (refused) or valid for reading and writing one pointer.
unsafe fn deserialize<M: Model>(
    i: &Instance<M>,
    buffer: *const u8,
    size: usize,
    state: *mut StateHandle,
) -> Result<Status, ExportError> {
    if state.is_null() {
        return refuse!(Argument, "the FMU state argument is NULL");
    }
    // SAFETY: the pointer and count are the caller's, valid as the standard requires (# Safety).
    let core = Core::<M>::deserialize(unsafe { slice(buffer, size, "serializedState")? })?;
    // SAFETY: the pointer was checked non-NULL above and is valid for reading and writing, as the standard requires.
    let existing = unsafe { *state };
    let owner = i as *const Instance<M> as usize;
    let mut core = Some(core);
    let reused = !existing.is_null()
        && with_state::<M, _>(existing, |saved, held| {
            *saved = core.take().expect("written once");
            held.owner = owner;
        })
        .is_ok();
    if !reused {
        // A NULL (or anything not ours, which is left untouched): a new state.
        // SAFETY: the pointer was checked non-NULL above and is valid for writing, as the standard requires.
        unsafe { *state = register_state(core.take().expect("not written"), i)? };
    }
    Ok(OK)
}
