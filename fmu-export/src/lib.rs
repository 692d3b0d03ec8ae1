//! A co-simulation export layer for FMI 2.0 and FMI 3.0 from one declaration.
//!
//! A model implements [`Model`] and declares each of its variables once, as one line of a
//! static table of [`Variable`]s ([`real_parameter!`], [`real_input!`], [`real_output!`], …):
//! the value reference is the number the line opens with, the name is the Rust field's, the
//! start value is the field's `Default`. From that one declaration this crate derives both versions'
//! `modelDescription.xml` ([`fmi2::description`], [`fmi3::description`]), the get/set dispatch
//! of both C APIs, and what a host needs to read and write the model's structs by name (the
//! names, and the getters and setters of [`Access`]; [`numbered`] gives the value references).
//! The C entry points are stamped out by `export_fmi2!` and `export_fmi3!` (feature `c-api`), which also
//! check at compile time that every exported function has the signature of the standard's
//! header (via `fmi-sys`). One shared library can carry both: their symbols do not collide.
//!
//! The generic part — instance state machine, argument checks, logging through the
//! environment's callback, `catch_unwind` at every entry — lives in `instance` and `entry`, and
//! the entry points whose rules both versions share (FMU state save/restore/serialise among
//! them) in `shared`. The state machine of both versions is one table of calls × states
//! (`calls`). What differs per version is its C signatures (`api`) and its XML.

#[cfg(feature = "c-api")]
pub mod calls;
mod declare;
pub mod describe;
pub mod documentation;
#[cfg(feature = "c-api")]
mod entry;
mod error;
pub mod fmi2;
pub mod fmi3;
#[cfg(feature = "c-api")]
pub mod instance;
#[cfg(feature = "c-api")]
pub mod shared;
#[cfg(all(test, feature = "c-api"))]
mod tests;
pub mod units;

use crate::error::refuse;
pub use declare::Choice;
pub use error::ExportError;
#[cfg(feature = "c-api")]
#[doc(hidden)]
pub use paste;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// A unit as FMI 2.0 defines it: a name and the exponents of the SI base units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
    /// An alternative unit for display: `display = factor · value`.
    pub display: Option<(&'static str, f64)>,
}

/// A declared type (FMI 2.0 `SimpleType`): what the value is, in which unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantity {
    /// The `SimpleType` name variables refer to by `declaredType`.
    pub type_name: &'static str,
    pub quantity: &'static str,
    pub unit: Unit,
    /// Show values in the unit's display unit (e.g. degrees for an angle).
    pub display: bool,
}

/// Reads a choice parameter's Integer value from one of its names.
pub type ParseName = fn(&str) -> Result<i32, ExportError>;

/// How a variable is read and written: the causality and the Rust field behind it.
///
/// Parameters live in `M::Params` (fixed: set before initialisation ends), inputs in
/// `M::Inputs` (continuous, settable at any time), outputs in `M::Outputs` (computed by the
/// model). Start values come from the `Default` of the structs, through the same getters.
pub enum Access<M: Model> {
    RealParameter {
        get: fn(&M::Params) -> f64,
        set: fn(&mut M::Params, f64) -> Result<(), ExportError>,
    },
    /// A count: FMI 2.0 Integer, FMI 3.0 Int32.
    IntegerParameter {
        get: fn(&M::Params) -> i32,
        set: fn(&mut M::Params, i32) -> Result<(), ExportError>,
    },
    /// A 64-bit unsigned parameter (a seed): FMI 3.0 UInt64. FMI 2.0 has no such type, so
    /// there it is an Integer that takes 0 to 2³¹−1 and reads larger values as 2³¹−1.
    UInt64Parameter {
        get: fn(&M::Params) -> u64,
        set: fn(&mut M::Params, u64) -> Result<(), ExportError>,
    },
    /// A [`Choice`]: an Enumeration in both versions, its value the variant's index (set with
    /// fmi2SetInteger, fmi3SetInt64).
    EnumerationParameter {
        get: fn(&M::Params) -> i64,
        set: fn(&mut M::Params, i64) -> Result<(), ExportError>,
        enumeration: Enumeration,
    },
    RealInput {
        get: fn(&M::Inputs) -> f64,
        set: fn(&mut M::Inputs, f64),
    },
    /// `discrete`: changes only at communication points where the model samples. `set` is
    /// for hosts that rebuild the outputs from values read through an FMU.
    RealOutput {
        get: fn(&M::Outputs) -> f64,
        set: fn(&mut M::Outputs, f64),
        discrete: bool,
    },
    IntegerOutput {
        get: fn(&M::Outputs) -> i32,
        set: fn(&mut M::Outputs, i32),
    },
    /// A flag: FMI 3.0 Boolean; in FMI 2.0 an Integer, 1 or 0, as the FMUs have always had it.
    BooleanOutput {
        get: fn(&M::Outputs) -> bool,
        set: fn(&mut M::Outputs, bool),
    },
}

