//! [`export_fmi3_unsupported!`]: the FMI 3.0 functions of the modes and interfaces the FMU does
//! not have (Configuration Mode, clocks, Model Exchange, Scheduled Execution), for
//! [`export_fmi3!`](crate::export_fmi3), which calls it where its model type `M` and the
//! header's types are in scope. Each fails with the reason: importers such as fmpy resolve every
//! symbol when they load the library.

/// The unsupported functions of `export_fmi3!`, each written once below with the header's
/// arguments after the instance, under the reason it gives, and checked against the header's
/// function type. Used by `export_fmi3!` only.
#[doc(hidden)]
#[macro_export]
macro_rules! export_fmi3_unsupported {
    () => {
        $crate::export_fmi3_unsupported!(@refuse "the FMU has no structural parameters":
            fmi3EnterConfigurationMode();
            fmi3ExitConfigurationMode();
        );
        $crate::export_fmi3_unsupported!(@refuse "the FMU has no clocks":
            fmi3GetIntervalDecimal(valueReferences: *const fmi3ValueReference, nValueReferences: usize, intervals: *mut fmi3Float64, qualifiers: *mut fmi3IntervalQualifier);
            fmi3GetIntervalFraction(valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *mut fmi3UInt64, resolutions: *mut fmi3UInt64, qualifiers: *mut fmi3IntervalQualifier);
            fmi3GetShiftDecimal(valueReferences: *const fmi3ValueReference, nValueReferences: usize, shifts: *mut fmi3Float64);
            fmi3GetShiftFraction(valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *mut fmi3UInt64, resolutions: *mut fmi3UInt64);
            fmi3SetIntervalDecimal(valueReferences: *const fmi3ValueReference, nValueReferences: usize, intervals: *const fmi3Float64);
            fmi3SetIntervalFraction(valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *const fmi3UInt64, resolutions: *const fmi3UInt64);
            fmi3SetShiftDecimal(valueReferences: *const fmi3ValueReference, nValueReferences: usize, shifts: *const fmi3Float64);
            fmi3SetShiftFraction(valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *const fmi3UInt64, resolutions: *const fmi3UInt64);
        );
        $crate::export_fmi3_unsupported!(@refuse "providesEvaluateDiscreteStates is false":
            fmi3EvaluateDiscreteStates();
        );
        $crate::export_fmi3_unsupported!(@refuse "hasEventMode is false":
            fmi3UpdateDiscreteStates(discreteStatesNeedUpdate: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean, nominalsOfContinuousStatesChanged: *mut fmi3Boolean, valuesOfContinuousStatesChanged: *mut fmi3Boolean, nextEventTimeDefined: *mut fmi3Boolean, nextEventTime: *mut fmi3Float64);
        );
        $crate::export_fmi3_unsupported!(@refuse "the FMU implements co-simulation only":
            fmi3EnterContinuousTimeMode();
            fmi3CompletedIntegratorStep(noSetFMUStatePriorToCurrentPoint: fmi3Boolean, enterEventMode: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean);
            fmi3SetTime(time: fmi3Float64);
            fmi3SetContinuousStates(continuousStates: *const fmi3Float64, nContinuousStates: usize);
            fmi3GetContinuousStateDerivatives(derivatives: *mut fmi3Float64, nContinuousStates: usize);
            fmi3GetEventIndicators(eventIndicators: *mut fmi3Float64, nEventIndicators: usize);
            fmi3GetContinuousStates(continuousStates: *mut fmi3Float64, nContinuousStates: usize);
            fmi3GetNominalsOfContinuousStates(nominals: *mut fmi3Float64, nContinuousStates: usize);
            fmi3GetNumberOfEventIndicators(nEventIndicators: *mut usize);
            fmi3GetNumberOfContinuousStates(nContinuousStates: *mut usize);
            fmi3ActivateModelPartition(clockReference: fmi3ValueReference, activationTime: fmi3Float64);
        );
    };
    (@refuse $why:literal: $($name:ident($($arg:ident: $t:ty),*);)*) => { $crate::paste::paste! { $(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(instance: fmi3Instance $(, $arg: $t)*) -> fmi3Status {
            $(let _ = $arg;)*
            unsafe { $crate::shared::unsupported::<M, $crate::calls::Fmi3>(instance, stringify!($name), $why) }
        }
        const _: [<$name TYPE>] = Some($name);
    )* } };
}
