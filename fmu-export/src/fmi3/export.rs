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
            use $crate::{fmi3::api, shared};
            type M = $model;
            type F = $crate::calls::Fmi3;

            $crate::export_fn! {
                fmi3GetVersion() -> *const ::std::os::raw::c_char => api::version();
                fmi3SetDebugLogging(
                    instance: fmi3Instance, loggingOn: fmi3Boolean, nCategories: usize,
                    categories: *const fmi3String
                ) -> fmi3Status
                    => shared::set_debug_logging::<M, F>(instance, loggingOn, nCategories, categories);
                fmi3InstantiateModelExchange(
                    instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String,
                    visible: fmi3Boolean, loggingOn: fmi3Boolean,
                    instanceEnvironment: fmi3InstanceEnvironment, logMessage: fmi3LogMessageCallback
                ) -> fmi3Instance
                    => api::instantiate_other::<M>(
                        "fmi3InstantiateModelExchange", instanceName, instanceEnvironment, logMessage
                    );
                fmi3InstantiateCoSimulation(
                    instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String,
                    visible: fmi3Boolean, loggingOn: fmi3Boolean, eventModeUsed: fmi3Boolean,
                    earlyReturnAllowed: fmi3Boolean,
                    requiredIntermediateVariables: *const fmi3ValueReference,
                    nRequiredIntermediateVariables: usize, instanceEnvironment: fmi3InstanceEnvironment,
                    logMessage: fmi3LogMessageCallback,
                    intermediateUpdate: fmi3IntermediateUpdateCallback
                ) -> fmi3Instance
                    => api::instantiate_co_simulation::<M>(
                        instanceName, instantiationToken, resourcePath, visible, loggingOn,
                        eventModeUsed, earlyReturnAllowed, requiredIntermediateVariables,
                        nRequiredIntermediateVariables, instanceEnvironment, logMessage,
                        intermediateUpdate
                    );
                fmi3InstantiateScheduledExecution(
                    instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String,
                    visible: fmi3Boolean, loggingOn: fmi3Boolean,
                    instanceEnvironment: fmi3InstanceEnvironment, logMessage: fmi3LogMessageCallback,
                    clockUpdate: fmi3ClockUpdateCallback, lockPreemption: fmi3LockPreemptionCallback,
                    unlockPreemption: fmi3UnlockPreemptionCallback
                ) -> fmi3Instance
                    => api::instantiate_other::<M>(
                        "fmi3InstantiateScheduledExecution", instanceName, instanceEnvironment,
                        logMessage
                    );
                fmi3FreeInstance(instance: fmi3Instance) => shared::free_instance::<M, F>(instance);
                fmi3EnterInitializationMode(
                    instance: fmi3Instance, toleranceDefined: fmi3Boolean, tolerance: fmi3Float64,
                    startTime: fmi3Float64, stopTimeDefined: fmi3Boolean, stopTime: fmi3Float64
                ) -> fmi3Status
                    => api::enter_initialization_mode::<M>(
                        instance, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime
                    );
                fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status
                    => shared::exit_initialization_mode::<M, F>(instance);
                fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status
                    => shared::unsupported::<M, F>(
                        instance, "fmi3EnterEventMode",
                        "hasEventMode is false: the FMU is in Step Mode from fmi3ExitInitializationMode on"
                    );
                fmi3Terminate(instance: fmi3Instance) -> fmi3Status => shared::terminate::<M, F>(instance);
                fmi3Reset(instance: fmi3Instance) -> fmi3Status => shared::reset::<M, F>(instance);
            }

            // The Get and Set functions of every type, stamped out by the same rule.
            $crate::export_fmi3_values!();

            $crate::export_fn! {
                fmi3GetNumberOfVariableDependencies(
                    instance: fmi3Instance, valueReference: fmi3ValueReference,
                    nDependencies: *mut usize
                ) -> fmi3Status
                    => shared::unsupported::<M, F>(
                        instance, "fmi3GetNumberOfVariableDependencies",
                        "providesPerElementDependencies is false (the dependencies are in the model description)"
                    );
                fmi3GetVariableDependencies(
                    instance: fmi3Instance, dependent: fmi3ValueReference,
                    elementIndicesOfDependent: *mut usize, independents: *mut fmi3ValueReference,
                    elementIndicesOfIndependents: *mut usize, dependencyKinds: *mut fmi3DependencyKind,
                    nDependencies: usize
                ) -> fmi3Status
                    => shared::unsupported::<M, F>(
                        instance, "fmi3GetVariableDependencies",
                        "providesPerElementDependencies is false (the dependencies are in the model description)"
                    );
                fmi3GetFMUState(instance: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status
                    => shared::get_fmu_state::<M, F>(instance, FMUState);
                fmi3SetFMUState(instance: fmi3Instance, FMUState: fmi3FMUState) -> fmi3Status
                    => shared::set_fmu_state::<M, F>(instance, FMUState);
                fmi3FreeFMUState(instance: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status
                    => shared::free_fmu_state::<M, F>(instance, FMUState);
                fmi3SerializedFMUStateSize(
                    instance: fmi3Instance, FMUState: fmi3FMUState, size: *mut usize
                ) -> fmi3Status
                    => shared::serialized_fmu_state_size::<M, F>(instance, FMUState, size);
                fmi3SerializeFMUState(
                    instance: fmi3Instance, FMUState: fmi3FMUState, serializedState: *mut fmi3Byte,
                    size: usize
                ) -> fmi3Status
                    => shared::serialize_fmu_state::<M, F>(instance, FMUState, serializedState, size);
                fmi3DeserializeFMUState(
                    instance: fmi3Instance, serializedState: *const fmi3Byte, size: usize,
                    FMUState: *mut fmi3FMUState
                ) -> fmi3Status
                    => shared::deserialize_fmu_state::<M, F>(instance, serializedState, size, FMUState);
                fmi3GetDirectionalDerivative(
                    instance: fmi3Instance, unknowns: *const fmi3ValueReference, nUnknowns: usize,
                    knowns: *const fmi3ValueReference, nKnowns: usize, seed: *const fmi3Float64,
                    nSeed: usize, sensitivity: *mut fmi3Float64, nSensitivity: usize
                ) -> fmi3Status
                    => shared::unsupported::<M, F>(
                        instance, "fmi3GetDirectionalDerivative",
                        "providesDirectionalDerivatives is false"
                    );
                fmi3GetAdjointDerivative(
                    instance: fmi3Instance, unknowns: *const fmi3ValueReference, nUnknowns: usize,
                    knowns: *const fmi3ValueReference, nKnowns: usize, seed: *const fmi3Float64,
                    nSeed: usize, sensitivity: *mut fmi3Float64, nSensitivity: usize
                ) -> fmi3Status
                    => shared::unsupported::<M, F>(
                        instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives is false"
                    );
            }

            // The functions of the modes and interfaces this FMU does not have, each failing with
            // the reason.
            $crate::export_fmi3_unsupported!();

            $crate::export_fn! {
                fmi3EnterStepMode(instance: fmi3Instance) -> fmi3Status
                    => shared::unsupported::<M, F>(
                        instance, "fmi3EnterStepMode",
                        concat!(
                            "hasEventMode is false: the FMU is in Step Mode from fmi3ExitInitializationMode on, ",
                            "never in Event Mode"
                        )
                    );
                fmi3GetOutputDerivatives(
                    instance: fmi3Instance, valueReferences: *const fmi3ValueReference,
                    nValueReferences: usize, orders: *const fmi3Int32, values: *mut fmi3Float64,
                    nValues: usize
                ) -> fmi3Status
                    => shared::unsupported::<M, F>(
                        instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0"
                    );
                fmi3DoStep(
                    instance: fmi3Instance, currentCommunicationPoint: fmi3Float64,
                    communicationStepSize: fmi3Float64, noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
                    eventHandlingNeeded: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean,
                    earlyReturn: *mut fmi3Boolean, lastSuccessfulTime: *mut fmi3Float64
                ) -> fmi3Status
                    => api::do_step::<M>(
                        instance, currentCommunicationPoint, communicationStepSize,
                        noSetFMUStatePriorToCurrentPoint, eventHandlingNeeded, terminateSimulation,
                        earlyReturn, lastSuccessfulTime
                    );
            }
        };
    };
}
