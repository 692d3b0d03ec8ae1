//! [`FmuInstance`]: one running instance, driven through its library's binding.

use std::ffi::CString;
use std::sync::Arc;

use fmi::fmi2;
use fmi::fmi3;
use fmi::traits::FmiStatus;

use crate::library::{FmuLibrary, Import};
use crate::log::{last_message, log_fmi3};
use crate::{HostError, Kind, Value};

// One per instance, never in a collection: the size of a variant costs nothing.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Instance {
    /// `_callbacks` are the instance's fmi2CallbackFunctions, alive as long as the instance.
    V2 { ptr: fmi2::binding::fmi2Component, _callbacks: Box<fmi2::CallbackFunctions> },
    /// `_name` is the logger's environment, alive as long as the instance.
    V3 { ptr: fmi3::binding::fmi3Instance, _name: Box<CString> },
}

/// One running FMU instance.
pub struct FmuInstance {
    pub(crate) library: Arc<FmuLibrary>,
    pub(crate) instance: Instance,
    pub(crate) name: String,
}

// SAFETY: an instance is used by one thread at a time (`&mut self` for every call); FMI allows
// an instance to be called from another thread than the one that made it, one call at a time.
unsafe impl Send for FmuInstance {}

impl Drop for FmuInstance {
    fn drop(&mut self) {
        match self.instance {
            Instance::V2 { .. } => {
                let (binding, ptr) = self.v2();
                // SAFETY: the instance was made by this binding and is freed once, here.
                unsafe { binding.fmi2FreeInstance(ptr) }
            }
            Instance::V3 { .. } => {
                let (binding, ptr) = self.v3();
                // SAFETY: the instance was made by this binding and is freed once, here.
                unsafe { binding.fmi3FreeInstance(ptr) }
            }
        }
    }
}

/// One array call of either version on `$self`: FMI 2.0's `$f2` takes one count for both arrays
/// (checked equal first), FMI 3.0's `$f3` a count for each.
macro_rules! array_call {
    ($self:ident, $f2:ident, $f3:ident, $vrs:expr, $values:expr, $as_ptr:ident) => {{
        let (vrs, values) = ($vrs, $values);
        match $self.instance {
            Instance::V2 { .. } => {
                same_length(vrs.len(), values.len())?;
                // SAFETY: the instance is live and both slices hold the count given.
                $self.call2(stringify!($f2), |b, p| unsafe { b.$f2(p, vrs.as_ptr(), vrs.len(), values.$as_ptr()) })
            }
            // SAFETY: the instance is live and the slices hold the counts given.
            Instance::V3 { .. } => $self.call3(stringify!($f3), |b, p| unsafe {
                b.$f3(p, vrs.as_ptr(), vrs.len(), values.$as_ptr(), values.len())
            }),
        }
    }};
}

impl FmuInstance {
    #[inline]
    fn check<T, E: std::fmt::Display>(&self, r: Result<T, E>, function: &str) -> Result<T, HostError> {
        r.map_err(|e| self.refused(function, e))
    }

    /// The error of a call the FMU refused, with its last log line: out of the calls' path.
    #[cold]
    #[inline(never)]
    fn refused(&self, function: &str, e: impl std::fmt::Display) -> HostError {
        match last_message(&self.name) {
            Some(m) => HostError::Call(format!("{}: {function} returned {e}: {m}", self.name)),
            None => HostError::Call(format!("{}: {function} returned {e}", self.name)),
        }
    }

    #[inline]
    fn check3(&self, status: fmi3::binding::fmi3Status, function: &str) -> Result<(), HostError> {
        // OK, the status of nearly every call, without the conversion of the others.
        if status == fmi3::binding::fmi3Status_fmi3OK {
            return Ok(());
        }
        let r = fmi::fmi3::Fmi3Status::from(status).ok();
        self.check(r, function).map(|_| ())
    }

    /// One FMI 3.0 call on this instance through the library's binding, its status checked.
    #[inline]
    fn call3(
        &self,
        function: &str,
        call: impl FnOnce(&fmi3::binding::Fmi3Binding, fmi3::binding::fmi3Instance) -> fmi3::binding::fmi3Status,
    ) -> Result<(), HostError> {
        let (binding, ptr) = self.v3();
        self.check3(call(binding, ptr), function)
    }

