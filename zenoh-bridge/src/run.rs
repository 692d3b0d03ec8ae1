//! `zenoh-bridge run`: every node of a system as its own process on loopback, a recorder
//! that keeps every sample with its sequence number, and the files of `cosim run` plus
//! `latency.json`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cosim::output::{self, file};
use serde::Serialize;
use zenoh::Wait;

use crate::error::{as_failed, failed, BridgeError};
use crate::flown::Flown;
use crate::net::{self, Payload};
use crate::node::NodeReport;
use crate::security;
use crate::system::{Mode, System, RECORDER};
use crate::vehicle::Vehicle;

mod files;
mod recorder;
pub(crate) use files::read_report;
use files::write_files;
use recorder::{gaps, samples_of, SamplesByNode};
pub use recorder::{Gap, Record, Recorder};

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
    /// A secured system: what the router's rules refused, from whom, on which key (the
    /// router's last count to reach the recorder).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refused: Option<Vec<crate::security::refusals::Refusal>>,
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
    if let Some(keystore) = system.keystore() {
        let keystore = std::path::absolute(&keystore).map_err(as_failed)?;
        s.security = Some(crate::system::Security { keystore });
    }
    let path = dir.join(file::SYSTEM);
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
        .arg(dir.join(file::node_report("{node}")))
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
    let endpoint = net::free_loopback_endpoint("tcp")?;
    system.recorder.listen = vec![endpoint.clone()];
    for n in system.nodes.values_mut() {
        n.connect = vec![endpoint.clone()];
    }
    Ok(Some(endpoint))
}

/// A secured system without a router: `run` serves one itself on a free loopback QUIC port, with
/// the rules derived from the wiring (none with `rules` false: for the benchmark only), and
/// makes every node and the recorder its clients.
fn secure_locally(system: &mut System, rules: bool) -> Result<Option<security::SecureRouter>, BridgeError> {
    let Some(keystore) = security::Keystore::of(system) else { return Ok(None) };
    if system.router.is_some() {
        return Ok(None);
    }
    let endpoint = net::free_loopback_endpoint("quic")?;
    for (listen, connect) in system
        .nodes
        .values_mut()
        .map(|n| (&mut n.listen, &mut n.connect))
        .chain(std::iter::once((&mut system.recorder.listen, &mut system.recorder.connect)))
    {
        listen.clear();
        connect.clear();
    }
    system.router = Some(endpoint.clone());
    let router = security::SecureRouter::serve(system, &keystore, std::slice::from_ref(&endpoint), rules)?;
    eprintln!(
        "[run] keystore {}: a router on {endpoint}{}; every node and the recorder are its clients",
        keystore.dir().display(),
        if rules { " with the rules derived from the wiring" } else { " without rules" }
    );
    Ok(Some(router))
}

/// The Zenoh config of every process of a secured run, in `dir/zenoh/`: what each process made
/// from the keystore (and the router's, if `run` serves it).
fn write_configs(system: &System, router: Option<&security::SecureRouter>, dir: &Path) -> Result<(), BridgeError> {
    let (Some(keystore), Some(endpoint)) = (security::Keystore::of(system), &system.router) else { return Ok(()) };
    let configs = dir.join(file::ZENOH_CONFIGS);
    output::create_dir(&configs)?;
    let mut processes: Vec<Vec<String>> = crate::fleet::processes(system).into_iter().map(|(_, n)| n).collect();
    processes.push(vec![RECORDER.to_string()]);
    for nodes in processes {
        let id = security::identity_of(system, &nodes)?;
        let config = keystore.client_config(endpoint, system.input_timeout, &id);
        security::write_config(&configs.join(format!("{}.json5", id.file_stem())), &config)?;
    }
    if let Some(router) = router {
        security::write_config(&configs.join(format!("{}.json5", security::ROUTER)), &router.config)?;
    }
    Ok(())
}

/// Whether a process's end stops the run: any failure in lock-step (its readers would wait for
/// it), a plant's in real time (a controller killed in real time is reported, not fatal: the
/// plant flies its safe inputs).
fn fatal(mode: Mode, p: &Process, status: &std::process::ExitStatus) -> bool {
    !status.success() && (mode == Mode::Lockstep || p.nodes.iter().any(|n| n.starts_with(Flown::PLANT)))
}

/// What [`supervise`] saw: each process's exit status (in the processes' order), the one whose
/// end stopped the run, and how many it stopped.
struct Ended {
    statuses: Vec<std::process::ExitStatus>,
    first_fatal: Option<usize>,
    stopped: usize,
}

