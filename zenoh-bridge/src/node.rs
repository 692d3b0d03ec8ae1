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
use zenoh::Wait;

use crate::net::{self, Conditions, Out, Payload};
use crate::system::{Mode, System, Wire};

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
    /// same number arrived), and how long after publication [s]: sensor-to-actuation.
    pub answered: Vec<(u64, f64)>,
    /// Own samples never answered before the end.
    pub lost: u64,
    /// Answers that arrived after the step that should have used them.
    pub late: u64,
    /// Ticks that started more than one period after their deadline (real-time).
    pub missed_deadlines: u64,
    pub log: Vec<String>,
}

struct Wiring {
    /// Per source node: (input value reference, output name).
    from: BTreeMap<String, Vec<(u32, String)>>,
    constants: Vec<(String, f64)>,
}

pub struct Node {
    name: String,
    system: System,
    library: Arc<FmuLibrary>,
    parameters: Vec<(String, Value)>,
    wiring: Wiring,
    feedthrough: bool,
    real_outputs: (Vec<String>, Vec<u32>),
    integer_outputs: (Vec<String>, Vec<u32>),
    session: zenoh::Session,
    out: Out,
    /// Samples of the wired sources, by source name (one subscriber per source key, so a
    /// node never receives its own samples or those it does not read).
    inbox: std::sync::mpsc::Receiver<(String, Vec<u8>, u64)>,
    /// When the last sample `receive` returned arrived [ns, this host's clock].
    arrived_ns: u64,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    report: NodeReport,
}

