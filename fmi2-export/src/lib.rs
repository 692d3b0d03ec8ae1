//! An FMI 2.0 co-simulation export layer.
//!
//! A model implements [`Model`] and declares each of its variables once, in a static table of
//! [`Variable`]s (name, value reference, description, quantity, and how to read or write it).
//! From that one declaration this crate derives both `modelDescription.xml`
//! ([`description::model_description_xml`]) and the get/set dispatch of the C API. The C entry
//! points themselves are stamped out by [`export_fmi2!`], which also checks at compile time
//! that every exported function has the signature of the standard's header (via `fmi-sys`).
//!
//! The generic part — instance state machine, argument checks, logging through the
//! environment's callback, FMU state save/restore/serialise, `catch_unwind` at every entry —
//! lives in [`instance`] and [`api`]; model crates stay small and FFI-free.

pub mod api;
pub mod description;
pub mod instance;
pub mod state;
#[cfg(test)]
mod tests;

pub use fmi_sys::fmi2 as sys;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// A unit as FMI 2.0 defines it: a name and the exponents of the SI base units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
    /// An alternative unit for display: `display = factor · value`.
    pub display: Option<(&'static str, f64)>,
}

/// A declared type (FMI 2.0 `SimpleType`): what the value is, in which unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantity {
    /// The `SimpleType` name variables refer to by `declaredType`.
    pub type_name: &'static str,
    pub quantity: &'static str,
    pub unit: Unit,
    /// Show values in the unit's display unit (e.g. degrees for an angle).
    pub display: bool,
}

/// How a variable is read and written: the causality and the Rust field behind it.
///
/// Parameters live in `M::Params` (fixed: set before initialisation ends), inputs in
/// `M::Inputs` (continuous, settable at any time), outputs in `M::Outputs` (computed by the
/// model). Start values come from the `Default` of the structs, through the same getters.
pub enum Access<M: Model> {
    RealParameter {
        get: fn(&M::Params) -> f64,
        set: fn(&mut M::Params, f64) -> Result<(), String>,
    },
    IntegerParameter {
        get: fn(&M::Params) -> i32,
        set: fn(&mut M::Params, i32) -> Result<(), String>,
    },
    RealInput {
        get: fn(&M::Inputs) -> f64,
        set: fn(&mut M::Inputs, f64),
    },
    /// `discrete`: changes only at communication points where the model samples.
    RealOutput {
        get: fn(&M::Outputs) -> f64,
        discrete: bool,
    },
    IntegerOutput {
        get: fn(&M::Outputs) -> i32,
    },
}

/// One variable of a model, declared once.
pub struct Variable<M: Model> {
    pub name: &'static str,
    pub value_reference: u32,
    pub description: &'static str,
    /// Unit and declared type; None for dimensionless counts and Integer variables.
    pub quantity: Option<&'static Quantity>,
    pub access: Access<M>,
}

impl<M: Model> Variable<M> {
    pub fn is_real(&self) -> bool {
        matches!(self.access, Access::RealParameter { .. } | Access::RealInput { .. } | Access::RealOutput { .. })
    }
}

/// What the model description says about the FMU as a whole.
#[derive(Debug, Clone, Copy)]
pub struct ModelInfo {
    pub model_name: &'static str,
    pub model_identifier: &'static str,
    pub description: &'static str,
    pub author: &'static str,
    pub version: &'static str,
    pub can_handle_variable_communication_step_size: bool,
    /// Whether outputs at a communication point depend on the inputs set there (direct
    /// feedthrough); false means they depend on none.
    pub outputs_depend_on_inputs: bool,
    pub default_start: f64,
    pub default_stop: f64,
    pub default_step: f64,
    /// The model's own section of `documentation/index.html` (trusted HTML).
    pub documentation_html: &'static str,
}

