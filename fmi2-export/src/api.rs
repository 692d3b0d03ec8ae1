//! The C API, generic over the model: pointer and argument checks, `catch_unwind` at every
//! entry, and the mapping of `Result`s onto `fmi2Status` with one log line per failure.
//!
//! Instances are tracked in a registry of live handles, so a NULL, foreign or already freed
//! `fmi2Component` is answered with `fmi2Error` (and a line on stderr, the only channel left
//! when there is no instance to log through) instead of undefined behaviour.

use std::collections::HashSet;
use std::ffi::{c_char, CStr, CString};
use std::hash::{BuildHasherDefault, Hasher};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Mutex, OnceLock};

use crate::description;
use crate::instance::{Core, Instance, LogCategory};
use crate::state::{Function, Stage};
use crate::sys::{self, fmi2Boolean, fmi2Component, fmi2FMUstate, fmi2Status, fmi2ValueReference};
use crate::Model;

const OK: fmi2Status = sys::fmi2Status_fmi2OK;
const DISCARD: fmi2Status = sys::fmi2Status_fmi2Discard;
const ERROR: fmi2Status = sys::fmi2Status_fmi2Error;
const FATAL: fmi2Status = sys::fmi2Status_fmi2Fatal;

/// Hashes an instance's address: a multiply and a fold, where SipHash cost more than the rest
/// of a small fmi2GetReal (every call checks the registry).
#[derive(Default)]
struct AddressHasher(u64);

impl Hasher for AddressHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_usize(self.0 as usize ^ usize::from(*b));
        }
    }
    fn write_usize(&mut self, address: usize) {
        // The low bits of an aligned address are zero: fold the well-mixed high half down.
        let h = (address as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 32);
    }
}

type Addresses = HashSet<usize, BuildHasherDefault<AddressHasher>>;

fn live() -> &'static Mutex<Addresses> {
    static LIVE: OnceLock<Mutex<Addresses>> = OnceLock::new();
    LIVE.get_or_init(|| Mutex::new(Addresses::default()))
}

fn is_live(c: fmi2Component) -> bool {
    live().lock().map(|s| s.contains(&(c as usize))).unwrap_or(false)
}

/// The FMU states this library handed out and has not freed. A state pointer from another
/// FMU (or a freed one) is refused instead of being reinterpreted as ours.
/// Live FMU states by (model type, address): a state is only ever taken for the model that
/// made it, even in a binary that links several models.
fn live_states() -> &'static Mutex<HashSet<(std::any::TypeId, usize)>> {
    static LIVE: OnceLock<Mutex<HashSet<(std::any::TypeId, usize)>>> = OnceLock::new();
    LIVE.get_or_init(|| Mutex::new(HashSet::new()))
}

const NOT_OURS: &str = "FMUstate was not made by this FMU's fmi2GetFMUstate or fmi2DeSerializeFMUstate, or is freed";

fn check_state<M: Model>(state: fmi2FMUstate) -> Result<(), String> {
    if state.is_null() {
        return Err("FMUstate is NULL".into());
    }
    let key = (std::any::TypeId::of::<M>(), state as usize);
    if live_states().lock().map(|s| s.contains(&key)).unwrap_or(false) {
        Ok(())
    } else {
        Err(NOT_OURS.into())
    }
}

/// Hands out a new FMU state.
fn register_state<M: Model>(core: Core<M>) -> fmi2FMUstate {
    let state = Box::into_raw(Box::new(core)) as fmi2FMUstate;
    if let Ok(mut s) = live_states().lock() {
        s.insert((std::any::TypeId::of::<M>(), state as usize));
    }
    state
}

/// Takes a state out of the registry, checking and removing under one lock, so two frees of
/// one state cannot both pass.
fn unregister_state<M: Model>(state: fmi2FMUstate) -> Result<(), String> {
    let key = (std::any::TypeId::of::<M>(), state as usize);
    let removed = live_states().lock().map(|mut s| s.remove(&key)).unwrap_or(false);
    if removed {
        Ok(())
    } else {
        Err(NOT_OURS.into())
    }
}