/// The enumeration type of a [`Choice`] parameter, as both versions' `TypeDefinitions` write
/// it: its name, what it is, and its items in index order.
#[derive(Clone, Copy)]
pub struct Enumeration {
    pub type_name: &'static str,
    pub description: &'static str,
    /// The item of an index: (name, description); None past the last.
    pub item: fn(usize) -> Option<(&'static str, &'static str)>,
    /// The index of a name, with a message listing every name.
    pub parse: ParseName,
}

impl Enumeration {
    /// (value, name, description) of every item.
    pub fn items(&self) -> impl Iterator<Item = (i64, &'static str, &'static str)> + '_ {
        (0..).map_while(|i| (self.item)(i).map(|(n, d)| (i as i64, n, d)))
    }
}

/// What a variable's values are, independent of the FMI version: each version maps these onto
/// its own types ([`fmi2::type_of`], [`fmi3::type_of`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueType {
    Float64,
    Int32,
    UInt64,
    Enumeration,
    Boolean,
}

/// One variable of a model, declared once.
pub struct Variable<M: Model> {
    /// Written in the declaration, never derived from the line's position (see [`check_table`]).
    pub value_reference: u32,
    pub name: &'static str,
    pub description: &'static str,
    /// Unit and declared type; None for dimensionless counts and Integer variables.
    pub quantity: Option<&'static Quantity>,
    pub access: Access<M>,
}

impl<M: Model> Variable<M> {
    pub fn is_real(&self) -> bool {
        self.value_type() == ValueType::Float64
    }

    pub fn value_type(&self) -> ValueType {
        match self.access {
            Access::RealParameter { .. } | Access::RealInput { .. } | Access::RealOutput { .. } => ValueType::Float64,
            Access::IntegerParameter { .. } | Access::IntegerOutput { .. } => ValueType::Int32,
            Access::UInt64Parameter { .. } => ValueType::UInt64,
            Access::EnumerationParameter { .. } => ValueType::Enumeration,
            Access::BooleanOutput { .. } => ValueType::Boolean,
        }
    }

    /// The causality, as both versions spell it.
    pub fn causality(&self) -> &'static str {
        match self.access {
            Access::RealParameter { .. }
            | Access::IntegerParameter { .. }
            | Access::UInt64Parameter { .. }
            | Access::EnumerationParameter { .. } => "parameter",
            Access::RealInput { .. } => "input",
            Access::RealOutput { .. } | Access::IntegerOutput { .. } | Access::BooleanOutput { .. } => "output",
        }
    }

    /// The start value as the model description writes it (parameters and inputs), from the
    /// `Default` of the struct that holds the field; None for outputs (calculated).
    pub fn start_text(&self) -> Option<String> {
        let (params, inputs) = (M::Params::default(), M::Inputs::default());
        match &self.access {
            Access::RealParameter { get, .. } => Some(format_real(get(&params))),
            Access::IntegerParameter { get, .. } => Some(get(&params).to_string()),
            Access::UInt64Parameter { get, .. } => Some(get(&params).to_string()),
            Access::EnumerationParameter { get, .. } => Some(get(&params).to_string()),
            Access::RealInput { get, .. } => Some(format_real(get(&inputs))),
            _ => None,
        }
    }
}

