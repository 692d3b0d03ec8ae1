//! `zenoh-bridge run`: every node of a system as its own process on loopback, a recorder
//! that keeps every sample with its sequence number, and the files of `cosim run` plus
//! `latency.json`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cosim::output;
use serde::Serialize;
use zenoh::Wait;

use crate::delphin2::{self, PLANT};
use crate::error::{as_failed, failed, BridgeError};
use crate::net::{self, Payload};
use crate::node::NodeReport;
use crate::system::{Mode, System, RECORDER};

/// One recorded sample.
#[derive(Debug, Clone, Serialize)]
pub struct Recorded {
    pub node: String,
    pub seq: u64,
    pub t: f64,
    pub stamp_ns: u64,
    pub received_ns: u64,
}

/// `latency.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Latency {
    pub mode: Mode,
    pub speed: f64,
    /// Sensor-to-actuation latency \[s\]: from the plant's publication of a sample to the
    /// arrival (after the injected conditions) of the command computed from it.
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
    /// Plant samples that expected a command.
    pub samples: u64,
    /// Of those, never answered.
    pub lost: u64,
    /// Answered too late for the step after the sample.
    pub late: u64,
    /// Commands dropped by the injected loss.
    pub dropped: u64,
    /// Plant ticks that started more than a period late.
    pub missed_deadlines: u64,
    /// Samples the recorder never received, per node (a dead node, a router restart).
    pub missing_samples: BTreeMap<String, u64>,
    /// The same as ranges of sequence numbers.
    pub gaps: Vec<Gap>,
    /// Nodes whose end-of-run report never reached the recorder (killed, or cut off).
    pub reports_missing: Vec<String>,
    /// A fleet: each vehicle's own figures (the ones above pool every vehicle's).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub vehicles: BTreeMap<String, VehicleLatency>,
}

/// One vehicle's sensor-to-actuation figures, from its plant's report.
#[derive(Debug, Clone, Serialize)]
pub struct VehicleLatency {
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
    pub lost: u64,
    pub late: u64,
    pub dropped: u64,
    pub missed_deadlines: u64,
}

/// A row of a fleet's `summary.csv`: a vehicle's statistics and latency.
#[derive(Debug, Clone, Serialize)]
pub struct FleetRow {
    pub vehicle: String,
    pub sigma_noise: f64,
    pub seed: u64,
    pub sigma_z: f64,
    pub sigma_theta: f64,
    pub sigma_du: f64,
    pub z_final: f64,
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    pub lost: u64,
    pub late: u64,
}

impl FleetRow {
    /// The row of vehicle `name`: its closed loop's statistics and its plant's latencies.
    fn new(name: &str, s: &cosim::Summary, l: &VehicleLatency) -> Self {
        FleetRow {
            vehicle: name.to_string(),
            sigma_noise: s.sigma_noise,
            seed: s.seed,
            sigma_z: s.sigma_z,
            sigma_theta: s.sigma_theta,
            sigma_du: s.sigma_du,
            z_final: s.z_final,
            p50: l.p50,
            p99: l.p99,
            max: l.max,
            lost: l.lost,
            late: l.late,
        }
    }
}

