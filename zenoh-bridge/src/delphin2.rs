//! The Delphin2 loop on the bridge: what the generic nodes, recorder, fleets and studies need to
//! know of this project's two models, in one place, as [`Vehicle`]. The node names of the loop,
//! the scenario a system amounts to, the files of `cosim run` from a record, the names the
//! controller's choice parameters take in a system file, the delay it compensates, the sample
//! period it must keep, and the parameters of its sensor noise.

use std::path::Path;

use cosim::closed_loop::Row;
use cosim::output::{self, file};
use cosim::scenario::Scenario;
use delphin2_mpc::fmu::ControllerFmu;
use delphin2_mpc::ControllerOutputs;
use delphin2_plant::fmu::PlantFmu;
use delphin2_plant::PlantOutputs;
use fmu_export::{Access, Model};
use fmu_host::{FmuInstance, FmuLibrary, Kind, Value};

use crate::error::{invalid, BridgeError};
use crate::net::Payload;
use crate::system::{Mode, NodeConfig, System, Wire};
use crate::vehicle::{Vehicle, VehicleNodes};

/// The Delphin2 depth-and-pitch loop: the plant FMU and the MPC controller FMU.
pub struct Delphin2;

impl Vehicle for Delphin2 {
    const PLANT: &'static str = "plant";
    const CONTROLLER: &'static str = "controller";

    /// What a node of this project's models takes from the system rather than from its own
    /// parameters: with the system's delay compensation, an FMU that can predict over a known delay
    /// (the controller's `delay_compensation`) gets the delay of the command path into the nodes it
    /// drives.
    fn system_parameters(system: &System, name: &str, library: &FmuLibrary, parameters: &mut Vec<(String, Value)>) {
        const DELAY_COMPENSATION: &str = "delay_compensation";
        if system.compensate_delay && library.variable(DELAY_COMPENSATION).is_ok() {
            let drives =
                |n: &crate::system::NodeConfig| n.inputs.values().any(|w| matches!(w, Wire::From(s) if s.node == name));
            let d =
                system.nodes.iter().filter(|(_, n)| drives(n)).map(|(n, _)| system.delay_into(n)).max().unwrap_or(0);
            parameters.retain(|(k, _)| k != DELAY_COMPENSATION);
            parameters.push((DELAY_COMPENSATION.into(), Value::Integer(d as i64)));
        }
    }

    /// A sampled FMU (one with a `dt` parameter, the controller) must sample at the system's step,
    /// or lock-step would ask it to skip samples or step between them.
    fn check_node(system: &System, name: &str, library: &FmuLibrary, fmu: &mut FmuInstance) -> Result<(), BridgeError> {
        if let Ok((vr, Kind::Real)) = library.variable("dt") {
            let mut dt = [0.0];
            fmu.get_reals(&[vr], &mut dt)?;
            if (dt[0] - system.step).abs() > 1e-9 * system.step {
                return Err(invalid!(
                    "{name}: the FMU's `dt` = {} s does not match the system's `step` = {} s; set both \
                    (parameters = {{ dt = {} }})",
                    dt[0],
                    system.step,
                    system.step
                ));
            }
        }
        Ok(())
    }

    /// A parameter given by name in a system file (`feedback = "polynomial"`), for whichever of the
    /// two models `library` is; other FMUs take numbers only.
    fn named_parameter(library: &FmuLibrary, parameter: &str, text: &str) -> Result<i64, BridgeError> {
        let id = library.model_identifier();
        if id == ControllerFmu::INFO.model_identifier {
            Ok(fmu_host::named_by::<ControllerFmu>(parameter, text)?)
        } else if id == PlantFmu::INFO.model_identifier {
            Ok(fmu_host::named_by::<PlantFmu>(parameter, text)?)
        } else {
            Err(invalid!("parameter `{parameter}` = {text:?} is not a number"))
        }
    }

    fn check_parameters(system: &System) -> Result<(), BridgeError> {
        for v in Self::vehicles(system) {
            let s = scenario_of_vehicle(system, &v.plant, &v.controller)?;
            s.validate().map_err(|e| invalid!("nodes.{} / nodes.{}: {e}", v.plant, v.controller))?;
        }
        Ok(())
    }

    fn simulate(system: &System) -> Result<cosim::Summary, BridgeError> {
        let scenario = scenario_of_vehicle(system, Self::PLANT, Self::CONTROLLER)?;
        let rows = cosim::closed_loop::run_in_process(&scenario)?;
        Ok(cosim::summarize(&scenario, &rows))
    }

