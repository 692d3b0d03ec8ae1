//! [`export_fmi2!`]: the C entry points of FMI 2.0 co-simulation for a model type, each a thin
//! call into [`crate::fmi2::api`] or [`crate::shared`], checked against the header's function
//! types from `fmi-sys`.

/// Both versions' C APIs for a model type: [`export_fmi2!`] and
/// [`export_fmi3!`](crate::export_fmi3). One library serves FMI 2.0 and FMI 3.0 importers.
#[macro_export]
macro_rules! export_fmi {
    ($model:ty) => {
        $crate::export_fmi2!($model);
        $crate::export_fmi3!($model);
    };
}

/// Stamps out every function of the FMI 2.0 common and co-simulation API for a model type,
/// each a thin call into [`api`] or [`crate::shared`], and checks each against the header's
/// function type.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        const _: () = {
            use $crate::fmi2::sys::*;
            use $crate::{fmi2::api, shared};
            type M = $model;
            type F = $crate::calls::Fmi2;

            $crate::export_fn! {
                fmi2GetTypesPlatform() -> *const ::std::os::raw::c_char => api::types_platform();
                fmi2GetVersion() -> *const ::std::os::raw::c_char => api::version();
                fmi2SetDebugLogging(
                    c: fmi2Component, on: fmi2Boolean, n: usize, cats: *const fmi2String
                ) -> fmi2Status
                    => shared::set_debug_logging::<M, F>(c, on != 0, n, cats);
                fmi2Instantiate(
                    name: fmi2String, kind: fmi2Type, guid: fmi2String, resources: fmi2String,
                    functions: *const fmi2CallbackFunctions, visible: fmi2Boolean,
                    logging_on: fmi2Boolean
                ) -> fmi2Component
                    => api::instantiate::<M>(name, kind, guid, resources, functions, visible, logging_on);
                fmi2FreeInstance(c: fmi2Component) => shared::free_instance::<M, F>(c);
                fmi2SetupExperiment(
                    c: fmi2Component, tol_defined: fmi2Boolean, tol: fmi2Real, start: fmi2Real,
                    stop_defined: fmi2Boolean, stop: fmi2Real
                ) -> fmi2Status
                    => api::setup_experiment::<M>(c, tol_defined, tol, start, stop_defined, stop);
                fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status
                    => api::enter_initialization_mode::<M>(c);
                fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status
                    => shared::exit_initialization_mode::<M, F>(c);
                fmi2Terminate(c: fmi2Component) -> fmi2Status => shared::terminate::<M, F>(c);
                fmi2Reset(c: fmi2Component) -> fmi2Status => shared::reset::<M, F>(c);
                fmi2GetReal(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut fmi2Real
                ) -> fmi2Status
                    => api::get_real::<M>(c, vr, n, v);
                fmi2GetInteger(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut fmi2Integer
                ) -> fmi2Status
                    => api::get_integer::<M>(c, vr, n, v);
                fmi2GetBoolean(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, _v: *mut fmi2Boolean
                ) -> fmi2Status
                    => api::no_such_type::<M>(c, "fmi2GetBoolean", vr, n);
                fmi2GetString(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, _v: *mut fmi2String
                ) -> fmi2Status
                    => api::no_such_type::<M>(c, "fmi2GetString", vr, n);
                fmi2SetReal(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const fmi2Real
                ) -> fmi2Status
                    => api::set_real::<M>(c, vr, n, v);
                fmi2SetInteger(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const fmi2Integer
                ) -> fmi2Status
                    => api::set_integer::<M>(c, vr, n, v);
                fmi2SetBoolean(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, _v: *const fmi2Boolean
                ) -> fmi2Status
                    => api::no_such_type::<M>(c, "fmi2SetBoolean", vr, n);
                fmi2SetString(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, _v: *const fmi2String
                ) -> fmi2Status
                    => api::no_such_type::<M>(c, "fmi2SetString", vr, n);
                fmi2GetFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status
                    => shared::get_fmu_state::<M, F>(c, s);
                fmi2SetFMUstate(c: fmi2Component, s: fmi2FMUstate) -> fmi2Status
                    => shared::set_fmu_state::<M, F>(c, s);
                fmi2FreeFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status
                    => shared::free_fmu_state::<M, F>(c, s);
                fmi2SerializedFMUstateSize(c: fmi2Component, s: fmi2FMUstate, size: *mut usize) -> fmi2Status
                    => shared::serialized_fmu_state_size::<M, F>(c, s, size);
                fmi2SerializeFMUstate(
                    c: fmi2Component, s: fmi2FMUstate, buf: *mut fmi2Byte, size: usize
                ) -> fmi2Status
                    => shared::serialize_fmu_state::<M, F>(c, s, buf as *mut u8, size);
                fmi2DeSerializeFMUstate(
                    c: fmi2Component, buf: *const fmi2Byte, size: usize, s: *mut fmi2FMUstate
                ) -> fmi2Status
                    => shared::deserialize_fmu_state::<M, F>(c, buf as *const u8, size, s);
                fmi2GetDirectionalDerivative(
                    c: fmi2Component, _u: *const fmi2ValueReference, _nu: usize,
                    _k: *const fmi2ValueReference, _nk: usize, _dk: *const fmi2Real, _du: *mut fmi2Real
                ) -> fmi2Status
                    => shared::unsupported::<M, F>(
                        c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false"
                    );
                fmi2SetRealInputDerivatives(
                    c: fmi2Component, _vr: *const fmi2ValueReference, _n: usize,
                    _order: *const fmi2Integer, _v: *const fmi2Real
                ) -> fmi2Status
                    => shared::unsupported::<M, F>(
                        c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false"
                    );
                fmi2GetRealOutputDerivatives(
                    c: fmi2Component, _vr: *const fmi2ValueReference, _n: usize,
                    _order: *const fmi2Integer, _v: *mut fmi2Real
                ) -> fmi2Status
                    => shared::unsupported::<M, F>(
                        c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0"
                    );
                fmi2DoStep(c: fmi2Component, t: fmi2Real, h: fmi2Real, no_prior: fmi2Boolean) -> fmi2Status
                    => api::do_step::<M>(c, t, h, no_prior);
                fmi2CancelStep(c: fmi2Component) -> fmi2Status
                    => shared::unsupported::<M, F>(
                        c, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending, so there is no step to cancel"
                    );
                fmi2GetStatus(c: fmi2Component, kind: fmi2StatusKind, v: *mut fmi2Status) -> fmi2Status
                    => api::get_status::<M>(c, kind, v);
                fmi2GetRealStatus(c: fmi2Component, kind: fmi2StatusKind, v: *mut fmi2Real) -> fmi2Status
                    => api::get_real_status::<M>(c, kind, v);
                fmi2GetIntegerStatus(c: fmi2Component, kind: fmi2StatusKind, _v: *mut fmi2Integer) -> fmi2Status
                    => api::no_status::<M>(c, "fmi2GetIntegerStatus", kind);
                fmi2GetBooleanStatus(c: fmi2Component, kind: fmi2StatusKind, v: *mut fmi2Boolean) -> fmi2Status
                    => api::get_boolean_status::<M>(c, kind, v);
                fmi2GetStringStatus(c: fmi2Component, kind: fmi2StatusKind, _v: *mut fmi2String) -> fmi2Status
                    => api::no_status::<M>(c, "fmi2GetStringStatus", kind);
            }
        };
    };
}

/// The exported C functions of a list, each written once: `name(arguments) -> type => body;`.
/// Each is `#[no_mangle]` under its name and checked against the header's function type of
/// that name (`nameTYPE`), so a wrong argument or return type does not compile. Used by the
/// export macros only.
#[doc(hidden)]
#[macro_export]
macro_rules! export_fn {
    ($($name:ident($($arg:ident: $t:ty),* $(,)?) $(-> $ret:ty)? => $body:expr;)*) => { $crate::paste::paste! { $(
        #[unsafe(no_mangle)]
        #[allow(unused_unsafe, unused_variables)]
        pub unsafe extern "C" fn $name($($arg: $t),*) $(-> $ret)? {
            // SAFETY: the arguments are the caller's, under the contract of the standard's C
            // function of this name (see `shared` and the version's `api`).
            unsafe { $body }
        }
        const _: [<$name TYPE>] = Some($name);
    )* } };
}
