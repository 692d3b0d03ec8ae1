//! One node: an FMU in its own process, publishing all its outputs once per communication
//! step on `<prefix>/<node>/out` and reading the outputs its inputs are wired to.
//!
//! Whether a node publishes before or after it reads its inputs follows the FMU's model
//! structure: without direct feedthrough (the plant) it publishes first and then waits for
//! its inputs; with feedthrough (the controller) it reads its inputs, then publishes. That is
//! the Gauss–Seidel order of docs/model.md §3, so a lock-step run equals the in-process one.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use fmu_host::{FmuInstance, FmuLibrary, Kind, Value};
use serde::{Deserialize, Serialize};
use tokio::sync::mpsc::error::TryRecvError;
use zenoh::Wait;

pub use pool::{children_cpu_seconds, cpu_seconds, cpu_seconds_of, ProcessUse};

use crate::error::{failed, invalid, BridgeError};
use crate::flown::Flown;
use crate::net::{self, Out, Payload};
use crate::system::{Mode, System, Wire};
use crate::vehicle::Vehicle;

mod clock;
mod lockstep;
mod pool;
mod realtime;

#[derive(Debug, Default, Clone)]
pub struct NodeOptions {
    /// Join a running system: skip the start handshake, start at the first input received.
    pub join: bool,
    pub zenoh_config: Option<PathBuf>,
}

/// What a node saw, written as JSON for `zenoh-bridge run`.
#[derive(Debug, Default, Clone, Serialize, Deserialize)]
pub struct NodeReport {
    pub node: String,
    pub published: u64,
    pub received: u64,
    /// Samples dropped by the injected loss, by sequence number.
    pub dropped: Vec<u64>,
    /// Sequence numbers of this node's own samples that were answered (a wired sample with the
    /// same number arrived), and how long after publication \[s\]: sensor-to-actuation.
    pub answered: Vec<(u64, f64)>,
    /// Own samples never answered before the end.
    pub lost: u64,
    /// Answers that arrived after the step that should have used them.
    pub late: u64,
    /// Ticks that started more than one period after their deadline (real-time).
    pub missed_deadlines: u64,
    pub log: Vec<String>,
    /// What the process this node ran in used: the same in every report of one process.
    #[serde(default)]
    pub process: ProcessUse,
}

struct Wiring {
    /// Per source node: (input value reference, output name).
    from: BTreeMap<String, Vec<(u32, String)>>,
    constants: Vec<(String, f64)>,
}

/// One node: its FMU, its wiring and its inbox. A node is a task, not a thread: it waits for
/// its inputs without holding a thread, so a process's nodes share one pool (see [`run_nodes`]).
pub struct Node {
    name: String,
    system: Arc<System>,
    library: Arc<FmuLibrary>,
    parameters: Vec<(String, Value)>,
    wiring: Wiring,
    feedthrough: bool,
    real_outputs: Outputs,
    integer_outputs: Outputs,
    /// FMI 3.0 Boolean outputs.
    boolean_outputs: Outputs,
    session: zenoh::Session,
    out: Out,
    /// Samples of the wired sources, by source name (one subscriber per source key, so a
    /// node never receives its own samples or those it does not read). The subscriber's
    /// callback fills it and wakes the node's task.
    inbox: tokio::sync::mpsc::UnboundedReceiver<(String, Vec<u8>, u64)>,
    /// When the last sample `receive` returned arrived [ns, this host's clock].
    arrived_ns: u64,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    report: NodeReport,
    /// The last sample this node published, to send again while a lock-step wait is silent.
    last: Option<Payload>,
}

/// A node's parameters as its FMU declares them, with what the models of this project take
/// from the system itself (see [`Vehicle::system_parameters`]).
fn parameters_of(
    system: &System,
    name: &str,
    config: &crate::system::NodeConfig,
    library: &FmuLibrary,
) -> Result<Vec<(String, Value)>, BridgeError> {
    let mut parameters = Vec::new();
    for (k, v) in &config.parameters {
        parameters.push((k.clone(), toml_value(library, k, v)?));
    }
    Flown::system_parameters(system, name, library, &mut parameters);
    Ok(parameters)
}

