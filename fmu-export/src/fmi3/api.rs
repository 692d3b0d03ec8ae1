//! The bodies of the FMI 3.0 C entry points, generic over the model: each converts the C
//! arguments and runs in `entry::with_instance`, which checks the instance, the state table
//! (`fmi3::state`) and catches panics. The rules are FMI 2.0's (see `fmi2::api`); what differs
//! is the signatures: typed getters and setters with `nValues`, the environment's logger with
//! its `instanceEnvironment`, fmi3EnterInitializationMode taking the experiment, and
//! fmi3DoStep's out-arguments.
//!
//! # Safety
//!
//! Every `pub unsafe fn` here takes the arguments of the FMI 3.0 C function of its name: an
//! `fmi3Instance` is NULL or any pointer (only a live instance of this model, checked against
//! the registry, is dereferenced), and every other pointer is NULL (refused unless its count
//! is 0) or valid for the number of elements the standard gives it.

use std::ffi::{c_char, CString};

use super::description::TIME_VALUE_REFERENCE;
use super::state::Function;
use super::sys::{self, fmi3Boolean, fmi3FMUState, fmi3Instance, fmi3Status, fmi3ValueReference};
use crate::entry::{self, guarded, slice, string, with_instance, OK};
use crate::error::{refuse, ExportError};
use crate::instance::{Instance, Logger, Scalar};
use crate::{Model, ValueType};

pub fn version() -> *const c_char {
    c"3.0".as_ptr()
}

/// The body of fmi3InstantiateCoSimulation.
///
/// # Safety
///
/// See the module's safety section.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<M: Model>(
    name: sys::fmi3String,
    token: sys::fmi3String,
    _resource_path: sys::fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    event_mode_used: fmi3Boolean,
    _early_return_allowed: fmi3Boolean,
    _required_intermediate: *const fmi3ValueReference,
    n_required_intermediate: usize,
    environment: sys::fmi3InstanceEnvironment,
    log_message: sys::fmi3LogMessageCallback,
    _intermediate_update: sys::fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    guarded(std::ptr::null_mut(), || {
        // SAFETY: a string argument is NULL or a NUL-terminated C string (the caller's contract, # Safety).
        let name_str = unsafe { string(name) }.unwrap_or("");
        let logger = Logger::Fmi3 { callback: log_message, environment };
        let instance = Instance::<M>::new(CString::new(name_str).unwrap_or_default(), logger, logging_on);
        let fail = |why: String| {
            instance.error(&format!("fmi3InstantiateCoSimulation: {why}"));
            if log_message.is_none() {
                eprintln!("{}: fmi3InstantiateCoSimulation: {why}", M::INFO.model_identifier);
            }
            std::ptr::null_mut()
        };
        if name_str.is_empty() {
            return fail("instanceName is NULL or empty".into());
        }
        if event_mode_used {
            return fail("eventModeUsed is true, but this FMU has no event mode (hasEventMode is false)".into());
        }
        if n_required_intermediate > 0 {
            return fail(format!(
                "{n_required_intermediate} requiredIntermediateVariables, but this FMU provides no intermediate update"
            ));
        }
        let expected = crate::token::<M>();
        // SAFETY: a string argument is NULL or a NUL-terminated C string (the caller's contract, # Safety).
        match unsafe { string(token) } {
            Some(t) if t == expected => {}
            Some(t) => {
                return fail(format!(
                "instantiationToken {t} does not match this binary's {expected}; the modelDescription.xml belongs to another build"
            ))
            }
            None => return fail(format!("the instantiationToken is NULL or not UTF-8; this binary's is {expected}")),
        }
        instance.trace("fmi3InstantiateCoSimulation");
        entry::register_instance(instance)
    })
}

/// The body of fmi3InstantiateModelExchange and fmi3InstantiateScheduledExecution: this FMU
/// is co-simulation only, so NULL, with the reason through the logger if there is one.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn instantiate_other<M: Model>(
    function: &'static str,
    name: sys::fmi3String,
    environment: sys::fmi3InstanceEnvironment,
    log_message: sys::fmi3LogMessageCallback,
) -> fmi3Instance {
    guarded(std::ptr::null_mut(), || {
        // SAFETY: a string argument is NULL or a NUL-terminated C string (the caller's contract, # Safety).
        let name_str = unsafe { string(name) }.unwrap_or("");
        let logger = Logger::Fmi3 { callback: log_message, environment };
        let instance = Instance::<M>::new(CString::new(name_str).unwrap_or_default(), logger, false);
        let why = format!("{function}: {} implements co-simulation only", M::INFO.model_identifier);
        instance.error(&why);
        if log_message.is_none() {
            eprintln!("{why}");
        }
        std::ptr::null_mut()
    })
}

