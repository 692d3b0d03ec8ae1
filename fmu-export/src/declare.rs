//! The declaration macros: one line per variable in a model's table gives its value reference
//! (the number it opens with), its name (the Rust field's name), type, causality, declared type
//! and description; its start value comes from the `Default` of the struct that holds it. The C
//! dispatch, `modelDescription.xml` and the host-side readers all come from that line.
//!
//! A value reference is written, not counted: a line may go anywhere in the table (the model
//! description lists the variables in the table's order) without renumbering the others. A new
//! variable takes a number no other variable has had; [`check_table`](crate::check_table)
//! refuses a number used twice.

use crate::error::ExportError;

/// An Enumeration variable whose values name the variants of a Rust enum (a mode switch).
///
/// `ALL` lists the variants in index order: the FMU's value of a variant is its position
/// there, and its name is the enumeration item's name. Names are what configuration files,
/// command lines and FMI tools' drop-downs use. Parsing either form, and the messages of a bad
/// value, are written once here for every such enum.
pub trait Choice: Copy + PartialEq + Sized + 'static {
    /// What a value is called in messages, e.g. "feedback mode".
    const WHAT: &'static str;
    /// The enumeration type's name in the model description, e.g. "FeedbackMode".
    const TYPE_NAME: &'static str;
    const ALL: &'static [Self];

    fn name(self) -> &'static str;

    /// The item's description in the model description.
    fn describe(self) -> &'static str;

    fn index(self) -> i32 {
        Self::ALL.iter().position(|c| *c == self).expect("every variant is listed in ALL") as i32
    }

    fn from_index(i: i64) -> Option<Self> {
        usize::try_from(i).ok().and_then(|i| Self::ALL.get(i)).copied()
    }

    fn from_name(s: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|c| c.name() == s)
    }

    /// Parses a name, with a message that lists every name.
    fn parse_name(s: &str) -> Result<Self, ExportError> {
        Self::from_name(s)
            .ok_or_else(|| ExportError::Argument(format!("unknown {} `{s}` (expected {})", Self::WHAT, Self::names())))
    }

    /// Parses an index, with a message that lists every index and its name; `what` names the
    /// value in the message (e.g. "parameter `feedback`").
    fn parse_index(what: &str, i: i64) -> Result<Self, ExportError> {
        Self::from_index(i)
            .ok_or_else(|| ExportError::Argument(format!("{what} = {i} is not one of {}", Self::indices())))
    }

    /// "a, b or c".
    fn names() -> String {
        let names: Vec<&str> = Self::ALL.iter().map(|c| c.name()).collect();
        match names.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
            _ => names.concat(),
        }
    }

    /// "0 (a), 1 (b), 2 (c)".
    fn indices() -> String {
        Self::ALL.iter().enumerate().map(|(i, c)| format!("{i} ({})", c.name())).collect::<Vec<_>>().join(", ")
    }
}

/// The one shape every declaration expands to; the macros below differ only in the access.
#[doc(hidden)]
#[macro_export]
macro_rules! __variable {
    ($vr:literal, $field:ident, $quantity:expr, $desc:literal, $access:expr) => {
        $crate::Variable {
            value_reference: $vr,
            name: stringify!($field),
            description: $desc,
            quantity: $quantity,
            access: $access,
        }
    };
}

/// A parameter of `Params` that is stored as it is given (a Real, a 64-bit seed): its
/// `Access` variant, a getter that reads the field and a setter that writes it.
#[doc(hidden)]
#[macro_export]
macro_rules! __stored_parameter {
    ($vr:literal, $field:ident, $quantity:expr, $desc:literal, $variant:ident) => {
        $crate::__variable!(
            $vr,
            $field,
            $quantity,
            $desc,
            $crate::Access::$variant {
                get: |p| p.$field,
                set: |p, v| {
                    p.$field = v;
                    Ok(())
                },
            }
        )
    };
}

/// Declares a Real parameter backed by the field of `Params` of the same name.
#[macro_export]
macro_rules! real_parameter {
    ($vr:literal, $field:ident, $q:expr, $desc:literal) => {
        $crate::__stored_parameter!($vr, $field, Some(&$q), $desc, RealParameter)
    };
}

/// Declares an Integer parameter backed by the unsigned field of `Params` of the same name.
#[macro_export]
macro_rules! count_parameter {
    ($vr:literal, $field:ident : $t:ty, $desc:literal) => {
        $crate::__variable!(
            $vr,
            $field,
            None,
            $desc,
            $crate::Access::IntegerParameter {
                get: |p| i32::try_from(p.$field).unwrap_or(i32::MAX),
                set: |p, v| {
                    p.$field = <$t>::try_from(v).map_err(|_| {
                        $crate::ExportError::Model(format!("parameter `{}` = {v} must be >= 0", stringify!($field)))
                    })?;
                    Ok(())
                },
            }
        )
    };
}

/// Declares a 64-bit unsigned parameter (a seed) backed by the `u64` field of `Params` of the
/// same name.
#[macro_export]
macro_rules! uint64_parameter {
    ($vr:literal, $field:ident, $desc:literal) => {
        $crate::__stored_parameter!($vr, $field, None, $desc, UInt64Parameter)
    };
}