    /// One FMI 2.0 call on this instance through the library's binding, its status checked.
    #[inline]
    fn call2(
        &self,
        function: &str,
        call: impl FnOnce(&fmi2::binding::Fmi2Binding, fmi2::binding::fmi2Component) -> fmi2::binding::fmi2Status,
    ) -> Result<(), HostError> {
        let (binding, ptr) = self.v2();
        let status = call(binding, ptr);
        // OK, the status of nearly every call, without the conversion of the others.
        if status == fmi2::binding::fmi2Status_fmi2OK {
            return Ok(());
        }
        self.check(fmi2::Fmi2Status::from(status).ok(), function).map(|_| ())
    }

    /// The FMI 2.0 binding and the instance's pointer, in one match.
    #[inline]
    fn v2(&self) -> (&fmi2::binding::Fmi2Binding, fmi2::binding::fmi2Component) {
        match (&self.library.import, &self.instance) {
            (Import::V2 { binding, .. }, Instance::V2 { ptr, .. }) => (binding, *ptr),
            _ => unreachable!("an FMI 2.0 instance comes from an FMI 2.0 library"),
        }
    }

    /// The FMI 3.0 binding and the instance's pointer.
    #[inline]
    fn v3(&self) -> (&fmi3::binding::Fmi3Binding, fmi3::binding::fmi3Instance) {
        match (&self.library.import, &self.instance) {
            (Import::V3 { binding, .. }, Instance::V3 { ptr, .. }) => (binding, *ptr),
            _ => unreachable!("an FMI 3.0 instance comes from an FMI 3.0 library"),
        }
    }

    /// Initialisation at `start_time`, without a stop time or a tolerance.
    pub(crate) fn initialize(&mut self, start_time: f64) -> Result<(), HostError> {
        // SAFETY (each call): the instance is live.
        match self.instance {
            Instance::V2 { .. } => {
                // SAFETY: the instance is live (owned by `self`) and every pointer argument is valid for the call.
                self.call2("fmi2SetupExperiment", |b, p| unsafe {
                    b.fmi2SetupExperiment(p, 0, 0.0, start_time, 0, 0.0)
                })?;
                // SAFETY: the instance is live (owned by `self`) and every pointer argument is valid for the call.
                self.call2("fmi2EnterInitializationMode", |b, p| unsafe { b.fmi2EnterInitializationMode(p) })?;
                // SAFETY: the instance is live (owned by `self`) and every pointer argument is valid for the call.
                self.call2("fmi2ExitInitializationMode", |b, p| unsafe { b.fmi2ExitInitializationMode(p) })
            }
            Instance::V3 { .. } => {
                // SAFETY: the instance is live (owned by `self`) and every pointer argument is valid for the call.
                self.call3("fmi3EnterInitializationMode", |b, p| unsafe {
                    b.fmi3EnterInitializationMode(p, false, 0.0, start_time, false, 0.0)
                })?;
                // SAFETY: the instance is live (owned by `self`) and every pointer argument is valid for the call.
                self.call3("fmi3ExitInitializationMode", |b, p| unsafe { b.fmi3ExitInitializationMode(p) })
            }
        }
    }

    /// Sets the variable `name` to `value`, converted to the type the FMU declares it with.
    pub fn set(&mut self, name: &str, value: Value) -> Result<(), HostError> {
        let (vr, kind) = self.library.variable(name)?;
        self.set_at(vr, kind, name, value)
    }

