//! The system file: which FMUs run as nodes, how their inputs are wired, the time mode, the
//! network conditions, the key prefix and the Zenoh endpoints (docs/model.md §5).
//!
//! ```toml
//! prefix = "auv/delphin2"
//! step = 0.1
//! duration = 120.0
//! mode = "lockstep"            # or "realtime"
//!
//! [nodes.plant]
//! fmu = "../target/fmu/Delphin2DepthPitch.fmu"
//! listen = ["tcp/127.0.0.1:7447"]
//! parameters = { sigma_z = 1e-3, sigma_theta = 1e-3, seed = 0 }
//! inputs = { T_vf = "controller.T_vf", T_vr = "controller.T_vr" }
//! receive = { delay_steps = 0 }
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{invalid, BridgeError};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Virtual time: a node steps when the inputs for that step have arrived.
    #[default]
    Lockstep,
    /// Wall-clock paced; commands applied when they arrive.
    Realtime,
}

// The one list of the modes' names (the system file, `--mode`, the logs).
fmu_export::choices!(Mode, what: "mode", type_name: "Mode", {
    Lockstep => "lockstep", "virtual time: a node steps when the inputs for that step have arrived";
    Realtime => "realtime", "the wall clock: the plant ticks every step/speed seconds";
});

/// Network conditions injected on receive, at the receiving node.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Receive {
    /// Lock-step: the input used at step k is the one published at step k − delay_steps.
    pub delay_steps: usize,
    /// Real-time: fixed delay added to every sample [s of wall time].
    pub delay: f64,
    /// Real-time: uniform jitter of ± jitter added to the delay [s of wall time].
    pub jitter: f64,
    /// Real-time: probability of dropping a sample.
    pub loss: f64,
    /// Both modes: the network of `cosim run --delay` (delay in seconds of simulated time, any
    /// fraction of a step, jitter, loss, bursts, seed) on what this node receives; a sample
    /// takes effect where it arrives inside a step. Lock-step flies it in virtual time, bit
    /// for bit as `cosim`; real time waits each drawn delay out on the wall clock (÷ speed),
    /// with the same draws for the same seed.
    #[serde(skip_serializing_if = "cosim::network::Network::is_ideal")]
    pub network: cosim::network::Network,
}

/// An input wired to another node's output (`"plant.z_meas"` in a system file) or held at a
/// constant.
#[derive(Debug, Clone, PartialEq)]
pub enum Wire {
    From(Source),
    Constant(f64),
}

/// Another node's output: `node.output` in a system file, split once where it is read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Source {
    pub node: String,
    pub output: String,
}

impl Source {
    /// `node.output`, both parts non-empty (an output name may itself hold dots).
    pub fn parse(text: &str) -> Option<Source> {
        let (node, output) = text.split_once('.')?;
        (!node.is_empty() && !output.is_empty()).then(|| Source { node: node.into(), output: output.into() })
    }
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}", self.node, self.output)
    }
}

impl Serialize for Wire {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Wire::From(source) => s.collect_str(source),
            Wire::Constant(c) => s.serialize_f64(*c),
        }
    }
}