/// A [`Choice`] from its one table, each variant once with its name and its description, and
/// with it `serde::Serialize` by name, `serde::Deserialize` by name or index
/// ([`deserialize_choice!`](crate::deserialize_choice)) and `Display` by name (padded as a `str`
/// is). Every name a user sees (files, flags, help texts, the FMU's enumeration items) comes
/// from this table. The enum itself and its other derives stay where it is declared.
#[macro_export]
macro_rules! choices {
    (
        $t:ident,
        what: $what:literal,
        type_name: $type_name:literal,
        { $($variant:ident => $name:literal, $description:literal;)+ }
    ) => {
        impl $crate::Choice for $t {
            const WHAT: &'static str = $what;
            const TYPE_NAME: &'static str = $type_name;
            const ALL: &'static [Self] = &[$($t::$variant),+];

            fn name(self) -> &'static str {
                match self {
                    $($t::$variant => $name),+
                }
            }

            fn describe(self) -> &'static str {
                match self {
                    $($t::$variant => $description),+
                }
            }
        }

        $crate::deserialize_choice!($t);

        impl ::serde::Serialize for $t {
            fn serialize<S: ::serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(<$t as $crate::Choice>::name(*self))
            }
        }

        impl ::std::fmt::Display for $t {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.pad(<$t as $crate::Choice>::name(*self))
            }
        }
    };
}

/// `serde::Deserialize` for a [`Choice`]: by name (`"polynomial"`) or by index (`2`), the two
/// ways a user may write it (a scenario, a system file, the FMU's Integer alias); an unknown
/// name or index is an error that lists the valid ones. [`choices!`](crate::choices) serialises
/// by name.
#[macro_export]
macro_rules! deserialize_choice {
    ($t:ty) => {
        impl<'de> ::serde::Deserialize<'de> for $t {
            fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                #[derive(::serde::Deserialize)]
                #[serde(untagged)]
                enum Repr {
                    Name(String),
                    Index(i64),
                }
                match Repr::deserialize(d)? {
                    Repr::Name(s) => <$t as $crate::Choice>::parse_name(&s),
                    Repr::Index(i) => <$t as $crate::Choice>::parse_index(<$t as $crate::Choice>::WHAT, i),
                }
                .map_err(::serde::de::Error::custom)
            }
        }
    };
}

/// Declares an Enumeration parameter backed by a field of `Params` whose type is a [`Choice`].
#[macro_export]
macro_rules! choice_parameter {
    ($vr:literal, $field:ident : $t:ty, $desc:literal) => {
        $crate::__variable!(
            $vr,
            $field,
            None,
            $desc,
            $crate::Access::EnumerationParameter {
                get: |p| <$t as $crate::Choice>::index(p.$field).into(),
                set: |p, v| {
                    let what = concat!("parameter `", stringify!($field), "`");
                    p.$field = <$t as $crate::Choice>::parse_index(what, v)?;
                    Ok(())
                },
                enumeration: $crate::Enumeration {
                    type_name: <$t as $crate::Choice>::TYPE_NAME,
                    description: <$t as $crate::Choice>::WHAT,
                    item: |i| {
                        <$t as $crate::Choice>::ALL
                            .get(i)
                            .map(|c| ($crate::Choice::name(*c), $crate::Choice::describe(*c)))
                    },
                    parse: |s| <$t as $crate::Choice>::parse_name(s).map(<$t as $crate::Choice>::index),
                },
            }
        )
    };
}

/// Declares a Real input backed by the field of `Inputs` of the same name.
#[macro_export]
macro_rules! real_input {
    ($vr:literal, $field:ident, $q:expr, $desc:literal) => {
        $crate::__variable!(
            $vr,
            $field,
            Some(&$q),
            $desc,
            $crate::Access::RealInput { get: |i| i.$field, set: |i, v| i.$field = v }
        )
    };
}

/// Declares a Real output backed by the field of `Outputs` of the same name.
#[macro_export]
macro_rules! real_output {
    ($vr:literal, $field:ident, $q:expr, discrete = $d:expr, $desc:literal) => {
        $crate::__variable!(
            $vr,
            $field,
            Some(&$q),
            $desc,
            $crate::Access::RealOutput { get: |o| o.$field, set: |o, v| o.$field = v, discrete: $d }
        )
    };
}

/// Declares an Integer output backed by the count field of `Outputs` of the same name (a
/// host reading a negative value gets 0).
#[macro_export]
macro_rules! count_output {
    ($vr:literal, $field:ident, $desc:literal) => {
        $crate::__variable!(
            $vr,
            $field,
            None,
            $desc,
            $crate::Access::IntegerOutput {
                get: |o| i32::try_from(o.$field).unwrap_or(i32::MAX),
                set: |o, v| o.$field = v.max(0) as _,
            }
        )
    };
}

/// Declares a Boolean output (an Integer, 1 true and 0 false, in FMI 2.0) backed by the `bool`
/// field of `Outputs` of the same name.
#[macro_export]
macro_rules! flag_output {
    ($vr:literal, $field:ident, $desc:literal) => {
        $crate::__variable!(
            $vr,
            $field,
            None,
            $desc,
            $crate::Access::BooleanOutput { get: |o| o.$field, set: |o, v| o.$field = v }
        )
    };
}
