//! One FMU instance of either version: the co-simulation state machine around a [`Model`],
//! the value store its variables read and write, and logging through the environment's
//! callback.
//!
//! Every operation returns `Result<_, ExportError>`; the message is logged once where the call
//! entered (`entry::with_instance`) and turned into an Error status, after which the instance
//! is in the error state until reset or a set FMU state (FMI 2.0 §2.1.5, FMI 3.0 §2.3.1).

use std::ffi::CString;

use serde::{Deserialize, Serialize};

use crate::error::{refuse, ExportError, Status, OK};
use crate::LOG_CATEGORIES;
use crate::{Access, Model, ValueType, Variable};

pub use crate::calls::InstanceState;

/// How far two times may differ and still be the same instant, relative to the larger of 1 s
/// and the time: a master's sum of steps drifts by rounding. It applies to the communication
/// point a step starts from and to the end of a step at the stop time. At t = 120 s it is
/// 1.2e-7 s; a sum of 1 200 steps of 0.1 s drifts by about 1e-12 s.
pub const TIME_TOLERANCE: f64 = 1e-9;

/// Everything an FMU state captures: restoring it resumes the run bit for bit.
#[derive(Clone)]
pub struct Core<M: Model> {
    pub state: InstanceState,
    pub params: M::Params,
    pub inputs: M::Inputs,
    pub model: Option<M>,
    pub time: f64,
    pub start_time: f64,
    /// The stop time the master defined at setup, if it did: no step may end past it.
    pub stop_time: Option<f64>,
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
    #[serde(rename = "stage")]
    state: InstanceState,
    params: M::Params,
    inputs: M::Inputs,
    memory: Option<M::Memory>,
    time: f64,
    start_time: f64,
    #[serde(default)]
    stop_time: Option<f64>,
    #[serde(default)]
    inputs_set: bool,
}

impl<M: Model> Core<M> {
    pub fn new() -> Self {
        Self {
            state: InstanceState::Instantiated,
            params: M::Params::default(),
            inputs: M::Inputs::default(),
            model: None,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            params_dirty: true,
            outputs: None,
            inputs_set: false,
        }
    }

