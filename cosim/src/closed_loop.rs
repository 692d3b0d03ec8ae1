//! The closed loop of docs/model.md §3, in its one and only step order, over any pair of units that
//! speak the FMI co-simulation vocabulary (outputs, inputs, doStep). The in-process units live
//! here; the FMU-backed ones (`--via-fmu`) implement the same traits.

use fmu_controller::{Controller, ControllerInputs, ControllerOutputs, Feedback};
use fmu_plant::{Plant, PlantOutputs};
use serde::{Deserialize, Serialize};

use crate::scenario::Scenario;

/// An error from a unit, with the unit's own words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{unit} at t = {t}: {message}")]
pub struct SimError {
    pub unit: &'static str,
    pub t: f64,
    pub message: String,
}

/// The plant side of the loop.
pub trait PlantUnit {
    fn outputs(&mut self) -> Result<PlantOutputs, String>;
    fn set_input(&mut self, u: [f64; 2]) -> Result<(), String>;
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String>;
}

/// The controller side of the loop: outputs are computed from the inputs set, and committed
/// by `do_step`.
pub trait ControllerUnit {
    fn set_inputs(&mut self, inputs: &ControllerInputs) -> Result<(), String>;
    fn outputs(&mut self) -> Result<ControllerOutputs, String>;
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String>;
}

/// The plant model run directly.
pub struct InProcessPlant(pub Plant);

impl PlantUnit for InProcessPlant {
    fn outputs(&mut self) -> Result<PlantOutputs, String> {
        Ok(self.0.outputs())
    }
    fn set_input(&mut self, u: [f64; 2]) -> Result<(), String> {
        self.0.set_input(u[0], u[1]).map_err(|e| e.to_string())
    }
    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), String> {
        self.0.step(h).map_err(|e| e.to_string())
    }
}

/// The controller run directly.
pub struct InProcessController {
    controller: Controller,
    inputs: ControllerInputs,
}

impl InProcessController {
    pub fn new(controller: Controller) -> Self {
        Self { controller, inputs: ControllerInputs::default() }
    }
}

impl ControllerUnit for InProcessController {
    fn set_inputs(&mut self, inputs: &ControllerInputs) -> Result<(), String> {
        self.inputs = *inputs;
        Ok(())
    }
    fn outputs(&mut self) -> Result<ControllerOutputs, String> {
        self.controller.evaluate(&self.inputs).map_err(|e| e.to_string())
    }
    fn do_step(&mut self, _t: f64, _h: f64) -> Result<(), String> {
        // The master read the outputs for these inputs, so this commits that evaluation.
        self.controller.commit().map(|_| ()).map_err(|e| e.to_string())
    }
}

/// How the plant's outputs feed the controller's inputs: full-state feedback gets the true
/// depth and pitch, every other mode the measured ones; rates are always the true ones (only
/// full-state uses them).
pub fn wire(o: &PlantOutputs, feedback: Feedback, z_ref: f64, theta_ref: f64) -> ControllerInputs {
    let (z, theta) = match feedback {
        Feedback::FullState => (o.z, o.theta),
        _ => (o.z_meas, o.theta_meas),
    };
    ControllerInputs { z_meas: z, theta_meas: theta, w_meas: o.w, q_meas: o.q, z_ref, theta_ref }
}

/// One sample of the trajectory (the `trajectory.csv` row). `T_*`/`dT_*` are the controller's
/// commands at that sample; with a delay the plant receives them `delay_steps` later.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct Row {
    pub t: f64,
    pub z: f64,
    pub w: f64,
    pub theta: f64,
    pub q: f64,
    pub z_meas: f64,
    pub theta_meas: f64,
    pub z_ref: f64,
    pub theta_ref: f64,
    pub T_vf: f64,
    pub T_vr: f64,
    pub dT_vf: f64,
    pub dT_vr: f64,
    pub qp_iterations: usize,
    /// Whether the QP met its stopping rule; not a column of trajectory.csv (its count is in
    /// summary.json), so the file format stays as it is.
    #[serde(skip_serializing, default = "converged")]
    pub qp_converged: bool,
    /// Constraints with a positive multiplier; not a column either (its share of the samples
    /// is `constrained_fraction` in summary.json).
    #[serde(skip_serializing, default)]
    pub active_constraints: usize,
}

/// A way to run one scenario (in process, or through the FMUs).
pub type Runner<'a> = &'a (dyn Fn(&Scenario) -> Result<Vec<Row>, crate::Error> + Sync);

impl Row {
    /// The row at time `t` from the plant's outputs, the set-points `[z_ref, theta_ref]` and
    /// the controller's command.
    pub fn new(t: f64, o: &PlantOutputs, reference: [f64; 2], c: &ControllerOutputs) -> Self {
        Row {
            t,
            z: o.z,
            w: o.w,
            theta: o.theta,
            q: o.q,
            z_meas: o.z_meas,
            theta_meas: o.theta_meas,
            z_ref: reference[0],
            theta_ref: reference[1],
            T_vf: c.T_vf,
            T_vr: c.T_vr,
            dT_vf: c.dT_vf,
            dT_vr: c.dT_vr,
            qp_iterations: c.qp_iterations,
            qp_converged: c.qp_converged,
            active_constraints: c.active_constraints,
        }
    }
}

fn converged() -> bool {
    true
}

/// Builds the in-process units of a scenario.
pub fn in_process_units(s: &Scenario) -> Result<(InProcessPlant, InProcessController), crate::scenario::ScenarioError> {
    Ok((InProcessPlant(Plant::new(s.plant.clone())?), InProcessController::new(Controller::new(s.controller.clone())?)))
}

/// Runs `samples` steps of `dt` in the order of docs/model.md §3 and returns `samples + 1` rows (the
/// last is read at t = duration, with the controller evaluated but not stepped).
///
/// 1. read plant outputs at t;  2. set controller inputs, read its command;
/// 3. set the (possibly delayed) command on the plant;  4. doStep plant, then controller.
pub fn run(s: &Scenario, plant: &mut dyn PlantUnit, controller: &mut dyn ControllerUnit) -> Result<Vec<Row>, SimError> {
    let dt = s.controller.dt;
    let n = s.samples();
    let d = s.run.delay_steps;
    // Commands in flight; the plant holds u_start until the first one arrives.
    let mut in_flight = std::collections::VecDeque::with_capacity(d + 1);
    let mut rows = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * dt;
        let plant_err = |message: String| SimError { unit: "plant", t, message };
        let ctl_err = |message: String| SimError { unit: "controller", t, message };
        let o = plant.outputs().map_err(plant_err)?;
        controller.set_inputs(&wire(&o, s.controller.feedback, s.run.z_ref, s.run.theta_ref)).map_err(ctl_err)?;
        let c = controller.outputs().map_err(ctl_err)?;
        rows.push(Row::new(t, &o, [s.run.z_ref, s.run.theta_ref], &c));
        if k == n {
            break;
        }
        in_flight.push_back([c.T_vf, c.T_vr]);
        let applied =
            if in_flight.len() > d { in_flight.pop_front().expect("non-empty") } else { [s.controller.u_start; 2] };
        plant.set_input(applied).map_err(plant_err)?;
        plant.do_step(t, dt).map_err(plant_err)?;
        controller.do_step(t, dt).map_err(ctl_err)?;
    }
    Ok(rows)
}

/// The whole in-process run of a scenario.
pub fn run_in_process(s: &Scenario) -> Result<Vec<Row>, crate::Error> {
    s.validate()?;
    let (mut p, mut c) = in_process_units(s)?;
    Ok(run(s, &mut p, &mut c)?)
}
