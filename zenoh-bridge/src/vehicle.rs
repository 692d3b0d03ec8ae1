//! What the bridge knows of the vehicle it flies, as one trait. The rest of the bridge (nodes,
//! recorder, runs, fleets, studies) works for any vehicle made of a plant FMU and a controller
//! FMU. `delphin2.rs` implements the trait for this project's two models, and `flown.rs` plugs
//! it in as [`crate::flown::Flown`]: the one place that names it.

use std::path::Path;

use fmu_host::{FmuInstance, FmuLibrary, Value};

use crate::error::BridgeError;
use crate::net::Payload;
use crate::system::System;

/// A vehicle: what its two FMUs need from a system, and what its record amounts to.
pub trait Vehicle {
    /// The name of the node that flies the vehicle: its record is the vehicle's trajectory,
    /// and a study delays what it receives. A fleet numbers it (`plant0`, `plant1`, …).
    const PLANT: &'static str;
    /// The name of the node that commands it.
    const CONTROLLER: &'static str;

    /// Parameters node `node` takes from the system rather than from its own table (a delay
    /// to compensate, say), added to `parameters`.
    fn system_parameters(system: &System, node: &str, library: &FmuLibrary, parameters: &mut Vec<(String, Value)>);

    /// Checks a node's started FMU against the system (its sample period, say).
    fn check_node(system: &System, node: &str, library: &FmuLibrary, fmu: &mut FmuInstance) -> Result<(), BridgeError>;

    /// A parameter given by name in a system file (`feedback = "polynomial"`).
    fn named_parameter(library: &FmuLibrary, parameter: &str, text: &str) -> Result<i64, BridgeError>;

    /// Every vehicle's parameters read and checked as its FMUs will take them, before any
    /// node is started.
    fn check_parameters(system: &System) -> Result<(), BridgeError>;

    /// The same system of one vehicle run in process, in virtual time: what a real-time run
    /// is compared with (the same settings and noise draws).
    fn simulate(system: &System) -> Result<cosim::Summary, BridgeError>;

    /// One vehicle's files in the formats of `cosim run`, in `dir`, from the recorded samples
    /// (`find(node, seq)`).
    fn files<'a>(
        system: &System,
        vehicle: &VehicleNodes,
        find: &dyn Fn(&str, u64) -> Option<&'a Payload>,
        dir: &Path,
    ) -> Result<cosim::Summary, BridgeError>;

    /// Sensor noise on the vehicle of nodes `plant` and `controller`: the seed of its noise,
    /// and if given its σ (the controller told it too).
    fn set_noise(
        system: &mut System,
        plant: &str,
        controller: &str,
        sigma: Option<f64>,
        seed: u64,
    ) -> Result<(), BridgeError>;

    /// The system's step, and the controller's sample period with it.
    fn set_step(system: &mut System, step: f64);

    /// What a study's title says the system flies.
    fn describe(system: &System) -> Result<String, BridgeError>;

    /// Vehicle i's nodes in a fleet.
    fn vehicle_nodes(i: usize) -> (String, String) {
        (format!("{}{i}", Self::PLANT), format!("{}{i}", Self::CONTROLLER))
    }

    /// The vehicles of a system: the plant and controller nodes (one vehicle, its files at the
    /// top of the run's folder: name ""), or each numbered pair of a fleet.
    fn vehicles(system: &System) -> Vec<VehicleNodes> {
        let (plant, controller) = (Self::PLANT, Self::CONTROLLER);
        if system.nodes.contains_key(plant) && system.nodes.contains_key(controller) {
            return vec![VehicleNodes { name: String::new(), plant: plant.into(), controller: controller.into() }];
        }
        (0..)
            .map(Self::vehicle_nodes)
            .take_while(|(p, c)| system.nodes.contains_key(p) && system.nodes.contains_key(c))
            .enumerate()
            .map(|(i, (plant, controller))| VehicleNodes { name: format!("vehicle{i}"), plant, controller })
            .collect()
    }
}

/// One vehicle of a system: its name (the folder of its files) and its two nodes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VehicleNodes {
    pub name: String,
    pub plant: String,
    pub controller: String,
}