    pub fn serialize(&self) -> Result<Vec<u8>, ExportError> {
        let saved = SavedCore::<M> {
            format: format!("{}/{}", M::INFO.model_identifier, M::INFO.version),
            state: self.state,
            params: self.params.clone(),
            inputs: self.inputs,
            // With parameters changed since the model was built (possible before initialisation
            // completes, and in the error state after a failed build) the live instance would
            // rebuild its model from the parameters before using it, so the state keeps none.
            memory: if self.params_dirty { None } else { self.model.as_ref().map(M::memory) },
            time: self.time,
            start_time: self.start_time,
            stop_time: self.stop_time,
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
        if let Some(stop) = saved.stop_time {
            if !(stop.is_finite() && stop >= saved.start_time) {
                return refuse!(State, "serialised state has stop time {stop} and start time {}", saved.start_time);
            }
        }
        for v in M::variables() {
            if let crate::Access::RealInput { get, .. } = &v.access {
                let value = get(&saved.inputs);
                if !value.is_finite() {
                    return refuse!(State, "serialised input `{}` = {value} is not finite", v.name);
                }
            }
        }
        let needs_model = matches!(saved.state, InstanceState::Stepping | InstanceState::Terminated);
        let model = match saved.memory {
            // Restoring validates the parameters like the API does and rebuilds derived data.
            Some(memory) => Some(M::restore(&saved.params, saved.start_time, memory).map_err(ExportError::model)?),
            None if needs_model => {
                return refuse!(State, "serialised state in state {:?} has no model memory", saved.state)
            }
            None => None,
        };
        Ok(Self {
            state: saved.state,
            params_dirty: model.is_none(),
            params: saved.params,
            inputs: saved.inputs,
            model,
            time: saved.time,
            start_time: saved.start_time,
            stop_time: saved.stop_time,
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
    Fmi2 { callback: fmi_sys::fmi2::fmi2CallbackLogger, environment: fmi_sys::fmi2::fmi2ComponentEnvironment },
    Fmi3 { callback: fmi_sys::fmi3::fmi3LogMessageCallback, environment: fmi_sys::fmi3::fmi3InstanceEnvironment },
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
    /// The model's variables by value reference ([`crate::reference_index`]).
    by_reference: Box<[u16]>,
    pub core: Core<M>,
}

impl<M: Model> Instance<M> {
    pub fn new(name: CString, logger: Logger, logging_on: bool) -> Self {
        let by_reference = crate::reference_index(M::variables());
        Self { name, logger, logging_on, categories: [true; LOG_CATEGORIES.len()], by_reference, core: Core::new() }
    }

    /// Which version's API made the instance.
    pub fn version(&self) -> crate::calls::Version {
        match self.logger {
            Logger::Fmi2 { .. } => crate::calls::Version::Fmi2,
            Logger::Fmi3 { .. } => crate::calls::Version::Fmi3,
        }
    }

    /// Sends one line to the environment's logger, in `category`. With debug logging on, a
    /// line goes out only in a category the master enabled. With it off, only the line of a
    /// call that fails (Error or Fatal) goes out: FMI 2.0 and 3.0 let an FMU report its
    /// failures whatever `loggingOn` says, and nothing else.
    #[inline]
    pub fn log(&self, status: Status, category: LogCategory, message: &str) {
        // Checked inline: logging is off in nearly every run (a call tests `traces` before it
        // names itself for its trace).
        let fails = status >= crate::error::ERROR;
        if self.enabled(category) || (!self.logging_on && fails) {
            self.emit(status, category as usize, message);
        }
    }

    /// Whether debug logging is on with `category` enabled.
    #[inline]
    fn enabled(&self, category: LogCategory) -> bool {
        self.logging_on && self.categories[category as usize]
    }

    #[cold]
    fn emit(&self, status: Status, category: usize, message: &str) {
        let category = CString::new(LOG_CATEGORIES[category].0).expect("no NUL in category names");
        // A message may name a variable as `#<vr>#`, so a literal '#' is written `##` (FMI 2.0
        // §2.1.5, FMI 3.0 §2.3.1). Ours name none: every '#' is one of the user's (a name, a
        // category, a path).
        let message = message.replace('#', "##");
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
        self.log(crate::error::ERROR, LogCategory::Error, message);
    }

    /// Whether calls are traced: debug logging on, with the `logAll` category enabled.
    #[inline]
    pub fn traces(&self) -> bool {
        self.enabled(LogCategory::Calls)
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

    /// The start time, and the stop time if the master defines one: a step may then end at
    /// at most [`TIME_TOLERANCE`] × max(1 s, |stop|) past it.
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
        self.core.stop_time = stop;
        Ok(())
    }

    /// Builds (or rebuilds) the model when parameters changed.
    #[inline]
    fn ensure_model(&mut self) -> Result<&mut M, ExportError> {
        if self.core.model.is_none() || self.core.params_dirty {
            self.build_model()?;
        }
        Ok(self.core.model.as_mut().expect("just built"))
    }

    /// Out of the path of every read and step: a model is built once, or when a parameter
    /// changed.
    #[cold]
    #[inline(never)]
    fn build_model(&mut self) -> Result<(), ExportError> {
        let core = &mut self.core;
        core.model = Some(M::build(&core.params, core.start_time).map_err(ExportError::model)?);
        core.params_dirty = false;
        core.outputs = None;
        Ok(())
    }

    pub fn enter_initialization_mode(&mut self) -> Result<(), ExportError> {
        self.ensure_model()?;
        self.core.state = InstanceState::Initialization;
        Ok(())
    }

    pub fn exit_initialization_mode(&mut self) -> Result<(), ExportError> {
        self.ensure_model()?;
        self.core.state = InstanceState::Stepping;
        // Inputs set during initialisation are not the first sample's: the first outputs
        // read in step mode hold the start values until the master sets inputs again.
        self.core.inputs_set = false;
        self.core.outputs = None;
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<(), ExportError> {
        self.core.state = InstanceState::Terminated;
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
        if !t.is_finite() || (t - now).abs() > TIME_TOLERANCE * now.abs().max(1.0) {
            return refuse!(
                Argument,
                "currentCommunicationPoint = {t} does not continue from the last communication point {now}"
            );
        }
        if let Some(stop) = self.core.stop_time {
            if t + h > stop + TIME_TOLERANCE * stop.abs().max(1.0) {
                return refuse!(
                    Argument,
                    "the step from {t} by {h} ends at {}, past the stop time {stop} defined at setup",
                    t + h
                );
            }
        }
        let inputs = self.core.inputs;
        let model = self
            .core
            .model
            .as_mut()
            .ok_or_else(|| ExportError::NotNow("no model: initialisation did not complete".into()))?;
        model.do_step(&inputs, t, h).map_err(ExportError::model)?;
        if let Some(warning) = model.warning() {
            let function = crate::calls::shared(self.version()).do_step.name;
            self.log(crate::error::WARNING, LogCategory::Warning, &format!("{function}: {warning}"));
        }
        self.core.time = t + h;
        self.core.outputs = None;
        self.core.inputs_set = false;
        Ok(())
    }
}

mod values;