/// Waits for every process. The first whose end is [`fatal`] halts the others (killed, then
/// reaped). `halted` is set then, and once every process has ended.
fn supervise(
    processes: &mut [Process],
    mode: Mode,
    halted: &std::sync::atomic::AtomicBool,
) -> Result<Ended, BridgeError> {
    use std::sync::atomic::Ordering;
    let mut statuses: Vec<Option<std::process::ExitStatus>> = vec![None; processes.len()];
    let (mut first_fatal, mut stopped) = (None, 0);
    while statuses.iter().any(Option::is_none) {
        for i in 0..processes.len() {
            if statuses[i].is_some() {
                continue;
            }
            let Some(status) = processes[i].child.try_wait().map_err(as_failed)? else { continue };
            statuses[i] = Some(status);
            if first_fatal.is_none() && fatal(mode, &processes[i], &status) {
                first_fatal = Some(i);
                halted.store(true, Ordering::Relaxed);
                for (p, _) in processes.iter_mut().zip(&statuses).filter(|(_, s)| s.is_none()) {
                    let _ = p.child.kill();
                    stopped += 1;
                }
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    halted.store(true, Ordering::Relaxed);
    Ok(Ended { statuses: statuses.into_iter().flatten().collect(), first_fatal, stopped })
}

/// Runs the system (every node, or every group of a fleet's numbered nodes, its own process)
/// and writes the run's files into `dir`.
pub fn run(system: &System, dir: &Path) -> Result<RunResult, BridgeError> {
    run_with(system, dir, true)
}

/// [`run`]; a secured system's own router without its rules if `rules` is false (to measure
/// what the rules cost).
pub(crate) fn run_with(system: &System, dir: &Path, rules: bool) -> Result<RunResult, BridgeError> {
    output::create_dir(dir)?;
    let mut system = system.clone();
    let router = secure_locally(&mut system, rules)?;
    if let Some(endpoint) = wire_locally(&mut system)? {
        eprintln!(
            "[run] the system file names no endpoints: the recorder listens on {endpoint} and every node \
            connects to it"
        );
    }
    let system = &system;
    let system_file = write_effective(system, dir)?;
    write_configs(system, router.as_ref(), dir)?;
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
            let _ = std::fs::remove_file(dir.join(file::node_report(name)));
        }
        match spawn(&system_file, &arg, &nodes, dir) {
            Ok(p) => processes.push(p),
            Err(e) => return Err(stop(&mut processes, e)),
        }
    }
    let pids: Vec<(String, u32)> =
        processes.iter().flat_map(|p| p.nodes.iter().map(|n| (n.clone(), p.child.id()))).collect();
    if let Err(e) = std::fs::write(dir.join(file::PIDS), serde_json::to_vec(&pids).expect("serialises")) {
        return Err(stop(&mut processes, as_failed(e)));
    }
    if processes.len() < system.nodes.len() {
        eprintln!("[run] {} nodes in {} processes", system.nodes.len(), processes.len());
    }
    // The handshake and the watch over the processes go on together: a process that fails
    // where the run cannot go on stops the others and ends the handshake at once.
    let halted = std::sync::atomic::AtomicBool::new(false);
    let session = recorder.session();
    let (handshake, statuses) = std::thread::scope(|scope| {
        let handshake = scope.spawn(|| {
            let timeout = Duration::from_secs_f64(system.input_timeout);
            net::handshake_or_halt(&session, system, RECORDER, timeout, &halted)
        });
        let statuses = supervise(&mut processes, system.mode, &halted);
        let handshake = handshake.join().unwrap_or_else(|_| Err(failed!("the recorder's handshake panicked")));
        (handshake, statuses)
    });
    let mut failures = Vec::new();
    let ended = match statuses {
        Ok(s) => s,
        Err(e) => return Err(stop(&mut processes, e)),
    };
    if let Some(i) = ended.first_fatal {
        let p = &processes[i];
        let tail: String =
            std::fs::read_to_string(&p.log).unwrap_or_default().lines().rev().take(3).collect::<Vec<_>>().join(" | ");
        return Err(failed!(
            "node {} failed ({}): {tail}{}",
            p.nodes.join(", "),
            ended.statuses[i],
            match ended.stopped {
                0 => String::new(),
                n => format!("; stopped the other {n} process(es) of the run"),
            }
        ));
    }
    for (p, status) in processes.iter().zip(ended.statuses) {
        if !status.success() {
            failures.push((
                p.nodes.join(", "),
                p.nodes.iter().any(|n| n.starts_with(Flown::PLANT)),
                status,
                p.log.clone(),
            ));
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
    // The router is in this process: its count is exact, and complete once the nodes are done.
    if router.is_some() {
        record.refused = Some(security::refusals::refusals());
    }
    // A report that did not come over the network is read from the node's file.
    for name in system.nodes.keys() {
        if !record.reports.contains_key(name) {
            if let Some(r) = read_report(&dir.join(file::node_report(name))) {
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
    if let (Some(keystore), Some(endpoint)) = (security::Keystore::of(system), &system.router) {
        let id = security::identity_of(system, &[RECORDER.to_string()])?;
        let configs = dir.join(file::ZENOH_CONFIGS);
        output::create_dir(&configs)?;
        let config = keystore.client_config(endpoint, system.input_timeout, &id);
        security::write_config(&configs.join(format!("{RECORDER}.json5")), &config)?;
    }
    let recorder =
        Recorder::open(system, config.map(Path::to_path_buf).or_else(|| system.zenoh_config(RECORDER)).as_deref())?;
    eprintln!("[recorder] {}", system.describe());
    recorder.handshake(system)?;
    eprintln!("[recorder] every node is up: recording");
    let record = recorder.collect(system, Duration::from_secs_f64(system.input_timeout));
    write_files(system, &record, dir)
}
