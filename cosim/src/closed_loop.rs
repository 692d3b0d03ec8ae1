//! The closed loop of docs/model.md §3, in its one and only step order, over any pair of units that
//! speak the FMI co-simulation vocabulary (outputs, inputs, doStep). The in-process units live
//! here; the FMU-backed ones (`--via-fmu`) implement the same traits.

use delphin2_mpc::{Controller, ControllerInputs, ControllerOutputs, Feedback};
use delphin2_plant::{Plant, PlantOutputs};
use serde::{Deserialize, Serialize};

use crate::network::{Link, NetworkCounts};
use crate::scenario::Scenario;

/// An error from a unit, with the unit's own words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{unit} at t = {t}: {message}")]
pub struct SimError {
    pub unit: &'static str,
    pub t: f64,
    pub message: String,
}

/// Why a unit refused a call: the model's own error in process, the host's through an FMU.
#[derive(Debug, thiserror::Error)]
pub enum UnitError {
    #[error(transparent)]
    Plant(#[from] delphin2_plant::PlantError),
    #[error(transparent)]
    Controller(#[from] delphin2_mpc::ControllerError),
    #[error(transparent)]
    Fmu(#[from] fmu_host::HostError),
}

/// The plant side of the loop.
pub trait PlantUnit {
    fn outputs(&mut self) -> Result<PlantOutputs, UnitError>;
    fn set_input(&mut self, u: [f64; 2]) -> Result<(), UnitError>;
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), UnitError>;
}

/// The controller side of the loop: outputs are computed from the inputs set, and committed
/// by `do_step`.
pub trait ControllerUnit {
    fn set_inputs(&mut self, inputs: &ControllerInputs) -> Result<(), UnitError>;
    fn outputs(&mut self) -> Result<ControllerOutputs, UnitError>;
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), UnitError>;
}

/// The plant model run directly.
pub(crate) struct InProcessPlant(pub Plant);

impl PlantUnit for InProcessPlant {
    fn outputs(&mut self) -> Result<PlantOutputs, UnitError> {
        Ok(self.0.outputs())
    }
    fn set_input(&mut self, u: [f64; 2]) -> Result<(), UnitError> {
        Ok(self.0.set_input(u[0], u[1])?)
    }
    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), UnitError> {
        Ok(self.0.step(h)?)
    }
}

/// The controller run directly.
pub(crate) struct InProcessController {
    controller: Controller,
    inputs: ControllerInputs,
}

impl InProcessController {
    pub fn new(controller: Controller) -> Self {
        Self { controller, inputs: ControllerInputs::default() }
    }
}

impl ControllerUnit for InProcessController {
    fn set_inputs(&mut self, inputs: &ControllerInputs) -> Result<(), UnitError> {
        self.inputs = *inputs;
        Ok(())
    }
    fn outputs(&mut self) -> Result<ControllerOutputs, UnitError> {
        Ok(self.controller.evaluate(&self.inputs)?)
    }
    fn do_step(&mut self, _t: f64, _h: f64) -> Result<(), UnitError> {
        // The master read the outputs for these inputs, so this commits that evaluation.
        Ok(self.controller.commit().map(|_| ())?)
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
pub(crate) fn in_process_units(
    s: &Scenario,
) -> Result<(InProcessPlant, InProcessController), crate::scenario::ScenarioError> {
    Ok((InProcessPlant(Plant::new(s.plant.clone())?), InProcessController::new(Controller::new(s.controller.clone())?)))
}

/// A command as the plant flies it: from `t` on (until the next one), with the sample it was
/// computed at. The `applied.csv` row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct Applied {
    pub t: f64,
    pub T_vf: f64,
    pub T_vr: f64,
    /// The sample the command was computed at; -1 for `u_start`, before any arrived.
    pub sent: i64,
}

/// What a run records besides its rows: each change of the plant's command and what the
/// network did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    pub applied: Vec<Applied>,
    pub network: NetworkCounts,
}

/// Runs `samples` steps of `dt` in the order of docs/model.md §3 and returns `samples + 1` rows (the
/// last is read at t = duration, with the controller evaluated but not stepped).
///
/// 1. read plant outputs at t;  2. set controller inputs, read its command;
/// 3. send the command through the network;  4. doStep the plant, then the controller.
pub fn run(s: &Scenario, plant: &mut dyn PlantUnit, controller: &mut dyn ControllerUnit) -> Result<Vec<Row>, SimError> {
    run_recorded(s, plant, controller).map(|(rows, _)| rows)
}

/// [`run`], with the [`Record`]. A command arrives `delay_steps` samples and the network's
/// delay after it was computed (docs/model.md §3): at a sample it is flown for the whole
/// period, exactly as the plain delay of `delay_steps`; inside a period the plant's step is
/// split there, the old command flown up to the arrival and the new one after it (the
/// controller keeps its grid).
pub fn run_recorded(
    s: &Scenario,
    plant: &mut dyn PlantUnit,
    controller: &mut dyn ControllerUnit,
) -> Result<(Vec<Row>, Record), SimError> {
    let dt = s.controller.dt;
    let n = s.samples();
    let mut link = Link::new(&s.run.network, dt, s.run.delay_steps);
    let mut applied = [s.controller.u_start; 2];
    // One change a sample, and u_start: sized once, so the samples allocate nothing.
    let mut changes = Vec::with_capacity(n + 2);
    changes.push(Applied { t: 0.0, T_vf: applied[0], T_vr: applied[1], sent: -1 });
    let mut record = Record { applied: changes, ..Default::default() };
    let mut rows = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * dt;
        let plant_err = |e: UnitError| SimError { unit: "plant", t, message: e.to_string() };
        let ctl_err = |e: UnitError| SimError { unit: "controller", t, message: e.to_string() };
        let o = plant.outputs().map_err(plant_err)?;
        controller.set_inputs(&wire(&o, s.controller.feedback, s.run.z_ref, s.run.theta_ref)).map_err(ctl_err)?;
        let c = controller.outputs().map_err(ctl_err)?;
        rows.push(Row::new(t, &o, [s.run.z_ref, s.run.theta_ref], &c));
        if k == n {
            break;
        }
        link.send(k, [c.T_vf, c.T_vr]);
        // The plant's step from t_k, split at each arrival inside it.
        let mut from = 0.0;
        while let Some((fraction, sent, command)) = link.next_in(k) {
            if fraction > from {
                plant.set_input(applied).map_err(plant_err)?;
                plant.do_step(t + from * dt, (fraction - from) * dt).map_err(plant_err)?;
                from = fraction;
            }
            applied = command;
            record.applied.push(Applied { t: t + from * dt, T_vf: command[0], T_vr: command[1], sent: sent as i64 });
        }
        plant.set_input(applied).map_err(plant_err)?;
        plant.do_step(t + from * dt, (1.0 - from) * dt).map_err(plant_err)?;
        controller.do_step(t, dt).map_err(ctl_err)?;
    }
    record.network = link.finish();
    Ok((rows, record))
}

/// The whole in-process run of a scenario.
pub fn run_in_process(s: &Scenario) -> Result<Vec<Row>, crate::Error> {
    run_in_process_recorded(s).map(|(rows, _)| rows)
}

/// [`run_in_process`], with the [`Record`].
pub fn run_in_process_recorded(s: &Scenario) -> Result<(Vec<Row>, Record), crate::Error> {
    s.validate()?;
    let (mut p, mut c) = in_process_units(s)?;
    Ok(run_recorded(s, &mut p, &mut c)?)
}