    /// For one vehicle (a plant and a controller node): `trajectory.csv` and `summary.json` in the
    /// formats of `cosim run`, from the recorded samples (`find(node, seq)`), in `dir`.
    fn files<'a>(
        system: &System,
        vehicle: &VehicleNodes,
        find: &dyn Fn(&str, u64) -> Option<&'a Payload>,
        dir: &Path,
    ) -> Result<cosim::Summary, BridgeError> {
        let (plant_node, controller_node) = (vehicle.plant.as_str(), vehicle.controller.as_str());
        let scenario = scenario_of_vehicle(system, plant_node, controller_node)?;
        let n = system.samples() as u64;
        let mut rows = Vec::with_capacity(n as usize + 1);
        let mut missing_controller = 0;
        for k in 0..=n {
            // A gap (a sample the recorder never got) stays a gap: no row, never a guess.
            let Some(plant) = find(plant_node, k) else { continue };
            let c = find(controller_node, k);
            if c.is_none() {
                missing_controller += 1;
            }
            // The payloads carry every output by name; the model crates' tables name them. A
            // sample without a command keeps NaN thrusts (and no QP figures), never a guess.
            let plant = outputs_of::<PlantFmu>(Some(plant), PlantOutputs::default());
            let unanswered = ControllerOutputs {
                T_vf: f64::NAN,
                T_vr: f64::NAN,
                dT_vf: f64::NAN,
                dT_vr: f64::NAN,
                qp_iterations: 0,
                active_constraints: 0,
                qp_converged: true,
            };
            let command = outputs_of::<ControllerFmu>(c, unanswered);
            rows.push(Row::new(k as f64 * system.step, &plant, [scenario.run.z_ref, scenario.run.theta_ref], &command));
        }

        // Samples without a command (real time) are left out of the statistics, not filled.
        let answered: Vec<Row> = rows.iter().copied().filter(|r| r.dT_vf.is_finite()).collect();
        let summary = cosim::summarize(&scenario, if missing_controller > 0 { &answered } else { &rows });
        output::create_dir(dir)?;
        output::write_csv(&dir.join(file::TRAJECTORY), &rows)?;
        output::write_json(&dir.join(file::SUMMARY), &summary)?;
        Ok(summary)
    }

    /// The plant's `seed` and, with σ, its `sigma_z` and `sigma_theta`; the controller's
    /// `sigma_z_model` and `sigma_theta_model` (floored for the Kalman filter, as `cosim` does).
    fn set_noise(
        system: &mut System,
        plant: &str,
        controller: &str,
        sigma: Option<f64>,
        seed: u64,
    ) -> Result<(), BridgeError> {
        fn node<'s>(system: &'s mut System, name: &str) -> Result<&'s mut NodeConfig, BridgeError> {
            system.nodes.get_mut(name).ok_or_else(|| invalid!("there is no node `{name}`"))
        }
        let p = &mut node(system, plant)?.parameters;
        p.insert("seed".into(), toml::Value::Integer(seed as i64));
        let Some(sigma) = sigma else { return Ok(()) };
        p.insert("sigma_z".into(), toml::Value::Float(sigma));
        p.insert("sigma_theta".into(), toml::Value::Float(sigma));
        let told = sigma.max(cosim::scenario::KALMAN_SIGMA_FLOOR);
        let c = &mut node(system, controller)?.parameters;
        c.insert("sigma_z_model".into(), toml::Value::Float(told));
        c.insert("sigma_theta_model".into(), toml::Value::Float(told));
        Ok(())
    }

    /// The controller samples at `dt`, which must be the system's step.
    fn set_step(system: &mut System, step: f64) {
        system.step = step;
        if let Some(c) = system.nodes.get_mut(Self::CONTROLLER) {
            c.parameters.insert("dt".into(), toml::Value::Float(step));
        }
    }

    /// The controller's feedback mode and how time runs: "polynomial feedback, real time".
    fn describe(system: &System) -> Result<String, BridgeError> {
        let feedback = scenario_of_vehicle(system, Self::PLANT, Self::CONTROLLER)?.controller.feedback;
        let time = match system.mode {
            Mode::Lockstep => "lock-step (virtual time)",
            Mode::Realtime => "real time",
        };
        Ok(format!("{} feedback, {time}", delphin2_mpc::Choice::name(feedback)))
    }
}

/// The outputs of model `M` from a payload, by the names of `M`'s table; `absent` if there is
/// no payload. A Real the payload lacks is NaN; an Integer it lacks (or holds as a non-finite
/// number) keeps its `absent` value.
fn outputs_of<M: Model>(payload: Option<&Payload>, absent: M::Outputs) -> M::Outputs {
    let Some(p) = payload else { return absent };
    let mut o = absent;
    for v in M::variables() {
        let value = p.values.get(v.name).copied();
        match (&v.access, value) {
            (Access::RealOutput { set, .. }, _) => set(&mut o, value.unwrap_or(f64::NAN)),
            (Access::IntegerOutput { set, .. }, Some(x)) if x.is_finite() => set(&mut o, x as i32),
            (Access::BooleanOutput { set, .. }, Some(x)) if x.is_finite() => set(&mut o, x != 0.0),
            _ => {}
        }
    }
    o
}

/// The scenario of one vehicle of a system: its plant and controller nodes.
fn scenario_of_vehicle(system: &System, plant_node: &str, controller_node: &str) -> Result<Scenario, BridgeError> {
    let mut s = Scenario::default();
    let table =
        |node: &str| system.nodes.get(node).map(|n| toml::Value::Table(n.parameters.clone().into_iter().collect()));
    if let Some(t) = table(plant_node) {
        s.plant = t.try_into().map_err(|e| invalid!("nodes.{plant_node}.parameters: {e}"))?;
    }
    if let Some(t) = table(controller_node) {
        s.controller = t.try_into().map_err(|e| invalid!("nodes.{controller_node}.parameters: {e}"))?;
        for (input, target) in [("z_ref", &mut s.run.z_ref), ("theta_ref", &mut s.run.theta_ref)] {
            if let Some(Wire::Constant(c)) = system.nodes[controller_node].inputs.get(input) {
                *target = *c;
            }
        }
    }
    s.controller.dt = system.step;
    s.run.duration = system.duration;
    if let Ok(plant) = system.node(plant_node) {
        // The whole-sample part of the delay (in real time the wall-clock delay, rounded),
        // and the network on top.
        s.run.delay_steps = match system.mode {
            Mode::Lockstep => plant.receive.delay_steps,
            Mode::Realtime => (plant.receive.delay * system.speed / system.step).round() as usize,
        };
        s.run.network = plant.receive.network;
    }
    if system.compensate_delay {
        s.controller.delay_compensation = system.delay_into(plant_node);
    }
    Ok(s)
}