/// Runs `body` on the instance behind `c`; a failure is logged and becomes fmi2Error (the
/// instance enters the error state), a panic becomes fmi2Fatal.
unsafe fn with_instance<M: Model>(
    c: fmi2Component,
    function: Function,
    body: impl FnOnce(&mut Instance<M>) -> Result<fmi2Status, String>,
) -> fmi2Status {
    let function_name = function.name();
    if c.is_null() {
        eprintln!("{}: {function_name} called with a NULL instance", M::INFO.model_identifier);
        return ERROR;
    }
    if !is_live(c) {
        eprintln!(
            "{}: {function_name} called with an instance that is not live (freed already, or not from fmi2Instantiate)",
            M::INFO.model_identifier
        );
        return ERROR;
    }
    // SAFETY: `c` came from `instantiate::<M>` (it is in the registry) and is not freed.
    let instance = unsafe { &mut *(c as *mut Instance<M>) };
    instance.trace(function_name);
    // The one check of the state machine, for every function (state.rs).
    let checked = |instance: &mut Instance<M>| function.check(instance.core.stage).and_then(|_| body(instance));
    match catch_unwind(AssertUnwindSafe(|| checked(instance))) {
        Ok(Ok(status)) => status,
        Ok(Err(message)) => {
            instance.error(&format!("{function_name}: {message}"));
            instance.core.stage = Stage::Error;
            ERROR
        }
        Err(_) => {
            // A panic is a bug in the model; the instance cannot be trusted any more.
            let _ = catch_unwind(AssertUnwindSafe(|| {
                instance.log(
                    FATAL,
                    LogCategory::Error,
                    &format!("{function_name}: internal error (panic); the instance is unusable"),
                )
            }));
            instance.core.stage = Stage::Error;
            FATAL
        }
    }
}

/// Guards a function without an instance against panics.
fn guarded<T>(fallback: T, body: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or(fallback)
}

unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(format!("{what} is NULL with {n} elements"));
    }
    // SAFETY: the caller promises `n` valid elements behind a non-NULL pointer.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(format!("{what} is NULL with {n} elements"));
    }
    // SAFETY: as above, for writing.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

unsafe fn string<'a>(ptr: *const c_char) -> Option<&'a str> {
    if ptr.is_null() {
        None
    } else {
        // SAFETY: a non-NULL fmi2String is a NUL-terminated C string.
        unsafe { CStr::from_ptr(ptr) }.to_str().ok()
    }
}

pub fn types_platform() -> *const c_char {
    c"default".as_ptr()
}

pub fn version() -> *const c_char {
    c"2.0".as_ptr()
}

/// The body of the C entry point for `instantiate`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn instantiate<M: Model>(
    name: sys::fmi2String,
    kind: sys::fmi2Type,
    guid: sys::fmi2String,
    _resources: sys::fmi2String,
    functions: *const sys::fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    guarded(std::ptr::null_mut(), || {
        let id = M::INFO.model_identifier;
        if functions.is_null() {
            eprintln!("{id}: fmi2Instantiate: functions (the callback table) is NULL");
            return std::ptr::null_mut();
        }
        // SAFETY: checked non-NULL; the table outlives the instance by the standard.
        let functions = unsafe { &*functions };
        let name_str = unsafe { string(name) }.unwrap_or("");
        let instance = Instance::<M>::new(CString::new(name_str).unwrap_or_default(), functions, logging_on != 0);
        let fail = |why: String| {
            instance.error(&format!("fmi2Instantiate: {why}"));
            std::ptr::null_mut()
        };
        if name_str.is_empty() {
            return fail("instanceName is NULL or empty".into());
        }
        if kind != sys::fmi2Type_fmi2CoSimulation {
            return fail(format!("fmuType {kind} requested, but {id} implements co-simulation only"));
        }
        let expected = description::guid::<M>();
        match unsafe { string(guid) } {
            Some(g) if g == expected => {}
            Some(g) => {
                return fail(format!(
                "GUID {g} does not match this binary's {expected}; the modelDescription.xml belongs to another build"
            ))
            }
            None => return fail(format!("the GUID is NULL or not UTF-8; this binary's is {expected}")),
        }
        instance.trace("fmi2Instantiate");
        let c = Box::into_raw(Box::new(instance)) as fmi2Component;
        if let Ok(mut set) = live().lock() {
            set.insert(c as usize);
        }
        c
    })
}

/// The body of the C entry point for `free_instance`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn free_instance<M: Model>(c: fmi2Component) {
    guarded((), || {
        let removed = !c.is_null() && live().lock().map(|mut s| s.remove(&(c as usize))).unwrap_or(false);
        if !removed {
            let why = if c.is_null() { "a NULL instance" } else { "an instance that is not live (freed twice?)" };
            eprintln!("{}: fmi2FreeInstance called with {why}; ignored", M::INFO.model_identifier);
            return;
        }
        // SAFETY: it was live, so it is a Box<Instance<M>> from `instantiate`, freed once here.
        let instance = unsafe { Box::from_raw(c as *mut Instance<M>) };
        instance.trace("fmi2FreeInstance");
    })
}

