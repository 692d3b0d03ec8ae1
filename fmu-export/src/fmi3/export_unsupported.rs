//! [`export_fmi3_unsupported!`]: the FMI 3.0 functions of the modes and interfaces the FMU does
//! not have (Configuration Mode, clocks, Model Exchange, Scheduled Execution), for
//! [`export_fmi3!`](crate::export_fmi3), which calls it where its model type `M` and the
//! header's types are in scope. Each fails with the reason: importers such as fmpy resolve every
//! symbol when they load the library.

/// The unsupported functions of `export_fmi3!`, each checked against the header's function type.
/// Used by `export_fmi3!` only.
#[doc(hidden)]
#[macro_export]
macro_rules! export_fmi3_unsupported {
    () => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3EnterConfigurationMode(instance: fmi3Instance) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3EnterConfigurationMode",
                    "the FMU has no structural parameters",
                )
            }
        }
        const _: fmi3EnterConfigurationModeTYPE = Some(fmi3EnterConfigurationMode);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3ExitConfigurationMode(instance: fmi3Instance) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3ExitConfigurationMode",
                    "the FMU has no structural parameters",
                )
            }
        }
        const _: fmi3ExitConfigurationModeTYPE = Some(fmi3ExitConfigurationMode);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetIntervalDecimal(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            intervals: *mut fmi3Float64,
            qualifiers: *mut fmi3IntervalQualifier,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3GetIntervalDecimal",
                    "the FMU has no clocks",
                )
            }
        }
        const _: fmi3GetIntervalDecimalTYPE = Some(fmi3GetIntervalDecimal);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetIntervalFraction(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            counters: *mut fmi3UInt64,
            resolutions: *mut fmi3UInt64,
            qualifiers: *mut fmi3IntervalQualifier,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3GetIntervalFraction",
                    "the FMU has no clocks",
                )
            }
        }
        const _: fmi3GetIntervalFractionTYPE = Some(fmi3GetIntervalFraction);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetShiftDecimal(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            shifts: *mut fmi3Float64,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3GetShiftDecimal",
                    "the FMU has no clocks",
                )
            }
        }
        const _: fmi3GetShiftDecimalTYPE = Some(fmi3GetShiftDecimal);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetShiftFraction(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            counters: *mut fmi3UInt64,
            resolutions: *mut fmi3UInt64,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3GetShiftFraction",
                    "the FMU has no clocks",
                )
            }
        }
        const _: fmi3GetShiftFractionTYPE = Some(fmi3GetShiftFraction);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetIntervalDecimal(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            intervals: *const fmi3Float64,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3SetIntervalDecimal",
                    "the FMU has no clocks",
                )
            }
        }
        const _: fmi3SetIntervalDecimalTYPE = Some(fmi3SetIntervalDecimal);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetIntervalFraction(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            counters: *const fmi3UInt64,
            resolutions: *const fmi3UInt64,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3SetIntervalFraction",
                    "the FMU has no clocks",
                )
            }
        }
        const _: fmi3SetIntervalFractionTYPE = Some(fmi3SetIntervalFraction);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetShiftDecimal(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            shifts: *const fmi3Float64,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3SetShiftDecimal",
                    "the FMU has no clocks",
                )
            }
        }
        const _: fmi3SetShiftDecimalTYPE = Some(fmi3SetShiftDecimal);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetShiftFraction(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            counters: *const fmi3UInt64,
            resolutions: *const fmi3UInt64,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3SetShiftFraction",
                    "the FMU has no clocks",
                )
            }
        }
        const _: fmi3SetShiftFractionTYPE = Some(fmi3SetShiftFraction);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(instance: fmi3Instance) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3EvaluateDiscreteStates",
                    "providesEvaluateDiscreteStates is false",
                )
            }
        }
        const _: fmi3EvaluateDiscreteStatesTYPE = Some(fmi3EvaluateDiscreteStates);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
            instance: fmi3Instance,
            discreteStatesNeedUpdate: *mut fmi3Boolean,
            terminateSimulation: *mut fmi3Boolean,
            nominalsOfContinuousStatesChanged: *mut fmi3Boolean,
            valuesOfContinuousStatesChanged: *mut fmi3Boolean,
            nextEventTimeDefined: *mut fmi3Boolean,
            nextEventTime: *mut fmi3Float64,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3UpdateDiscreteStates",
                    "hasEventMode is false",
                )
            }
        }
        const _: fmi3UpdateDiscreteStatesTYPE = Some(fmi3UpdateDiscreteStates);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(instance: fmi3Instance) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3EnterContinuousTimeMode",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3EnterContinuousTimeModeTYPE = Some(fmi3EnterContinuousTimeMode);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
            instance: fmi3Instance,
            noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
            enterEventMode: *mut fmi3Boolean,
            terminateSimulation: *mut fmi3Boolean,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3CompletedIntegratorStep",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3CompletedIntegratorStepTYPE = Some(fmi3CompletedIntegratorStep);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetTime(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3SetTime",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3SetTimeTYPE = Some(fmi3SetTime);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetContinuousStates(
            instance: fmi3Instance,
            continuousStates: *const fmi3Float64,
            nContinuousStates: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3SetContinuousStates",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3SetContinuousStatesTYPE = Some(fmi3SetContinuousStates);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
            instance: fmi3Instance,
            derivatives: *mut fmi3Float64,
            nContinuousStates: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3GetContinuousStateDerivatives",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3GetContinuousStateDerivativesTYPE = Some(fmi3GetContinuousStateDerivatives);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetEventIndicators(
            instance: fmi3Instance,
            eventIndicators: *mut fmi3Float64,
            nEventIndicators: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3GetEventIndicators",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3GetEventIndicatorsTYPE = Some(fmi3GetEventIndicators);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetContinuousStates(
            instance: fmi3Instance,
            continuousStates: *mut fmi3Float64,
            nContinuousStates: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3GetContinuousStates",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3GetContinuousStatesTYPE = Some(fmi3GetContinuousStates);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
            instance: fmi3Instance,
            nominals: *mut fmi3Float64,
            nContinuousStates: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3GetNominalsOfContinuousStates",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3GetNominalsOfContinuousStatesTYPE = Some(fmi3GetNominalsOfContinuousStates);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
            instance: fmi3Instance,
            nEventIndicators: *mut usize,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3GetNumberOfEventIndicators",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3GetNumberOfEventIndicatorsTYPE = Some(fmi3GetNumberOfEventIndicators);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
            instance: fmi3Instance,
            nContinuousStates: *mut usize,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3GetNumberOfContinuousStates",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3GetNumberOfContinuousStatesTYPE = Some(fmi3GetNumberOfContinuousStates);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3ActivateModelPartition(
            instance: fmi3Instance,
            clockReference: fmi3ValueReference,
            activationTime: fmi3Float64,
        ) -> fmi3Status {
            unsafe {
                $crate::shared::unsupported::<M, $crate::fmi3::state::Function>(
                    instance,
                    "fmi3ActivateModelPartition",
                    "the FMU implements co-simulation only",
                )
            }
        }
        const _: fmi3ActivateModelPartitionTYPE = Some(fmi3ActivateModelPartition);
    };
}