/// A model behind an FMU. Pure: no FFI, no I/O.
pub trait Model: Sized + Clone + 'static {
    type Params: Default + Clone + Serialize + DeserializeOwned;
    type Inputs: Default + Copy + Serialize + DeserializeOwned;
    type Outputs: Copy;
    /// What persists between steps, for serialised FMU states.
    type Memory: Serialize + DeserializeOwned;

    const INFO: ModelInfo;

    /// The one declaration of every variable.
    fn variables() -> &'static [Variable<Self>];

    /// A model at `start_time` from its parameters; the error names the invalid parameter.
    fn build(params: &Self::Params, start_time: f64) -> Result<Self, String>;

    /// The outputs at communication point `time` for `inputs` (evaluated, not committed).
    ///
    /// `inputs_set` is true once the master has set an input at this communication point in
    /// step mode; it is false right after initialisation and after every doStep. A sampled
    /// model with feedthrough uses it to hold its last committed outputs until the inputs of
    /// the new sample are there, so a master that reads before it writes (Jacobi) never sees
    /// outputs computed from an earlier sample's inputs.
    fn outputs(&mut self, inputs: &Self::Inputs, time: f64, inputs_set: bool) -> Result<Self::Outputs, String>;

    /// Advances from `time` by `h` with `inputs`. Must leave the model unchanged on error.
    fn do_step(&mut self, inputs: &Self::Inputs, time: f64, h: f64) -> Result<(), String>;

    /// A warning from the last step, logged once through the environment's logger.
    fn warning(&mut self) -> Option<String> {
        None
    }

    fn memory(&self) -> Self::Memory;

    /// Rebuilds a model from its parameters and saved memory.
    fn restore(params: &Self::Params, start_time: f64, memory: Self::Memory) -> Result<Self, String>;
}

/// Helper for Integer parameters backed by an unsigned field: rejects negatives.
pub fn non_negative(name: &str, v: i32) -> Result<usize, String> {
    usize::try_from(v).map_err(|_| format!("parameter `{name}` = {v} must be >= 0"))
}

