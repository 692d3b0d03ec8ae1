//! [`export_fmi3_values!`]: the Get and Set functions of every FMI 3.0 type, for
//! [`export_fmi3!`](crate::export_fmi3), which calls it where its model type `M` and the
//! header's types are in scope. The pair of a type is written once below, for a list of types:
//! its names and C types come from the type's name.

/// The Get and Set functions of `export_fmi3!`, each a thin call into [`crate::fmi3::api`] and
/// checked against the header's function type. Used by `export_fmi3!` only.
#[doc(hidden)]
#[macro_export]
macro_rules! export_fmi3_values {
    () => {
        // The types the FMU has, each read and written as the Rust type beside it, and the ones
        // it has not (refused with the reason).
        $crate::export_fmi3_values!(@pair Float64 f64, Int32 i32, Int64 i64, UInt64 u64, Boolean bool);
        $crate::export_fmi3_values!(@none Float32, Int8, UInt8, Int16, UInt16, UInt32, String);
        // Binary and Clock take other arguments.
        $crate::export_fn! {
            fmi3GetBinary(
                instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize,
                valueSizes: *mut usize, values: *mut fmi3Binary, nValues: usize
            ) -> fmi3Status
                => $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetBinary", valueReferences, nValueReferences);
            fmi3SetBinary(
                instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize,
                valueSizes: *const usize, values: *const fmi3Binary, nValues: usize
            ) -> fmi3Status
                => $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetBinary", valueReferences, nValueReferences);
            fmi3GetClock(
                instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize,
                values: *mut fmi3Clock
            ) -> fmi3Status
                => $crate::fmi3::api::no_such_type::<M>(instance, "fmi3GetClock", valueReferences, nValueReferences);
            fmi3SetClock(
                instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize,
                values: *const fmi3Clock
            ) -> fmi3Status
                => $crate::fmi3::api::no_such_type::<M>(instance, "fmi3SetClock", valueReferences, nValueReferences);
        }
    };
    (@pair $($t:ident $rust:ty),*) => { $(
        $crate::export_fmi3_values!(@fns $t,
            get: $crate::fmi3::api::get::<M, $rust>,
            set: $crate::fmi3::api::set::<M, $rust>);
    )* };
    (@none $($t:ident),*) => { $(
        $crate::export_fmi3_values!(@fns $t,
            get: $crate::fmi3::api::lacks::<M, _>,
            set: $crate::fmi3::api::lacks::<M, _>);
    )* };
    (@fns $t:ident, get: $get:expr, set: $set:expr) => { $crate::paste::paste! { $crate::export_fn! {
        [<fmi3Get $t>](
            instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize,
            values: *mut [<fmi3 $t>], nValues: usize
        ) -> fmi3Status
            => $get(instance, concat!("fmi3Get", stringify!($t)), valueReferences, nValueReferences, values, nValues);
        [<fmi3Set $t>](
            instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize,
            values: *const [<fmi3 $t>], nValues: usize
        ) -> fmi3Status
            => $set(instance, concat!("fmi3Set", stringify!($t)), valueReferences, nValueReferences, values, nValues);
    } } };
}