/// The shortest text that reads back to the same `f64` (Rust's `Display` of a float).
fn format_real(x: f64) -> String {
    x.to_string()
}

/// The value of the enumeration parameter `parameter` given by name (`"polynomial"`); the
/// error says whether the name is unknown or the parameter takes no names.
pub fn parse_named<M: Model>(parameter: &str, text: &str) -> Result<i32, ExportError> {
    let enumeration = M::variables().iter().find(|v| v.name == parameter).and_then(|v| match v.access {
        Access::EnumerationParameter { enumeration, .. } => Some(enumeration),
        _ => None,
    });
    match enumeration {
        Some(e) => (e.parse)(text),
        None => refuse!(Argument, "parameter `{parameter}` = {text:?} is not a number"),
    }
}

/// `named!(p.{a, b})` is `[("a", p.a), ("b", p.b)]`: the fields a check names, each written
/// once, so a message cannot name one field and check another.
#[macro_export]
macro_rules! named {
    ($owner:ident . { $($field:ident),+ $(,)? }) => {
        [$((stringify!($field), $owner.$field)),+]
    };
}

/// The first named value of `values` that `ok` refuses: the one rule of a model's parameter
/// checks ("every one of these must be finite and > 0"), whose error then names it.
pub fn first_failing<'a, T: Copy>(values: &[(&'a str, T)], ok: impl Fn(T) -> bool) -> Option<(&'a str, T)> {
    values.iter().copied().find(|&(_, v)| !ok(v))
}

/// The model's variables with their value references, in the table's order.
pub fn numbered<M: Model>() -> impl Iterator<Item = (u32, &'static Variable<M>)> {
    M::variables().iter().map(|v| (v.value_reference, v))
}

/// Whether two sets of a model's inputs are equal bit for bit, input by input as the table
/// lists them: a model that reuses work done for some inputs must not take -0.0 for 0.0.
pub fn same_inputs<M: Model>(a: &M::Inputs, b: &M::Inputs) -> bool {
    M::variables().iter().all(|v| match v.access {
        Access::RealInput { get, .. } => get(a).to_bits() == get(b).to_bits(),
        _ => true,
    })
}

/// The largest value reference a model's own variable may have. Below FMI 3.0's `time`
/// ([`fmi3::description::TIME_VALUE_REFERENCE`]), and small enough for an instance to find a
/// variable by a table indexed by value reference ([`reference_index`]).
pub const MAX_VALUE_REFERENCE: u32 = 65_534;

/// Whether a model's table can be exported: every value reference at most
/// [`MAX_VALUE_REFERENCE`] and none used twice (a model crate's tests call it with
/// `M::variables()`, and so does the describer program that packages the FMUs).
pub fn check_table<M: Model>(variables: &[Variable<M>]) -> Result<(), String> {
    let mut seen = std::collections::BTreeMap::new();
    for v in variables {
        let vr = v.value_reference;
        if vr > MAX_VALUE_REFERENCE {
            return Err(format!("`{}` has value reference {vr}, above {MAX_VALUE_REFERENCE}", v.name));
        }
        if let Some(first) = seen.insert(vr, v.name) {
            return Err(format!("`{first}` and `{}` both have value reference {vr}", v.name));
        }
    }
    Ok(())
}

/// `index[vr]` is the position in `variables` of the variable with value reference `vr`
/// (`u16::MAX`: none), made once an instance so that each value of a get or set call is found
/// in one step.
pub fn reference_index<M: Model>(variables: &[Variable<M>]) -> Box<[u16]> {
    let len = variables.iter().map(|v| v.value_reference.min(MAX_VALUE_REFERENCE) as usize + 1).max().unwrap_or(0);
    let mut index = vec![u16::MAX; len];
    // Reversed, so the first of two lines with one number wins (check_table refuses that).
    for (position, v) in variables.iter().enumerate().rev() {
        if let Some(slot) = index.get_mut(v.value_reference as usize) {
            *slot = position as u16;
        }
    }
    index.into_boxed_slice()
}