/// Stamps out every function of the FMI 2.0 common and co-simulation API for a model type,
/// each a thin call into [`api`], and checks each against the header's function type.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        const _: () = {
            use $crate::sys::*;
            type M = $model;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const ::std::os::raw::c_char {
                $crate::api::types_platform()
            }
            const _: fmi2GetTypesPlatformTYPE = Some(fmi2GetTypesPlatform);

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> *const ::std::os::raw::c_char {
                $crate::api::version()
            }
            const _: fmi2GetVersionTYPE = Some(fmi2GetVersion);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                on: fmi2Boolean,
                n: usize,
                cats: *const fmi2String,
            ) -> fmi2Status {
                unsafe { $crate::api::set_debug_logging::<M>(c, on, n, cats) }
            }
            const _: fmi2SetDebugLoggingTYPE = Some(fmi2SetDebugLogging);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: fmi2String,
                kind: fmi2Type,
                guid: fmi2String,
                resources: fmi2String,
                functions: *const fmi2CallbackFunctions,
                visible: fmi2Boolean,
                logging_on: fmi2Boolean,
            ) -> fmi2Component {
                unsafe { $crate::api::instantiate::<M>(name, kind, guid, resources, functions, visible, logging_on) }
            }
            const _: fmi2InstantiateTYPE = Some(fmi2Instantiate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                unsafe { $crate::api::free_instance::<M>(c) }
            }
            const _: fmi2FreeInstanceTYPE = Some(fmi2FreeInstance);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: fmi2Component,
                tol_defined: fmi2Boolean,
                tol: fmi2Real,
                start: fmi2Real,
                stop_defined: fmi2Boolean,
                stop: fmi2Real,
            ) -> fmi2Status {
                unsafe { $crate::api::setup_experiment::<M>(c, tol_defined, tol, start, stop_defined, stop) }
            }
            const _: fmi2SetupExperimentTYPE = Some(fmi2SetupExperiment);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                unsafe { $crate::api::enter_initialization_mode::<M>(c) }
            }
            const _: fmi2EnterInitializationModeTYPE = Some(fmi2EnterInitializationMode);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                unsafe { $crate::api::exit_initialization_mode::<M>(c) }
            }
            const _: fmi2ExitInitializationModeTYPE = Some(fmi2ExitInitializationMode);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                unsafe { $crate::api::terminate::<M>(c) }
            }
            const _: fmi2TerminateTYPE = Some(fmi2Terminate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                unsafe { $crate::api::reset::<M>(c) }
            }
            const _: fmi2ResetTYPE = Some(fmi2Reset);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { $crate::api::get_real::<M>(c, vr, n, v) }
            }
            const _: fmi2GetRealTYPE = Some(fmi2GetReal);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Integer,
            ) -> fmi2Status {
                unsafe { $crate::api::get_integer::<M>(c, vr, n, v) }
            }
            const _: fmi2GetIntegerTYPE = Some(fmi2GetInteger);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                _v: *mut fmi2Boolean,
            ) -> fmi2Status {
                unsafe { $crate::api::no_such_type::<M>(c, "fmi2GetBoolean", vr, n) }
            }
            const _: fmi2GetBooleanTYPE = Some(fmi2GetBoolean);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                _v: *mut fmi2String,
            ) -> fmi2Status {
                unsafe { $crate::api::no_such_type::<M>(c, "fmi2GetString", vr, n) }
            }
            const _: fmi2GetStringTYPE = Some(fmi2GetString);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Real,
            ) -> fmi2Status {
                unsafe { $crate::api::set_real::<M>(c, vr, n, v) }
            }
            const _: fmi2SetRealTYPE = Some(fmi2SetReal);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Integer,
            ) -> fmi2Status {
                unsafe { $crate::api::set_integer::<M>(c, vr, n, v) }
            }
            const _: fmi2SetIntegerTYPE = Some(fmi2SetInteger);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                _v: *const fmi2Boolean,
            ) -> fmi2Status {
                unsafe { $crate::api::no_such_type::<M>(c, "fmi2SetBoolean", vr, n) }
            }
            const _: fmi2SetBooleanTYPE = Some(fmi2SetBoolean);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                _v: *const fmi2String,
            ) -> fmi2Status {
                unsafe { $crate::api::no_such_type::<M>(c, "fmi2SetString", vr, n) }
            }
            const _: fmi2SetStringTYPE = Some(fmi2SetString);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
                unsafe { $crate::api::get_fmu_state::<M>(c, s) }
            }
            const _: fmi2GetFMUstateTYPE = Some(fmi2GetFMUstate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, s: fmi2FMUstate) -> fmi2Status {
                unsafe { $crate::api::set_fmu_state::<M>(c, s) }
            }
            const _: fmi2SetFMUstateTYPE = Some(fmi2SetFMUstate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
                unsafe { $crate::api::free_fmu_state::<M>(c, s) }
            }
            const _: fmi2FreeFMUstateTYPE = Some(fmi2FreeFMUstate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                s: fmi2FMUstate,
                size: *mut usize,
            ) -> fmi2Status {
                unsafe { $crate::api::serialized_fmu_state_size::<M>(c, s, size) }
            }
            const _: fmi2SerializedFMUstateSizeTYPE = Some(fmi2SerializedFMUstateSize);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
                buf: *mut fmi2Byte,
                size: usize,
            ) -> fmi2Status {
                unsafe { $crate::api::serialize_fmu_state::<M>(c, s, buf, size) }
            }
            const _: fmi2SerializeFMUstateTYPE = Some(fmi2SerializeFMUstate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                buf: *const fmi2Byte,
                size: usize,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                unsafe { $crate::api::deserialize_fmu_state::<M>(c, buf, size, s) }
            }
            const _: fmi2DeSerializeFMUstateTYPE = Some(fmi2DeSerializeFMUstate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: fmi2Component,
                _u: *const fmi2ValueReference,
                _nu: usize,
                _k: *const fmi2ValueReference,
                _nk: usize,
                _dk: *const fmi2Real,
                _du: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe {
                    $crate::api::unsupported::<M>(
                        c,
                        "fmi2GetDirectionalDerivative",
                        "providesDirectionalDerivative is false",
                    )
                }
            }
            const _: fmi2GetDirectionalDerivativeTYPE = Some(fmi2GetDirectionalDerivative);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _v: *const fmi2Real,
            ) -> fmi2Status {
                unsafe {
                    $crate::api::unsupported::<M>(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false")
                }
            }
            const _: fmi2SetRealInputDerivativesTYPE = Some(fmi2SetRealInputDerivatives);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _v: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe {
                    $crate::api::unsupported::<M>(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0")
                }
            }
            const _: fmi2GetRealOutputDerivativesTYPE = Some(fmi2GetRealOutputDerivatives);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DoStep(
                c: fmi2Component,
                t: fmi2Real,
                h: fmi2Real,
                no_prior: fmi2Boolean,
            ) -> fmi2Status {
                unsafe { $crate::api::do_step::<M>(c, t, h, no_prior) }
            }
            const _: fmi2DoStepTYPE = Some(fmi2DoStep);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                unsafe {
                    $crate::api::unsupported::<M>(
                        c,
                        "fmi2CancelStep",
                        "fmi2DoStep never returns fmi2Pending, so there is no step to cancel",
                    )
                }
            }
            const _: fmi2CancelStepTYPE = Some(fmi2CancelStep);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Status,
            ) -> fmi2Status {
                unsafe { $crate::api::get_status::<M>(c, kind, v) }
            }
            const _: fmi2GetStatusTYPE = Some(fmi2GetStatus);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { $crate::api::get_real_status::<M>(c, kind, v) }
            }
            const _: fmi2GetRealStatusTYPE = Some(fmi2GetRealStatus);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                _v: *mut fmi2Integer,
            ) -> fmi2Status {
                unsafe { $crate::api::no_status::<M>(c, "fmi2GetIntegerStatus", kind) }
            }
            const _: fmi2GetIntegerStatusTYPE = Some(fmi2GetIntegerStatus);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                unsafe { $crate::api::get_boolean_status::<M>(c, kind, v) }
            }
            const _: fmi2GetBooleanStatusTYPE = Some(fmi2GetBooleanStatus);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                _v: *mut fmi2String,
            ) -> fmi2Status {
                unsafe { $crate::api::no_status::<M>(c, "fmi2GetStringStatus", kind) }
            }
            const _: fmi2GetStringStatusTYPE = Some(fmi2GetStringStatus);
        };
    };
}

