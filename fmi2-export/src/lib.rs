//! An FMI 2.0 co-simulation export layer.
//!
//! A model implements [`Model`] and declares each of its variables once, as one line of a
//! static table of [`Variable`]s ([`real_parameter!`], [`real_input!`], [`real_output!`], …):
//! the name is the Rust field's, the value reference is the line's position, the start value is
//! the field's `Default`. From that one declaration this crate derives `modelDescription.xml`
//! ([`description::model_description_xml`]), the get/set dispatch of the C API, and what a
//! host needs to read and write the model's structs by name (the names, and the getters and
//! setters of [`Access`]; [`numbered`] gives the value references). The C entry points are stamped out by [`export_fmi2!`], which also
//! checks at compile time that every exported function has the signature of the standard's
//! header (via `fmi-sys`).
//!
//! The generic part — instance state machine, argument checks, logging through the
//! environment's callback, FMU state save/restore/serialise, `catch_unwind` at every entry —
//! lives in [`instance`] and [`api`]; model crates stay small and FFI-free.

#[cfg(feature = "c-api")]
pub mod api;
mod declare;
pub mod description;
#[cfg(feature = "c-api")]
mod export;
#[cfg(feature = "c-api")]
pub mod instance;
#[cfg(feature = "c-api")]
pub mod state;
#[cfg(all(test, feature = "c-api"))]
mod tests;
pub mod units;

pub use declare::Choice;

#[cfg(feature = "c-api")]
pub use fmi_sys::fmi2 as sys;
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
pub type ParseName = fn(&str) -> Result<i32, String>;

/// How a variable is read and written: the causality and the Rust field behind it.
///
/// Parameters live in `M::Params` (fixed: set before initialisation ends), inputs in
/// `M::Inputs` (continuous, settable at any time), outputs in `M::Outputs` (computed by the
/// model). Start values come from the `Default` of the structs, through the same getters.
pub enum Access<M: Model> {
    RealParameter {
        get: fn(&M::Params) -> f64,
        set: fn(&mut M::Params, f64) -> Result<(), String>,
    },
    /// `named` reads the parameter's value from a name, for a [`Choice`] parameter.
    IntegerParameter {
        get: fn(&M::Params) -> i32,
        set: fn(&mut M::Params, i32) -> Result<(), String>,
        named: Option<ParseName>,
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
}

/// One variable of a model, declared once.
pub struct Variable<M: Model> {
    pub name: &'static str,
    pub description: &'static str,
    /// Unit and declared type; None for dimensionless counts and Integer variables.
    pub quantity: Option<&'static Quantity>,
    pub access: Access<M>,
}

impl<M: Model> Variable<M> {
    pub fn is_real(&self) -> bool {
        matches!(self.access, Access::RealParameter { .. } | Access::RealInput { .. } | Access::RealOutput { .. })
    }

    /// The value reference: the variable's position in [`Model::variables`].
    pub fn value_reference(&'static self) -> u32 {
        let position = M::variables().iter().position(|v| std::ptr::eq(v, self));
        position.expect("a variable of the model's own table") as u32
    }
}

/// The Integer value of the choice parameter `parameter` given by name (`"polynomial"`); the
/// error says whether the name is unknown or the parameter takes no names.
pub fn parse_named<M: Model>(parameter: &str, text: &str) -> Result<i32, String> {
    let named = M::variables().iter().find(|v| v.name == parameter).and_then(|v| match v.access {
        Access::IntegerParameter { named, .. } => named,
        _ => None,
    });
    match named {
        Some(parse) => parse(text),
        None => Err(format!("parameter `{parameter}` = {text:?} is not a number")),
    }
}

/// The model's variables with their value references.
pub fn numbered<M: Model>() -> impl Iterator<Item = (u32, &'static Variable<M>)> {
    M::variables().iter().enumerate().map(|(i, v)| (i as u32, v))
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

    /// A warning from the last step, logged once through the environment's logger.
    fn warning(&mut self) -> Option<String> {
        None
    }

    fn memory(&self) -> Self::Memory;

    /// Rebuilds a model from its parameters and saved memory.
    fn restore(params: &Self::Params, start_time: f64, memory: Self::Memory) -> Result<Self, Self::Error>;
}
