//! The bodies of the FMI 3.0 C entry points, generic over the model: each converts the C
//! arguments and runs in `entry::with_instance`, which checks the instance, the state table
//! (`calls`) and catches panics. The rules are FMI 2.0's (see `fmi2::api`); what differs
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
use super::sys::{self, fmi3Boolean, fmi3Instance, fmi3Status, fmi3ValueReference};
use crate::calls::{self, Api, Fmi3};
use crate::entry::{self, guarded, slice, string, with_instance};
use crate::error::OK;
use crate::error::{refuse, ExportError};
use crate::instance::{Instance, Logger, Scalar};
use crate::{Model, ValueType};

mod values;
pub use values::*;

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
                "instantiationToken {t} does not match this binary's {expected}; the modelDescription.xml belongs to \
                    another build"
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

crate::entry::entry_points! {
    /// The body of fmi3EnterInitializationMode: the experiment's start (and stop) and then
    /// Initialization Mode, which FMI 2.0 splits into two calls.
    enter_initialization_mode<M: Model>(
        _tolerance_defined: fmi3Boolean, _tolerance: f64, start: f64, stop_defined: fmi3Boolean, stop: f64
    ) in Fmi3::SHARED.enter_initialization_mode =>
        |i| {
            i.setup_experiment(start, stop_defined.then_some(stop))?;
            i.enter_initialization_mode().map(|_| OK)
        };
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
        with_instance::<M>(c, Fmi3::SHARED.do_step, |i| {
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
