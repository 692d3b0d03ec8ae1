//! One FMU instance of either version: the co-simulation state machine around a [`Model`],
//! the value store its variables read and write, and logging through the environment's
//! callback.
//!
//! Every operation returns `Result<_, ExportError>`; the message is logged once where the call
//! entered (`entry::with_instance`) and turned into an Error status, after which the instance
//! is in the error state until reset or a set FMU state (FMI 2.0 §2.1.5, FMI 3.0 §2.3.1).

use std::ffi::CString;

use serde::{Deserialize, Serialize};

use crate::entry::{Status, OK};
use crate::error::{refuse, ExportError};
use crate::LOG_CATEGORIES;
use crate::{fmi2, fmi3};
use crate::{Access, Model, ValueType, Variable};

pub use crate::stage::Stage;

/// Everything an FMU state captures: restoring it resumes the run bit for bit.
#[derive(Clone)]
pub struct Core<M: Model> {
    pub stage: Stage,
    pub params: M::Params,
    pub inputs: M::Inputs,
    pub model: Option<M>,
    pub time: f64,
    pub start_time: f64,
    /// Parameters changed since the model was built.
    pub params_dirty: bool,
    /// Outputs for the current inputs and time, computed on first read.
    pub outputs: Option<M::Outputs>,
    /// An input was set at the current communication point in step mode (see
    /// [`Model::outputs`]).
    pub inputs_set: bool,
}

/// The serialised form of a [`Core`]: the model is kept as its memory and rebuilt.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct SavedCore<M: Model> {
    format: String,
    stage: Stage,
    params: M::Params,
    inputs: M::Inputs,
    memory: Option<M::Memory>,
    time: f64,
    start_time: f64,
    #[serde(default)]
    inputs_set: bool,
}

impl<M: Model> Core<M> {
    pub fn new() -> Self {
        Self {
            stage: Stage::Instantiated,
            params: M::Params::default(),
            inputs: M::Inputs::default(),
            model: None,
            time: 0.0,
            start_time: 0.0,
            params_dirty: true,
            outputs: None,
            inputs_set: false,
        }
    }

    pub fn serialize(&self) -> Result<Vec<u8>, ExportError> {
        let saved = SavedCore::<M> {
            format: format!("{}/{}", M::INFO.model_identifier, M::INFO.version),
            stage: self.stage,
            params: self.params.clone(),
            inputs: self.inputs,
            // With parameters changed since the model was built (possible before initialisation
            // completes, and in the error state after a failed build) the live instance would
            // rebuild its model from the parameters before using it, so the state keeps none.
            memory: if self.params_dirty { None } else { self.model.as_ref().map(M::memory) },
            time: self.time,
            start_time: self.start_time,
            inputs_set: self.inputs_set,
        };
        serde_json::to_vec(&saved).map_err(|e| ExportError::State(format!("cannot serialise the FMU state: {e}")))
    }

    pub fn deserialize(bytes: &[u8]) -> Result<Self, ExportError> {
        let saved: SavedCore<M> = serde_json::from_slice(bytes)
            .map_err(|e| ExportError::State(format!("not a serialised {} state: {e}", M::INFO.model_identifier)))?;
        let expected = format!("{}/{}", M::INFO.model_identifier, M::INFO.version);
        if saved.format != expected {
            return refuse!(State, "serialised state is for `{}`, this FMU is `{expected}`", saved.format);
        }
        if !(saved.time.is_finite() && saved.start_time.is_finite() && saved.time >= saved.start_time) {
            return refuse!(State, "serialised state has time {} and start time {}", saved.time, saved.start_time);
        }
        for v in M::variables() {
            if let crate::Access::RealInput { get, .. } = &v.access {
                let value = get(&saved.inputs);
                if !value.is_finite() {
                    return refuse!(State, "serialised input `{}` = {value} is not finite", v.name);
                }
            }
        }
        let needs_model = matches!(saved.stage, Stage::Stepping | Stage::Terminated);
        let model = match saved.memory {
            // Restoring validates the parameters like the API does and rebuilds derived data.
            Some(memory) => Some(M::restore(&saved.params, saved.start_time, memory).map_err(ExportError::model)?),
            None if needs_model => {
                return refuse!(State, "serialised state in stage {:?} has no model memory", saved.stage)
            }
            None => None,
        };
        Ok(Self {
            stage: saved.stage,
            params_dirty: model.is_none(),
            params: saved.params,
            inputs: saved.inputs,
            model,
            time: saved.time,
            start_time: saved.start_time,
            outputs: None,
            inputs_set: saved.inputs_set,
        })
    }
}

