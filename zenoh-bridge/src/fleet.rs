//! Fleets: a system file's `plant` and `controller` as the template of N vehicles. A `[fleet]`
//! table expands them to `plant0`, `controller0`, … with each pair wired to itself, vehicle i's
//! noise seeded `seed + i` (and its plant's network, if any, `network.seed + i`) and, if asked,
//! its σ_n spread evenly over the fleet. `read` reads a system file with its fleet expanded;
//! the vehicles of a system and their node names are `vehicle.rs`'s (`vehicles`).

use std::path::Path;

use crate::error::{invalid, BridgeError};
use crate::flown::Flown;
use crate::system::{Source, System, Wire};
use crate::vehicle::Vehicle;

/// Most vehicles a fleet takes: far beyond what one machine runs, a guard against a typo.
pub const MAX_VEHICLES: usize = 10_000;

/// Reads a system file, its `[fleet]` expanded to its vehicles; call
/// [`System::validate`] once any overrides are applied.
pub fn read(path: &Path) -> Result<System, BridgeError> {
    let mut s = System::template(path)?;
    expand(&mut s).map_err(|e| invalid!("invalid system file {}: {e}", path.display()))?;
    Ok(s)
}

/// Expands `system.fleet` into its vehicles' nodes (and clears it, so the expanded system
/// written for the nodes' processes is read as it is).
pub fn expand(system: &mut System) -> Result<(), BridgeError> {
    let Some(fleet) = system.fleet.take() else { return Ok(()) };
    if !(1..=MAX_VEHICLES).contains(&fleet.count) {
        return Err(invalid!("fleet.count = {} must be within 1 … {MAX_VEHICLES}", fleet.count));
    }
    if let Some([a, b]) = fleet.sigma {
        if !(a.is_finite() && b.is_finite() && a >= 0.0 && b >= 0.0) {
            return Err(invalid!("fleet.sigma = [{a}, {b}] must be two finite values >= 0"));
        }
    }
    let mut template = Vec::new();
    let (plant_node, controller_node) = (Flown::PLANT, Flown::CONTROLLER);
    for name in [plant_node, controller_node] {
        let node = system.nodes.remove(name).ok_or_else(|| {
            invalid!("a [fleet] needs the template nodes `{plant_node}` and `{controller_node}`; there is no `{name}`")
        })?;
        if !node.listen.is_empty() || !node.connect.is_empty() {
            return Err(invalid!(
                "nodes.{name}: a fleet's nodes are wired by `run` (or a `router`), not by fixed \
                endpoints: drop its `listen` and `connect`"
            ));
        }
        template.push(node);
    }
    for i in 0..fleet.count {
        let (plant, controller) = Flown::vehicle_nodes(i);
        let rename = |wire: &Wire| match wire {
            Wire::From(src) => {
                let node = match src.node.as_str() {
                    n if n == plant_node => plant.as_str(),
                    n if n == controller_node => controller.as_str(),
                    other => other,
                };
                Wire::From(Source { node: node.into(), output: src.output.clone() })
            }
            c => c.clone(),
        };
        let mut nodes = template.clone();
        for n in &mut nodes {
            n.inputs = n.inputs.iter().map(|(k, w)| (k.clone(), rename(w))).collect();
        }
        let sigma =
            fleet
                .sigma
                .map(|[a, b]| if fleet.count > 1 { a + (b - a) * i as f64 / (fleet.count - 1) as f64 } else { a });
        // Each vehicle its own noise and its own network draws.
        nodes[0].receive.network.seed = nodes[0].receive.network.seed.wrapping_add(i as u64);
        let mut nodes = nodes.into_iter();
        system.nodes.insert(plant.clone(), nodes.next().expect("two"));
        system.nodes.insert(controller.clone(), nodes.next().expect("two"));
        Flown::set_noise(system, &plant, &controller, sigma, fleet.seed + i as u64)?;
    }
    Ok(())
}

/// The wall time between the instants a fleet's real-time clocks tick at. Vehicles that tick
/// together send their samples together, and Zenoh carries them in one batch; a millisecond
/// keeps a tick's queue short (at 100 Hz, ten instants a period) and saves most of the
/// wake-ups of an instant a vehicle.
pub const PHASE_SLOT: f64 = 1e-3;

