//! [`export_fmi3_set!`]: the Set functions of every FMI 3.0 type, for
//! [`export_fmi3!`](crate::export_fmi3), which calls it where its model type `M` and the
//! header's types are in scope.

/// The Set functions of `export_fmi3!`, each a thin call into [`crate::fmi3::api`] and checked
/// against the header's function type. Used by `export_fmi3!` only.
#[doc(hidden)]
#[macro_export]
macro_rules! export_fmi3_set {
    () => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetFloat32(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3Float32,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetFloat32", valueReferences, nValueReferences)
            }
        }
        const _: fmi3SetFloat32TYPE = Some(fmi3SetFloat32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetFloat64(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3Float64,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::set::<M, f64>(
                    instance,
                    "fmi3SetFloat64",
                    valueReferences,
                    nValueReferences,
                    values,
                    nValues,
                )
            }
        }
        const _: fmi3SetFloat64TYPE = Some(fmi3SetFloat64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetInt8(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3Int8,
            nValues: usize,
        ) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetInt8", valueReferences, nValueReferences) }
        }
        const _: fmi3SetInt8TYPE = Some(fmi3SetInt8);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetUInt8(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3UInt8,
            nValues: usize,
        ) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetUInt8", valueReferences, nValueReferences) }
        }
        const _: fmi3SetUInt8TYPE = Some(fmi3SetUInt8);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetInt16(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3Int16,
            nValues: usize,
        ) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetInt16", valueReferences, nValueReferences) }
        }
        const _: fmi3SetInt16TYPE = Some(fmi3SetInt16);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetUInt16(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3UInt16,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetUInt16", valueReferences, nValueReferences)
            }
        }
        const _: fmi3SetUInt16TYPE = Some(fmi3SetUInt16);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetInt32(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3Int32,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::set::<M, i32>(
                    instance,
                    "fmi3SetInt32",
                    valueReferences,
                    nValueReferences,
                    values,
                    nValues,
                )
            }
        }
        const _: fmi3SetInt32TYPE = Some(fmi3SetInt32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetUInt32(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3UInt32,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetUInt32", valueReferences, nValueReferences)
            }
        }
        const _: fmi3SetUInt32TYPE = Some(fmi3SetUInt32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetInt64(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3Int64,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::set::<M, i64>(
                    instance,
                    "fmi3SetInt64",
                    valueReferences,
                    nValueReferences,
                    values,
                    nValues,
                )
            }
        }
        const _: fmi3SetInt64TYPE = Some(fmi3SetInt64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetUInt64(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3UInt64,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::set::<M, u64>(
                    instance,
                    "fmi3SetUInt64",
                    valueReferences,
                    nValueReferences,
                    values,
                    nValues,
                )
            }
        }
        const _: fmi3SetUInt64TYPE = Some(fmi3SetUInt64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetBoolean(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3Boolean,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::set::<M, bool>(
                    instance,
                    "fmi3SetBoolean",
                    valueReferences,
                    nValueReferences,
                    values,
                    nValues,
                )
            }
        }
        const _: fmi3SetBooleanTYPE = Some(fmi3SetBoolean);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetString(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3String,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetString", valueReferences, nValueReferences)
            }
        }
        const _: fmi3SetStringTYPE = Some(fmi3SetString);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetBinary(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            valueSizes: *const usize,
            values: *const fmi3Binary,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetBinary", valueReferences, nValueReferences)
            }
        }
        const _: fmi3SetBinaryTYPE = Some(fmi3SetBinary);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetClock(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const fmi3Clock,
        ) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetClock", valueReferences, nValueReferences) }
        }
        const _: fmi3SetClockTYPE = Some(fmi3SetClock);
    };
}
