//! [`export_fmi3_values!`]: the Get and Set functions of every FMI 3.0 type, for
//! [`export_fmi3!`](crate::export_fmi3), which calls it where its model type `M` and the
//! header's types are in scope.

/// The Get and Set functions of `export_fmi3!`, each a thin call into [`crate::fmi3::api`] and
/// checked against the header's function type. Used by `export_fmi3!` only.
// One line a signature, as in `export_fmi3!`, so each reads against the header.
#[rustfmt::skip]
#[doc(hidden)]
#[macro_export]
macro_rules! export_fmi3_values {
    () => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetFloat32(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Float32, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetFloat32", valueReferences, nValueReferences) }
        }
        const _: fmi3GetFloat32TYPE = Some(fmi3GetFloat32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetFloat64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Float64, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::get::<M, f64>(instance, "fmi3GetFloat64", valueReferences, nValueReferences, values, nValues) }
        }
        const _: fmi3GetFloat64TYPE = Some(fmi3GetFloat64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetInt8(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Int8, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetInt8", valueReferences, nValueReferences) }
        }
        const _: fmi3GetInt8TYPE = Some(fmi3GetInt8);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetUInt8(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3UInt8, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetUInt8", valueReferences, nValueReferences) }
        }
        const _: fmi3GetUInt8TYPE = Some(fmi3GetUInt8);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetInt16(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Int16, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetInt16", valueReferences, nValueReferences) }
        }
        const _: fmi3GetInt16TYPE = Some(fmi3GetInt16);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetUInt16(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3UInt16, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetUInt16", valueReferences, nValueReferences) }
        }
        const _: fmi3GetUInt16TYPE = Some(fmi3GetUInt16);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetInt32(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Int32, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::get::<M, i32>(instance, "fmi3GetInt32", valueReferences, nValueReferences, values, nValues) }
        }
        const _: fmi3GetInt32TYPE = Some(fmi3GetInt32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetUInt32(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3UInt32, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetUInt32", valueReferences, nValueReferences) }
        }
        const _: fmi3GetUInt32TYPE = Some(fmi3GetUInt32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetInt64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Int64, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::get::<M, i64>(instance, "fmi3GetInt64", valueReferences, nValueReferences, values, nValues) }
        }
        const _: fmi3GetInt64TYPE = Some(fmi3GetInt64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetUInt64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3UInt64, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::get::<M, u64>(instance, "fmi3GetUInt64", valueReferences, nValueReferences, values, nValues) }
        }
        const _: fmi3GetUInt64TYPE = Some(fmi3GetUInt64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetBoolean(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Boolean, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::get::<M, bool>(instance, "fmi3GetBoolean", valueReferences, nValueReferences, values, nValues) }
        }
        const _: fmi3GetBooleanTYPE = Some(fmi3GetBoolean);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetString(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3String, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetString", valueReferences, nValueReferences) }
        }
        const _: fmi3GetStringTYPE = Some(fmi3GetString);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetBinary(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, valueSizes: *mut usize, values: *mut fmi3Binary, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetBinary", valueReferences, nValueReferences) }
        }
        const _: fmi3GetBinaryTYPE = Some(fmi3GetBinary);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3GetClock(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Clock) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetClock", valueReferences, nValueReferences) }
        }
        const _: fmi3GetClockTYPE = Some(fmi3GetClock);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetFloat32(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Float32, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetFloat32", valueReferences, nValueReferences) }
        }
        const _: fmi3SetFloat32TYPE = Some(fmi3SetFloat32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetFloat64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Float64, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::set::<M, f64>(instance, "fmi3SetFloat64", valueReferences, nValueReferences, values, nValues) }
        }
        const _: fmi3SetFloat64TYPE = Some(fmi3SetFloat64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetInt8(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Int8, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetInt8", valueReferences, nValueReferences) }
        }
        const _: fmi3SetInt8TYPE = Some(fmi3SetInt8);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetUInt8(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3UInt8, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetUInt8", valueReferences, nValueReferences) }
        }
        const _: fmi3SetUInt8TYPE = Some(fmi3SetUInt8);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetInt16(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Int16, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetInt16", valueReferences, nValueReferences) }
        }
        const _: fmi3SetInt16TYPE = Some(fmi3SetInt16);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetUInt16(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3UInt16, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetUInt16", valueReferences, nValueReferences) }
        }
        const _: fmi3SetUInt16TYPE = Some(fmi3SetUInt16);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetInt32(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Int32, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::set::<M, i32>(instance, "fmi3SetInt32", valueReferences, nValueReferences, values, nValues) }
        }
        const _: fmi3SetInt32TYPE = Some(fmi3SetInt32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetUInt32(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3UInt32, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetUInt32", valueReferences, nValueReferences) }
        }
        const _: fmi3SetUInt32TYPE = Some(fmi3SetUInt32);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetInt64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Int64, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::set::<M, i64>(instance, "fmi3SetInt64", valueReferences, nValueReferences, values, nValues) }
        }
        const _: fmi3SetInt64TYPE = Some(fmi3SetInt64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetUInt64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3UInt64, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::set::<M, u64>(instance, "fmi3SetUInt64", valueReferences, nValueReferences, values, nValues) }
        }
        const _: fmi3SetUInt64TYPE = Some(fmi3SetUInt64);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetBoolean(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Boolean, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::set::<M, bool>(instance, "fmi3SetBoolean", valueReferences, nValueReferences, values, nValues) }
        }
        const _: fmi3SetBooleanTYPE = Some(fmi3SetBoolean);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetString(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3String, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetString", valueReferences, nValueReferences) }
        }
        const _: fmi3SetStringTYPE = Some(fmi3SetString);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetBinary(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, valueSizes: *const usize, values: *const fmi3Binary, nValues: usize) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetBinary", valueReferences, nValueReferences) }
        }
        const _: fmi3SetBinaryTYPE = Some(fmi3SetBinary);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi3SetClock(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Clock) -> fmi3Status {
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetClock", valueReferences, nValueReferences) }
        }
        const _: fmi3SetClockTYPE = Some(fmi3SetClock);
    };
}
