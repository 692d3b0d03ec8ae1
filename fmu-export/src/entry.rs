//! What every C entry point of both versions goes through: the registry of live instances, the
//! one check of the state table where a call enters, `catch_unwind`, the mapping of `Result`s
//! onto a status with one log line per failure, and the pointer checks. (The FMU states, whose
//! rules both versions share, are in `shared`.)
//!
//! Instances are tracked in a registry of live handles, so a NULL, foreign or already freed
//! instance pointer is answered with an error status (and a line on stderr, the only channel
//! left when there is no instance to log through) instead of undefined behaviour.

use std::any::TypeId;
use std::cell::Cell;
use std::collections::HashMap;
use std::ffi::{c_char, c_void, CStr};
use std::hash::{BuildHasherDefault, Hasher};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

use crate::calls::{Call, InstanceState};
use crate::error::{refuse, ExportError};
use crate::instance::{Instance, LogCategory};
use crate::Model;

use crate::error::{Status, ERROR, FATAL, OK};

/// An instance handle of either version (fmi2Component, fmi3Instance: both `void*`).
pub type Handle = *mut c_void;
/// An FMU state of either version (fmi2FMUstate, fmi3FMUState: both `void*`).
pub type StateHandle = *mut c_void;

/// Hashes an instance's address: a multiply and a fold, where SipHash cost more than the rest
/// of a small fmi2GetReal (every call checks the registry).
#[derive(Default)]
pub(crate) struct AddressHasher(u64);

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

/// Live instances by address, with the model type that made each: one is only ever
/// taken for that model (and so that `Instance<M>` type), even in a binary that links several
/// models. Keyed by the address alone, which the cheap hasher is made for.
pub(crate) type Live = HashMap<usize, TypeId, BuildHasherDefault<AddressHasher>>;

pub(crate) fn registry(which: &'static OnceLock<Mutex<Live>>) -> &'static Mutex<Live> {
    which.get_or_init(|| Mutex::new(Live::default()))
}

static INSTANCES: OnceLock<Mutex<Live>> = OnceLock::new();

/// Whether `p` is live in `live` for model `M`.
pub(crate) fn holds<M: Model>(live: &Live, p: *mut c_void) -> bool {
    live.get(&(p as usize)) == Some(&TypeId::of::<M>())
}

/// Hands out a new instance.
pub fn register_instance<M: Model>(instance: Instance<M>) -> Handle {
    let c = Box::into_raw(Box::new(instance)) as Handle;
    if let Ok(mut live) = registry(&INSTANCES).lock() {
        live.insert(c as usize, TypeId::of::<M>());
    }
    c
}

/// Takes an instance out of the registry (checked and removed under one lock, so two frees
/// cannot both pass) and gives it back to be dropped; None if it is not live.
pub fn unregister_instance<M: Model>(c: Handle) -> Option<Box<Instance<M>>> {
    let removed = !c.is_null()
        && registry(&INSTANCES)
            .lock()
            .map(|mut live| {
                let removed = holds::<M>(&live, c) && live.remove(&(c as usize)).is_some();
                // Counted under the lock, before the memory goes: no thread's memory of
                // this handle is believed after this.
                if removed {
                    FREED.fetch_add(1, Ordering::AcqRel);
                }
                removed
            })
            .unwrap_or(false);
    // SAFETY: it was live, so it is a Box<Instance<M>> from `register_instance`, freed once.
    removed.then(|| unsafe { Box::from_raw(c as *mut Instance<M>) })
}

/// How many instances have left the registry: a thread's memory of the last handle it found
/// live holds only while this count is unchanged.
static FREED: AtomicU64 = AtomicU64::new(0);

thread_local! {
    /// The last (handle, model, FREED) this thread found live: a master calls the same
    /// instance many times in a row, and the registry's lock and lookup cost more than a small
    /// fmi2GetReal.
    static LAST_LIVE: Cell<Option<(usize, TypeId, u64)>> = const { Cell::new(None) };
}

fn is_live<M: Model>(c: Handle) -> bool {
    let key = (c as usize, TypeId::of::<M>());
    let freed = FREED.load(Ordering::Acquire);
    if LAST_LIVE.with(|last| last.get() == Some((key.0, key.1, freed))) {
        return true;
    }
    let live = registry(&INSTANCES).lock().map(|live| holds::<M>(&live, c)).unwrap_or(false);
    if live {
        LAST_LIVE.with(|last| last.set(Some((key.0, key.1, freed))));
    }
    live
}

/// Runs `body` on the instance behind `c` after the one check of the state table for `call`;
/// a failure is logged and becomes Error (the instance enters the error state), a panic
/// becomes Fatal.
///
/// # Safety
///
/// `c` is NULL or any pointer: only a live instance of `M` (in the registry) is dereferenced.
#[inline]
pub unsafe fn with_instance<M: Model>(
    c: Handle,
    call: Call,
    body: impl FnOnce(&mut Instance<M>) -> Result<Status, ExportError>,
) -> Status {
    // Inlined into each entry point, so `call` is a constant there and its state check folds
    // to a compare or two; the failures are handled out of line.
    if c.is_null() || !is_live::<M>(c) {
        return not_live::<M>(c, call.name);
    }
    // SAFETY: `c` came from `register_instance::<M>` (it is in the registry) and is not freed.
    let instance = unsafe { &mut *(c as *mut Instance<M>) };
    if instance.traces() {
        instance.trace(call.name);
    }
    let checked = |instance: &mut Instance<M>| call.check(instance.core.state).and_then(|_| body(instance));
    match catch_unwind(AssertUnwindSafe(|| checked(instance))) {
        Ok(Ok(status)) => status,
        Ok(Err(message)) => failed(instance, call.name, message),
        Err(_) => panicked(instance, call.name),
    }
}

/// Writes entry-point bodies, each run by [`with_instance`] under its call:
/// `name<generics>(arguments after the instance) in CALL => |instance| body;`. Each takes the
/// instance first and returns a status; its safety contract is its module's.
macro_rules! entry_points {
    ($($(#[doc = $doc:literal])* $name:ident<$($g:ident $(: $b:path)?),*>($($arg:ident: $t:ty),* $(,)?)
        in $call:expr => |$i:pat_param| $body:expr;)*) => { $(
        $(#[doc = $doc])*
        ///
        /// # Safety
        ///
        /// See the module's safety section.
        pub unsafe fn $name<$($g $(: $b)?),*>(c: $crate::entry::Handle $(, $arg: $t)*) -> $crate::error::Status {
            // SAFETY: the arguments are this function's, under its # Safety contract; the
            // instance is checked against the registry before use, every pointer where it is
            // used.
            unsafe { $crate::entry::with_instance::<M>(c, $call, |$i| $body) }
        }
    )* };
}
pub(crate) use entry_points;

/// A call that failed: logged, and the instance enters the error state.
#[cold]
#[inline(never)]
fn failed<M: Model>(instance: &mut Instance<M>, function_name: &str, message: ExportError) -> Status {
    instance.error(&format!("{function_name}: {message}"));
    instance.core.state = InstanceState::Error;
    ERROR
}

/// A call that panicked: a bug in the model, so the instance cannot be trusted any more.
#[cold]
#[inline(never)]
fn panicked<M: Model>(instance: &mut Instance<M>, function_name: &str) -> Status {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        instance.log(
            FATAL,
            LogCategory::Error,
            &format!("{function_name}: internal error (panic); the instance is unusable"),
        )
    }));
    instance.core.state = InstanceState::Error;
    FATAL
}