impl<'de> Deserialize<'de> for Wire {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged, expecting = "an input wired to \"node.output\" or held at a number")]
        enum Written {
            Source(String),
            Constant(f64),
        }
        match Written::deserialize(d)? {
            Written::Source(text) => Source::parse(&text)
                .map(Wire::From)
                .ok_or_else(|| serde::de::Error::custom(format!("wire {text:?}: expected \"node.output\""))),
            Written::Constant(c) => Ok(Wire::Constant(c)),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeConfig {
    /// The FMU, relative to the system file.
    pub fmu: PathBuf,
    #[serde(default)]
    pub parameters: BTreeMap<String, toml::Value>,
    #[serde(default)]
    pub inputs: BTreeMap<String, Wire>,
    #[serde(default)]
    pub receive: Receive,
    #[serde(default)]
    pub listen: Vec<String>,
    #[serde(default)]
    pub connect: Vec<String>,
    /// Real-time: how long the last command is held when commands stop [s of wall time].
    #[serde(default = "default_hold_timeout")]
    pub hold_timeout: f64,
    /// Real-time: inputs applied after `hold_timeout` without commands.
    #[serde(default)]
    pub safe_inputs: BTreeMap<String, f64>,
    /// Zenoh json5 config file for this node (overrides the endpoints above).
    #[serde(default)]
    pub zenoh_config: Option<PathBuf>,
}

fn default_hold_timeout() -> f64 {
    0.5
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecorderConfig {
    pub listen: Vec<String>,
    pub connect: Vec<String>,
    pub zenoh_config: Option<PathBuf>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct System {
    #[serde(default = "default_prefix")]
    pub prefix: String,
    #[serde(default = "default_step")]
    pub step: f64,
    #[serde(default = "default_duration")]
    pub duration: f64,
    #[serde(default)]
    pub mode: Mode,
    /// Real-time: simulated seconds per wall-clock second.
    #[serde(default = "one")]
    pub speed: f64,
    /// Seed of the injected jitter and loss.
    #[serde(default)]
    pub seed: u64,
    /// Lock-step: how long a node waits for an input before it gives up \[s\].
    #[serde(default = "default_input_timeout")]
    pub input_timeout: f64,
    /// The controller node predicts over the command delay of the node it drives (sets the
    /// FMU's `delay_compensation` from that node's receive delay).
    #[serde(default)]
    pub compensate_delay: bool,
    /// A Zenoh router every node and the recorder connect to as clients (`"tcp/HOST:7447"`);
    /// then their own `listen`/`connect` are not used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub router: Option<String>,
    pub nodes: BTreeMap<String, NodeConfig>,
    /// Vehicles made from the `plant` and `controller` nodes (expanded by `fleet::read`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fleet: Option<Fleet>,
    #[serde(default)]
    pub recorder: RecorderConfig,
    /// Mutual TLS and access rules derived from the wiring (`security.rs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub security: Option<Security>,
    /// Where the file was read from; FMU paths are relative to it.
    #[serde(skip)]
    pub dir: PathBuf,
}

/// The `[fleet]` table: vehicles made from the `plant` and `controller` nodes (the expansion is
/// `fleet::expand`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fleet {
    /// Vehicles, each a copy of the template's plant and controller.
    pub count: usize,
    /// Vehicle i's sensor noise is seeded `seed + i`.
    #[serde(default)]
    pub seed: u64,
    /// σ_n of the first and of the last vehicle (both sensors, and the controller's noise
    /// model), spread evenly in between; absent: the template's own.
    #[serde(default)]
    pub sigma: Option<[f64; 2]>,
}

/// The `[security]` table (or `--keystore`): every process a TLS client of the router with its
/// own certificate, and the router's rules derived from the wiring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Security {
    /// The folder `zenoh-bridge keys` wrote, relative to the system file.
    pub keystore: PathBuf,
}

fn default_prefix() -> String {
    "auv/delphin2".into()
}
fn default_step() -> f64 {
    delphin2_facts::RUN.step
}
fn default_duration() -> f64 {
    delphin2_facts::RUN.stop - delphin2_facts::RUN.start
}
fn one() -> f64 {
    1.0
}
fn default_input_timeout() -> f64 {
    20.0
}

/// The name the recorder uses for itself.
pub const RECORDER: &str = "recorder";

impl System {
    /// A system file as written, a `[fleet]` table not yet expanded.
    pub fn template(path: &Path) -> Result<Self, BridgeError> {
        let text =
            std::fs::read_to_string(path).map_err(|e| invalid!("cannot read system file {}: {e}", path.display()))?;
        let mut s: System = toml::from_str(&text).map_err(|e| {
            invalid!("invalid system file {}: {}", path.display(), cosim::scenario::toml_error(&text, &e))
        })?;
        s.dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(s)
    }

    pub fn fmu_path(&self, node: &str) -> Result<PathBuf, BridgeError> {
        let n = self.node(node)?;
        Ok(if n.fmu.is_absolute() { n.fmu.clone() } else { self.dir.join(&n.fmu) })
    }

    pub fn node(&self, name: &str) -> Result<&NodeConfig, BridgeError> {
        self.nodes.get(name).ok_or_else(|| {
            invalid!(
                "the system has no node `{name}` (nodes: {})",
                self.nodes.keys().cloned().collect::<Vec<_>>().join(", ")
            )
        })
    }

    pub fn samples(&self) -> usize {
        (self.duration / self.step).round() as usize
    }

    pub fn validate(&self) -> Result<(), BridgeError> {
        if !(self.step.is_finite() && self.step > 0.0) {
            return Err(invalid!("`step` = {} must be finite and > 0", self.step));
        }
        let ratio = self.duration / self.step;
        if !(self.duration.is_finite() && self.duration > 0.0) || (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0)
        {
            return Err(invalid!(
                "`duration` = {} must be > 0 and a whole number of steps of {}",
                self.duration,
                self.step
            ));
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(invalid!("`speed` = {} must be finite and > 0", self.speed));
        }
        if self.prefix.is_empty()
            || self.prefix.contains(['*', '$', '?', '#'])
            || self.prefix.starts_with('/')
            || self.prefix.ends_with('/')
        {
            return Err(invalid!("`prefix` = {:?} is not a plain key expression", self.prefix));
        }
        if self.nodes.is_empty() {
            return Err(invalid!("the system has no [nodes]"));
        }
        if let Some(router) = &self.router {
            if !router.contains('/') {
                return Err(invalid!("`router` = {router:?}: expected an endpoint like \"tcp/HOST:7447\""));
            }
            let peers = self.nodes.iter().map(|(n, c)| (n.as_str(), &c.listen, &c.connect)).chain(std::iter::once((
                RECORDER,
                &self.recorder.listen,
                &self.recorder.connect,
            )));
            for (name, listen, connect) in peers {
                if !listen.is_empty() || !connect.is_empty() {
                    return Err(invalid!(
                        "{name}: with `router` every node and the recorder are its clients; drop their \
                         `listen` and `connect`"
                    ));
                }
            }
        }
        for (name, n) in &self.nodes {
            self.validate_node(name, n)?;
        }
        if self.security.is_some() {
            self.validate_security()?;
        }
        Ok(())
    }

    /// What a keystore rules out: a router reached without certificates (plain TCP or UDP), and
    /// json5 files of one's own (the keystore makes every process's Zenoh config).
    fn validate_security(&self) -> Result<(), BridgeError> {
        if let Some(router) = self.router.as_deref().filter(|r| !crate::security::is_secure_endpoint(r)) {
            return Err(invalid!(
                "`router` = {router:?}: with a keystore every process reaches the router with its certificate; \
                 write it as \"quic/HOST:PORT\" (or \"tls/HOST:PORT\")"
            ));
        }
        if self.nodes.contains_key(crate::security::ROUTER) {
            return Err(invalid!("with a keystore `router` is the router's name: rename the node `router`"));
        }
        let configs = self.nodes.iter().map(|(n, c)| (n.as_str(), &c.zenoh_config));
        for (name, config) in configs.chain(std::iter::once((RECORDER, &self.recorder.zenoh_config))) {
            if config.is_some() {
                return Err(invalid!(
                    "{name}: with a keystore the Zenoh config of every process is made from it; drop `zenoh_config`"
                ));
            }
        }
        Ok(())
    }

    /// One node's name, wires and conditions (the checks of [`System::validate`] per node).
    fn validate_node(&self, name: &str, n: &NodeConfig) -> Result<(), BridgeError> {
        if name == RECORDER || name.contains(['/', '*', '.']) {
            return Err(invalid!("node name `{name}` is reserved or not a plain key chunk"));
        }
        for (input, wire) in &n.inputs {
            if let Wire::From(src) = wire {
                self.node(&src.node).map_err(|e| invalid!("nodes.{name}.inputs.{input}: {e}"))?;
            }
        }
        let r = &n.receive;
        for (what, v) in [("delay", r.delay), ("jitter", r.jitter)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid!("nodes.{name}.receive.{what} = {v} must be finite and >= 0"));
            }
        }
        if !(0.0..1.0).contains(&r.loss) {
            return Err(invalid!("nodes.{name}.receive.loss = {} must be in [0, 1)", r.loss));
        }
        if self.mode == Mode::Lockstep && (r.loss > 0.0 || r.delay > 0.0 || r.jitter > 0.0) {
            return Err(invalid!(
                "nodes.{name}.receive: lock-step takes `delay_steps` and `network`; delay, jitter \
                 and loss are real-time conditions"
            ));
        }
        if self.mode == Mode::Realtime && r.delay_steps > 0 {
            return Err(invalid!(
                "nodes.{name}.receive.delay_steps is a lock-step condition; in real time give \
                 network.delay (simulated s) or delay (wall s)"
            ));
        }
        if let Some((what, v, why)) = r.network.invalid() {
            return Err(invalid!("nodes.{name}.receive.network.{what} = {v} {why}"));
        }
        if !(n.hold_timeout.is_finite() && n.hold_timeout > 0.0) {
            return Err(invalid!("nodes.{name}.hold_timeout = {} must be finite and > 0", n.hold_timeout));
        }
        Ok(())
    }

    /// Every participant of the start handshake: the nodes and the recorder.
    pub fn participants(&self) -> Vec<String> {
        self.nodes.keys().cloned().chain(std::iter::once(RECORDER.to_string())).collect()
    }

    /// Whom `who` waits for in the start handshake, itself included: the recorder waits for
    /// every node; a node for the nodes it reads, the nodes that read it, and the recorder.
    pub fn waits_for(&self, who: &str) -> Vec<String> {
        if who == RECORDER {
            return self.participants();
        }
        let reads =
            |n: &NodeConfig, source: &str| n.inputs.values().any(|w| matches!(w, Wire::From(s) if s.node == source));
        let mut peers: std::collections::BTreeSet<String> = [who.to_string(), RECORDER.to_string()].into();
        if let Some(me) = self.nodes.get(who) {
            peers.extend(self.nodes.keys().filter(|n| reads(me, n)).cloned());
        }
        peers.extend(self.nodes.iter().filter(|(_, n)| reads(n, who)).map(|(name, _)| name.clone()));
        peers.into_iter().collect()
    }

    pub fn output_key(&self, node: &str) -> String {
        format!("{}/{node}/out", self.prefix)
    }

    pub fn report_key(&self, node: &str) -> String {
        format!("{}/{node}/report", self.prefix)
    }

    pub fn ready_key(&self, node: &str) -> String {
        format!("{}/{node}/ready", self.prefix)
    }

    /// The samples of delay on the command path into `node` that a compensating controller is
    /// told: the whole-sample delay and the network's delay, rounded to samples.
    pub fn delay_into(&self, node: &str) -> usize {
        self.nodes.get(node).map_or(0, |n| {
            let whole = match self.mode {
                Mode::Lockstep => n.receive.delay_steps,
                Mode::Realtime => (n.receive.delay * self.speed / self.step).round() as usize,
            };
            cosim::network::known_delay_steps(whole, n.receive.network.delay, self.step)
        })
    }
}