/// The body of fmi3FreeInstance.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn free_instance<M: Model>(c: fmi3Instance) {
    guarded((), || match entry::unregister_instance::<M>(c) {
        Some(instance) => instance.trace("fmi3FreeInstance"),
        None => {
            let why = if c.is_null() { "a NULL instance" } else { "an instance that is not live (freed twice?)" };
            eprintln!("{}: fmi3FreeInstance called with {why}; ignored", M::INFO.model_identifier);
        }
    })
}

/// The body of fmi3SetDebugLogging.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn set_debug_logging<M: Model>(
    c: fmi3Instance,
    on: fmi3Boolean,
    n: usize,
    categories: *const sys::fmi3String,
) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe {
        with_instance::<M, _>(c, Function::SetDebugLogging, |i| {
            let cats = slice(categories, n, "categories")?;
            let names: Vec<&str> = cats
                .iter()
                .map(|&p| string(p).ok_or(ExportError::Argument("a category is NULL or not UTF-8".into())))
                .collect::<Result<_, _>>()?;
            i.set_debug_logging(on, &names)?;
            Ok(OK)
        })
    }
}

/// The body of fmi3EnterInitializationMode: the experiment's start (and stop) and then
/// Initialization Mode, which FMI 2.0 splits into two calls.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn enter_initialization_mode<M: Model>(
    c: fmi3Instance,
    _tolerance_defined: fmi3Boolean,
    _tolerance: f64,
    start: f64,
    stop_defined: fmi3Boolean,
    stop: f64,
) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe {
        with_instance::<M, _>(c, Function::EnterInitializationMode, |i| {
            i.setup_experiment(start, stop_defined.then_some(stop))?;
            i.enter_initialization_mode().map(|_| OK)
        })
    }
}

/// The body of fmi3ExitInitializationMode: Step Mode follows, since there is no event mode.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn exit_initialization_mode<M: Model>(c: fmi3Instance) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::ExitInitializationMode, |i| i.exit_initialization_mode().map(|_| OK)) }
}

/// The body of fmi3Terminate.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn terminate<M: Model>(c: fmi3Instance) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::Terminate, |i| i.terminate().map(|_| OK)) }
}

/// The body of fmi3Reset.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn reset<M: Model>(c: fmi3Instance) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe {
        with_instance::<M, _>(c, Function::Reset, |i| {
            i.reset();
            Ok(OK)
        })
    }
}

/// A value of FMI 3.0 type `T`, as the variable's own value.
pub trait Fmi3Value: Copy {
    const TYPE: ValueType;
    fn to_scalar(self) -> Scalar;
    fn from_scalar(s: Scalar) -> Option<Self>;
    /// The instance's fast path for a get of this type, if it has one (see
    /// [`Instance::read_float64s`]).
    fn read_fast<M: Model>(_: &mut Instance<M>, _: &[u32], _: &mut [Self]) -> Result<bool, ExportError> {
        Ok(false)
    }
    /// The instance's fast path for a set of this type, if it has one.
    fn write_fast<M: Model>(_: &mut Instance<M>, _: &[u32], _: &[Self]) -> Result<bool, ExportError> {
        Ok(false)
    }
}

macro_rules! fmi3_value {
    ($t:ty, $variant:ident, $vt:ident $(, { $($fast:item)* })?) => {
        impl Fmi3Value for $t {
            const TYPE: ValueType = ValueType::$vt;
            $($($fast)*)?
            fn to_scalar(self) -> Scalar {
                Scalar::$variant(self)
            }
            fn from_scalar(s: Scalar) -> Option<Self> {
                match s {
                    Scalar::$variant(x) => Some(x),
                    _ => None,
                }
            }
        }
    };
}
fmi3_value!(f64, Float64, Float64, {
    fn read_fast<M: Model>(i: &mut Instance<M>, vrs: &[u32], out: &mut [f64]) -> Result<bool, ExportError> {
        i.read_float64s(vrs, out)
    }
    fn write_fast<M: Model>(i: &mut Instance<M>, vrs: &[u32], values: &[f64]) -> Result<bool, ExportError> {
        i.write_float64_inputs(vrs, values)
    }
});
fmi3_value!(i32, Int32, Int32, {
    fn read_fast<M: Model>(i: &mut Instance<M>, vrs: &[u32], out: &mut [i32]) -> Result<bool, ExportError> {
        i.read_int32s(vrs, out, false)
    }
});
fmi3_value!(u64, UInt64, UInt64);
// An Enumeration's value is read and set as an Int64 (FMI 3.0 §2.2.6.2).
fmi3_value!(i64, Enumeration, Enumeration);
fmi3_value!(bool, Boolean, Boolean);