    /// [`FmuInstance::set`] for a variable already resolved to its value reference and kind.
    pub fn set_at(&mut self, vr: u32, kind: Kind, name: &str, value: Value) -> Result<(), HostError> {
        let bad = |why: String| HostError::Variable(format!("`{name}` = {why}"));
        let v3 = matches!(self.instance, Instance::V3 { .. });
        match (kind, value) {
            (Kind::Real, Value::Real(v)) => self.set_reals(&[vr], &[v]),
            (Kind::Real, Value::Integer(v)) => self.set_reals(&[vr], &[v as f64]),
            (Kind::Integer | Kind::Enumeration, Value::Integer(v)) if !v3 => {
                let v = i32::try_from(v).map_err(|_| bad(format!("{v} does not fit an FMI 2.0 Integer")))?;
                self.set_integers(&[vr], &[v])
            }
            (Kind::Integer, Value::Integer(v)) => {
                let v = i32::try_from(v).map_err(|_| bad(format!("{v} does not fit an Int32")))?;
                self.set_integers(&[vr], &[v])
            }
            // SAFETY (both calls): the instance is live; one reference, one value.
            (Kind::Enumeration, Value::Integer(v)) => {
                // SAFETY: the instance is live (owned by `self`) and every pointer argument is valid for the call.
                self.call3("fmi3SetInt64", |b, p| unsafe { b.fmi3SetInt64(p, &vr, 1, &v, 1) })
            }
            (Kind::UInt64, Value::Integer(v)) => {
                let v = u64::try_from(v).map_err(|_| bad(format!("{v} must be >= 0")))?;
                self.set_at(vr, kind, name, Value::UInt64(v))
            }
            (Kind::UInt64, Value::UInt64(v)) => {
                // SAFETY: the instance is live (owned by `self`) and every pointer argument is valid for the call.
                self.call3("fmi3SetUInt64", |b, p| unsafe { b.fmi3SetUInt64(p, &vr, 1, &v, 1) })
            }
            (Kind::Integer, Value::UInt64(v)) => {
                let v = i64::try_from(v).map_err(|_| bad(format!("{v} is too large")))?;
                self.set_at(vr, kind, name, Value::Integer(v))
            }
            (k, v) => Err(HostError::Variable(format!("`{name}` is {k:?} and cannot take {v:?}"))),
        }
    }

    #[inline]
    pub fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), HostError> {
        array_call!(self, fmi2SetReal, fmi3SetFloat64, vrs, values, as_ptr)
    }

    #[inline]
    pub fn get_reals(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), HostError> {
        array_call!(self, fmi2GetReal, fmi3GetFloat64, vrs, values, as_mut_ptr)
    }

    /// FMI 2.0 Integers (also its Enumerations and flags), FMI 3.0 Int32s.
    #[inline]
    pub fn get_integers(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<(), HostError> {
        array_call!(self, fmi2GetInteger, fmi3GetInt32, vrs, values, as_mut_ptr)
    }

    /// FMI 2.0 Integers (also its Enumerations), FMI 3.0 Int32s.
    #[inline]
    pub fn set_integers(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), HostError> {
        array_call!(self, fmi2SetInteger, fmi3SetInt32, vrs, values, as_ptr)
    }

    /// FMI 3.0 Booleans (FMI 2.0 FMUs declare their flags as Integers).
    #[inline]
    pub fn get_booleans(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<(), HostError> {
        match self.instance {
            Instance::V2 { .. } => {
                Err(HostError::Variable("FMI 2.0 flags are Integers: read them with get_integers".into()))
            }
            // SAFETY: the instance is live (owned by `self`) and every pointer argument is valid for the call.
            Instance::V3 { .. } => self.call3("fmi3GetBoolean", |b, p| unsafe {
                b.fmi3GetBoolean(p, vrs.as_ptr(), vrs.len(), values.as_mut_ptr(), values.len())
            }),
        }
    }

    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), HostError> {
        match self.instance {
            // SAFETY: the instance is live.
            Instance::V2 { .. } => self.call2("fmi2DoStep", |b, p| unsafe { b.fmi2DoStep(p, t, h, 1) }),
            Instance::V3 { .. } => {
                let (binding, ptr) = self.v3();
                let (mut event, mut terminate, mut early, mut reached) = (false, false, false, t);
                // SAFETY: the instance is live (owned by `self`) and every pointer argument is valid for the call.
                let status = unsafe {
                    binding.fmi3DoStep(ptr, t, h, true, &mut event, &mut terminate, &mut early, &mut reached)
                };
                self.check3(status, "fmi3DoStep")?;
                if event || terminate || early {
                    return Err(HostError::Call(format!(
                        "{}: fmi3DoStep from t = {t} asked for event handling, termination or returned early (at \
                         {reached}), which this master does not do",
                        self.name
                    )));
                }
                Ok(())
            }
        }
    }
}