impl<M: Model> Default for Core<M> {
    fn default() -> Self {
        Self::new()
    }
}

/// The log categories of the model description. A message's category is one of these; its
/// position in [`LOG_CATEGORIES`] is the enum's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogCategory {
    Error = 0,
    Warning = 1,
    Calls = 2,
}

/// The environment's log callback, as each version passes it.
#[derive(Clone, Copy)]
pub enum Logger {
    Fmi2 { callback: fmi2::sys::fmi2CallbackLogger, environment: fmi2::sys::fmi2ComponentEnvironment },
    Fmi3 { callback: fmi3::sys::fmi3LogMessageCallback, environment: fmi3::sys::fmi3InstanceEnvironment },
}

/// A value of a variable, of the variable's own type ([`ValueType`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scalar {
    Float64(f64),
    Int32(i32),
    UInt64(u64),
    Enumeration(i64),
    Boolean(bool),
}

pub struct Instance<M: Model> {
    pub name: CString,
    logger: Logger,
    logging_on: bool,
    /// Which of [`LOG_CATEGORIES`] are enabled for non-error messages.
    categories: [bool; LOG_CATEGORIES.len()],
    pub core: Core<M>,
}

impl<M: Model> Instance<M> {
    pub fn new(name: CString, logger: Logger, logging_on: bool) -> Self {
        Self { name, logger, logging_on, categories: [true; LOG_CATEGORIES.len()], core: Core::new() }
    }

    /// Which version's API made the instance.
    pub fn is_fmi3(&self) -> bool {
        matches!(self.logger, Logger::Fmi3 { .. })
    }

    /// Sends one line to the environment's logger. Errors and warnings are always sent;
    /// other messages only while debug logging is on for their category.
    #[inline]
    pub fn log(&self, status: Status, category: LogCategory, message: &str) {
        // Checked inline: every call traces itself, and logging is off in nearly every run.
        if status != OK || self.logging_on && self.categories[category as usize] {
            self.emit(status, category as usize, message);
        }
    }

    #[cold]
    fn emit(&self, status: Status, category: usize, message: &str) {
        let category = CString::new(LOG_CATEGORIES[category].0).expect("no NUL in category names");
        match self.logger {
            Logger::Fmi2 { callback: Some(logger), environment } => {
                // The FMI 2.0 logger formats `message` like printf. The text goes in
                // pre-formatted with '%' doubled and no variadic arguments: printf-style
                // loggers (the C and Rust masters) print it as is, and loggers that cannot read
                // varargs (fmpy's ctypes callback) still see the whole text.
                let message = CString::new(message.replace('\0', " ").replace('%', "%%")).expect("NUL bytes replaced");
                // SAFETY: the logger is the environment's callback from instantiation; every string
                // is a valid C string for the call.
                unsafe { logger(environment, self.name.as_ptr(), status, category.as_ptr(), message.as_ptr()) };
            }
            Logger::Fmi3 { callback: Some(logger), environment } => {
                // FMI 3.0's callback takes the message as it is (no format string).
                let message = CString::new(message.replace('\0', " ")).expect("NUL bytes replaced");
                // SAFETY: the logger is the environment's callback from instantiation; every string
                // is a valid C string for the call.
                unsafe { logger(environment, status, category.as_ptr(), message.as_ptr()) };
            }
            _ => {}
        }
    }