/// SI units and declared types shared by models.
pub mod units {
    use crate::{Quantity, Unit};

    const fn unit(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> Unit {
        Unit { name, kg, m, s, rad, display: None }
    }

    pub const M: Unit = unit("m", 0, 1, 0, 0);
    pub const M_PER_S: Unit = unit("m/s", 0, 1, -1, 0);
    pub const RAD: Unit = Unit { display: Some(("deg", 180.0 / std::f64::consts::PI)), ..unit("rad", 0, 0, 0, 1) };
    pub const RAD_PER_S: Unit =
        Unit { display: Some(("deg/s", 180.0 / std::f64::consts::PI)), ..unit("rad/s", 0, 0, -1, 1) };
    pub const N: Unit = unit("N", 1, 1, -2, 0);
    pub const N2: Unit = unit("N2", 2, 2, -4, 0);
    pub const KG: Unit = unit("kg", 1, 0, 0, 0);
    pub const KG_M2: Unit = unit("kg.m2", 1, 2, 0, 0);
    pub const KG_PER_M3: Unit = unit("kg/m3", 1, -3, 0, 0);
    pub const M3: Unit = unit("m3", 0, 3, 0, 0);
    pub const S: Unit = unit("s", 0, 0, 1, 0);
    pub const N_S_PER_M: Unit = unit("N.s/m", 1, 0, -1, 0);
    pub const N_M_S_PER_RAD: Unit = unit("N.m.s/rad", 1, 2, -1, -1);
    pub const ONE: Unit = unit("1", 0, 0, 0, 0);

    const fn q(type_name: &'static str, quantity: &'static str, unit: Unit, display: bool) -> Quantity {
        Quantity { type_name, quantity, unit, display }
    }

    pub static DEPTH: Quantity = q("Depth", "Length", M, false);
    pub static LENGTH: Quantity = q("Length", "Length", M, false);
    pub static VELOCITY: Quantity = q("Velocity", "Velocity", M_PER_S, false);
    pub static ANGLE: Quantity = q("Angle", "Angle", RAD, true);
    pub static ANGULAR_VELOCITY: Quantity = q("AngularVelocity", "AngularVelocity", RAD_PER_S, true);
    pub static FORCE: Quantity = q("Force", "Force", N, false);
    pub static FORCE_VARIANCE: Quantity = q("ForceVariance", "ForceVariance", N2, false);
    pub static MASS: Quantity = q("Mass", "Mass", KG, false);
    pub static INERTIA: Quantity = q("MomentOfInertia", "MomentOfInertia", KG_M2, false);
    pub static DENSITY: Quantity = q("Density", "Density", KG_PER_M3, false);
    pub static VOLUME: Quantity = q("Volume", "Volume", M3, false);
    pub static TIME: Quantity = q("Time", "Time", S, false);
    pub static LINEAR_DAMPING: Quantity =
        q("TranslationalDampingConstant", "TranslationalDampingConstant", N_S_PER_M, false);
    pub static ANGULAR_DAMPING: Quantity =
        q("RotationalDampingConstant", "RotationalDampingConstant", N_M_S_PER_RAD, false);
    pub static DIMENSIONLESS: Quantity = q("Dimensionless", "Dimensionless", ONE, false);
}

/// Declares a Real parameter backed by a field of `Params` (the field's default is the start).
#[macro_export]
macro_rules! real_parameter {
    ($vr:expr, $name:literal, $($field:ident).+, $q:expr, $desc:literal) => {
        $crate::Variable { name: $name, value_reference: $vr, description: $desc, quantity: Some(&$q),
            access: $crate::Access::RealParameter { get: |p| p.$($field).+, set: |p, v| { p.$($field).+ = v; Ok(()) } } }
    };
}

/// Declares an Integer parameter backed by an unsigned field of `Params`.
#[macro_export]
macro_rules! count_parameter {
    ($vr:expr, $name:literal, $($field:ident).+ : $t:ty, $desc:literal) => {
        $crate::Variable { name: $name, value_reference: $vr, description: $desc, quantity: None,
            access: $crate::Access::IntegerParameter {
                get: |p| i32::try_from(p.$($field).+).unwrap_or(i32::MAX),
                set: |p, v| { p.$($field).+ = <$t>::try_from(v).map_err(|_| format!("parameter `{}` = {v} must be >= 0", $name))?; Ok(()) },
            } }
    };
}

/// Declares a Real input backed by a field of `Inputs`.
#[macro_export]
macro_rules! real_input {
    ($vr:expr, $name:literal, $field:ident, $q:expr, $desc:literal) => {
        $crate::Variable {
            name: $name,
            value_reference: $vr,
            description: $desc,
            quantity: Some(&$q),
            access: $crate::Access::RealInput { get: |i| i.$field, set: |i, v| i.$field = v },
        }
    };
}

/// Declares a Real output backed by a field of `Outputs`.
#[macro_export]
macro_rules! real_output {
    ($vr:expr, $name:literal, $field:ident, $q:expr, discrete = $d:expr, $desc:literal) => {
        $crate::Variable {
            name: $name,
            value_reference: $vr,
            description: $desc,
            quantity: Some(&$q),
            access: $crate::Access::RealOutput { get: |o| o.$field, discrete: $d },
        }
    };
}

/// Declares an Integer output backed by a count field of `Outputs`.
#[macro_export]
macro_rules! count_output {
    ($vr:expr, $name:literal, $field:ident, $desc:literal) => {
        $crate::Variable {
            name: $name,
            value_reference: $vr,
            description: $desc,
            quantity: None,
            access: $crate::Access::IntegerOutput { get: |o| i32::try_from(o.$field).unwrap_or(i32::MAX) },
        }
    };
}