/// Refuses a variable of another type than `T`.
fn expect<M: Model, T: Fmi3Value>(i: &Instance<M>, vr: u32, function: &str) -> Result<(), ExportError> {
    let (name, t) = i.value_type(vr)?;
    if t == T::TYPE {
        Ok(())
    } else {
        refuse!(
            Argument,
            "`{name}` (value reference {vr}) is {} variable, not for {function}",
            article(super::type_of(t))
        )
    }
}

fn article(type_name: &str) -> String {
    let a = if type_name.starts_with(['A', 'E', 'I', 'O', 'U']) { "an" } else { "a" };
    format!("{a} {type_name}")
}

/// Every variable here is a scalar, so a call passes one value per value reference.
fn scalars(n_vr: usize, n_values: usize) -> Result<(), ExportError> {
    if n_vr == n_values {
        Ok(())
    } else {
        refuse!(
            Argument,
            "nValues = {n_values} with {n_vr} value references, but every variable of this FMU is a scalar"
        )
    }
}

/// The body of fmi3GetFloat64, fmi3GetInt32, fmi3GetInt64 (Enumerations), fmi3GetUInt64 and
/// fmi3GetBoolean.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn get<M: Model, T: Fmi3Value>(
    c: fmi3Instance,
    function: &'static str,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *mut T,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe {
        with_instance::<M, _>(c, Function::Get(function), |i| {
            scalars(n_vr, n_values)?;
            entry::read_values(i, vr, n_vr, values, T::read_fast, |i, v| {
                if v == TIME_VALUE_REFERENCE {
                    return T::from_scalar(Scalar::Float64(i.core.time))
                        .ok_or_else(|| ExportError::Argument(format!("`time` is a Float64, not for {function}")));
                }
                expect::<M, T>(i, v, function)?;
                Ok(T::from_scalar(i.get(v)?).expect("checked by `expect`"))
            })
        })
    }
}

/// The body of fmi3SetFloat64, fmi3SetInt32, fmi3SetInt64 (Enumerations), fmi3SetUInt64 and
/// fmi3SetBoolean.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn set<M: Model, T: Fmi3Value>(
    c: fmi3Instance,
    function: &'static str,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *const T,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe {
        with_instance::<M, _>(c, Function::Set(function), |i| {
            scalars(n_vr, n_values)?;
            entry::write_values(i, vr, n_vr, values, T::write_fast, |i, v, x: T| {
                if v == TIME_VALUE_REFERENCE {
                    return refuse!(Argument, "`time` is the independent variable and cannot be set");
                }
                expect::<M, T>(i, v, function)?;
                i.set(v, x.to_scalar())
            })
        })
    }
}

/// Access to a type the FMU has no variables of: any reference is unknown.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn no_such_type<M: Model>(
    c: fmi3Instance,
    function: &'static str,
    vr: *const fmi3ValueReference,
    n_vr: usize,
) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe {
        with_instance::<M, _>(c, Function::Other(function), |_| match slice(vr, n_vr, "valueReferences")?.first() {
            None => Ok(OK),
            Some(v) => refuse!(Argument, "unknown value reference {v}: this FMU has no variables of that type"),
        })
    }
}

/// A function of a capability the FMU does not declare: an error with the reason, in any state.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn unsupported<M: Model>(c: fmi3Instance, function: &'static str, why: &str) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe { with_instance::<M, _>(c, Function::Other(function), |_| refuse!(Argument, "not supported: {why}")) }
}

/// The body of fmi3DoStep. The step always completes (no event mode, no early return), so
/// eventHandlingNeeded, terminateSimulation and earlyReturn are false and lastSuccessfulTime
/// is the end of the step; after a failed step it is the time the instance is still at.
///
/// # Safety
///
/// See the module's safety section.
#[allow(clippy::too_many_arguments)]
pub unsafe fn do_step<M: Model>(
    c: fmi3Instance,
    t: f64,
    h: f64,
    _no_prior: fmi3Boolean,
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut f64,
) -> fmi3Status {
    // SAFETY: the arguments are this function's, under its # Safety contract; the instance is
    // checked against the registry before use.
    unsafe {
        with_instance::<M, _>(c, Function::DoStep, |i| {
            let outs = [
                (event_handling_needed, "eventHandlingNeeded"),
                (terminate_simulation, "terminateSimulation"),
                (early_return, "earlyReturn"),
            ];
            if let Some((_, what)) = outs.iter().find(|(p, _)| p.is_null()) {
                return refuse!(Argument, "{what} is NULL");
            }
            if last_successful_time.is_null() {
                return refuse!(Argument, "lastSuccessfulTime is NULL");
            }
            for (p, _) in outs {
                *p = false;
            }
            let stepped = i.do_step(t, h);
            *last_successful_time = i.core.time;
            stepped.map(|_| OK)
        })
    }
}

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