/// What the model description says about the FMU as a whole.
#[derive(Debug, Clone, Copy)]
pub struct ModelInfo {
    pub model_name: &'static str,
    pub model_identifier: &'static str,
    pub description: &'static str,
    pub author: &'static str,
    pub version: &'static str,
    pub can_handle_variable_communication_step_size: bool,
    /// Whether outputs at a communication point depend on the inputs set there (direct
    /// feedthrough); false means they depend on none.
    pub outputs_depend_on_inputs: bool,
    pub default_start: f64,
    pub default_stop: f64,
    pub default_step: f64,
    /// The model's own section of `documentation/index.html` (trusted HTML).
    pub documentation_html: &'static str,
}

/// A model behind an FMU. Pure: no FFI, no I/O.
pub trait Model: Sized + Clone + 'static {
    type Params: Default + Clone + Serialize + DeserializeOwned;
    type Inputs: Default + Copy + Serialize + DeserializeOwned;
    type Outputs: Copy;
    /// What persists between steps, for serialised FMU states.
    type Memory: Serialize + DeserializeOwned;
    /// Why building, evaluating, stepping or restoring failed; its text is what the FMU logs.
    type Error: std::fmt::Display;

    const INFO: ModelInfo;

    /// The one declaration of every variable.
    fn variables() -> &'static [Variable<Self>];

    /// A model at `start_time` from its parameters; the error names the invalid parameter.
    fn build(params: &Self::Params, start_time: f64) -> Result<Self, Self::Error>;

    /// The outputs at communication point `time` for `inputs` (evaluated, not committed).
    ///
    /// `inputs_set` is true once the master has set an input at this communication point in
    /// step mode; it is false right after initialisation and after every doStep. A sampled
    /// model with feedthrough uses it to hold its last committed outputs until the inputs of
    /// the new sample are there, so a master that reads before it writes (Jacobi) never sees
    /// outputs computed from an earlier sample's inputs.
    fn outputs(&mut self, inputs: &Self::Inputs, time: f64, inputs_set: bool) -> Result<Self::Outputs, Self::Error>;

    /// Advances from `time` by `h` with `inputs`. Must leave the model unchanged on error.
    fn do_step(&mut self, inputs: &Self::Inputs, time: f64, h: f64) -> Result<(), Self::Error>;

    /// A warning from the last step. It goes to the environment's logger only while debug
    /// logging is on with the warning category enabled: a warning is no failure, so with
    /// logging off the FMU must not call the logger for it. Say the same in an output.
    fn warning(&mut self) -> Option<String> {
        None
    }

    fn memory(&self) -> Self::Memory;

    /// Rebuilds a model from its parameters and saved memory.
    fn restore(params: &Self::Params, start_time: f64, memory: Self::Memory) -> Result<Self, Self::Error>;
}

/// The FMI 2.0 GUID and FMI 3.0 instantiationToken: a hash of everything the binary and the
/// XML must agree on (identifier, version and each variable's name, reference and type), so a
/// stale XML is caught at instantiation. Both versions of an FMU carry the same token.
pub fn token<M: Model>() -> String {
    let mut text = format!("{}|{}|{}", M::INFO.model_identifier, M::INFO.model_name, M::INFO.version);
    for (vr, v) in numbered::<M>() {
        text.push_str(&format!("|{}:{}:{}:{:?}", v.name, vr, v.causality(), v.value_type()));
    }
    // Two FNV-1a passes with different offsets give 128 bits.
    let fnv = |offset: u64| text.bytes().fold(offset, |h, b| (h ^ b as u64).wrapping_mul(0x100000001b3));
    let (a, b) = (fnv(0xcbf29ce484222325), fnv(0x84222325cbf29ce4));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// Log categories declared in both versions' model descriptions, in the order of
/// `instance::LogCategory`.
pub const LOG_CATEGORIES: [(&str, &str); 3] = [
    ("logStatusError", "Errors: misuse of the API, invalid parameters or inputs, failed steps"),
    ("logStatusWarning", "Warnings"),
    ("logAll", "Every call on an instance (its function name), for debugging"),
];

/// Text for an XML attribute or element.
pub(crate) fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
