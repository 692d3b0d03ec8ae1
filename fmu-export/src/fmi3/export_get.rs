//! [`export_fmi3_get!`]: the Get functions of every FMI 3.0 type, for
//! [`export_fmi3!`](crate::export_fmi3), which calls it where its model type `M` and the
//! header's types are in scope.

/// The Get functions of `export_fmi3!`, each a thin call into [`crate::fmi3::api`] and checked
/// against the header's function type. Used by `export_fmi3!` only.
#[doc(hidden)]
#[macro_export]
macro_rules! export_fmi3_get {
    () => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetFloat32(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3Float32,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetFloat32", valueReferences, nValueReferences)
            }
        }
        const _: fmi3GetFloat32TYPE = Some(fmi3GetFloat32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetFloat64(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3Float64,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::get::<M, f64>(
                    instance,
                    "fmi3GetFloat64",
                    valueReferences,
                    nValueReferences,
                    values,
                    nValues,
                )
            }
        }
        const _: fmi3GetFloat64TYPE = Some(fmi3GetFloat64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetInt8(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3Int8,
            nValues: usize,
        ) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetInt8", valueReferences, nValueReferences) }
        }
        const _: fmi3GetInt8TYPE = Some(fmi3GetInt8);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetUInt8(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3UInt8,
            nValues: usize,
        ) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetUInt8", valueReferences, nValueReferences) }
        }
        const _: fmi3GetUInt8TYPE = Some(fmi3GetUInt8);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetInt16(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3Int16,
            nValues: usize,
        ) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetInt16", valueReferences, nValueReferences) }
        }
        const _: fmi3GetInt16TYPE = Some(fmi3GetInt16);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetUInt16(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3UInt16,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetUInt16", valueReferences, nValueReferences)
            }
        }
        const _: fmi3GetUInt16TYPE = Some(fmi3GetUInt16);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetInt32(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3Int32,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::get::<M, i32>(
                    instance,
                    "fmi3GetInt32",
                    valueReferences,
                    nValueReferences,
                    values,
                    nValues,
                )
            }
        }
        const _: fmi3GetInt32TYPE = Some(fmi3GetInt32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetUInt32(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3UInt32,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetUInt32", valueReferences, nValueReferences)
            }
        }
        const _: fmi3GetUInt32TYPE = Some(fmi3GetUInt32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetInt64(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3Int64,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::get::<M, i64>(
                    instance,
                    "fmi3GetInt64",
                    valueReferences,
                    nValueReferences,
                    values,
                    nValues,
                )
            }
        }
        const _: fmi3GetInt64TYPE = Some(fmi3GetInt64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetUInt64(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3UInt64,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::get::<M, u64>(
                    instance,
                    "fmi3GetUInt64",
                    valueReferences,
                    nValueReferences,
                    values,
                    nValues,
                )
            }
        }
        const _: fmi3GetUInt64TYPE = Some(fmi3GetUInt64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetBoolean(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3Boolean,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::get::<M, bool>(
                    instance,
                    "fmi3GetBoolean",
                    valueReferences,
                    nValueReferences,
                    values,
                    nValues,
                )
            }
        }
        const _: fmi3GetBooleanTYPE = Some(fmi3GetBoolean);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetString(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3String,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetString", valueReferences, nValueReferences)
            }
        }
        const _: fmi3GetStringTYPE = Some(fmi3GetString);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetBinary(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            valueSizes: *mut usize,
            values: *mut fmi3Binary,
            nValues: usize,
        ) -> fmi3Status {
            unsafe {
                $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetBinary", valueReferences, nValueReferences)
            }
        }
        const _: fmi3GetBinaryTYPE = Some(fmi3GetBinary);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetClock(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut fmi3Clock,
        ) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetClock", valueReferences, nValueReferences) }
        }
        const _: fmi3GetClockTYPE = Some(fmi3GetClock);
    };
}