/// The body of the C entry point for `set_debug_logging`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn set_debug_logging<M: Model>(
    c: fmi2Component,
    on: fmi2Boolean,
    n: usize,
    categories: *const sys::fmi2String,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::SetDebugLogging, |i| {
            let cats = slice(categories, n, "categories")?;
            let names: Vec<&str> =
                cats.iter().map(|&p| string(p).ok_or("a category is NULL or not UTF-8")).collect::<Result<_, _>>()?;
            i.set_debug_logging(on != 0, &names)?;
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `setup_experiment`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn setup_experiment<M: Model>(
    c: fmi2Component,
    _tol_defined: fmi2Boolean,
    _tol: f64,
    start: f64,
    stop_defined: fmi2Boolean,
    stop: f64,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::SetupExperiment, |i| {
            i.setup_experiment(start, (stop_defined != 0).then_some(stop))?;
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `enter_initialization_mode`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn enter_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with_instance::<M>(c, Function::EnterInitializationMode, |i| i.enter_initialization_mode().map(|_| OK)) }
}

/// The body of the C entry point for `exit_initialization_mode`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn exit_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with_instance::<M>(c, Function::ExitInitializationMode, |i| i.exit_initialization_mode().map(|_| OK)) }
}

/// The body of the C entry point for `terminate`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with_instance::<M>(c, Function::Terminate, |i| i.terminate().map(|_| OK)) }
}

/// The body of the C entry point for `reset`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::Reset, |i| {
            i.reset();
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `get_real`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn get_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    values: *mut f64,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::GetReal, |i| {
            let (vrs, out) = (slice(vr, n, "vr")?, slice_mut(values, n, "value")?);
            for (v, o) in vrs.iter().zip(out.iter_mut()) {
                *o = i.get_real(*v)?;
            }
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `get_integer`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn get_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    values: *mut i32,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::GetInteger, |i| {
            let (vrs, out) = (slice(vr, n, "vr")?, slice_mut(values, n, "value")?);
            for (v, o) in vrs.iter().zip(out.iter_mut()) {
                *o = i.get_integer(*v)?;
            }
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `set_real`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn set_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    values: *const f64,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::SetReal, |i| {
            let (vrs, vals) = (slice(vr, n, "vr")?, slice(values, n, "value")?);
            for (v, x) in vrs.iter().zip(vals) {
                i.set_real(*v, *x)?;
            }
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `set_integer`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn set_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    values: *const i32,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::SetInteger, |i| {
            let (vrs, vals) = (slice(vr, n, "vr")?, slice(values, n, "value")?);
            for (v, x) in vrs.iter().zip(vals) {
                i.set_integer(*v, *x)?;
            }
            Ok(OK)
        })
    }
}

/// Boolean and String access: the models have no such variables, so any reference is unknown.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn no_such_type<M: Model>(
    c: fmi2Component,
    function: &'static str,
    vr: *const fmi2ValueReference,
    n: usize,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::Other(function), |_| {
            let vrs = slice(vr, n, "vr")?;
            match vrs.first() {
                None => Ok(OK),
                Some(v) => Err(format!("unknown value reference {v}: this FMU has no variables of that type")),
            }
        })
    }
}

/// The body of the C entry point for `unsupported`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn unsupported<M: Model>(c: fmi2Component, function: &'static str, why: &str) -> fmi2Status {
    unsafe { with_instance::<M>(c, Function::Other(function), |_| Err(format!("not supported: {why}"))) }
}

/// The body of the C entry point for `do_step`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn do_step<M: Model>(c: fmi2Component, t: f64, h: f64, _no_prior: fmi2Boolean) -> fmi2Status {
    unsafe { with_instance::<M>(c, Function::DoStep, |i| i.do_step(t, h).map(|_| OK)) }
}