/// Where in the period a fleet vehicle's real-time clock ticks, in [0, 1): node `stemI` of N
/// nodes `stem0` … `stem(N-1)` ticks in slot ⌊i·S/N⌋ of the period's S slots, S = min(N,
/// period / [`PHASE_SLOT`]); 0 for any other node.
pub fn phase(system: &System, node: &str) -> f64 {
    let stem = node.trim_end_matches(|c: char| c.is_ascii_digit());
    let (Ok(i), false) = (node[stem.len()..].parse::<usize>(), stem.is_empty()) else { return 0.0 };
    let n = (0..).take_while(|k| system.nodes.contains_key(&format!("{stem}{k}"))).count();
    let period = system.step / system.speed;
    // (A hair over the quotient: 0.1 s / 10.000000000000002 is still ten slots.)
    let slots = n.min(((period / PHASE_SLOT + 1e-6).floor() as usize).max(1));
    if i < n {
        (i * slots / n) as f64 / slots as f64
    } else {
        0.0
    }
}

/// `name` as a stem and its trailing number (`plant12` → `plant`), if it has both.
pub fn numbered(name: &str) -> Option<&str> {
    let stem = name.trim_end_matches(|c: char| c.is_ascii_digit());
    (!stem.is_empty() && stem.len() < name.len()).then_some(stem)
}

/// The processes `run` starts, each as (the `--node` argument, its nodes): nodes that differ
/// only by a trailing number and reach the network alike (the same `listen`, `connect` and
/// `zenoh_config`: one session serves them all) share one, `plant0,plant1,…`; every other node
/// has its own.
pub fn processes(system: &System) -> Vec<(String, Vec<String>)> {
    let mut groups: std::collections::BTreeMap<String, Vec<String>> = std::collections::BTreeMap::new();
    for name in system.nodes.keys() {
        let key = numbered(name).map_or_else(|| name.clone(), |stem| format!("{stem}*"));
        groups.entry(key).or_default().push(name.clone());
    }
    let reach = |n: &str| {
        let c = &system.nodes[n];
        (c.listen.clone(), c.connect.clone(), c.zenoh_config.clone())
    };
    let mut out = Vec::new();
    for (_, names) in groups {
        if names.iter().all(|n| reach(n) == reach(&names[0])) {
            out.push((names.join(","), names));
        } else {
            out.extend(names.into_iter().map(|n| (n.clone(), vec![n])));
        }
    }
    out
}