pub struct RunResult {
    /// The statistics of `summary.json`, for a system with a `plant` and a `controller`.
    pub summary: Option<cosim::Summary>,
    pub latency: Latency,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

/// The system as the children will read it: overrides applied, paths absolute.
fn write_effective(system: &System, dir: &Path) -> Result<PathBuf, BridgeError> {
    let mut s = system.clone();
    for name in system.nodes.keys() {
        let path = system.fmu_path(name)?;
        let absolute = std::path::absolute(&path).map_err(|e| failed!("{}: {e}", path.display()))?;
        s.nodes.get_mut(name).expect("exists").fmu = absolute;
        if let Some(c) = &system.nodes[name].zenoh_config {
            let c = if c.is_absolute() { c.clone() } else { system.dir.join(c) };
            s.nodes.get_mut(name).expect("exists").zenoh_config = Some(std::path::absolute(&c).map_err(as_failed)?);
        }
    }
    let path = dir.join("system.toml");
    let text = toml::to_string(&s).map_err(|e| failed!("cannot write the effective system: {e}"))?;
    output::write_bytes(&path, text.as_bytes())?;
    Ok(path)
}

/// A process of `run`: the nodes it hosts (one, or a fleet's plants or controllers) and its log.
struct Process {
    nodes: Vec<String>,
    log: PathBuf,
    child: Child,
}

fn spawn(system_file: &Path, pattern: &str, nodes: &[String], dir: &Path) -> Result<Process, BridgeError> {
    let log = match nodes {
        [one] => dir.join(format!("{one}.log")),
        [first, ..] => dir.join(format!("{}-nodes.log", first.trim_end_matches(|c: char| c.is_ascii_digit()))),
        [] => return Err(failed!("a process without nodes")),
    };
    let file = std::fs::File::create(&log).map_err(as_failed)?;
    let child = Command::new(std::env::current_exe().map_err(as_failed)?)
        .args(["node", "--system"])
        .arg(system_file)
        .args(["--node", pattern, "--report"])
        .arg(dir.join("{node}.report.json"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(file)
        .spawn()
        .map_err(|e| failed!("cannot start node {pattern}: {e}"))?;
    Ok(Process { nodes: nodes.to_vec(), log, child })
}

/// A system written without any endpoint (every node a default peer) would never meet: its
/// peers listen on ports nobody knows. `run` knows every node, so it wires them: the recorder
/// listens on a free loopback port and every node connects to it (gossip then connects the
/// nodes to each other). Returns that endpoint, or None when the file says how to meet.
fn wire_locally(system: &mut System) -> Result<Option<String>, BridgeError> {
    let silent = |listen: &[String], connect: &[String], config: &Option<PathBuf>| {
        listen.is_empty() && connect.is_empty() && config.is_none()
    };
    let r = &system.recorder;
    if system.router.is_some()
        || !silent(&r.listen, &r.connect, &r.zenoh_config)
        || !system.nodes.values().all(|n| silent(&n.listen, &n.connect, &n.zenoh_config))
    {
        return Ok(None);
    }
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map_err(|e| failed!("cannot find a free loopback port: {e}"))?
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    system.recorder.listen = vec![endpoint.clone()];
    for n in system.nodes.values_mut() {
        n.connect = vec![endpoint.clone()];
    }
    Ok(Some(endpoint))
}

/// Runs the system (every node, or every group of a fleet's numbered nodes, its own process)
/// and writes the run's files into `dir`.
pub fn run(system: &System, dir: &Path) -> Result<RunResult, BridgeError> {
    output::create_dir(dir)?;
    let mut system = system.clone();
    if let Some(endpoint) = wire_locally(&mut system)? {
        eprintln!("[run] the system file names no endpoints: the recorder listens on {endpoint} and every node connects to it");
    }
    let system = &system;
    let system_file = write_effective(system, dir)?;
    // The recorder subscribes before the nodes start, so it sees every sample.
    let recorder = Recorder::open(system, system.zenoh_config(RECORDER).as_deref())?;
    let mut processes: Vec<Process> = Vec::new();
    // On an error before the nodes are waited for, the ones already started are stopped.
    let stop = |processes: &mut Vec<Process>, e: BridgeError| {
        for p in processes.iter_mut() {
            let _ = p.child.kill();
            let _ = p.child.wait();
        }
        e
    };
    for (arg, nodes) in crate::fleet::processes(system) {
        // A report left by an earlier run in this directory must not stand in for this one's.
        for name in &nodes {
            let _ = std::fs::remove_file(dir.join(format!("{name}.report.json")));
        }
        match spawn(&system_file, &arg, &nodes, dir) {
            Ok(p) => processes.push(p),
            Err(e) => return Err(stop(&mut processes, e)),
        }
    }
    let pids: Vec<(String, u32)> =
        processes.iter().flat_map(|p| p.nodes.iter().map(|n| (n.clone(), p.child.id()))).collect();
    if let Err(e) = std::fs::write(dir.join("pids.json"), serde_json::to_vec(&pids).expect("serialises")) {
        return Err(stop(&mut processes, as_failed(e)));
    }
    if processes.len() < system.nodes.len() {
        eprintln!("[run] {} nodes in {} processes", system.nodes.len(), processes.len());
    }
    let handshake = recorder.handshake(system);
    // Wait for the nodes; in real time a node that was killed is reported, not fatal, as long
    // as the plants finish.
    let mut failures = Vec::new();
    let statuses: Vec<std::io::Result<std::process::ExitStatus>> =
        processes.iter_mut().map(|p| p.child.wait()).collect();
    if let Some(e) = statuses.iter().find_map(|s| s.as_ref().err().map(as_failed)) {
        return Err(stop(&mut processes, e));
    }
    for (p, status) in processes.iter().zip(statuses.into_iter().flatten()) {
        if !status.success() {
            failures.push((p.nodes.join(", "), p.nodes.iter().any(|n| n.starts_with(PLANT)), status, p.log.clone()));
        }
    }
    let mut record = recorder.collect(system, Duration::from_millis(500));
    let log_tail = |log: &Path| {
        std::fs::read_to_string(log).unwrap_or_default().lines().rev().take(3).collect::<Vec<_>>().join(" | ")
    };
    if let Err(e) = handshake {
        let logs: Vec<String> =
            processes.iter().map(|p| format!("{}: {}", p.nodes.join(", "), log_tail(&p.log))).collect();
        return Err(failed!("{e}; node logs: {}", logs.join("; ")));
    }
    for (names, plant, status, log) in &failures {
        if system.mode == Mode::Lockstep || *plant {
            return Err(failed!("node {names} failed ({status}): {}", log_tail(log)));
        }
    }
    // A report that did not come over the network is read from the node's file.
    for name in system.nodes.keys() {
        if !record.reports.contains_key(name) {
            if let Some(r) = read_report(&dir.join(format!("{name}.report.json"))) {
                record.reports.insert(name.clone(), r);
            }
        }
    }
    write_files(system, &record, dir)
}

/// `zenoh-bridge record`: the recorder alone, on any host: it joins the start handshake,
/// records until every node has reported (or nothing arrived for `input_timeout`), and
/// writes the files `run` writes.
pub fn record(system: &System, config: Option<&Path>, dir: &Path) -> Result<RunResult, BridgeError> {
    output::create_dir(dir)?;
    write_effective(system, dir)?;
    let recorder = Recorder::open(system, config.map(Path::to_path_buf).or(system.zenoh_config(RECORDER)).as_deref())?;
    eprintln!("[recorder] {}", system.describe());
    recorder.handshake(system)?;
    eprintln!("[recorder] every node is up: recording");
    let record = recorder.collect(system, Duration::from_secs_f64(system.input_timeout));
    write_files(system, &record, dir)
}

/// Everything the recorder took in.
#[derive(Default)]
pub struct Record {
    /// (node, sample, arrival stamp \[ns\]) in arrival order.
    pub samples: Vec<(String, Payload, u64)>,
    pub reports: BTreeMap<String, NodeReport>,
    pub errors: Vec<String>,
}

enum Event {
    Sample(String, Payload, u64),
    Report(String, NodeReport),
    Bad(String),
}

/// A Zenoh session subscribed to every node's samples and end-of-run report.
pub struct Recorder {
    session: zenoh::Session,
    events: std::sync::mpsc::Receiver<Event>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
}

impl Recorder {
    pub fn open(system: &System, config: Option<&Path>) -> Result<Self, BridgeError> {
        let session = net::open(net::endpoints_of(system, RECORDER, config)?)?;
        let (tx, events) = std::sync::mpsc::channel();
        let node_of = |key: &str| key.rsplit('/').nth(1).unwrap_or_default().to_string();
        let samples = {
            let tx = tx.clone();
            session
                .declare_subscriber(format!("{}/*/out", system.prefix))
                .callback(move |s| {
                    let node = node_of(s.key_expr().as_str());
                    let _ = tx.send(match net::decode(&s.payload().to_bytes()) {
                        Ok(p) => Event::Sample(node, p, net::now_ns()),
                        Err(e) => Event::Bad(format!("{}: {e}", s.key_expr())),
                    });
                })
                .wait()
                .map_err(as_failed)?
        };
        let reports = session
            .declare_subscriber(format!("{}/*/report", system.prefix))
            .callback(move |s| {
                let node = node_of(s.key_expr().as_str());
                if let Ok(r) = serde_json::from_slice::<NodeReport>(&s.payload().to_bytes()) {
                    let _ = tx.send(Event::Report(node, r));
                }
            })
            .wait()
            .map_err(as_failed)?;
        Ok(Self { session, events, _subscribers: vec![samples, reports] })
    }

    pub fn handshake(&self, system: &System) -> Result<(), BridgeError> {
        net::handshake(&self.session, system, RECORDER, Duration::from_secs_f64(system.input_timeout))
    }

    /// Takes in events until every node has reported and `linger` passed, or nothing arrived
    /// for `idle`.
    pub fn collect(self, system: &System, idle: Duration) -> Record {
        let mut record = Record::default();
        let mut seen: std::collections::HashSet<(String, u64)> = std::collections::HashSet::new();
        let mut all_reported: Option<Instant> = None;
        let linger = Duration::from_millis(300);
        loop {
            let wait = match all_reported {
                Some(at) => linger.saturating_sub(at.elapsed()),
                None => idle,
            };
            match self.events.recv_timeout(wait) {
                Ok(Event::Sample(node, p, at)) => {
                    // A sample published again (the plant's sample 0 until it is answered) is
                    // recorded once, at its first arrival.
                    if seen.insert((node.clone(), p.seq)) {
                        record.samples.push((node, p, at));
                    }
                }
                Ok(Event::Report(node, r)) => {
                    record.reports.insert(node, r);
                }
                Ok(Event::Bad(e)) => record.errors.push(e),
                Err(_) if all_reported.is_some() => break,
                Err(_) => {
                    let missing: Vec<&String> =
                        system.nodes.keys().filter(|n| !record.reports.contains_key(*n)).collect();
                    eprintln!(
                        "[recorder] nothing arrived for {:.1} s: stopping (no end-of-run report from {missing:?})",
                        idle.as_secs_f64()
                    );
                    break;
                }
            }
            if all_reported.is_none() && system.nodes.keys().all(|n| record.reports.contains_key(n)) {
                all_reported = Some(Instant::now());
            }
        }
        let _ = self.session.close().wait();
        record
    }
}

/// A run of missing sequence numbers in a node's record.
#[derive(Debug, Clone, Serialize)]
pub struct Gap {
    pub node: String,
    pub first: u64,
    pub last: u64,
}

/// The missing samples of every node, as ranges.
fn gaps(system: &System, record: &Record) -> Vec<Gap> {
    let n = system.samples() as u64;
    let mut out = Vec::new();
    for node in system.nodes.keys() {
        let seen: std::collections::BTreeSet<u64> =
            record.samples.iter().filter(|(m, _, _)| m == node).map(|(_, p, _)| p.seq).collect();
        let mut k = 0;
        while k <= n {
            if seen.contains(&k) {
                k += 1;
                continue;
            }
            let first = k;
            while k <= n && !seen.contains(&k) {
                k += 1;
            }
            out.push(Gap { node: node.clone(), first, last: k - 1 });
        }
    }
    out
}

/// The files of a run from what the recorder took in.
fn write_files(system: &System, record: &Record, dir: &Path) -> Result<RunResult, BridgeError> {
    if let Some(e) = record.errors.first() {
        return Err(failed!("recorder: {e}"));
    }
    let samples = &record.samples;
    // Every sample with its sequence number.
    let recorded: Vec<Recorded> = samples
        .iter()
        .map(|(n, p, r)| Recorded { node: n.clone(), seq: p.seq, t: p.t, stamp_ns: p.stamp_ns, received_ns: *r })
        .collect();
    output::write_csv(&dir.join("samples.csv"), &recorded)?;
    write_node_records(samples, system, dir)?;
    let gaps = gaps(system, record);
    for g in &gaps {
        eprintln!("[recorder] gap: {} samples {}..={} are missing from the record", g.node, g.first, g.last);
    }
    let n = system.samples() as u64;
    // Index the record once: (node, seq) → the last sample with that number.
    let index: std::collections::HashMap<(&str, u64), &Payload> =
        samples.iter().map(|(n, p, _)| ((n.as_str(), p.seq), p)).collect();
    let find = |node: &str, seq: u64| index.get(&(node, seq)).copied();
    // The Delphin2 loop gets the files of `cosim run`, a fleet those of each vehicle under
    // vehicles/<name>/ and summary.csv; any other system its per-node records.
    let vehicles = crate::fleet::vehicles(system);
    let figures = |plants: &[&str]| vehicle_latency(record, plants, system.mode == Mode::Lockstep);
    let mut summary = None;
    let mut per_vehicle = BTreeMap::new();
    match vehicles.as_slice() {
        [v] if v.name.is_empty() => summary = Some(delphin2::files(system, v, &find, dir)?),
        _ => {
            let mut rows = Vec::new();
            for v in &vehicles {
                let s = delphin2::files(system, v, &find, &dir.join("vehicles").join(&v.name))?;
                let l = figures(&[v.plant.as_str()]);
                rows.push(FleetRow::new(&v.name, &s, &l));
                per_vehicle.insert(v.name.clone(), l);
            }
            if !rows.is_empty() {
                output::write_csv(&dir.join("summary.csv"), &rows)?;
            }
        }
    }
    // Latency on one clock, the plant's: from its publication of sample k to the arrival of
    // the command computed from it (its own report), so it holds across hosts; a fleet's
    // pooled over its plants.
    let plants: Vec<&str> = match vehicles.is_empty() {
        true => vec![PLANT],
        false => vehicles.iter().map(|v| v.plant.as_str()).collect(),
    };
    let pooled = figures(&plants);
    let missing = |node: &str| gaps.iter().filter(|g| g.node == node).map(|g| g.last - g.first + 1).sum::<u64>();
    let latency = Latency {
        mode: system.mode,
        speed: system.speed,
        p50: pooled.p50,
        p90: pooled.p90,
        p99: pooled.p99,
        max: pooled.max,
        samples: n * plants.len() as u64,
        lost: pooled.lost,
        late: pooled.late,
        dropped: pooled.dropped,
        missed_deadlines: pooled.missed_deadlines,
        missing_samples: system.nodes.keys().map(|k| (k.clone(), missing(k))).collect(),
        gaps,
        reports_missing: system.nodes.keys().filter(|k| !record.reports.contains_key(*k)).cloned().collect(),
        vehicles: per_vehicle,
    };
    output::write_json(&dir.join("latency.json"), &latency)?;
    Ok(RunResult { summary, latency })
}

/// The latency figures of the plants `plants` from their own reports (pooled if several).
fn vehicle_latency(record: &Record, plants: &[&str], lockstep: bool) -> VehicleLatency {
    let reports: Vec<NodeReport> = plants.iter().map(|p| record.reports.get(*p).cloned().unwrap_or_default()).collect();
    let mut lat: Vec<f64> = reports.iter().flat_map(|r| r.answered.iter().map(|(_, l)| *l)).collect();
    lat.sort_by(f64::total_cmp);
    let sum = |f: fn(&NodeReport) -> u64| reports.iter().map(f).sum::<u64>();
    VehicleLatency {
        p50: percentile(&lat, 0.5),
        p90: percentile(&lat, 0.9),
        p99: percentile(&lat, 0.99),
        max: lat.last().copied().unwrap_or(f64::NAN),
        lost: if lockstep { 0 } else { sum(|r| r.lost) },
        late: sum(|r| r.late),
        dropped: sum(|r| r.dropped.len() as u64),
        missed_deadlines: sum(|r| r.missed_deadlines),
    }
}

/// `<node>.csv` for every node: seq, t, stamps and every output it published, one row a sample.
fn write_node_records(samples: &[(String, Payload, u64)], system: &System, dir: &Path) -> Result<(), BridgeError> {
    for node in system.nodes.keys() {
        let mine: Vec<&(String, Payload, u64)> = samples.iter().filter(|(n, _, _)| n == node).collect();
        let names: Vec<String> = mine.first().map(|(_, p, _)| p.values.keys().cloned().collect()).unwrap_or_default();
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec!["seq".to_string(), "t".into(), "stamp_ns".into(), "received_ns".into()];
        header.extend(names.iter().cloned());
        w.write_record(&header).map_err(as_failed)?;
        for (_, p, received) in &mine {
            let mut record = vec![p.seq.to_string(), p.t.to_string(), p.stamp_ns.to_string(), received.to_string()];
            record.extend(names.iter().map(|k| p.values.get(k).map_or(String::new(), |v| v.to_string())));
            w.write_record(&record).map_err(as_failed)?;
        }
        let bytes = w.into_inner().map_err(as_failed)?;
        output::write_bytes(&dir.join(format!("{node}.csv")), &bytes)?;
    }
    Ok(())
}

fn read_report(path: &Path) -> Option<NodeReport> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}
