//! The closed loop through the two FMUs (`--via-fmu`): the same loop, the same step order,
//! with each side an FMU instance loaded by [`fmu_host`].

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use delphin2_mpc::fmu::ControllerFmu;
use delphin2_mpc::{ControllerInputs, ControllerOutputs};
use delphin2_plant::fmu::{PlantFmu, PlantInputs};
use delphin2_plant::PlantOutputs;
use fmu_host::{Binding, FmiVersion, FmuInstance, FmuLibrary, HostError};

use crate::closed_loop::{self, ControllerUnit, PlantUnit, Row, UnitError};
use crate::open_loop::{self, PlantRow, ThrustPoint};
use crate::scenario::Scenario;
use crate::Error;

pub(crate) const PLANT_FMU: &str = "Delphin2DepthPitch.fmu";
pub(crate) const CONTROLLER_FMU: &str = "MpcDepthPitch.fmu";

/// The two FMUs, unpacked and bound to the model crates' structs once, shared by every run of
/// a sweep.
#[derive(Clone)]
pub struct FmuPair {
    pub plant: Arc<FmuLibrary>,
    pub controller: Arc<FmuLibrary>,
    /// Resolved once; each run takes a copy (its buffers are the run's own).
    plant_binding: Arc<Binding<PlantFmu>>,
    controller_binding: Arc<Binding<ControllerFmu>>,
}

impl FmuPair {
    /// Loads `Delphin2DepthPitch.fmu` and `MpcDepthPitch.fmu` of FMI version `version` from
    /// `dir`.
    pub fn load(dir: &Path, version: FmiVersion) -> Result<Self, Error> {
        let load = |name: &str| {
            let path = dir.join(name);
            if !path.exists() {
                return Err(Error::Argument(format!(
                    "{} not found (package the FMUs with `cargo xtask fmus`, or give --fmu-dir)",
                    path.display()
                )));
            }
            let library = FmuLibrary::load(&path)
                .map_err(|why| Error::Io { path: path.display().to_string(), why: why.to_string() })?;
            if library.version() != version {
                return Err(Error::Argument(format!(
                    "{} is an {} FMU, not {version} (give --fmi or --fmu-dir to match)",
                    path.display(),
                    library.version()
                )));
            }
            Ok(library)
        };
        let (plant, controller) = (load(PLANT_FMU)?, load(CONTROLLER_FMU)?);
        let bind = |e: HostError| Error::Argument(e.to_string());
        Ok(Self {
            plant_binding: Arc::new(Binding::new(&plant).map_err(bind)?),
            controller_binding: Arc::new(Binding::new(&controller).map_err(bind)?),
            plant,
            controller,
        })
    }

    /// One closed-loop run of `s` through fresh instances of both FMUs.
    pub fn run(&self, s: &Scenario) -> Result<Vec<Row>, Error> {
        self.run_recorded(s).map(|(rows, _)| rows)
    }

    /// [`FmuPair::run`], with the [`closed_loop::Record`].
    pub fn run_recorded(&self, s: &Scenario) -> Result<(Vec<Row>, closed_loop::Record), Error> {
        s.validate()?;
        static RUN: AtomicU64 = AtomicU64::new(0);
        let n = RUN.fetch_add(1, Ordering::Relaxed);
        let mut plant = self.start_plant(&format!("plant-{n}"), s)?;
        let mut controller = self.start_controller(&format!("controller-{n}"), s)?;
        Ok(closed_loop::run_recorded(s, &mut plant, &mut controller)?)
    }

    /// The plant FMU alone under a thrust table (see [`crate::open_loop`]).
    pub fn drive_plant(&self, s: &Scenario, table: &[ThrustPoint]) -> Result<Vec<PlantRow>, Error> {
        s.validate()?;
        let mut plant = self.start_plant("plant-open-loop", s)?;
        Ok(open_loop::drive(s, &mut plant, table)?)
    }
}

impl FmuPair {
    /// A fresh plant instance with the parameters of `s`, initialised at 0.
    pub fn start_plant(&self, name: &str, s: &Scenario) -> Result<FmuPlant, Error> {
        let binding = Binding::clone(&self.plant_binding);
        let fmu = self.plant.start_with(name, 0.0, |fmu| binding.set_parameters(fmu, &s.plant)).map_err(setup)?;
        Ok(FmuPlant { fmu, binding })
    }

    /// A fresh controller instance with the parameters of `s`, initialised at 0.
    pub fn start_controller(&self, name: &str, s: &Scenario) -> Result<FmuController, Error> {
        let binding = Binding::clone(&self.controller_binding);
        let fmu =
            self.controller.start_with(name, 0.0, |fmu| binding.set_parameters(fmu, &s.controller)).map_err(setup)?;
        Ok(FmuController { fmu, binding })
    }
}

/// A failure to instantiate or initialise an FMU, before the run's first sample.
fn setup(e: HostError) -> Error {
    Error::Sim(closed_loop::SimError { unit: "fmu", t: 0.0, message: e.to_string() })
}

/// The plant FMU, read and written through the plant crate's own variable table.
pub struct FmuPlant {
    fmu: FmuInstance,
    binding: Binding<PlantFmu>,
}

impl PlantUnit for FmuPlant {
    fn outputs(&mut self) -> Result<PlantOutputs, UnitError> {
        let mut o = PlantOutputs::default();
        self.binding.read_outputs(&mut self.fmu, &mut o)?;
        Ok(o)
    }
    fn set_input(&mut self, u: [f64; 2]) -> Result<(), UnitError> {
        Ok(self.binding.set_inputs(&mut self.fmu, &PlantInputs { T_vf: u[0], T_vr: u[1] })?)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), UnitError> {
        Ok(self.fmu.do_step(t, h)?)
    }
}

/// The controller FMU, read and written through the controller crate's own variable table.
pub struct FmuController {
    fmu: FmuInstance,
    binding: Binding<ControllerFmu>,
}

impl ControllerUnit for FmuController {
    fn set_inputs(&mut self, i: &ControllerInputs) -> Result<(), UnitError> {
        Ok(self.binding.set_inputs(&mut self.fmu, i)?)
    }
    fn outputs(&mut self) -> Result<ControllerOutputs, UnitError> {
        let mut o = ControllerOutputs::default();
        self.binding.read_outputs(&mut self.fmu, &mut o)?;
        Ok(o)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), UnitError> {
        Ok(self.fmu.do_step(t, h)?)
    }
}