/// FMI 2.0's get and set functions take one count for both arrays.
#[inline]
fn same_length(references: usize, values: usize) -> Result<(), HostError> {
    match references == values {
        true => Ok(()),
        false => Err(lengths_differ(references, values)),
    }
}

#[cold]
#[inline(never)]
fn lengths_differ(references: usize, values: usize) -> HostError {
    HostError::Variable(format!("{references} value references for {values} values"))
}

// Instances are made here, beside what they are, so the library knows nothing of them.
impl FmuLibrary {
    /// Instantiates, sets `parameters` by name, and initialises at `start_time`.
    pub fn start(
        self: &Arc<Self>,
        instance_name: &str,
        parameters: &[(String, Value)],
        start_time: f64,
    ) -> Result<FmuInstance, HostError> {
        self.start_with(instance_name, start_time, |fmu| {
            parameters.iter().try_for_each(|(name, value)| fmu.set(name, *value))
        })
    }

    /// Instantiates, lets `set_parameters` set what it will (e.g. [`crate::Binding::set_parameters`]),
    /// and initialises at `start_time`.
    pub fn start_with(
        self: &Arc<Self>,
        instance_name: &str,
        start_time: f64,
        set_parameters: impl FnOnce(&mut FmuInstance) -> Result<(), HostError>,
    ) -> Result<FmuInstance, HostError> {
        let instance = match &self.import {
            Import::V2 { binding, guid, resources, .. } => {
                let name = CString::new(instance_name)
                    .map_err(|e| HostError::Variable(format!("instance name {instance_name:?}: {e}")))?;
                // The `fmi` crate's callbacks: its logger forwards to the `log` facade with the
                // instance's name as target, which `FmuLog` keeps for that instance's errors.
                let callbacks = Box::new(fmi2::CallbackFunctions::default());
                // SAFETY: the strings are valid C strings that outlive the call; the callbacks
                // are boxed and kept alive with the instance (the FMU may keep their address);
                // `CallbackFunctions` is the `repr(C)` image of fmi2CallbackFunctions.
                let ptr = unsafe {
                    binding.fmi2Instantiate(
                        name.as_ptr(),
                        fmi2::binding::fmi2Type_fmi2CoSimulation,
                        guid.as_ptr(),
                        resources.as_ptr(),
                        &*callbacks as *const fmi2::CallbackFunctions as *const fmi2::binding::fmi2CallbackFunctions,
                        0,
                        0,
                    )
                };
                if ptr.is_null() {
                    let why = last_message(instance_name).unwrap_or_default();
                    return Err(HostError::Call(format!("{instance_name}: fmi2Instantiate failed: {why}")));
                }
                Instance::V2 { ptr, _callbacks: callbacks }
            }
            Import::V3 { binding, token, resources, .. } => {
                let name = Box::new(
                    CString::new(instance_name)
                        .map_err(|e| HostError::Variable(format!("instance name {instance_name:?}: {e}")))?,
                );
                // SAFETY: the arguments are valid C strings that outlive the call; the
                // environment is the instance's name, boxed and kept alive with the instance.
                let ptr = unsafe {
                    binding.fmi3InstantiateCoSimulation(
                        name.as_ptr(),
                        token.as_ptr(),
                        resources.as_ptr(),
                        false,
                        false,
                        false,
                        false,
                        std::ptr::null(),
                        0,
                        &*name as *const CString as *mut std::ffi::c_void,
                        Some(log_fmi3),
                        None,
                    )
                };
                if ptr.is_null() {
                    let why = last_message(instance_name).unwrap_or_default();
                    return Err(HostError::Call(format!("{instance_name}: fmi3InstantiateCoSimulation failed: {why}")));
                }
                Instance::V3 { ptr, _name: name }
            }
        };
        let mut fmu = FmuInstance { library: Arc::clone(self), instance, name: instance_name.to_string() };
        set_parameters(&mut fmu)?;
        fmu.initialize(start_time)?;
        Ok(fmu)
    }
}
