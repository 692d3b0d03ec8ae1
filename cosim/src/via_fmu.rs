//! The closed loop through the two FMUs (`--via-fmu`): the same loop, the same step order,
//! with each side an FMU instance loaded by [`crate::fmu_host`].

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use fmu_controller::{ControllerInputs, ControllerOutputs};
use fmu_plant::PlantOutputs;

use crate::closed_loop::{self, ControllerUnit, PlantUnit, Row};
use crate::fmu_host::{parameters_of, FmuInstance, FmuLibrary, Kind};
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
    /// Loads `Delphin2DepthPitch.fmu` and `MpcDepthPitch.fmu` from `dir`.
    pub fn load(dir: &Path) -> Result<Self, Error> {
        let load = |name: &str| {
            let path = dir.join(name);
            if !path.exists() {
                return Err(Error::Argument(format!(
                    "{} not found (package the FMUs with `cargo xtask fmus`, or give --fmu-dir)",
                    path.display()
                )));
            }
            FmuLibrary::load(&path).map_err(|why| Error::Io { path: path.display().to_string(), why })
        };
        Ok(Self { plant: load(PLANT_FMU)?, controller: load(CONTROLLER_FMU)? })
    }

    /// One closed-loop run of `s` through fresh instances of both FMUs.
    pub fn run(&self, s: &Scenario) -> Result<Vec<Row>, Error> {
        s.validate()?;
        static RUN: AtomicU64 = AtomicU64::new(0);
        let n = RUN.fetch_add(1, Ordering::Relaxed);
        let sim = |message: String| Error::Sim(closed_loop::SimError { unit: "fmu", t: 0.0, message });
        let plant_params = parameters_of(&s.plant, &self.plant).map_err(sim)?;
        let controller_params = parameters_of(&s.controller, &self.controller).map_err(sim)?;
        let mut plant =
            FmuPlant::new(self.plant.start(&format!("plant-{n}"), &plant_params, 0.0).map_err(sim)?).map_err(sim)?;
        let mut controller = FmuController::new(
            self.controller.start(&format!("controller-{n}"), &controller_params, 0.0).map_err(sim)?,
        )
        .map_err(sim)?;
        Ok(closed_loop::run(s, &mut plant, &mut controller)?)
    }

    /// The plant FMU alone under a thrust table (see [`crate::open_loop`]).
    pub fn drive_plant(&self, s: &Scenario, table: &[ThrustPoint]) -> Result<Vec<PlantRow>, Error> {
        s.validate()?;
        let sim = |message: String| Error::Sim(closed_loop::SimError { unit: "fmu", t: 0.0, message });
        let params = parameters_of(&s.plant, &self.plant).map_err(sim)?;
        let mut plant = FmuPlant::new(self.plant.start("plant-open-loop", &params, 0.0).map_err(sim)?).map_err(sim)?;
        Ok(open_loop::drive(s, &mut plant, table)?)
    }
}

const PLANT_OUTPUTS: [&str; 6] = ["z", "w", "theta", "q", "z_meas", "theta_meas"];
const PLANT_INPUTS: [&str; 2] = ["T_vf", "T_vr"];
const CONTROLLER_INPUTS: [&str; 6] = ["z_meas", "theta_meas", "w_meas", "q_meas", "z_ref", "theta_ref"];
const CONTROLLER_REAL_OUTPUTS: [&str; 4] = ["T_vf", "T_vr", "dT_vf", "dT_vr"];
const CONTROLLER_INTEGER_OUTPUTS: [&str; 3] = ["qp_iterations", "active_constraints", "qp_converged"];

pub struct FmuPlant {
    fmu: FmuInstance,
    outputs: Vec<u32>,
    inputs: Vec<u32>,
}

impl FmuPlant {
    pub fn new(fmu: FmuInstance) -> Result<Self, String> {
        Ok(Self {
            outputs: fmu.references(&PLANT_OUTPUTS, Kind::Real)?,
            inputs: fmu.references(&PLANT_INPUTS, Kind::Real)?,
            fmu,
        })
    }
}

impl PlantUnit for FmuPlant {
    fn outputs(&mut self) -> Result<PlantOutputs, String> {
        let mut v = [0.0; 6];
        self.fmu.get_reals(&self.outputs, &mut v)?;
        Ok(PlantOutputs { z: v[0], w: v[1], theta: v[2], q: v[3], z_meas: v[4], theta_meas: v[5] })
    }
    fn set_input(&mut self, u: [f64; 2]) -> Result<(), String> {
        self.fmu.set_reals(&self.inputs, &u)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        self.fmu.do_step(t, h)
    }
}

pub struct FmuController {
    fmu: FmuInstance,
    inputs: Vec<u32>,
    real_outputs: Vec<u32>,
    integer_outputs: Vec<u32>,
}

impl FmuController {
    pub fn new(fmu: FmuInstance) -> Result<Self, String> {
        Ok(Self {
            inputs: fmu.references(&CONTROLLER_INPUTS, Kind::Real)?,
            real_outputs: fmu.references(&CONTROLLER_REAL_OUTPUTS, Kind::Real)?,
            integer_outputs: fmu.references(&CONTROLLER_INTEGER_OUTPUTS, Kind::Integer)?,
            fmu,
        })
    }
}

impl ControllerUnit for FmuController {
    fn set_inputs(&mut self, i: &ControllerInputs) -> Result<(), String> {
        self.fmu.set_reals(&self.inputs, &[i.z_meas, i.theta_meas, i.w_meas, i.q_meas, i.z_ref, i.theta_ref])
    }
    fn outputs(&mut self) -> Result<ControllerOutputs, String> {
        let (mut r, mut n) = ([0.0; 4], [0i32; 3]);
        self.fmu.get_reals(&self.real_outputs, &mut r)?;
        self.fmu.get_integers(&self.integer_outputs, &mut n)?;
        Ok(ControllerOutputs {
            T_vf: r[0],
            T_vr: r[1],
            dT_vf: r[2],
            dT_vr: r[3],
            qp_iterations: n[0].max(0) as usize,
            active_constraints: n[1].max(0) as usize,
            qp_converged: n[2] != 0,
        })
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        self.fmu.do_step(t, h)
    }
}