    pub fn error(&self, message: &str) {
        self.log(crate::entry::ERROR, LogCategory::Error, message);
    }

    #[inline]
    pub fn trace(&self, message: &str) {
        self.log(OK, LogCategory::Calls, message);
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<(), ExportError> {
        let mut enabled = [categories.is_empty(); LOG_CATEGORIES.len()];
        for c in categories {
            let i = LOG_CATEGORIES.iter().position(|(n, _)| n == c).ok_or_else(|| {
                ExportError::Argument(format!(
                    "unknown log category `{c}` (declared: {})",
                    LOG_CATEGORIES.map(|c| c.0).join(", ")
                ))
            })?;
            enabled[i] = true;
        }
        self.logging_on = on;
        self.categories = enabled;
        Ok(())
    }

    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), ExportError> {
        if !start.is_finite() {
            return refuse!(Argument, "startTime = {start} is not finite");
        }
        if let Some(stop) = stop {
            if !(stop.is_finite() && stop >= start) {
                return refuse!(Argument, "stopTime = {stop} must be finite and >= startTime = {start}");
            }
        }
        self.core.start_time = start;
        self.core.time = start;
        Ok(())
    }

    /// Builds (or rebuilds) the model when parameters changed.
    fn ensure_model(&mut self) -> Result<&mut M, ExportError> {
        let core = &mut self.core;
        if core.model.is_none() || core.params_dirty {
            core.model = Some(M::build(&core.params, core.start_time).map_err(ExportError::model)?);
            core.params_dirty = false;
            core.outputs = None;
        }
        Ok(core.model.as_mut().expect("just built"))
    }

    pub fn enter_initialization_mode(&mut self) -> Result<(), ExportError> {
        self.ensure_model()?;
        self.core.stage = Stage::Initialization;
        Ok(())
    }

    pub fn exit_initialization_mode(&mut self) -> Result<(), ExportError> {
        self.ensure_model()?;
        self.core.stage = Stage::Stepping;
        // Inputs set during initialisation are not the first sample's: the first outputs
        // read in step mode hold the start values until the master sets inputs again.
        self.core.inputs_set = false;
        self.core.outputs = None;
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<(), ExportError> {
        self.core.stage = Stage::Terminated;
        Ok(())
    }

    /// Back to the state right after fmi2Instantiate, with default values.
    pub fn reset(&mut self) {
        self.core = Core::new();
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), ExportError> {
        if !(h.is_finite() && h > 0.0) {
            return refuse!(Argument, "communicationStepSize = {h} must be finite and > 0");
        }
        let now = self.core.time;
        if !t.is_finite() || (t - now).abs() > 1e-9 * now.abs().max(1.0) {
            return refuse!(
                Argument,
                "currentCommunicationPoint = {t} does not continue from the last communication point {now}"
            );
        }
        let inputs = self.core.inputs;
        let model =
            self.core.model.as_mut().ok_or(ExportError::NotNow("no model: initialisation did not complete".into()))?;
        model.do_step(&inputs, t, h).map_err(ExportError::model)?;
        if let Some(warning) = model.warning() {
            let function = if self.is_fmi3() { "fmi3DoStep" } else { "fmi2DoStep" };
            self.log(crate::entry::WARNING, LogCategory::Warning, &format!("{function}: {warning}"));
        }
        self.core.time = t + h;
        self.core.outputs = None;
        self.core.inputs_set = false;
        Ok(())
    }

    fn variable(&self, vr: u32) -> Result<&'static Variable<M>, ExportError> {
        // A value reference is the variable's position in the table.
        M::variables().get(vr as usize).ok_or_else(|| ExportError::Model(format!("unknown value reference {vr}")))
    }

    /// The outputs at the current point, evaluated once and kept until an input, a parameter
    /// or the time changes.
    fn current_outputs(&mut self) -> Result<&M::Outputs, ExportError> {
        if self.core.outputs.is_none() {
            let o = self.evaluate_outputs()?;
            self.core.outputs = Some(o);
        }
        Ok(self.core.outputs.as_ref().expect("just set"))
    }

