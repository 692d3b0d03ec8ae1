//! [`export_fmi3!`]: every C entry point of FMI 3.0 for a model type, each a thin call into
//! [`crate::fmi3::api`] or [`crate::shared`], checked against the header's function types from
//! `fmi-sys`.
//!
//! All 75 functions of the standard's headers are exported, those of Model Exchange and
//! Scheduled Execution too (they fail with the reason): importers such as fmpy resolve every
//! symbol when they load the library.

/// Stamps out every function of the FMI 3.0 API for a model type, each a thin call into
/// [`crate::fmi3::api`] or [`crate::shared`], and checks each against the header's function
/// type.
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        // The parameters keep the header's names, so each line reads against the standard.
        #[allow(non_snake_case, clippy::too_many_arguments)]
        const _: () = {
            use $crate::fmi3::sys::*;
            type M = $model;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3GetVersion() -> *const ::std::os::raw::c_char {
                $crate::fmi3::api::version()
            }
            const _: fmi3GetVersionTYPE = Some(fmi3GetVersion);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetDebugLogging(
                instance: fmi3Instance,
                loggingOn: fmi3Boolean,
                nCategories: usize,
                categories: *const fmi3String,
            ) -> fmi3Status {
                unsafe {
                    $crate::shared::set_debug_logging::<M, $crate::fmi3::state::Function>(
                        instance,
                        loggingOn,
                        nCategories,
                        categories,
                    )
                }
            }
            const _: fmi3SetDebugLoggingTYPE = Some(fmi3SetDebugLogging);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(
                instanceName: fmi3String,
                instantiationToken: fmi3String,
                resourcePath: fmi3String,
                visible: fmi3Boolean,
                loggingOn: fmi3Boolean,
                instanceEnvironment: fmi3InstanceEnvironment,
                logMessage: fmi3LogMessageCallback,
            ) -> fmi3Instance {
                unsafe {
                    $crate::fmi3::api::instantiate_other::<M>(
                        "fmi3InstantiateModelExchange",
                        instanceName,
                        instanceEnvironment,
                        logMessage,
                    )
                }
            }
            const _: fmi3InstantiateModelExchangeTYPE = Some(fmi3InstantiateModelExchange);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
                instanceName: fmi3String,
                instantiationToken: fmi3String,
                resourcePath: fmi3String,
                visible: fmi3Boolean,
                loggingOn: fmi3Boolean,
                eventModeUsed: fmi3Boolean,
                earlyReturnAllowed: fmi3Boolean,
                requiredIntermediateVariables: *const fmi3ValueReference,
                nRequiredIntermediateVariables: usize,
                instanceEnvironment: fmi3InstanceEnvironment,
                logMessage: fmi3LogMessageCallback,
                intermediateUpdate: fmi3IntermediateUpdateCallback,
            ) -> fmi3Instance {
                unsafe {
                    $crate::fmi3::api::instantiate_co_simulation::<M>(
                        instanceName,
                        instantiationToken,
                        resourcePath,
                        visible,
                        loggingOn,
                        eventModeUsed,
                        earlyReturnAllowed,
                        requiredIntermediateVariables,
                        nRequiredIntermediateVariables,
                        instanceEnvironment,
                        logMessage,
                        intermediateUpdate,
                    )
                }
            }
            const _: fmi3InstantiateCoSimulationTYPE = Some(fmi3InstantiateCoSimulation);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
                instanceName: fmi3String,
                instantiationToken: fmi3String,
                resourcePath: fmi3String,
                visible: fmi3Boolean,
                loggingOn: fmi3Boolean,
                instanceEnvironment: fmi3InstanceEnvironment,
                logMessage: fmi3LogMessageCallback,
                clockUpdate: fmi3ClockUpdateCallback,
                lockPreemption: fmi3LockPreemptionCallback,
                unlockPreemption: fmi3UnlockPreemptionCallback,
            ) -> fmi3Instance {
                unsafe {
                    $crate::fmi3::api::instantiate_other::<M>(
                        "fmi3InstantiateScheduledExecution",
                        instanceName,
                        instanceEnvironment,
                        logMessage,
                    )
                }
            }
            const _: fmi3InstantiateScheduledExecutionTYPE = Some(fmi3InstantiateScheduledExecution);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
                unsafe { $crate::shared::free_instance::<M, $crate::fmi3::state::Function>(instance) }
            }
            const _: fmi3FreeInstanceTYPE = Some(fmi3FreeInstance);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(
                instance: fmi3Instance,
                toleranceDefined: fmi3Boolean,
                tolerance: fmi3Float64,
                startTime: fmi3Float64,
                stopTimeDefined: fmi3Boolean,
                stopTime: fmi3Float64,
            ) -> fmi3Status {
                unsafe {
                    $crate::fmi3::api::enter_initialization_mode::<M>(
                        instance,
                        toleranceDefined,
                        tolerance,
                        startTime,
                        stopTimeDefined,
                        stopTime,
                    )
                }
            }
            const _: fmi3EnterInitializationModeTYPE = Some(fmi3EnterInitializationMode);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
                unsafe { $crate::shared::exit_initialization_mode::<M, $crate::fmi3::state::Function>(instance) }
            }
            const _: fmi3ExitInitializationModeTYPE = Some(fmi3ExitInitializationMode);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
                unsafe {
                    $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                        instance,
                        "fmi3EnterEventMode",
                        "hasEventMode is false: the FMU is in Step Mode from fmi3ExitInitializationMode on",
                    )
                }
            }
            const _: fmi3EnterEventModeTYPE = Some(fmi3EnterEventMode);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
                unsafe { $crate::shared::terminate::<M, $crate::fmi3::state::Function>(instance) }
            }
            const _: fmi3TerminateTYPE = Some(fmi3Terminate);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
                unsafe { $crate::shared::reset::<M, $crate::fmi3::state::Function>(instance) }
            }
            const _: fmi3ResetTYPE = Some(fmi3Reset);

            // The Get and Set functions of every type, stamped out by the same rule.
            $crate::export_fmi3_values!();

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
                instance: fmi3Instance,
                valueReference: fmi3ValueReference,
                nDependencies: *mut usize,
            ) -> fmi3Status {
                unsafe {
                    $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                        instance,
                        "fmi3GetNumberOfVariableDependencies",
                        "providesPerElementDependencies is false (the dependencies are in the model description)",
                    )
                }
            }
            const _: fmi3GetNumberOfVariableDependenciesTYPE = Some(fmi3GetNumberOfVariableDependencies);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(
                instance: fmi3Instance,
                dependent: fmi3ValueReference,
                elementIndicesOfDependent: *mut usize,
                independents: *mut fmi3ValueReference,
                elementIndicesOfIndependents: *mut usize,
                dependencyKinds: *mut fmi3DependencyKind,
                nDependencies: usize,
            ) -> fmi3Status {
                unsafe {
                    $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                        instance,
                        "fmi3GetVariableDependencies",
                        "providesPerElementDependencies is false (the dependencies are in the model description)",
                    )
                }
            }
            const _: fmi3GetVariableDependenciesTYPE = Some(fmi3GetVariableDependencies);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFMUState(
                instance: fmi3Instance,
                FMUState: *mut fmi3FMUState,
            ) -> fmi3Status {
                unsafe { $crate::shared::get_fmu_state::<M, $crate::fmi3::state::Function>(instance, FMUState) }
            }
            const _: fmi3GetFMUStateTYPE = Some(fmi3GetFMUState);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFMUState(instance: fmi3Instance, FMUState: fmi3FMUState) -> fmi3Status {
                unsafe { $crate::shared::set_fmu_state::<M, $crate::fmi3::state::Function>(instance, FMUState) }
            }
            const _: fmi3SetFMUStateTYPE = Some(fmi3SetFMUState);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeFMUState(
                instance: fmi3Instance,
                FMUState: *mut fmi3FMUState,
            ) -> fmi3Status {
                unsafe { $crate::shared::free_fmu_state::<M, $crate::fmi3::state::Function>(instance, FMUState) }
            }
            const _: fmi3FreeFMUStateTYPE = Some(fmi3FreeFMUState);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
                instance: fmi3Instance,
                FMUState: fmi3FMUState,
                size: *mut usize,
            ) -> fmi3Status {
                unsafe {
                    $crate::shared::serialized_fmu_state_size::<M, $crate::fmi3::state::Function>(
                        instance, FMUState, size,
                    )
                }
            }
            const _: fmi3SerializedFMUStateSizeTYPE = Some(fmi3SerializedFMUStateSize);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializeFMUState(
                instance: fmi3Instance,
                FMUState: fmi3FMUState,
                serializedState: *mut fmi3Byte,
                size: usize,
            ) -> fmi3Status {
                unsafe {
                    $crate::shared::serialize_fmu_state::<M, $crate::fmi3::state::Function>(
                        instance,
                        FMUState,
                        serializedState,
                        size,
                    )
                }
            }
            const _: fmi3SerializeFMUStateTYPE = Some(fmi3SerializeFMUState);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(
                instance: fmi3Instance,
                serializedState: *const fmi3Byte,
                size: usize,
                FMUState: *mut fmi3FMUState,
            ) -> fmi3Status {
                unsafe {
                    $crate::shared::deserialize_fmu_state::<M, $crate::fmi3::state::Function>(
                        instance,
                        serializedState,
                        size,
                        FMUState,
                    )
                }
            }
            const _: fmi3DeserializeFMUStateTYPE = Some(fmi3DeserializeFMUState);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
                instance: fmi3Instance,
                unknowns: *const fmi3ValueReference,
                nUnknowns: usize,
                knowns: *const fmi3ValueReference,
                nKnowns: usize,
                seed: *const fmi3Float64,
                nSeed: usize,
                sensitivity: *mut fmi3Float64,
                nSensitivity: usize,
            ) -> fmi3Status {
                unsafe {
                    $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                        instance,
                        "fmi3GetDirectionalDerivative",
                        "providesDirectionalDerivatives is false",
                    )
                }
            }
            const _: fmi3GetDirectionalDerivativeTYPE = Some(fmi3GetDirectionalDerivative);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(
                instance: fmi3Instance,
                unknowns: *const fmi3ValueReference,
                nUnknowns: usize,
                knowns: *const fmi3ValueReference,
                nKnowns: usize,
                seed: *const fmi3Float64,
                nSeed: usize,
                sensitivity: *mut fmi3Float64,
                nSensitivity: usize,
            ) -> fmi3Status {
                unsafe {
                    $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                        instance,
                        "fmi3GetAdjointDerivative",
                        "providesAdjointDerivatives is false",
                    )
                }
            }
            const _: fmi3GetAdjointDerivativeTYPE = Some(fmi3GetAdjointDerivative);

            // The functions of the modes and interfaces this FMU does not have, each failing with
            // the reason.
            $crate::export_fmi3_unsupported!();

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterStepMode(instance: fmi3Instance) -> fmi3Status {
                unsafe {
                    $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                        instance,
                        "fmi3EnterStepMode",
                        "hasEventMode is false: the FMU is in Step Mode from fmi3ExitInitializationMode on, \
                         never in Event Mode",
                    )
                }
            }
            const _: fmi3EnterStepModeTYPE = Some(fmi3EnterStepMode);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetOutputDerivatives(
                instance: fmi3Instance,
                valueReferences: *const fmi3ValueReference,
                nValueReferences: usize,
                orders: *const fmi3Int32,
                values: *mut fmi3Float64,
                nValues: usize,
            ) -> fmi3Status {
                unsafe {
                    $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                        instance,
                        "fmi3GetOutputDerivatives",
                        "maxOutputDerivativeOrder is 0",
                    )
                }
            }
            const _: fmi3GetOutputDerivativesTYPE = Some(fmi3GetOutputDerivatives);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DoStep(
                instance: fmi3Instance,
                currentCommunicationPoint: fmi3Float64,
                communicationStepSize: fmi3Float64,
                noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
                eventHandlingNeeded: *mut fmi3Boolean,
                terminateSimulation: *mut fmi3Boolean,
                earlyReturn: *mut fmi3Boolean,
                lastSuccessfulTime: *mut fmi3Float64,
            ) -> fmi3Status {
                unsafe {
                    $crate::fmi3::api::do_step::<M>(
                        instance,
                        currentCommunicationPoint,
                        communicationStepSize,
                        noSetFMUStatePriorToCurrentPoint,
                        eventHandlingNeeded,
                        terminateSimulation,
                        earlyReturn,
                        lastSuccessfulTime,
                    )
                }
            }
            const _: fmi3DoStepTYPE = Some(fmi3DoStep);
        };
    };
}
