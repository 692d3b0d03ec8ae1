//! The bodies of the FMI 2.0 C entry points, generic over the model: each converts the C
//! arguments and runs in `entry::with_instance`, which checks the instance, the state table
//! (`calls`) and catches panics.
//!
//! # Safety
//!
//! Every `pub unsafe fn` here takes the arguments of the FMI 2.0 C function of its name: an
//! `fmi2Component` is NULL or any pointer (only a live instance of this model, checked against
//! the registry, is dereferenced), and every other pointer is NULL (refused unless its count
//! is 0) or valid for the number of elements the standard gives it.

use std::ffi::{c_char, CString};

use super::sys::{self, fmi2Boolean, fmi2Component, fmi2Status, fmi2ValueReference};
use crate::calls::{self, Api, Fmi2, InstanceState};
use crate::entry::{self, guarded, slice, string};
use crate::error::{refuse, ExportError};
use crate::error::{DISCARD, ERROR, OK};
use crate::instance::{Instance, LogCategory, Logger, Scalar};
use crate::{Model, ValueType};

mod values;
pub use values::*;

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
/// See the module's safety section.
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
        // SAFETY: a string argument is NULL or a NUL-terminated C string (the caller's contract, # Safety).
        let name_str = unsafe { string(name) }.unwrap_or("");
        let logger = Logger::Fmi2 { callback: functions.logger, environment: functions.componentEnvironment };
        let instance = Instance::<M>::new(CString::new(name_str).unwrap_or_default(), logger, logging_on != 0);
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
        let expected = crate::token::<M>();
        // SAFETY: a string argument is NULL or a NUL-terminated C string (the caller's contract, # Safety).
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
        entry::register_instance(instance)
    })
}

crate::entry::entry_points! {
    /// The body of the C entry point for `setup_experiment`.
    setup_experiment<M: Model>(
        _tol_defined: fmi2Boolean, _tol: f64, start: f64, stop_defined: fmi2Boolean, stop: f64
    ) in calls::fmi2::SETUP_EXPERIMENT =>
        |i| {
            i.setup_experiment(start, (stop_defined != 0).then_some(stop))?;
            Ok(OK)
        };
    /// The body of the C entry point for `enter_initialization_mode`.
    enter_initialization_mode<M: Model>() in Fmi2::SHARED.enter_initialization_mode =>
        |i| i.enter_initialization_mode().map(|_| OK);
    /// The body of the C entry point for `do_step`.
    do_step<M: Model>(t: f64, h: f64, _no_prior: fmi2Boolean) in Fmi2::SHARED.do_step =>
        |i| i.do_step(t, h).map(|_| OK);
    /// The body of the C entry point for `get_status`.
    get_status<M: Model>(kind: sys::fmi2StatusKind, value: *mut fmi2Status) in calls::fmi2::GET_STATUS =>
        |i| {
            if kind == sys::fmi2StatusKind_fmi2DoStepStatus && !value.is_null() {
                // Steps are synchronous: the last one has finished with its returned status.
                *value = if i.core.state == InstanceState::Error { ERROR } else { OK };
                return Ok(OK);
            }
            i.log(
                DISCARD,
                LogCategory::Warning,
                &format!("fmi2GetStatus: status kind {kind} is not available (no asynchronous steps)"),
            );
            Ok(DISCARD)
        };
    /// The body of the C entry point for `get_real_status`.
    get_real_status<M: Model>(kind: sys::fmi2StatusKind, value: *mut f64) in calls::fmi2::GET_REAL_STATUS =>
        |i| {
            if kind == sys::fmi2StatusKind_fmi2LastSuccessfulTime && !value.is_null() {
                *value = i.core.time;
                return Ok(OK);
            }
            i.log(DISCARD, LogCategory::Warning, &format!("fmi2GetRealStatus: status kind {kind} is not available"));
            Ok(DISCARD)
        };
    /// The body of the C entry point for `get_boolean_status`.
    get_boolean_status<M: Model>(
        kind: sys::fmi2StatusKind, value: *mut fmi2Boolean
    ) in calls::fmi2::GET_BOOLEAN_STATUS =>
        |i| {
            if kind == sys::fmi2StatusKind_fmi2Terminated && !value.is_null() {
                // The models never ask the master to stop.
                *value = 0;
                return Ok(OK);
            }
            i.log(DISCARD, LogCategory::Warning, &format!("fmi2GetBooleanStatus: status kind {kind} is not available"));
            Ok(DISCARD)
        };
    /// The body of the C entry point for `no_status`.
    no_status<M: Model>(
        function: &'static str, kind: sys::fmi2StatusKind
    ) in calls::other(calls::Version::Fmi2, function) =>
        |i| {
            i.log(DISCARD, LogCategory::Warning, &format!("{function}: status kind {kind} is not available"));
            Ok(DISCARD)
        };
}
