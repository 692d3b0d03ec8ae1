//! The variable access of the FMI 3.0 API: one generic get and set for every type the models
//! declare, through [`Fmi3Value`]; the other types refused. The module safety section of `api`
//! applies.

use super::*;

/// A value of FMI 3.0 type `T`, as the variable's own value.
pub trait Fmi3Value: Copy {
    const TYPE: ValueType;
    fn to_scalar(self) -> Scalar;
    fn from_scalar(s: Scalar) -> Option<Self>;
    /// The instance's fast path for a get of this type, if it has one (see
    /// [`Instance::read_float64s`]).
    fn read_fast<M: Model>(_: &mut Instance<M>, _: &[u32], _: &mut [Self]) -> Result<bool, ExportError> {
        Ok(false)
    }
    /// The instance's fast path for a set of this type, if it has one.
    fn write_fast<M: Model>(_: &mut Instance<M>, _: &[u32], _: &[Self]) -> Result<bool, ExportError> {
        Ok(false)
    }
}

macro_rules! fmi3_value {
    ($t:ty, $variant:ident, $vt:ident $(, { $($fast:item)* })?) => {
        impl Fmi3Value for $t {
            const TYPE: ValueType = ValueType::$vt;
            $($($fast)*)?
            fn to_scalar(self) -> Scalar {
                Scalar::$variant(self)
            }
            fn from_scalar(s: Scalar) -> Option<Self> {
                match s {
                    Scalar::$variant(x) => Some(x),
                    _ => None,
                }
            }
        }
    };
}
fmi3_value!(f64, Float64, Float64, {
    fn read_fast<M: Model>(i: &mut Instance<M>, vrs: &[u32], out: &mut [f64]) -> Result<bool, ExportError> {
        i.read_float64s(vrs, out)
    }
    fn write_fast<M: Model>(i: &mut Instance<M>, vrs: &[u32], values: &[f64]) -> Result<bool, ExportError> {
        i.write_float64_inputs(vrs, values)
    }
});
fmi3_value!(i32, Int32, Int32, {
    fn read_fast<M: Model>(i: &mut Instance<M>, vrs: &[u32], out: &mut [i32]) -> Result<bool, ExportError> {
        i.read_int32s(vrs, out, false)
    }
});
fmi3_value!(u64, UInt64, UInt64);
// An Enumeration's value is read and set as an Int64 (FMI 3.0 §2.2.6.2).
fmi3_value!(i64, Enumeration, Enumeration);
fmi3_value!(bool, Boolean, Boolean);

/// Refuses a variable of another type than `T`.
fn expect<M: Model, T: Fmi3Value>(i: &Instance<M>, vr: u32, function: &str) -> Result<(), ExportError> {
    let (name, t) = i.value_type(vr)?;
    if t == T::TYPE {
        Ok(())
    } else {
        refuse!(
            Argument,
            "`{name}` (value reference {vr}) is {} variable, not for {function}",
            article(crate::fmi3::type_of(t))
        )
    }
}

fn article(type_name: &str) -> String {
    let a = if type_name.starts_with(['A', 'E', 'I', 'O', 'U']) { "an" } else { "a" };
    format!("{a} {type_name}")
}

/// Every variable here is a scalar, so a call passes one value per value reference.
fn scalars(n_vr: usize, n_values: usize) -> Result<(), ExportError> {
    if n_vr == n_values {
        Ok(())
    } else {
        refuse!(
            Argument,
            "nValues = {n_values} with {n_vr} value references, but every variable of this FMU is a scalar"
        )
    }
}

crate::entry::entry_points! {
    /// The body of fmi3GetFloat64, fmi3GetInt32, fmi3GetInt64 (Enumerations), fmi3GetUInt64 and
    /// fmi3GetBoolean.
    get<M: Model, T: Fmi3Value>(
        function: &'static str, vr: *const fmi3ValueReference, n_vr: usize, values: *mut T, n_values: usize
    ) in calls::fmi3::get(function) =>
        |i| {
            scalars(n_vr, n_values)?;
            entry::read_values(i, vr, n_vr, values, T::read_fast, |i, v| {
                if v == TIME_VALUE_REFERENCE {
                    return T::from_scalar(Scalar::Float64(i.core.time))
                        .ok_or_else(|| ExportError::Argument(format!("`time` is a Float64, not for {function}")));
                }
                expect::<M, T>(i, v, function)?;
                Ok(T::from_scalar(i.get(v)?).expect("checked by `expect`"))
            })
        };
    /// The body of fmi3SetFloat64, fmi3SetInt32, fmi3SetInt64 (Enumerations), fmi3SetUInt64 and
    /// fmi3SetBoolean.
    set<M: Model, T: Fmi3Value>(
        function: &'static str, vr: *const fmi3ValueReference, n_vr: usize, values: *const T, n_values: usize
    ) in calls::fmi3::set(function) =>
        |i| {
            scalars(n_vr, n_values)?;
            entry::write_values(i, vr, n_vr, values, T::write_fast, |i, v, x: T| {
                if v == TIME_VALUE_REFERENCE {
                    return refuse!(Argument, "`time` is the independent variable and cannot be set");
                }
                expect::<M, T>(i, v, function)?;
                i.set(v, x.to_scalar())
            })
        };
}

/// Get or Set of a type the FMU has no variables of, with the arguments of `get` and `set`:
/// any reference is unknown.
///
/// # Safety
///
/// See the module's safety section.
pub unsafe fn lacks<M: Model, T>(
    c: fmi3Instance,
    function: &'static str,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    _values: T,
    _n_values: usize,
) -> fmi3Status {
    // SAFETY: as for `no_such_type`.
    unsafe { no_such_type::<M>(c, function, vr, n_vr) }
}

crate::entry::entry_points! {
    /// Access to a type the FMU has no variables of: any reference is unknown.
    no_such_type<M: Model>(
        function: &'static str, vr: *const fmi3ValueReference, n_vr: usize
    ) in calls::other(calls::Version::Fmi3, function) =>
        |_| {
            match slice(vr, n_vr, "valueReferences")?.first() {
                None => Ok(OK),
                Some(v) => refuse!(Argument, "unknown value reference {v}: this FMU has no variables of that type"),
            }
        };
}
