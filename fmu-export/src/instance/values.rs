//! An instance's variables read and written by value reference: the per-value path of both
//! versions and the fast paths of Float64 and Int32 calls, from the model's declaration table.

use super::*;
use crate::calls;

impl<M: Model> Instance<M> {
    /// The variable with value reference `vr`, if the model has one.
    #[inline(always)]
    fn find(&self, vr: u32) -> Option<&'static Variable<M>> {
        let position = *self.by_reference.get(vr as usize)?;
        M::variables().get(usize::from(position))
    }

    fn variable(&self, vr: u32) -> Result<&'static Variable<M>, ExportError> {
        self.find(vr).ok_or_else(|| ExportError::Model(format!("unknown value reference {vr}")))
    }

    /// The outputs at the current point, evaluated once and kept until an input, a parameter
    /// or the time changes.
    // Always inlined (and the evaluation never): a read of many outputs pays a test per value
    // here, not a call that returns its result through memory.
    #[inline(always)]
    fn current_outputs(&mut self) -> Result<&M::Outputs, ExportError> {
        if self.core.outputs.is_none() {
            let o = self.evaluate_outputs()?;
            self.core.outputs = Some(o);
        }
        Ok(self.core.outputs.as_ref().expect("just set"))
    }

    #[inline(never)]
    fn evaluate_outputs(&mut self) -> Result<M::Outputs, ExportError> {
        // Outputs exist once the model is built (a rule of the variable, not the function).
        if self.core.state == InstanceState::Instantiated {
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
        for (i, (&vr, o)) in vrs.iter().zip(out.iter_mut()).enumerate() {
            *o = match self.find(vr).map(|v| &v.access) {
                // The outputs are evaluated at the first one read, once (see current_outputs).
                Some(Access::RealOutput { get, .. }) => get(self.current_outputs()?),
                Some(Access::RealInput { get, .. }) => get(&self.core.inputs),
                Some(Access::RealParameter { get, .. }) => get(&self.core.params),
                _ => return self.give_up(&vrs[i..], |a| matches!(a, Access::RealOutput { .. })),
            };
        }
        Ok(true)
    }

    /// [`Instance::read_float64s`] for Int32 outputs and parameters, and with `flags` (FMI
    /// 2.0, whose flags are Integers) for Boolean outputs as 1 or 0.
    pub fn read_int32s(&mut self, vrs: &[u32], out: &mut [i32], flags: bool) -> Result<bool, ExportError> {
        for (i, (&vr, o)) in vrs.iter().zip(out.iter_mut()).enumerate() {
            *o = match self.find(vr).map(|v| &v.access) {
                Some(Access::IntegerOutput { get, .. }) => get(self.current_outputs()?),
                Some(Access::BooleanOutput { get, .. }) if flags => i32::from(get(self.current_outputs()?)),
                Some(Access::IntegerParameter { get, .. }) => get(&self.core.params),
                _ => {
                    let is_output =
                        |a: &Access<M>| matches!(a, Access::IntegerOutput { .. } | Access::BooleanOutput { .. });
                    return self.give_up(&vrs[i..], is_output);
                }
            };
        }
        Ok(true)
    }

    /// A fast read hands the call to the per-value path at a reference it cannot take. If one
    /// of the `rest` is an output, the outputs are evaluated first, so a call that cannot have
    /// them fails on that (not allowed yet, or the model's own error) before any reference's
    /// error, as it did when every read evaluated them up front.
    #[cold]
    fn give_up(&mut self, rest: &[u32], is_output: impl Fn(&Access<M>) -> bool) -> Result<bool, ExportError> {
        if rest.iter().any(|&vr| self.find(vr).is_some_and(|v| is_output(&v.access))) {
            self.current_outputs()?;
        }
        Ok(false)
    }

    /// The fast path of fmi2SetReal and fmi3SetFloat64 for inputs: `Ok(false)` at the first
    /// reference that is not a Float64 input or value that is not finite, for the version's
    /// per-value path to answer the whole call (setting an input twice changes nothing).
    pub fn write_float64_inputs(&mut self, vrs: &[u32], values: &[f64]) -> Result<bool, ExportError> {
        for (&vr, &x) in vrs.iter().zip(values) {
            match self.find(vr).map(|v| &v.access) {
                Some(Access::RealInput { set, .. }) if x.is_finite() => set(&mut self.core.inputs, x),
                _ => return Ok(false),
            }
        }
        if !vrs.is_empty() {
            self.core.inputs_set |= self.core.state == InstanceState::Stepping;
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
        match self.core.state {
            InstanceState::Instantiated | InstanceState::Initialization => Ok(()),
            s => {
                let version = self.version();
                let (exit, state) = (calls::shared(version).exit_initialization_mode.name, s.name(version));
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
                self.core.inputs_set |= self.core.state == InstanceState::Stepping;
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
