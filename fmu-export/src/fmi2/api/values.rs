//! The variable access of the FMI 2.0 API: Real and Integer values by reference, Boolean and
//! String refused (the models have none). The module safety section of `api` applies.

use super::*;

crate::entry::entry_points! {
    /// The body of the C entry point for `get_real`.
    get_real<M: Model>(vr: *const fmi2ValueReference, n: usize, values: *mut f64) in calls::fmi2::GET_REAL =>
        |i| {
            entry::read_values(i, vr, n, values, Instance::read_float64s, read_real)
        };
    /// The body of the C entry point for `get_integer`: Integer, Enumeration (its index), the seed
    /// (at most 2³¹−1) and the flags (1, 0).
    get_integer<M: Model>(
        vr: *const fmi2ValueReference, n: usize, values: *mut i32
    ) in calls::fmi2::GET_INTEGER =>
        |i| {
            entry::read_values(i, vr, n, values, |i, v, o| i.read_int32s(v, o, true), read_integer)
        };
    /// The body of the C entry point for `set_real`.
    set_real<M: Model>(vr: *const fmi2ValueReference, n: usize, values: *const f64) in calls::fmi2::SET_REAL =>
        |i| {
            entry::write_values(i, vr, n, values, Instance::write_float64_inputs, |i, v, x| {
                expect(i, v, &[ValueType::Float64], "Real")?;
                i.set(v, Scalar::Float64(x))
            })
        };
    /// The body of the C entry point for `set_integer`: Integer, Enumeration (by index) and the
    /// seed (not negative).
    set_integer<M: Model>(
        vr: *const fmi2ValueReference, n: usize, values: *const i32
    ) in calls::fmi2::SET_INTEGER =>
        |i| {
            entry::write_values(
                i,
                vr,
                n,
                values,
                |_, _, _| Ok(false),
                |i, v, x| {
                    let (name, t) = i.value_type(v)?;
                    let value = match t {
                        ValueType::Int32 | ValueType::Boolean => Scalar::Int32(x),
                        ValueType::Enumeration => Scalar::Enumeration(x.into()),
                        ValueType::UInt64 => Scalar::UInt64(
                            u64::try_from(x)
                                .map_err(|_| ExportError::Model(format!("parameter `{name}` = {x} must be >= 0")))?,
                        ),
                        ValueType::Float64 => return Err(ExportError::Argument(mismatch(name, v, t, "Integer"))),
                    };
                    i.set(v, value)
                },
            )
        };
}

fn mismatch(name: &str, vr: u32, t: ValueType, asked: &str) -> String {
    let is = crate::fmi2::type_of(t);
    let article = if is.starts_with(['A', 'E', 'I', 'O', 'U']) { "an" } else { "a" };
    format!("`{name}` (value reference {vr}) is {article} {is}, not {asked}")
}

/// Refuses a variable whose type is not one of `types`.
fn expect<M: Model>(i: &Instance<M>, vr: u32, types: &[ValueType], asked: &str) -> Result<(), ExportError> {
    let (name, t) = i.value_type(vr)?;
    if types.contains(&t) {
        Ok(())
    } else {
        Err(ExportError::Argument(mismatch(name, vr, t, asked)))
    }
}

fn read_real<M: Model>(i: &mut Instance<M>, vr: u32) -> Result<f64, ExportError> {
    match i.get(vr)? {
        Scalar::Float64(x) => Ok(x),
        _ => Err(ExportError::Argument(mismatch(i.value_type(vr)?.0, vr, i.value_type(vr)?.1, "a Real"))),
    }
}

fn read_integer<M: Model>(i: &mut Instance<M>, vr: u32) -> Result<i32, ExportError> {
    expect(i, vr, &[ValueType::Int32, ValueType::UInt64, ValueType::Enumeration, ValueType::Boolean], "an Integer")?;
    Ok(match i.get(vr)? {
        Scalar::Int32(x) => x,
        Scalar::UInt64(x) => i32::try_from(x).unwrap_or(i32::MAX),
        Scalar::Enumeration(x) => i32::try_from(x).unwrap_or(i32::MAX),
        Scalar::Boolean(b) => i32::from(b),
        Scalar::Float64(_) => unreachable!("refused by `expect`"),
    })
}

crate::entry::entry_points! {
    /// Boolean and String access: the models have no such variables, so any reference is unknown.
    no_such_type<M: Model>(
        function: &'static str, vr: *const fmi2ValueReference, n: usize
    ) in calls::other(calls::Version::Fmi2, function) =>
        |_| {
            let vrs = slice(vr, n, "vr")?;
            match vrs.first() {
                None => Ok(OK),
                Some(v) => refuse!(Argument, "unknown value reference {v}: this FMU has no variables of that type"),
            }
        };
}
