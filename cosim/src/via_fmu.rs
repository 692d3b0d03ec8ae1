//! The closed loop through the two FMUs (`--via-fmu`): the same loop, the same step order,
//! with each side an FMU instance loaded by [`fmu_host`].

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use fmu_controller::fmu::ControllerFmu;
use fmu_controller::{ControllerInputs, ControllerOutputs};
use fmu_host::{named_by, parameters_of, Binding, FmiVersion, FmuInstance, FmuLibrary};
use fmu_plant::fmu::{PlantFmu, PlantInputs};
use fmu_plant::PlantOutputs;

use crate::closed_loop::{self, ControllerUnit, PlantUnit, Row};
use crate::open_loop::{self, PlantRow, ThrustPoint};
use crate::scenario::Scenario;
use crate::Error;

pub const PLANT_FMU: &str = "Delphin2DepthPitch.fmu";
pub const CONTROLLER_FMU: &str = "MpcDepthPitch.fmu";

/// The two FMUs, unpacked once and shared by every run of a sweep.
#[derive(Clone)]
pub struct FmuPair {
    pub plant: Arc<FmuLibrary>,
    pub controller: Arc<FmuLibrary>,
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
            let library = FmuLibrary::load(&path).map_err(|why| Error::Io { path: path.display().to_string(), why })?;
            if library.version() != version {
                return Err(Error::Argument(format!(
                    "{} is an {} FMU, not {version} (give --fmi or --fmu-dir to match)",
                    path.display(),
                    library.version()
                )));
            }
            Ok(library)
        };
        Ok(Self { plant: load(PLANT_FMU)?, controller: load(CONTROLLER_FMU)? })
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
        let sim = |message: String| Error::Sim(closed_loop::SimError { unit: "fmu", t: 0.0, message });
        let plant_params = parameters_of(&s.plant, &self.plant, &named_by::<PlantFmu>).map_err(sim)?;
        let controller_params =
            parameters_of(&s.controller, &self.controller, &named_by::<ControllerFmu>).map_err(sim)?;
        let mut plant =
            FmuPlant::new(self.plant.start(&format!("plant-{n}"), &plant_params, 0.0).map_err(sim)?).map_err(sim)?;
        let mut controller = FmuController::new(
            self.controller.start(&format!("controller-{n}"), &controller_params, 0.0).map_err(sim)?,
        )
        .map_err(sim)?;
        Ok(closed_loop::run_recorded(s, &mut plant, &mut controller)?)
    }

    /// The plant FMU alone under a thrust table (see [`crate::open_loop`]).
    pub fn drive_plant(&self, s: &Scenario, table: &[ThrustPoint]) -> Result<Vec<PlantRow>, Error> {
        s.validate()?;
        let sim = |message: String| Error::Sim(closed_loop::SimError { unit: "fmu", t: 0.0, message });
        let params = parameters_of(&s.plant, &self.plant, &named_by::<PlantFmu>).map_err(sim)?;
        let mut plant = FmuPlant::new(self.plant.start("plant-open-loop", &params, 0.0).map_err(sim)?).map_err(sim)?;
        Ok(open_loop::drive(s, &mut plant, table)?)
    }
}

/// The plant FMU, read and written through the plant crate's own variable table.
pub struct FmuPlant {
    fmu: FmuInstance,
    binding: Binding<PlantFmu>,
}

impl FmuPlant {
    pub fn new(fmu: FmuInstance) -> Result<Self, String> {
        Ok(Self { binding: Binding::new(&fmu)?, fmu })
    }
}

impl PlantUnit for FmuPlant {
    fn outputs(&mut self) -> Result<PlantOutputs, String> {
        let mut o = PlantOutputs::default();
        self.binding.read_outputs(&mut self.fmu, &mut o)?;
        Ok(o)
    }
    fn set_input(&mut self, u: [f64; 2]) -> Result<(), String> {
        self.binding.set_inputs(&mut self.fmu, &PlantInputs { T_vf: u[0], T_vr: u[1] })
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        self.fmu.do_step(t, h)
    }
}

/// The controller FMU, read and written through the controller crate's own variable table.
pub struct FmuController {
    fmu: FmuInstance,
    binding: Binding<ControllerFmu>,
}

impl FmuController {
    pub fn new(fmu: FmuInstance) -> Result<Self, String> {
        Ok(Self { binding: Binding::new(&fmu)?, fmu })
    }
}

impl ControllerUnit for FmuController {
    fn set_inputs(&mut self, i: &ControllerInputs) -> Result<(), String> {
        self.binding.set_inputs(&mut self.fmu, i)
    }
    fn outputs(&mut self) -> Result<ControllerOutputs, String> {
        let mut o = ControllerOutputs::default();
        self.binding.read_outputs(&mut self.fmu, &mut o)?;
        Ok(o)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        self.fmu.do_step(t, h)
    }
}