/// Where each input comes from: another node's output, by source node, or a constant.
fn wiring_of(name: &str, config: &crate::system::NodeConfig, library: &FmuLibrary) -> Result<Wiring, BridgeError> {
    let mut from: BTreeMap<String, Vec<(u32, String)>> = BTreeMap::new();
    let mut constants = Vec::new();
    for (input, wire) in &config.inputs {
        let (vr, kind) = library.variable(input)?;
        if kind != Kind::Real {
            return Err(invalid!("input `{input}` of {name} is not a Real"));
        }
        match wire {
            Wire::From(src) => {
                from.entry(src.node.clone()).or_default().push((vr, src.output.clone()));
            }
            Wire::Constant(c) => constants.push((input.clone(), *c)),
        }
    }
    Ok(Wiring { from, constants })
}

/// The FMU's outputs (names and value references) by the type they are read as.
type Outputs = (Vec<String>, Vec<u32>);

fn outputs_of(library: &FmuLibrary) -> Result<(Outputs, Outputs, Outputs), BridgeError> {
    let (mut real, mut integer, mut boolean) =
        ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
    for o in library.names_with_causality("output") {
        let (vr, kind) = library.variable(&o)?;
        let slot = match kind {
            Kind::Real => &mut real,
            // FMI 3.0 flags; a payload carries them as 1 and 0, like FMI 2.0's Integers.
            Kind::Boolean => &mut boolean,
            _ => &mut integer,
        };
        slot.0.push(o);
        slot.1.push(vr);
    }
    Ok((real, integer, boolean))
}

impl Node {
    /// A node on `session` (one session carries every node of a process), its FMU from
    /// `library` (one load serves every node of a process that flies the same FMU).
    fn in_session(
        system: Arc<System>,
        name: &str,
        session: zenoh::Session,
        library: Arc<FmuLibrary>,
    ) -> Result<Self, BridgeError> {
        let config = system.node(name)?.clone();
        let parameters = parameters_of(&system, name, &config, &library)?;
        let wiring = wiring_of(name, &config, &library)?;
        let (real_outputs, integer_outputs, boolean_outputs) = outputs_of(&library)?;
        let feedthrough = library.has_feedthrough();
        let (tx, inbox) = tokio::sync::mpsc::unbounded_channel();
        let mut subscribers = Vec::new();
        for source in wiring.from.keys() {
            let (tx, source_name) = (tx.clone(), source.clone());
            let sub = session
                .declare_subscriber(system.output_key(source))
                .callback(move |sample| {
                    // Stamped on arrival, before the node gets to read it.
                    let _ = tx.send((source_name.clone(), sample.payload().to_bytes().into_owned(), net::now_ns()));
                })
                .wait()
                .map_err(|e| failed!("cannot subscribe to {source}: {e}"))?;
            subscribers.push(sub);
        }
        let out = Out::new(&session, system.output_key(name))?;
        Ok(Self {
            name: name.to_string(),
            report: NodeReport { node: name.to_string(), ..Default::default() },
            last: None,
            system,
            library,
            parameters,
            wiring,
            feedthrough,
            real_outputs,
            integer_outputs,
            boolean_outputs,
            session,
            out,
            inbox,
            arrived_ns: 0,
            _subscribers: subscribers,
        })
    }

    fn log(&mut self, t: f64, message: String) {
        eprintln!("[{}] t = {t:.2} s: {message}", self.name);
        self.report.log.push(format!("t = {t:.2} s: {message}"));
    }

    fn start_fmu(&self, start_time: f64) -> Result<FmuInstance, BridgeError> {
        let mut fmu = self.library.start(&self.name, &self.parameters, start_time)?;
        for (input, value) in &self.wiring.constants {
            fmu.set(input, Value::Real(*value))?;
        }
        Flown::check_node(&self.system, &self.name, &self.library, &mut fmu)?;
        Ok(fmu)
    }

