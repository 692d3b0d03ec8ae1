//! The FMUs' own Rust layers run in process, without the C ABI, so the FMU path's extra cost
//! can be split by layer: the models' FMU wrappers (`Model`: the controller's grid detection
//! and solve reuse), then the instance (`Instance`: value tables, cached outputs, the time
//! checks of doStep). What remains beside the FMU path is the C entry (registry, state table,
//! `catch_unwind`), the host's side of each call, and each run's instantiation and parameter
//! calls, which these runs do not make (they set the parameters directly).

use std::ffi::CString;

use cosim::closed_loop::{ControllerUnit, PlantUnit, Row, UnitError};
use cosim::scenario::Scenario;
use fmu_controller::fmu::ControllerFmu;
use fmu_controller::{ControllerInputs, ControllerOutputs};
use fmu_export::instance::{Instance, Logger};
use fmu_export::{Access, Model};
use fmu_host::HostError;
use fmu_plant::fmu::{PlantFmu, PlantInputs};
use fmu_plant::PlantOutputs;

fn failed(e: impl std::fmt::Display) -> UnitError {
    UnitError::Fmu(HostError::Call(e.to_string()))
}

/// The plant's `Model` wrapper, called directly.
pub struct ModelPlant {
    model: PlantFmu,
    inputs: PlantInputs,
    time: f64,
}

impl PlantUnit for ModelPlant {
    fn outputs(&mut self) -> Result<PlantOutputs, UnitError> {
        self.model.outputs(&self.inputs, self.time, true).map_err(failed)
    }
    fn set_input(&mut self, u: [f64; 2]) -> Result<(), UnitError> {
        self.inputs = PlantInputs { T_vf: u[0], T_vr: u[1] };
        Ok(())
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), UnitError> {
        self.model.do_step(&self.inputs, t, h).map_err(failed)?;
        self.time = t + h;
        Ok(())
    }
}

/// The controller's `Model` wrapper, called directly.
pub struct ModelController {
    model: ControllerFmu,
    inputs: ControllerInputs,
    time: f64,
}

impl ControllerUnit for ModelController {
    fn set_inputs(&mut self, inputs: &ControllerInputs) -> Result<(), UnitError> {
        self.inputs = *inputs;
        Ok(())
    }
    fn outputs(&mut self) -> Result<ControllerOutputs, UnitError> {
        self.model.outputs(&self.inputs, self.time, true).map_err(failed)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), UnitError> {
        self.model.do_step(&self.inputs, t, h).map_err(failed)?;
        self.time = t + h;
        Ok(())
    }
}

/// One run of `s` through the two `Model` wrappers.
pub fn run_models(s: &Scenario) -> Result<Vec<Row>, UnitError> {
    // Checked as the in-process and FMU runs check it, so no layer is charged for it.
    s.validate().map_err(failed)?;
    let mut plant = ModelPlant { model: PlantFmu::build(&s.plant, 0.0)?, inputs: PlantInputs::default(), time: 0.0 };
    let mut controller = ModelController {
        model: ControllerFmu::build(&s.controller, 0.0).map_err(failed)?,
        inputs: ControllerInputs::default(),
        time: 0.0,
    };
    cosim::closed_loop::run(s, &mut plant, &mut controller).map_err(failed)
}

/// An `Instance` in step mode, read and written through its value tables as the C functions
/// do, and, as `fmu_host::Binding` holds them, the value references of its inputs and outputs
/// (their positions in the table) with their accessors, resolved once.
pub struct InstanceUnit<M: Model> {
    instance: Instance<M>,
    inputs: Vec<u32>,
    input_getters: Vec<fn(&M::Inputs) -> f64>,
    input_values: Vec<f64>,
    reals: Vec<u32>,
    real_setters: Vec<fn(&mut M::Outputs, f64)>,
    real_values: Vec<f64>,
    integers: Vec<u32>,
    integer_setters: Vec<IntegerSetter<M>>,
    integer_values: Vec<i32>,
}

/// An Integer output, or in FMI 2.0 a flag (an Integer, 1 or 0), as `Binding` reads them.
enum IntegerSetter<M: Model> {
    Count(fn(&mut M::Outputs, i32)),
    Flag(fn(&mut M::Outputs, bool)),
}

