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
            type M = $model;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const ::std::os::raw::c_char {
                $crate::fmi2::api::types_platform()
            }
            const _: fmi2GetTypesPlatformTYPE = Some(fmi2GetTypesPlatform);

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> *const ::std::os::raw::c_char {
                $crate::fmi2::api::version()
            }
            const _: fmi2GetVersionTYPE = Some(fmi2GetVersion);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                on: fmi2Boolean,
                n: usize,
                cats: *const fmi2String,
            ) -> fmi2Status {
                unsafe { $crate::shared::set_debug_logging::<M, $crate::fmi2::state::Function>(c, on != 0, n, cats) }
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
                unsafe {
                    $crate::fmi2::api::instantiate::<M>(name, kind, guid, resources, functions, visible, logging_on)
                }
            }
            const _: fmi2InstantiateTYPE = Some(fmi2Instantiate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                unsafe { $crate::shared::free_instance::<M, $crate::fmi2::state::Function>(c) }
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
                unsafe { $crate::fmi2::api::setup_experiment::<M>(c, tol_defined, tol, start, stop_defined, stop) }
            }
            const _: fmi2SetupExperimentTYPE = Some(fmi2SetupExperiment);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                unsafe { $crate::fmi2::api::enter_initialization_mode::<M>(c) }
            }
            const _: fmi2EnterInitializationModeTYPE = Some(fmi2EnterInitializationMode);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                unsafe { $crate::shared::exit_initialization_mode::<M, $crate::fmi2::state::Function>(c) }
            }
            const _: fmi2ExitInitializationModeTYPE = Some(fmi2ExitInitializationMode);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                unsafe { $crate::shared::terminate::<M, $crate::fmi2::state::Function>(c) }
            }
            const _: fmi2TerminateTYPE = Some(fmi2Terminate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                unsafe { $crate::shared::reset::<M, $crate::fmi2::state::Function>(c) }
            }
            const _: fmi2ResetTYPE = Some(fmi2Reset);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::get_real::<M>(c, vr, n, v) }
            }
            const _: fmi2GetRealTYPE = Some(fmi2GetReal);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Integer,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::get_integer::<M>(c, vr, n, v) }
            }
            const _: fmi2GetIntegerTYPE = Some(fmi2GetInteger);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                _v: *mut fmi2Boolean,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::no_such_type::<M>(c, "fmi2GetBoolean", vr, n) }
            }
            const _: fmi2GetBooleanTYPE = Some(fmi2GetBoolean);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                _v: *mut fmi2String,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::no_such_type::<M>(c, "fmi2GetString", vr, n) }
            }
            const _: fmi2GetStringTYPE = Some(fmi2GetString);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Real,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::set_real::<M>(c, vr, n, v) }
            }
            const _: fmi2SetRealTYPE = Some(fmi2SetReal);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Integer,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::set_integer::<M>(c, vr, n, v) }
            }
            const _: fmi2SetIntegerTYPE = Some(fmi2SetInteger);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                _v: *const fmi2Boolean,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::no_such_type::<M>(c, "fmi2SetBoolean", vr, n) }
            }
            const _: fmi2SetBooleanTYPE = Some(fmi2SetBoolean);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                _v: *const fmi2String,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::no_such_type::<M>(c, "fmi2SetString", vr, n) }
            }
            const _: fmi2SetStringTYPE = Some(fmi2SetString);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
                unsafe { $crate::shared::get_fmu_state::<M, $crate::fmi2::state::Function>(c, s) }
            }
            const _: fmi2GetFMUstateTYPE = Some(fmi2GetFMUstate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, s: fmi2FMUstate) -> fmi2Status {
                unsafe { $crate::shared::set_fmu_state::<M, $crate::fmi2::state::Function>(c, s) }
            }
            const _: fmi2SetFMUstateTYPE = Some(fmi2SetFMUstate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
                unsafe { $crate::shared::free_fmu_state::<M, $crate::fmi2::state::Function>(c, s) }
            }
            const _: fmi2FreeFMUstateTYPE = Some(fmi2FreeFMUstate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                s: fmi2FMUstate,
                size: *mut usize,
            ) -> fmi2Status {
                unsafe { $crate::shared::serialized_fmu_state_size::<M, $crate::fmi2::state::Function>(c, s, size) }
            }
            const _: fmi2SerializedFMUstateSizeTYPE = Some(fmi2SerializedFMUstateSize);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
                buf: *mut fmi2Byte,
                size: usize,
            ) -> fmi2Status {
                unsafe {
                    $crate::shared::serialize_fmu_state::<M, $crate::fmi2::state::Function>(c, s, buf as *mut u8, size)
                }
            }
            const _: fmi2SerializeFMUstateTYPE = Some(fmi2SerializeFMUstate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                buf: *const fmi2Byte,
                size: usize,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                unsafe {
                    $crate::shared::deserialize_fmu_state::<M, $crate::fmi2::state::Function>(
                        c,
                        buf as *const u8,
                        size,
                        s,
                    )
                }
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
                    $crate::shared::unsupported::<M, $crate::fmi2::state::Function>(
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
                    $crate::shared::unsupported::<M, $crate::fmi2::state::Function>(
                        c,
                        "fmi2SetRealInputDerivatives",
                        "canInterpolateInputs is false",
                    )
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
                    $crate::shared::unsupported::<M, $crate::fmi2::state::Function>(
                        c,
                        "fmi2GetRealOutputDerivatives",
                        "maxOutputDerivativeOrder is 0",
                    )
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
                unsafe { $crate::fmi2::api::do_step::<M>(c, t, h, no_prior) }
            }
            const _: fmi2DoStepTYPE = Some(fmi2DoStep);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                unsafe {
                    $crate::shared::unsupported::<M, $crate::fmi2::state::Function>(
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
                unsafe { $crate::fmi2::api::get_status::<M>(c, kind, v) }
            }
            const _: fmi2GetStatusTYPE = Some(fmi2GetStatus);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::get_real_status::<M>(c, kind, v) }
            }
            const _: fmi2GetRealStatusTYPE = Some(fmi2GetRealStatus);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                _v: *mut fmi2Integer,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::no_status::<M>(c, "fmi2GetIntegerStatus", kind) }
            }
            const _: fmi2GetIntegerStatusTYPE = Some(fmi2GetIntegerStatus);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::get_boolean_status::<M>(c, kind, v) }
            }
            const _: fmi2GetBooleanStatusTYPE = Some(fmi2GetBooleanStatus);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                _v: *mut fmi2String,
            ) -> fmi2Status {
                unsafe { $crate::fmi2::api::no_status::<M>(c, "fmi2GetStringStatus", kind) }
            }
            const _: fmi2GetStringStatusTYPE = Some(fmi2GetStringStatus);
        };
    };
}