    fn publish(&mut self, fmu: &mut FmuInstance, seq: u64, t: f64) -> Result<u64, BridgeError> {
        let mut reals = vec![0.0; self.real_outputs.1.len()];
        let mut ints = vec![0i32; self.integer_outputs.1.len()];
        fmu.get_reals(&self.real_outputs.1, &mut reals)?;
        if !ints.is_empty() {
            fmu.get_integers(&self.integer_outputs.1, &mut ints)?;
        }
        let mut flags = vec![false; self.boolean_outputs.1.len()];
        if !flags.is_empty() {
            fmu.get_booleans(&self.boolean_outputs.1, &mut flags)?;
        }
        let mut values = BTreeMap::new();
        for (n, v) in self.real_outputs.0.iter().zip(reals) {
            values.insert(n.clone(), v);
        }
        for (n, v) in self.integer_outputs.0.iter().zip(ints) {
            values.insert(n.clone(), v as f64);
        }
        for (n, v) in self.boolean_outputs.0.iter().zip(flags) {
            values.insert(n.clone(), f64::from(u8::from(v)));
        }
        let stamp_ns = net::now_ns();
        let payload = Payload { t, seq, stamp_ns, values };
        self.out.put(&payload)?;
        self.last = Some(payload);
        self.report.published += 1;
        Ok(stamp_ns)
    }

    /// Lock-step: the next sample from a wired source, sending this node's last sample again
    /// every [`RESEND`] while none comes, until `timeout`. At start a reader's subscription can
    /// reach this node's session after its first sample went out, and Zenoh sends a sample
    /// only where it knows a subscriber. A copy does no harm: a reader takes each sequence
    /// number once.
    async fn receive_or_resend(&mut self, timeout: Duration) -> Result<Option<(String, Payload)>, BridgeError> {
        let start = Instant::now();
        loop {
            match self.receive(RESEND.min(timeout.saturating_sub(start.elapsed()))).await? {
                Some(m) => return Ok(Some(m)),
                None if start.elapsed() >= timeout => return Ok(None),
                None => {
                    if let Some(last) = &self.last {
                        self.out.put(last)?;
                    }
                }
            }
        }
    }

    /// Sets the inputs wired from `source` to the values of its sample.
    fn apply(&self, fmu: &mut FmuInstance, source: &str, p: &Payload) -> Result<(), BridgeError> {
        let Some(wires) = self.wiring.from.get(source) else { return Ok(()) };
        let mut vrs = Vec::with_capacity(wires.len());
        let mut values = Vec::with_capacity(wires.len());
        for (vr, output) in wires {
            let v = *p.values.get(output).ok_or_else(|| failed!("sample {} of {source} has no `{output}`", p.seq))?;
            vrs.push(*vr);
            values.push(v);
        }
        Ok(fmu.set_reals(&vrs, &values)?)
    }

    /// The next sample from a wired source, with its source's name, or None after `timeout`
    /// (to the millisecond). The task sleeps while it waits: the subscriber's callback wakes it.
    async fn receive(&mut self, timeout: Duration) -> Result<Option<(String, Payload)>, BridgeError> {
        let got = match self.inbox.try_recv() {
            Ok(m) => Some(Some(m)),
            Err(TryRecvError::Empty) => tokio::time::timeout(timeout, self.inbox.recv()).await.ok(),
            Err(TryRecvError::Disconnected) => Some(None),
        };
        self.received(got)
    }

    /// [`Node::receive`] until the instant `at`, to the microsecond: a real-time node's tick.
    async fn receive_by(&mut self, at: Instant) -> Result<Option<(String, Payload)>, BridgeError> {
        let got = match self.inbox.try_recv() {
            Ok(m) => Some(Some(m)),
            Err(TryRecvError::Empty) => clock::by(at, self.inbox.recv()).await,
            Err(TryRecvError::Disconnected) => Some(None),
        };
        self.received(got)
    }

    /// What a wait for the inbox got: None (the wait ended first), the inbox closed, or a
    /// sample to decode.
    #[allow(clippy::type_complexity)]
    fn received(
        &mut self,
        got: Option<Option<(String, Vec<u8>, u64)>>,
    ) -> Result<Option<(String, Payload)>, BridgeError> {
        let Some(got) = got else { return Ok(None) };
        let (source, bytes, arrived_ns) = got.ok_or_else(|| failed!("the subscribers are gone"))?;
        self.report.received += 1;
        self.arrived_ns = arrived_ns;
        let p = net::decode(&bytes).map_err(|e| failed!("bad sample from {source}: {e}"))?;
        Ok(Some((source, p)))
    }