    fn evaluate_outputs(&mut self) -> Result<M::Outputs, ExportError> {
        // Outputs exist once the model is built (a rule of the variable, not the function).
        if self.core.stage == Stage::Instantiated {
            return Err(ExportError::NotNow(
                "reading an output is not allowed in state `instantiated` (enter initialisation mode first)".into(),
            ));
        }
        let inputs = self.core.inputs;
        let (time, inputs_set) = (self.core.time, self.core.inputs_set);
        let model = self.ensure_model()?;
        model.outputs(&inputs, time, inputs_set).map_err(ExportError::model)
    }

    /// The fast path of fmi2GetReal and fmi3GetFloat64: each Float64 parameter, input or
    /// output read straight from the declaration table, the outputs evaluated at most once.
    /// `Ok(false)` at the first reference that is not such a variable (unknown, of another
    /// type, FMI 3.0's `time`): the version's per-value path then answers the whole call, with
    /// its own message.
    pub fn read_float64s(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<bool, ExportError> {
        let table = M::variables();
        let access = |vr: u32| table.get(vr as usize).map(|v| &v.access);
        self.evaluate_if(vrs.iter().any(|&vr| matches!(access(vr), Some(Access::RealOutput { .. }))))?;
        let (core, outputs) = (&self.core, self.core.outputs.as_ref());
        for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
            *o = match (access(vr), outputs) {
                (Some(Access::RealOutput { get, .. }), Some(outputs)) => get(outputs),
                (Some(Access::RealInput { get, .. }), _) => get(&core.inputs),
                (Some(Access::RealParameter { get, .. }), _) => get(&core.params),
                _ => return Ok(false),
            };
        }
        Ok(true)
    }

