//! The FMUs' own Rust layers run in process, without the C ABI, so the FMU path's extra cost
//! can be split by layer: the models' FMU wrappers (`Model`: the controller's grid detection
//! and solve reuse), then the instance (`Instance`: value tables, cached outputs, the time
//! checks of doStep). What remains beside the FMU path is the C entry (registry, state table,
//! `catch_unwind`), the host's side of each call, and each run's instantiation and parameter
//! calls, which these runs do not make (they set the parameters directly).

use std::ffi::CString;

use cosim::closed_loop::{ControllerUnit, PlantUnit, Row, UnitError};
use cosim::scenario::Scenario;
use delphin2_mpc::fmu::ControllerFmu;
use delphin2_mpc::{ControllerInputs, ControllerOutputs};
use delphin2_plant::fmu::{PlantFmu, PlantInputs};
use delphin2_plant::PlantOutputs;
use fmu_export::instance::{Instance, Logger};
use fmu_export::Model;
use fmu_host::{HostError, Ports};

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
/// do, with the host's [`Ports`] (what `fmu_host::Binding` holds) resolved once to the table's
/// positions, which are the value references.
pub struct InstanceUnit<M: Model> {
    instance: Instance<M>,
    ports: Ports<M>,
}

impl<M: Model> InstanceUnit<M> {
    fn new(params: &M::Params) -> Result<Self, UnitError> {
        let logger = Logger::Fmi2 { callback: None, environment: std::ptr::null_mut() };
        let mut instance = Instance::<M>::new(CString::new("layers").expect("no NUL"), logger, false);
        instance.core.params = params.clone();
        instance.setup_experiment(0.0, None).map_err(failed)?;
        instance.enter_initialization_mode().map_err(failed)?;
        instance.exit_initialization_mode().map_err(failed)?;
        let reference = |name: &str, _| {
            let found = fmu_export::numbered::<M>().find(|(_, v)| v.name == name);
            found.map(|(vr, _)| vr).ok_or_else(|| failed(format!("no variable `{name}`")))
        };
        Ok(Self { instance, ports: Ports::resolve(true, reference)? })
    }

    fn write(&mut self, inputs: &M::Inputs) -> Result<(), UnitError> {
        let (refs, values) = self.ports.gather_inputs(inputs);
        // The fast path takes every finite input; the C path's per-value fallback is not copied.
        let taken = self.instance.write_float64_inputs(refs, values).map_err(failed)?;
        taken.then_some(()).ok_or_else(|| failed("an input the fast path refused"))
    }

    fn read(&mut self, outputs: &mut M::Outputs) -> Result<(), UnitError> {
        let (refs, values) = self.ports.reals();
        if !self.instance.read_float64s(refs, values).map_err(failed)? {
            return Err(failed("a Real output the fast path refused"));
        }
        self.ports.scatter_reals(outputs);
        let (refs, values) = self.ports.integers();
        if !refs.is_empty() {
            if !self.instance.read_int32s(refs, values, true).map_err(failed)? {
                return Err(failed("an Integer output the fast path refused"));
            }
            self.ports.scatter_integers(outputs);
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