/// The nodes a `--node` argument names: a name, a comma-separated list of names, or a stem
/// and `*` (every node of that stem and a trailing number: `plant*` is plant0, plant1, …).
pub fn matching(system: &System, pattern: &str) -> Result<Vec<String>, BridgeError> {
    let names: Vec<String> = match pattern.strip_suffix('*') {
        Some(stem) => system.nodes.keys().filter(|n| numbered(n) == Some(stem)).cloned().collect(),
        None => {
            let listed: Vec<String> = pattern.split(',').map(str::to_string).collect();
            for n in &listed {
                system.node(n)?;
            }
            listed
        }
    };
    if names.is_empty() {
        system.node(pattern)?; // the error that lists the nodes
    }
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fleet(extra: &str) -> Result<System, BridgeError> {
        let text = format!(
            "[fleet]\n{extra}\n[nodes.plant]\nfmu = \"p.fmu\"\ninputs = {{ T_vf = \"controller.T_vf\" }}\n\
             [nodes.controller]\nfmu = \"c.fmu\"\ninputs = {{ z = \"plant.z_meas\", z_ref = 1.0 }}\n"
        );
        let mut s: System = toml::from_str(&text).map_err(|e| invalid!("{e}"))?;
        expand(&mut s)?;
        s.validate().map(|_| s)
    }

    #[test]
    fn a_fleet_expands_to_pairs_wired_to_themselves_with_their_seeds_and_sigmas() {
        let s = fleet("count = 3\nseed = 10\nsigma = [0.0, 1e-3]").unwrap();
        assert_eq!(
            s.nodes.keys().collect::<Vec<_>>(),
            ["controller0", "controller1", "controller2", "plant0", "plant1", "plant2"]
        );
        assert_eq!(s.nodes["controller2"].inputs["z"], Wire::From(Source::parse("plant2.z_meas").unwrap()));
        assert_eq!(s.nodes["controller2"].inputs["z_ref"], Wire::Constant(1.0));
        assert_eq!(s.nodes["plant1"].inputs["T_vf"], Wire::From(Source::parse("controller1.T_vf").unwrap()));
        assert_eq!(s.nodes["plant1"].parameters["seed"], toml::Value::Integer(11));
        assert_eq!(s.nodes["plant1"].parameters["sigma_z"], toml::Value::Float(5e-4));
        assert_eq!(
            s.nodes["controller0"].parameters["sigma_z_model"],
            toml::Value::Float(cosim::scenario::KALMAN_SIGMA_FLOOR)
        );
        let v = Flown::vehicles(&s);
        assert_eq!(v.len(), 3);
        assert_eq!(
            (v[2].name.as_str(), v[2].plant.as_str(), v[2].controller.as_str()),
            ("vehicle2", "plant2", "controller2")
        );
        assert_eq!(
            processes(&s),
            [
                (
                    "controller0,controller1,controller2".to_string(),
                    vec!["controller0".to_string(), "controller1".into(), "controller2".into()]
                ),
                ("plant0,plant1,plant2".to_string(), vec!["plant0".to_string(), "plant1".into(), "plant2".into()])
            ]
        );
        assert_eq!(matching(&s, "plant*").unwrap().len(), 3);
        assert_eq!(matching(&s, "plant0,plant2").unwrap(), ["plant0", "plant2"]);
        assert!(matching(&s, "plant0,plant9").unwrap_err().to_string().contains("no node `plant9`"));
        assert_eq!([phase(&s, "plant0"), phase(&s, "plant2"), phase(&s, "controller1")], [0.0, 2.0 / 3.0, 1.0 / 3.0]);
        assert_eq!(matching(&s, "plant1").unwrap(), ["plant1"]);
        assert!(matching(&s, "plnt*").unwrap_err().to_string().contains("no node `plnt*`"));
    }

    #[test]
    fn a_large_fleet_ticks_a_millisecond_apart() {
        let mut s = fleet("count = 25").unwrap();
        let phases = |s: &System| (0..25).map(|i| phase(s, &format!("plant{i}"))).collect::<Vec<f64>>();
        // 10 ms a period (100 Hz as the bench sets it): ten instants, 1 ms apart.
        s.speed = 100.0 * s.step;
        let at_100_hz = phases(&s);
        let mut slots = at_100_hz.clone();
        slots.dedup();
        assert_eq!(slots, (0..10).map(|k| k as f64 / 10.0).collect::<Vec<_>>());
        assert_eq!([at_100_hz[2], at_100_hz[3], at_100_hz[24]], [0.0, 0.1, 0.9]);
        // 100 ms a period: a slot a vehicle; 1 ms a period: all together.
        s.speed = s.step / 0.1;
        assert_eq!(phases(&s)[24], 24.0 / 25.0);
        s.speed = s.step / 0.001;
        assert!(phases(&s).iter().all(|p| *p == 0.0));
    }

    #[test]
    fn only_numbered_nodes_that_reach_the_network_alike_share_a_process() {
        let text = "[nodes.plant]\nfmu = \"p.fmu\"\n[nodes.plant2]\nfmu = \"p.fmu\"\n[nodes.plant_log]\nfmu \
                    = \"p.fmu\"\n\
                    [nodes.sensor1]\nfmu = \"s.fmu\"\nlisten = [\"tcp/127.0.0.1:7001\"]\n[nodes.sensor2]\nfmu \
                    = \"s.fmu\"\nlisten = [\"tcp/127.0.0.1:7002\"]\n";
        let s: System = toml::from_str(text).unwrap();
        let p: Vec<String> = processes(&s).into_iter().map(|(arg, _)| arg).collect();
        assert_eq!(p, ["plant", "plant2", "plant_log", "sensor1", "sensor2"]);
        assert_eq!(matching(&s, "plant*").unwrap(), ["plant2"]);
    }

    #[test]
    fn a_bad_fleet_is_a_clear_error() {
        assert!(fleet("count = 0").unwrap_err().to_string().contains("fleet.count = 0"));
        assert!(fleet("count = 2\nsigma = [-1.0, 0.0]").unwrap_err().to_string().contains("fleet.sigma"));
        let text = "[fleet]\ncount = 2\n[nodes.plant]\nfmu = \"p.fmu\"\nlisten = \
            [\"tcp/127.0.0.1:7447\"]\n[nodes.controller]\nfmu = \"c.fmu\"\n";
        let mut s: System = toml::from_str(text).unwrap();
        assert!(expand(&mut s).unwrap_err().to_string().contains("drop its `listen` and `connect`"));
    }
}