impl Node {
    pub fn new(system: System, name: &str, options: &NodeOptions) -> Result<Self, String> {
        let config = system.node(name)?.clone();
        let library = FmuLibrary::load(&system.fmu_path(name)?)?;
        let mut parameters = Vec::new();
        for (k, v) in &config.parameters {
            parameters.push((k.clone(), toml_value(&library, k, v)?));
        }
        if system.compensate_delay && library.variable("delay_compensation").is_ok() {
            // Predict over the delay of the command path into the nodes this one drives.
            let d = system
                .nodes
                .iter()
                .filter(|(_, n)| {
                    n.inputs.values().any(|w| matches!(w, Wire::From(s) if s.starts_with(&format!("{name}."))))
                })
                .map(|(n, _)| system.delay_into(n))
                .max()
                .unwrap_or(0);
            parameters.retain(|(k, _)| k != "delay_compensation");
            parameters.push(("delay_compensation".into(), Value::Integer(d as i64)));
        }
        let mut from: BTreeMap<String, Vec<(u32, String)>> = BTreeMap::new();
        let mut constants = Vec::new();
        for (input, wire) in &config.inputs {
            let (vr, kind) = library.variable(input)?;
            if kind != Kind::Real {
                return Err(format!("input `{input}` of {name} is not a Real"));
            }
            match wire {
                Wire::From(src) => {
                    let (node, output) = src.split_once('.').expect("validated");
                    from.entry(node.to_string()).or_default().push((vr, output.to_string()));
                }
                Wire::Constant(c) => constants.push((input.clone(), *c)),
            }
        }
        let outputs = library.names_with_causality("output");
        let (mut real_outputs, mut integer_outputs) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
        for o in outputs {
            let (vr, kind) = library.variable(&o)?;
            let slot = if kind == Kind::Real { &mut real_outputs } else { &mut integer_outputs };
            slot.0.push(o);
            slot.1.push(vr);
        }
        let feedthrough = library.has_feedthrough();
        let zenoh_config = options.zenoh_config.clone().or(system.zenoh_config(name));
        let session = net::open(system.endpoints(name, zenoh_config.as_deref())?)?;
        let (tx, inbox) = std::sync::mpsc::channel();
        let mut subscribers = Vec::new();
        for source in from.keys() {
            let (tx, source_name) = (tx.clone(), source.clone());
            let sub = session
                .declare_subscriber(system.output_key(source))
                .callback(move |sample| {
                    // Stamped on arrival, before the node gets to read it.
                    let _ = tx.send((source_name.clone(), sample.payload().to_bytes().into_owned(), net::now_ns()));
                })
                .wait()
                .map_err(|e| format!("cannot subscribe to {source}: {e}"))?;
            subscribers.push(sub);
        }
        let out = Out::new(&session, system.output_key(name))?;
        Ok(Self {
            name: name.to_string(),
            report: NodeReport { node: name.to_string(), ..Default::default() },
            system,
            library,
            parameters,
            wiring: Wiring { from, constants },
            feedthrough,
            real_outputs,
            integer_outputs,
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

    fn start_fmu(&self, start_time: f64) -> Result<FmuInstance, String> {
        let mut fmu = self.library.start(&self.name, &self.parameters, start_time)?;
        for (input, value) in &self.wiring.constants {
            fmu.set(input, Value::Real(*value))?;
        }
        // A sampled FMU (one with a `dt` parameter, the controller) must sample at the
        // system's step, or lock-step would ask it to skip samples or step between them.
        if let Ok((vr, Kind::Real)) = self.library.variable("dt") {
            let mut dt = [0.0];
            fmu.get_reals(&[vr], &mut dt)?;
            if (dt[0] - self.system.step).abs() > 1e-9 * self.system.step {
                return Err(format!("{}: the FMU's `dt` = {} s does not match the system's `step` = {} s; set both (parameters = {{ dt = {} }})", self.name, dt[0], self.system.step, self.system.step));
            }
        }
        Ok(fmu)
    }

    fn publish(&mut self, fmu: &mut FmuInstance, seq: u64, t: f64) -> Result<u64, String> {
        let mut reals = vec![0.0; self.real_outputs.1.len()];
        let mut ints = vec![0i32; self.integer_outputs.1.len()];
        fmu.get_reals(&self.real_outputs.1, &mut reals)?;
        fmu.get_integers(&self.integer_outputs.1, &mut ints)?;
        let mut values = BTreeMap::new();
        for (n, v) in self.real_outputs.0.iter().zip(reals) {
            values.insert(n.clone(), v);
        }
        for (n, v) in self.integer_outputs.0.iter().zip(ints) {
            values.insert(n.clone(), v as f64);
        }
        let stamp_ns = net::now_ns();
        self.out.put(&Payload { t, seq, stamp_ns, values })?;
        self.report.published += 1;
        Ok(stamp_ns)
    }

    /// Sets the inputs wired from `source` to the values of its sample.
    fn apply(&self, fmu: &mut FmuInstance, source: &str, p: &Payload) -> Result<(), String> {
        let Some(wires) = self.wiring.from.get(source) else { return Ok(()) };
        let mut vrs = Vec::with_capacity(wires.len());
        let mut values = Vec::with_capacity(wires.len());
        for (vr, output) in wires {
            let v = *p.values.get(output).ok_or_else(|| format!("sample {} of {source} has no `{output}`", p.seq))?;
            vrs.push(*vr);
            values.push(v);
        }
        fmu.set_reals(&vrs, &values)
    }

    /// The next sample from a wired source, with its source's name.
    fn receive(&mut self, timeout: Duration) -> Result<Option<(String, Payload)>, String> {
        // In lock-step the answer usually comes within a couple of hundred microseconds:
        // poll briefly before sleeping, which saves the wake-up of a blocked thread per hop.
        // (Not in real time, where the nodes mostly wait for the clock.)
        let spin = if self.system.mode == Mode::Lockstep { SPIN.min(timeout) } else { Duration::ZERO };
        let spin_until = Instant::now() + spin;
        let mut next = None;
        while Instant::now() < spin_until {
            if let Ok(m) = self.inbox.try_recv() {
                next = Some(m);
                break;
            }
            std::thread::yield_now();
        }
        let got = match next {
            Some(m) => Ok(m),
            None => self.inbox.recv_timeout(timeout.saturating_sub(spin)),
        };
        match got {
            Ok((source, bytes, arrived_ns)) => {
                self.report.received += 1;
                self.arrived_ns = arrived_ns;
                let p = net::decode(&bytes).map_err(|e| format!("bad sample from {source}: {e}"))?;
                Ok(Some((source, p)))
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Ok(None),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => Err("the subscribers are gone".into()),
        }
    }

    pub fn run(mut self, options: &NodeOptions) -> Result<NodeReport, String> {
        let timeout = Duration::from_secs_f64(self.system.input_timeout);
        if !options.join {
            net::handshake(&self.session, &self.system, &self.name, timeout)?;
        }
        let result = match self.system.mode {
            Mode::Lockstep => self.lockstep(),
            Mode::Realtime if self.feedthrough => self.realtime_driven(),
            Mode::Realtime => self.realtime_clocked(),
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
                    std::thread::sleep(Duration::from_millis(100));
                }
            }
        }
        let _ = self.session.close().wait();
        result.map(|_| report)
    }

    /// Virtual time: step k uses, from every source, its sample k − delay_steps.
    fn lockstep(&mut self) -> Result<(), String> {
        let (n, dt) = (self.system.samples() as u64, self.system.step);
        let delay = self.system.node(&self.name)?.receive.delay_steps as u64;
        let timeout = Duration::from_secs_f64(self.system.input_timeout);
        let mut fmu = self.start_fmu(0.0)?;
        let mut pending: BTreeMap<(String, u64), Payload> = BTreeMap::new();
        let sources: Vec<String> = self.wiring.from.keys().cloned().collect();
        // This node's publication stamps, to time the answers on its own clock.
        let mut stamps: Vec<u64> = Vec::with_capacity(n as usize + 1);
        for k in 0..=n {
            let t = k as f64 * dt;
            if !self.feedthrough {
                stamps.push(self.publish(&mut fmu, k, t)?);
                if k == n {
                    break;
                }
            }
            if k >= delay {
                let need = k - delay;
                for source in &sources {
                    let p = loop {
                        if let Some(p) = pending.remove(&(source.clone(), need)) {
                            break p;
                        }
                        if let Some(later) = pending.keys().find(|(s, seq)| s == source && *seq > need) {
                            return Err(format!(
                                "sample {need} of {source} never arrived (sample {} did): lost",
                                later.1
                            ));
                        }
                        match self.receive(timeout)? {
                            Some((s, p)) if p.seq >= need => {
                                if let Some(&stamp) = stamps.get(p.seq as usize) {
                                    if self.report.answered.last().is_none_or(|(seq, _)| *seq < p.seq) {
                                        self.report
                                            .answered
                                            .push((p.seq, self.arrived_ns.saturating_sub(stamp) as f64 * 1e-9));
                                    }
                                }
                                pending.insert((s, p.seq), p);
                            }
                            Some(_) => {}
                            None => {
                                return Err(format!(
                                    "no sample {need} from {source} within {:.0} s",
                                    timeout.as_secs_f64()
                                ))
                            }
                        }
                    };
                    self.apply(&mut fmu, source, &p)?;
                }
            }
            if self.feedthrough {
                self.publish(&mut fmu, k, t)?;
                if k == n {
                    break;
                }
            }
            fmu.do_step(t, dt)?;
        }
        Ok(())
    }

    /// Real time, for a node without feedthrough (the plant): a tick every dt/speed of wall
    /// time; the newest answer that has arrived is applied at the next tick; without answers
    /// for `hold_timeout` the safe inputs are applied until answers return.
    fn realtime_clocked(&mut self) -> Result<(), String> {
        let (n, dt, speed) = (self.system.samples() as u64, self.system.step, self.system.speed);
        let config = self.system.node(&self.name)?.clone();
        let mut conditions =
            Conditions::new(&config.receive, self.system.seed ^ cosim::shard::fnv(self.name.as_bytes()));
        let mut fmu = self.start_fmu(0.0)?;
        let period = Duration::from_secs_f64(dt / speed);
        let mut stamps: Vec<u64> = Vec::with_capacity(n as usize + 1);
        let mut answered = vec![false; n as usize + 1];
        let mut newest: BTreeMap<String, Payload> = BTreeMap::new();
        let mut fresh: BTreeMap<String, bool> = BTreeMap::new();
        // The clock starts once sample 0 has been answered, so a slow start (sessions still
        // meeting after the handshake) never trips the fail-safe. Sample 0 is published again
        // every 100 ms until then, in case a copy was lost (the controller answers the first
        // it gets and steps over the rest; the recorder keeps the first).
        stamps.push(self.publish(&mut fmu, 0, 0.0)?);
        if !self.wiring.from.is_empty() {
            let timeout = Duration::from_secs_f64(self.system.input_timeout);
            let waited = Instant::now();
            loop {
                if waited.elapsed() > timeout {
                    return Err(format!(
                        "no answer to sample 0 within {:.0} s: is every node up?",
                        timeout.as_secs_f64()
                    ));
                }
                match self.receive(Duration::from_millis(100))? {
                    Some((source, p)) if p.seq == 0 => {
                        self.take_answer(source, p, 0, &stamps, &mut answered, &mut newest, &mut fresh);
                        break;
                    }
                    Some(_) => {}
                    None => stamps[0] = self.publish(&mut fmu, 0, 0.0)?,
                }
            }
        }
        let start = Instant::now();
        let mut last_answer = Instant::now();
        let mut holding_safe = false;
        for k in 0..=n {
            let t = k as f64 * dt;
            let deadline = start + period * k as u32;
            // Wait for the tick, taking in what arrives meanwhile (sample 0 is out already).
            if k > 0 {
                loop {
                    let now = Instant::now();
                    for (source, p) in conditions.release(now) {
                        self.take_answer(source, p, k, &stamps, &mut answered, &mut newest, &mut fresh);
                    }
                    if now >= deadline {
                        break;
                    }
                    let until = conditions.next_release().map_or(deadline, |r| r.min(deadline));
                    if let Some((source, p)) = self.receive(until.saturating_duration_since(now))? {
                        conditions.arrive(source, p, Instant::now());
                    }
                }
                if deadline.elapsed() > period {
                    self.report.missed_deadlines += 1;
                }
                stamps.push(self.publish(&mut fmu, k, t)?);
            }
            if k == n {
                break;
            }
            let mut any = false;
            for (source, p) in &newest {
                if fresh.get(source).copied().unwrap_or(false) {
                    self.apply(&mut fmu, source, p)?;
                    any = true;
                }
            }
            fresh.values_mut().for_each(|f| *f = false);
            if any {
                last_answer = Instant::now();
                if holding_safe {
                    holding_safe = false;
                    self.log(t, "commands are back: applying them again".into());
                }
            } else if !holding_safe
                && last_answer.elapsed().as_secs_f64() >= config.hold_timeout
                && !config.safe_inputs.is_empty()
            {
                holding_safe = true;
                for (input, v) in &config.safe_inputs {
                    fmu.set(input, Value::Real(*v))?;
                }
                let what: Vec<String> = config.safe_inputs.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                self.log(
                    t,
                    format!(
                        "no command for {:.2} s of wall time (hold_timeout {} s): applying the safe inputs {}",
                        last_answer.elapsed().as_secs_f64(),
                        config.hold_timeout,
                        what.join(", ")
                    ),
                );
            }
            fmu.do_step(t, dt)?;
        }
        // Answers still in flight are counted, not applied.
        let grace = Instant::now() + Duration::from_secs_f64(config.receive.delay + config.receive.jitter + 0.3);
        while Instant::now() < grace {
            let now = Instant::now();
            for (source, p) in conditions.release(now) {
                self.take_answer(source, p, n + 1, &stamps, &mut answered, &mut newest, &mut fresh);
            }
            if let Some((source, p)) = self.receive(Duration::from_millis(10))? {
                conditions.arrive(source, p, Instant::now());
            }
        }
        self.report.lost = answered[..n as usize].iter().filter(|a| !**a).count() as u64;
        self.report.dropped = conditions.dropped.clone();
        Ok(())
    }

    /// Books a sample from `source` released at tick `k`: if it answers one of this node's
    /// samples (same sequence number), its latency from that publication and whether it came
    /// in time for the step after it; the newest sample of each source is kept to apply.
    #[allow(clippy::too_many_arguments)]
    fn take_answer(
        &mut self,
        source: String,
        p: Payload,
        k: u64,
        stamps: &[u64],
        answered: &mut [bool],
        newest: &mut BTreeMap<String, Payload>,
        fresh: &mut BTreeMap<String, bool>,
    ) {
        let seq = p.seq as usize;
        if let (Some(&stamp), Some(done)) = (stamps.get(seq), answered.get_mut(seq)) {
            if !*done {
                *done = true;
                self.report.answered.push((p.seq, net::now_ns().saturating_sub(stamp) as f64 * 1e-9));
                if k > p.seq + 1 {
                    self.report.late += 1;
                }
            }
        }
        if newest.get(&source).is_none_or(|old| p.seq > old.seq) {
            newest.insert(source.clone(), p);
            fresh.insert(source, true);
        }
    }

    /// Real time, for a node with feedthrough (the controller): driven by its inputs. Each
    /// sample that arrives is answered at once; samples that never came are stepped over with
    /// the inputs held. Starts at the first sample it sees, so it can join a running system.
    fn realtime_driven(&mut self) -> Result<(), String> {
        let (n, dt) = (self.system.samples() as u64, self.system.step);
        let config = self.system.node(&self.name)?.clone();
        let mut conditions =
            Conditions::new(&config.receive, self.system.seed ^ cosim::shard::fnv(self.name.as_bytes()));
        let timeout = Duration::from_secs_f64(self.system.input_timeout);
        let mut fmu: Option<FmuInstance> = None;
        let mut next: u64 = 0;
        let mut last_input = Instant::now();
        loop {
            let now = Instant::now();
            for (source, p) in conditions.release(now) {
                if p.seq < next && fmu.is_some() {
                    continue; // older than what was already answered
                }
                let f = match fmu.as_mut() {
                    Some(f) => f,
                    None => {
                        next = p.seq;
                        self.log(p.t, format!("starting at sample {}", p.seq));
                        fmu.insert(self.start_fmu(p.t)?)
                    }
                };
                while next < p.seq {
                    f.do_step(next as f64 * dt, dt)?;
                    next += 1;
                }
                self.apply(f, &source, &p)?;
                self.publish(f, p.seq, p.t)?;
                if p.seq >= n {
                    self.report.dropped = conditions.dropped.clone();
                    return Ok(());
                }
                f.do_step(p.t, dt)?;
                next = p.seq + 1;
            }
            let until = conditions.next_release().unwrap_or(now + Duration::from_millis(100));
            match self.receive(until.saturating_duration_since(Instant::now()))? {
                Some((source, p)) => {
                    last_input = Instant::now();
                    conditions.arrive(source, p, last_input);
                }
                None if conditions.next_release().is_none() && last_input.elapsed() > timeout => {
                    self.report.dropped = conditions.dropped.clone();
                    return Err(format!("no input for {:.0} s: giving up", timeout.as_secs_f64()));
                }
                None => {}
            }
        }
    }
}

/// How long `receive` polls before it blocks.
const SPIN: Duration = Duration::from_micros(300);

/// A parameter from the system file: integers and floats as they are, a choice parameter (the
/// controller's feedback mode) also by name.
fn toml_value(library: &FmuLibrary, name: &str, v: &toml::Value) -> Result<Value, String> {
    match v {
        toml::Value::Integer(i) => Ok(Value::Integer(*i)),
        toml::Value::Float(f) => Ok(Value::Real(*f)),
        toml::Value::Boolean(b) => Ok(Value::Integer(*b as i64)),
        toml::Value::String(s) => crate::delphin2::named_parameter(library, name, s).map(Value::Integer),
        other => Err(format!("parameter `{name}` = {other} is not a number")),
    }
}