/// The body of the C entry point for `get_fmu_state`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::GetFMUstate, |i| {
            if state.is_null() {
                return Err("the FMUstate argument is NULL".into());
            }
            // Reuse a state the master hands back in, as the standard allows.
            let existing = *state;
            if existing.is_null() {
                *state = register_state(i.core.clone());
            } else {
                check_state::<M>(existing)?;
                // SAFETY: a live state of this library is a Box<Core<M>> (one model per library).
                *(existing as *mut Core<M>) = i.core.clone();
            }
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `set_fmu_state`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::SetFMUstate, |i| {
            check_state::<M>(state)?;
            // SAFETY: live states are Box<Core<M>> made by get/deserialize of this FMU.
            i.core = (*(state as *const Core<M>)).clone();
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `free_fmu_state`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::FreeFMUstate, |_| {
            if state.is_null() {
                return Err("the FMUstate argument is NULL".into());
            }
            if !(*state).is_null() {
                unregister_state::<M>(*state)?;
                // SAFETY: it was live, so it is ours and freed once here.
                drop(Box::from_raw(*state as *mut Core<M>));
                *state = std::ptr::null_mut();
            }
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `serialized_fmu_state_size`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::SerializedFMUstateSize, |_| {
            if size.is_null() {
                return Err("size is NULL".into());
            }
            check_state::<M>(state)?;
            *size = (*(state as *const Core<M>)).serialize()?.len();
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `serialize_fmu_state`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    buffer: *mut sys::fmi2Byte,
    size: usize,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::SerializeFMUstate, |_| {
            check_state::<M>(state)?;
            let bytes = (*(state as *const Core<M>)).serialize()?;
            if bytes.len() != size {
                return Err(format!(
                    "size = {size}, but the state serialises to {} bytes (ask fmi2SerializedFMUstateSize)",
                    bytes.len()
                ));
            }
            let out = slice_mut(buffer as *mut u8, size, "serializedState")?;
            out.copy_from_slice(&bytes);
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `deserialize_fmu_state`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    buffer: *const sys::fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::DeSerializeFMUstate, |_| {
            if state.is_null() {
                return Err("FMUstate is NULL".into());
            }
            let bytes = slice(buffer as *const u8, size, "serializedState")?;
            let core = Core::<M>::deserialize(bytes)?;
            let existing = *state;
            if !existing.is_null() && check_state::<M>(existing).is_ok() {
                // SAFETY: a live state of this library; reused like fmi2GetFMUstate does.
                *(existing as *mut Core<M>) = core;
            } else {
                // A NULL (or anything not ours, which is left untouched): a new state.
                *state = register_state(core);
            }
            Ok(OK)
        })
    }
}

/// The body of the C entry point for `get_status`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn get_status<M: Model>(c: fmi2Component, kind: sys::fmi2StatusKind, value: *mut fmi2Status) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::GetStatus, |i| {
            if kind == sys::fmi2StatusKind_fmi2DoStepStatus && !value.is_null() {
                // Steps are synchronous: the last one has finished with its returned status.
                *value = if i.core.stage == Stage::Error { ERROR } else { OK };
                return Ok(OK);
            }
            i.log(
                DISCARD,
                LogCategory::Warning,
                &format!("fmi2GetStatus: status kind {kind} is not available (no asynchronous steps)"),
            );
            Ok(DISCARD)
        })
    }
}

/// The body of the C entry point for `get_real_status`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn get_real_status<M: Model>(c: fmi2Component, kind: sys::fmi2StatusKind, value: *mut f64) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::GetRealStatus, |i| {
            if kind == sys::fmi2StatusKind_fmi2LastSuccessfulTime && !value.is_null() {
                *value = i.core.time;
                return Ok(OK);
            }
            i.log(DISCARD, LogCategory::Warning, &format!("fmi2GetRealStatus: status kind {kind} is not available"));
            Ok(DISCARD)
        })
    }
}

/// The body of the C entry point for `get_boolean_status`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn get_boolean_status<M: Model>(
    c: fmi2Component,
    kind: sys::fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::GetBooleanStatus, |i| {
            if kind == sys::fmi2StatusKind_fmi2Terminated && !value.is_null() {
                // The models never ask the master to stop.
                *value = 0;
                return Ok(OK);
            }
            i.log(DISCARD, LogCategory::Warning, &format!("fmi2GetBooleanStatus: status kind {kind} is not available"));
            Ok(DISCARD)
        })
    }
}

/// The body of the C entry point for `no_status`.
///
/// # Safety
///
/// The arguments are those of the FMI 2.0 C function: an `fmi2Component` is NULL or a value
/// this library returned (checked against the registry of live instances), and every other
/// pointer is NULL (refused) or valid for the number of elements the standard gives it.
pub unsafe fn no_status<M: Model>(c: fmi2Component, function: &'static str, kind: sys::fmi2StatusKind) -> fmi2Status {
    unsafe {
        with_instance::<M>(c, Function::Other(function), |i| {
            i.log(DISCARD, LogCategory::Warning, &format!("{function}: status kind {kind} is not available"));
            Ok(DISCARD)
        })
    }
}
