//! [`export_fmi3_values!`]: the Get and Set functions of every FMI 3.0 type, for
//! [`export_fmi3!`](crate::export_fmi3), which calls it where its model type `M` and the
//! header's types are in scope. Each function is written once below, for a list of types: its
//! name, its C type and its check against the header's function type come from the type's
//! name.

/// The Get and Set functions of `export_fmi3!`, each a thin call into [`crate::fmi3::api`] and
/// checked against the header's function type. Used by `export_fmi3!` only.
#[doc(hidden)]
#[macro_export]
macro_rules! export_fmi3_values {
    () => {
        // The types the FMU has, each read and written as the Rust type beside it.
        $crate::export_fmi3_values!(@has Float64 f64, Int32 i32, Int64 i64, UInt64 u64, Boolean bool);
        // The ones it has not: refused with the reason.
        $crate::export_fmi3_values!(@lacks Float32, Int8, UInt8, Int16, UInt16, UInt32, String);
        $crate::paste::paste! {
            // Binary and Clock take other arguments: written out.
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBinary(
                instance: fmi3Instance,
                valueReferences: *const fmi3ValueReference,
                nValueReferences: usize,
                valueSizes: *mut usize,
                values: *mut fmi3Binary,
                nValues: usize,
            ) -> fmi3Status {
                unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetBinary", valueReferences, nValueReferences) }
            }
            const _: fmi3GetBinaryTYPE = Some(fmi3GetBinary);

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBinary(
                instance: fmi3Instance,
                valueReferences: *const fmi3ValueReference,
                nValueReferences: usize,
                valueSizes: *const usize,
                values: *const fmi3Binary,
                nValues: usize,
            ) -> fmi3Status {
                unsafe { $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetBinary", valueReferences, nValueReferences) }
            }
            const _: fmi3SetBinaryTYPE = Some(fmi3SetBinary);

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
        }
    };
    (@has $($t:ident $rust:ty),*) => { $crate::paste::paste! { $(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn [<fmi3Get $t>](
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut [<fmi3 $t>],
            nValues: usize,
        ) -> fmi3Status {
            let name = concat!("fmi3Get", stringify!($t));
            unsafe {
                $crate::fmi3::api::get::<M, $rust>(instance, name, valueReferences, nValueReferences, values, nValues)
            }
        }
        const _: [<fmi3Get $t TYPE>] = Some([<fmi3Get $t>]);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn [<fmi3Set $t>](
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const [<fmi3 $t>],
            nValues: usize,
        ) -> fmi3Status {
            let name = concat!("fmi3Set", stringify!($t));
            unsafe {
                $crate::fmi3::api::set::<M, $rust>(instance, name, valueReferences, nValueReferences, values, nValues)
            }
        }
        const _: [<fmi3Set $t TYPE>] = Some([<fmi3Set $t>]);
    )* } };
    (@lacks $($t:ident),*) => { $crate::paste::paste! { $(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn [<fmi3Get $t>](
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut [<fmi3 $t>],
            nValues: usize,
        ) -> fmi3Status {
            let name = concat!("fmi3Get", stringify!($t));
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, name, valueReferences, nValueReferences) }
        }
        const _: [<fmi3Get $t TYPE>] = Some([<fmi3Get $t>]);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn [<fmi3Set $t>](
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const [<fmi3 $t>],
            nValues: usize,
        ) -> fmi3Status {
            let name = concat!("fmi3Set", stringify!($t));
            unsafe { $crate::fmi3::api::no_such_type::<M>(instance, name, valueReferences, nValueReferences) }
        }
        const _: [<fmi3Set $t TYPE>] = Some([<fmi3Set $t>]);
    )* } };
}