impl System {
    /// A node's (or the recorder's) json5 file from the system file, relative to it.
    pub fn zenoh_config(&self, who: &str) -> Option<PathBuf> {
        let c = if who == RECORDER {
            self.recorder.zenoh_config.clone()
        } else {
            self.nodes.get(who)?.zenoh_config.clone()
        }?;
        Some(if c.is_absolute() { c } else { self.dir.join(c) })
    }

    /// The keystore's folder, relative to the system file, if the system is secured.
    pub fn keystore(&self) -> Option<PathBuf> {
        let k = &self.security.as_ref()?.keystore;
        Some(if k.is_absolute() { k.clone() } else { self.dir.join(k) })
    }

    /// One line saying what a process will run, for its log.
    pub fn describe(&self) -> String {
        let net = match (&self.router, self.security.is_some()) {
            (Some(r), false) => format!("clients of the router {r}"),
            (Some(r), true) => format!("clients of the router {r}, mutual TLS and access rules"),
            (None, _) => "peers".into(),
        };
        format!(
            "{:?}, step {} s, duration {} s, speed {}, prefix {}, nodes {}, {net}",
            self.mode,
            self.step,
            self.duration,
            self.speed,
            self.prefix,
            self.nodes.keys().cloned().collect::<Vec<_>>().join(", ")
        )
    }
}

/// Adds `offset` to the port of every tcp/udp/tls endpoint of the system.
pub fn shift_ports(s: &mut System, offset: u16) -> Result<(), BridgeError> {
    let shift = |ep: &mut String| -> Result<(), BridgeError> {
        if let Some((head, port)) = ep.rsplit_once(':') {
            if let Ok(p) = port.parse::<u16>() {
                let shifted = p.checked_add(offset).ok_or_else(|| invalid!("port {p} + {offset} overflows"))?;
                *ep = format!("{head}:{shifted}");
            }
        }
        Ok(())
    };
    for n in s.nodes.values_mut() {
        for ep in n.listen.iter_mut().chain(n.connect.iter_mut()) {
            shift(ep)?;
        }
    }
    for ep in s.recorder.listen.iter_mut().chain(s.recorder.connect.iter_mut()).chain(s.router.iter_mut()) {
        shift(ep)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests;