    async fn run(mut self, options: &NodeOptions) -> Result<NodeReport, BridgeError> {
        let timeout = Duration::from_secs_f64(self.system.input_timeout);
        if !options.join {
            let halt = std::sync::atomic::AtomicBool::new(false);
            net::handshake_async(&self.session, &self.system, &self.name, timeout, &halt).await?;
        }
        let result = match self.system.mode {
            Mode::Lockstep => self.lockstep().await,
            Mode::Realtime if self.feedthrough => self.realtime_driven().await,
            Mode::Realtime => self.realtime_clocked().await,
        };
        let report = std::mem::take(&mut self.report);
        // The report goes to the recorder too (it may run on another host), once the run ended.
        if let Ok(bytes) = serde_json::to_vec(&report) {
            if let Ok(p) = self
                .session
                .declare_publisher(self.system.report_key(&self.name))
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .wait()
            {
                for _ in 0..3 {
                    let _ = p.put(bytes.clone()).wait();
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            }
        }
        result.map(|_| report)
    }
}

/// A node's name and its report, or why it failed.
pub type NodeOutcome = (String, Result<NodeReport, BridgeError>);

/// The nodes `names` in this process on one Zenoh session (a fleet's plants, say): each node a
/// task on one pool of as many threads as the machine has cores. The main thread keeps the
/// real-time ticks (`clock.rs`); timeouts use tokio's timer. A node's FMU instance is only ever
/// called from its own task, one call at a time (FMI's rule). Nodes that fly the same FMU share
/// one load of it, unless it can be instantiated only once per process. A publication that finds
/// the session's send queue full holds its pool thread until the queue drains (Zenoh's
/// `Block`): back-pressure for the whole process, as the network is one for all its nodes. The
/// session's endpoints are those of the first node (a fleet's nodes share them). Each node's
/// report, or why it failed, by name.
pub fn run_nodes(system: &System, names: &[String], options: &NodeOptions) -> Result<Vec<NodeOutcome>, BridgeError> {
    let first = names.first().ok_or_else(|| invalid!("no node to run"))?;
    let zenoh_config = options.zenoh_config.clone().or_else(|| system.zenoh_config(first));
    let session = net::open(net::endpoints_of(system, names, zenoh_config.as_deref())?)?;
    let system = Arc::new(system.clone());
    let mut libraries: BTreeMap<PathBuf, Arc<FmuLibrary>> = BTreeMap::new();
    let mut nodes = Vec::with_capacity(names.len());
    for name in names {
        let path = system.fmu_path(name)?;
        // An FMU that can be instantiated only once per process gets a load of its own for
        // each node: its own unpacked copy, so its own globals, as in a process of its own.
        let library = match libraries.get(&path) {
            Some(l) => l.clone(),
            None => {
                let l = FmuLibrary::load(&path)?;
                if !l.once_per_process() {
                    libraries.insert(path, l.clone());
                }
                l
            }
        };
        nodes.push(Node::in_session(system.clone(), name, session.clone(), library)?);
    }
    let pool = pool::Pool::new()?;
    let (mut reports, usage) = pool.run(nodes.into_iter().map(|node| {
        let (name, options) = (node.name.clone(), options.clone());
        (name, async move { node.run(&options).await })
    }));
    for (_, report) in &mut reports {
        if let Ok(r) = report {
            r.process = usage;
        }
    }
    let _ = session.close().wait();
    Ok(reports)
}

/// How long a lock-step wait stays silent before the node sends its last sample again.
const RESEND: Duration = Duration::from_millis(100);

/// A parameter from the system file: integers and floats as they are, a choice parameter (the
/// controller's feedback mode) also by name.
fn toml_value(library: &FmuLibrary, name: &str, v: &toml::Value) -> Result<Value, BridgeError> {
    match v {
        toml::Value::Integer(i) => Ok(Value::Integer(*i)),
        toml::Value::Float(f) => Ok(Value::Real(*f)),
        toml::Value::Boolean(b) => Ok(Value::Integer(*b as i64)),
        toml::Value::String(s) => Flown::named_parameter(library, name, s).map(Value::Integer),
        other => Err(invalid!("parameter `{name}` = {other} is not a number")),
    }
}