/// The answer to a call on a NULL or dead instance: there is no instance to log through, so
/// the line goes to stderr.
#[cold]
fn not_live<M: Model>(c: Handle, function_name: &str) -> Status {
    let model = M::INFO.model_identifier;
    if c.is_null() {
        eprintln!("{model}: {function_name} called with a NULL instance");
    } else {
        eprintln!(
            "{model}: {function_name} called with an instance that is not live (freed already, or not from this FMU's \
                instantiate)"
        );
    }
    ERROR
}

/// Guards a function without an instance against panics.
pub fn guarded<T>(fallback: T, body: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or(fallback)
}

/// `n` elements behind `ptr`; NULL is refused unless `n` is 0.
///
/// # Safety
///
/// A non-NULL `ptr` is valid for reading `n` elements, as the standard requires of the caller.
pub unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], ExportError> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return refuse!(Argument, "{what} is NULL with {n} elements");
    }
    // SAFETY: the caller promises `n` valid elements behind a non-NULL pointer.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// As [`slice`], for writing.
///
/// # Safety
///
/// A non-NULL `ptr` is valid for writing `n` elements.
pub unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, what: &str) -> Result<&'a mut [T], ExportError> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return refuse!(Argument, "{what} is NULL with {n} elements");
    }
    // SAFETY: as above, for writing.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

/// A C string as UTF-8; None for NULL or invalid UTF-8.
///
/// # Safety
///
/// A non-NULL `ptr` is a NUL-terminated C string.
pub unsafe fn string<'a>(ptr: *const c_char) -> Option<&'a str> {
    if ptr.is_null() {
        None
    } else {
        // SAFETY: a non-NULL string argument is a NUL-terminated C string.
        unsafe { CStr::from_ptr(ptr) }.to_str().ok()
    }
}

/// Reads `n` values, one per reference, into `values`: `fast` reads them all at once or says
/// `false`, and then `read` answers the call value by value.
///
/// # Safety
///
/// As [`slice`] and [`slice_mut`] for `vr` and `values`.
pub unsafe fn read_values<M: Model, T>(
    i: &mut Instance<M>,
    vr: *const u32,
    n: usize,
    values: *mut T,
    fast: impl Fn(&mut Instance<M>, &[u32], &mut [T]) -> Result<bool, ExportError>,
    read: impl Fn(&mut Instance<M>, u32) -> Result<T, ExportError>,
) -> Result<Status, ExportError> {
    // SAFETY: the pointer and count are the caller's, valid as the standard requires (# Safety).
    let (vrs, out) = unsafe { (slice(vr, n, "valueReferences")?, slice_mut(values, n, "values")?) };
    if fast(i, vrs, out)? {
        return Ok(OK);
    }
    for (v, o) in vrs.iter().zip(out.iter_mut()) {
        *o = read(i, *v)?;
    }
    Ok(OK)
}

/// Writes `n` values, one per reference: `fast` writes them all or says `false`, and then
/// `write` answers the call value by value.
///
/// # Safety
///
/// As [`slice`] for `vr` and `values`.
pub unsafe fn write_values<M: Model, T: Copy>(
    i: &mut Instance<M>,
    vr: *const u32,
    n: usize,
    values: *const T,
    fast: impl Fn(&mut Instance<M>, &[u32], &[T]) -> Result<bool, ExportError>,
    write: impl Fn(&mut Instance<M>, u32, T) -> Result<(), ExportError>,
) -> Result<Status, ExportError> {
    // SAFETY: the pointer and count are the caller's, valid as the standard requires (# Safety).
    let (vrs, vals) = unsafe { (slice(vr, n, "valueReferences")?, slice(values, n, "values")?) };
    if fast(i, vrs, vals)? {
        return Ok(OK);
    }
    for (v, x) in vrs.iter().zip(vals) {
        write(i, *v, *x)?;
    }
    Ok(OK)
}