    /// [`Instance::read_float64s`] for Int32 outputs and parameters, and with `flags` (FMI
    /// 2.0, whose flags are Integers) for Boolean outputs as 1 or 0.
    pub fn read_int32s(&mut self, vrs: &[u32], out: &mut [i32], flags: bool) -> Result<bool, ExportError> {
        let table = M::variables();
        let access = |vr: u32| table.get(vr as usize).map(|v| &v.access);
        let is_output =
            |vr: u32| matches!(access(vr), Some(Access::IntegerOutput { .. } | Access::BooleanOutput { .. }));
        self.evaluate_if(vrs.iter().any(|&vr| is_output(vr)))?;
        let (core, outputs) = (&self.core, self.core.outputs.as_ref());
        for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
            *o = match (access(vr), outputs) {
                (Some(Access::IntegerOutput { get, .. }), Some(outputs)) => get(outputs),
                (Some(Access::BooleanOutput { get, .. }), Some(outputs)) if flags => i32::from(get(outputs)),
                (Some(Access::IntegerParameter { get, .. }), _) => get(&core.params),
                _ => return Ok(false),
            };
        }
        Ok(true)
    }

    /// Evaluates the outputs at the current point if `needed` and not done yet (as
    /// [`Instance::current_outputs`]), for a fast read to take several values from.
    fn evaluate_if(&mut self, needed: bool) -> Result<(), ExportError> {
        if needed {
            self.current_outputs()?;
        }
        Ok(())
    }

    /// The fast path of fmi2SetReal and fmi3SetFloat64 for inputs: `Ok(false)` at the first
    /// reference that is not a Float64 input or value that is not finite, for the version's
    /// per-value path to answer the whole call (setting an input twice changes nothing).
    pub fn write_float64_inputs(&mut self, vrs: &[u32], values: &[f64]) -> Result<bool, ExportError> {
        for (&vr, &x) in vrs.iter().zip(values) {
            match M::variables().get(vr as usize).map(|v| &v.access) {
                Some(Access::RealInput { set, .. }) if x.is_finite() => set(&mut self.core.inputs, x),
                _ => return Ok(false),
            }
        }
        if !vrs.is_empty() {
            self.core.inputs_set |= self.core.stage == Stage::Stepping;
            self.core.outputs = None;
        }
        Ok(true)
    }

    /// The value of the variable `vr`, of its own type.
    pub fn get(&mut self, vr: u32) -> Result<Scalar, ExportError> {
        let v = self.variable(vr)?;
        let p = &self.core.params;
        Ok(match &v.access {
            Access::RealParameter { get, .. } => Scalar::Float64(get(p)),
            Access::IntegerParameter { get, .. } => Scalar::Int32(get(p)),
            Access::UInt64Parameter { get, .. } => Scalar::UInt64(get(p)),
            Access::EnumerationParameter { get, .. } => Scalar::Enumeration(get(p)),
            Access::RealInput { get, .. } => Scalar::Float64(get(&self.core.inputs)),
            Access::RealOutput { get, .. } => Scalar::Float64(get(self.current_outputs()?)),
            Access::IntegerOutput { get, .. } => Scalar::Int32(get(self.current_outputs()?)),
            Access::BooleanOutput { get, .. } => Scalar::Boolean(get(self.current_outputs()?)),
        })
    }

    /// The variable `vr` and its type, for a version's API to convert a value to.
    pub fn value_type(&self, vr: u32) -> Result<(&'static str, ValueType), ExportError> {
        self.variable(vr).map(|v| (v.name, v.value_type()))
    }

    fn parameter_settable(&self, name: &str) -> Result<(), ExportError> {
        match self.core.stage {
            Stage::Instantiated | Stage::Initialization => Ok(()),
            s => {
                let (exit, state) = if self.is_fmi3() {
                    ("fmi3ExitInitializationMode", fmi3::state::stage_name(s))
                } else {
                    ("fmi2ExitInitializationMode", fmi2::state::stage_name(s))
                };
                refuse!(NotNow, "parameter `{name}` is fixed: set it before {exit} (state is `{state}`)")
            }
        }
    }

    /// Sets the variable `vr`; `value` is of the variable's own type (the version's API has
    /// converted it, see [`Instance::value_type`]). Only finite, valid values are committed.
    pub fn set(&mut self, vr: u32, value: Scalar) -> Result<(), ExportError> {
        let v = self.variable(vr)?;
        match (&v.access, value) {
            (Access::RealParameter { set, .. }, Scalar::Float64(x)) => {
                finite(v.name, x)?;
                self.parameter_settable(v.name)?;
                set(&mut self.core.params, x)?;
            }
            (Access::IntegerParameter { set, .. }, Scalar::Int32(x)) => {
                self.parameter_settable(v.name)?;
                set(&mut self.core.params, x)?;
            }
            (Access::UInt64Parameter { set, .. }, Scalar::UInt64(x)) => {
                self.parameter_settable(v.name)?;
                set(&mut self.core.params, x)?;
            }
            (Access::EnumerationParameter { set, .. }, Scalar::Enumeration(x)) => {
                self.parameter_settable(v.name)?;
                set(&mut self.core.params, x)?;
            }
            (Access::RealInput { set, .. }, Scalar::Float64(x)) => {
                finite(v.name, x)?;
                set(&mut self.core.inputs, x);
                self.core.inputs_set |= self.core.stage == Stage::Stepping;
                self.core.outputs = None;
                return Ok(());
            }
            (Access::RealOutput { .. } | Access::IntegerOutput { .. } | Access::BooleanOutput { .. }, _) => {
                return refuse!(Argument, "`{}` is an output and cannot be set", v.name)
            }
            (_, other) => return refuse!(Argument, "`{}` (value reference {vr}) cannot take {other:?}", v.name),
        }
        self.core.params_dirty = true;
        self.core.outputs = None;
        Ok(())
    }
}

#[inline]
fn finite(name: &str, x: f64) -> Result<(), ExportError> {
    if x.is_finite() {
        Ok(())
    } else {
        refuse!(Model, "`{name}` = {x} is not a finite number")
    }
}