impl<M: Model> InstanceUnit<M> {
    fn new(params: &M::Params) -> Result<Self, UnitError> {
        let logger = Logger::Fmi2 { callback: None, environment: std::ptr::null_mut() };
        let mut instance = Instance::<M>::new(CString::new("layers").expect("no NUL"), logger, false);
        instance.core.params = params.clone();
        instance.setup_experiment(0.0, None).map_err(failed)?;
        instance.enter_initialization_mode().map_err(failed)?;
        instance.exit_initialization_mode().map_err(failed)?;
        let mut unit = Self {
            instance,
            inputs: Vec::new(),
            input_getters: Vec::new(),
            input_values: Vec::new(),
            reals: Vec::new(),
            real_setters: Vec::new(),
            real_values: Vec::new(),
            integers: Vec::new(),
            integer_setters: Vec::new(),
            integer_values: Vec::new(),
        };
        for (vr, v) in M::variables().iter().enumerate() {
            let vr = vr as u32;
            match v.access {
                Access::RealInput { get, .. } => {
                    unit.inputs.push(vr);
                    unit.input_getters.push(get);
                }
                Access::RealOutput { set, .. } => {
                    unit.reals.push(vr);
                    unit.real_setters.push(set);
                }
                Access::IntegerOutput { set, .. } => {
                    unit.integers.push(vr);
                    unit.integer_setters.push(IntegerSetter::Count(set));
                }
                Access::BooleanOutput { set, .. } => {
                    unit.integers.push(vr);
                    unit.integer_setters.push(IntegerSetter::Flag(set));
                }
                _ => {}
            }
        }
        unit.input_values = vec![0.0; unit.inputs.len()];
        unit.real_values = vec![0.0; unit.reals.len()];
        unit.integer_values = vec![0; unit.integers.len()];
        Ok(unit)
    }

    fn write(&mut self, inputs: &M::Inputs) -> Result<(), UnitError> {
        for (value, get) in self.input_values.iter_mut().zip(&self.input_getters) {
            *value = get(inputs);
        }
        // The fast path takes every finite input; the C path's per-value fallback is not copied.
        let taken = self.instance.write_float64_inputs(&self.inputs, &self.input_values).map_err(failed)?;
        taken.then_some(()).ok_or_else(|| failed("an input the fast path refused"))
    }

    fn read(&mut self, outputs: &mut M::Outputs) -> Result<(), UnitError> {
        if !self.instance.read_float64s(&self.reals, &mut self.real_values).map_err(failed)? {
            return Err(failed("a Real output the fast path refused"));
        }
        for (&value, set) in self.real_values.iter().zip(&self.real_setters) {
            set(outputs, value);
        }
        if !self.integers.is_empty() {
            if !self.instance.read_int32s(&self.integers, &mut self.integer_values, true).map_err(failed)? {
                return Err(failed("an Integer output the fast path refused"));
            }
            for (&value, set) in self.integer_values.iter().zip(&self.integer_setters) {
                match set {
                    IntegerSetter::Count(set) => set(outputs, value),
                    IntegerSetter::Flag(set) => set(outputs, value != 0),
                }
            }
        }
        Ok(())
    }
}

impl PlantUnit for InstanceUnit<PlantFmu> {
    fn outputs(&mut self) -> Result<PlantOutputs, UnitError> {
        let mut o = PlantOutputs::default();
        self.read(&mut o)?;
        Ok(o)
    }
    fn set_input(&mut self, u: [f64; 2]) -> Result<(), UnitError> {
        self.write(&PlantInputs { T_vf: u[0], T_vr: u[1] })
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), UnitError> {
        self.instance.do_step(t, h).map_err(failed)
    }
}

impl ControllerUnit for InstanceUnit<ControllerFmu> {
    fn set_inputs(&mut self, inputs: &ControllerInputs) -> Result<(), UnitError> {
        self.write(inputs)
    }
    fn outputs(&mut self) -> Result<ControllerOutputs, UnitError> {
        let mut o = ControllerOutputs::default();
        self.read(&mut o)?;
        Ok(o)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), UnitError> {
        self.instance.do_step(t, h).map_err(failed)
    }
}

/// One run of `s` through two `Instance`s, without the C ABI.
pub fn run_instances(s: &Scenario) -> Result<Vec<Row>, UnitError> {
    s.validate().map_err(failed)?;
    let mut plant = InstanceUnit::<PlantFmu>::new(&s.plant)?;
    let mut controller = InstanceUnit::<ControllerFmu>::new(&s.controller)?;
    cosim::closed_loop::run(s, &mut plant, &mut controller).map_err(failed)
}
