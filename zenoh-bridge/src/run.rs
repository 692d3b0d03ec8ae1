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
    /// Sensor-to-actuation latency [s]: from the plant's publication of a sample to the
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
fn write_effective(system: &System, dir: &Path) -> Result<PathBuf, String> {
    let mut s = system.clone();
    for name in system.nodes.keys() {
        let path = system.fmu_path(name)?;
        let absolute = std::path::absolute(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        s.nodes.get_mut(name).expect("exists").fmu = absolute;
        if let Some(c) = &system.nodes[name].zenoh_config {
            let c = if c.is_absolute() { c.clone() } else { system.dir.join(c) };
            s.nodes.get_mut(name).expect("exists").zenoh_config =
                Some(std::path::absolute(&c).map_err(|e| e.to_string())?);
        }
    }
    let path = dir.join("system.toml");
    let text = toml::to_string(&s).map_err(|e| format!("cannot write the effective system: {e}"))?;
    output::write_bytes(&path, text.as_bytes()).map_err(|e| e.to_string())?;
    Ok(path)
}

fn spawn(system_file: &Path, node: &str, dir: &Path) -> Result<Child, String> {
    let log = std::fs::File::create(dir.join(format!("{node}.log"))).map_err(|e| e.to_string())?;
    Command::new(std::env::current_exe().map_err(|e| e.to_string())?)
        .args(["node", "--system"])
        .arg(system_file)
        .args(["--node", node, "--report"])
        .arg(dir.join(format!("{node}.report.json")))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .map_err(|e| format!("cannot start node {node}: {e}"))
}

/// Runs the system, every node its own process, and writes the run's files into `dir`.
pub fn run(system: &System, dir: &Path) -> Result<RunResult, String> {
    output::create_dir(dir).map_err(|e| e.to_string())?;
    let system_file = write_effective(system, dir)?;
    // The recorder subscribes before the nodes start, so it sees every sample.
    let recorder = Recorder::open(system, system.zenoh_config(RECORDER).as_deref())?;
    let mut children = Vec::new();
    for name in system.nodes.keys() {
        // A report left by an earlier run in this directory must not stand in for this one's.
        let _ = std::fs::remove_file(dir.join(format!("{name}.report.json")));
        children.push((name.clone(), spawn(&system_file, name, dir)?));
    }
    std::fs::write(
        dir.join("pids.json"),
        serde_json::to_vec(&children.iter().map(|(n, c)| (n.clone(), c.id())).collect::<Vec<_>>()).expect("serialises"),
    )
    .map_err(|e| e.to_string())?;
    let handshake = recorder.handshake(system);
    // Wait for the nodes; in real time a node that was killed is reported, not fatal, as long
    // as the plant finishes.
    let mut failures = Vec::new();
    for (name, mut child) in children {
        let status = child.wait().map_err(|e| e.to_string())?;
        if !status.success() {
            failures.push((name, status));
        }
    }
    let mut record = recorder.collect(system, Duration::from_millis(500));
    let log_tail = |name: &str| {
        std::fs::read_to_string(dir.join(format!("{name}.log")))
            .unwrap_or_default()
            .lines()
            .rev()
            .take(3)
            .collect::<Vec<_>>()
            .join(" | ")
    };
    if let Err(e) = handshake {
        return Err(format!(
            "{e}; node logs: {}",
            system.nodes.keys().map(|n| format!("{n}: {}", log_tail(n))).collect::<Vec<_>>().join("; ")
        ));
    }
    for (name, status) in &failures {
        if system.mode == Mode::Lockstep || name == PLANT {
            return Err(format!("node {name} failed ({status}): {}", log_tail(name)));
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
pub fn record(system: &System, config: Option<&Path>, dir: &Path) -> Result<RunResult, String> {
    output::create_dir(dir).map_err(|e| e.to_string())?;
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
    /// (node, sample, arrival stamp [ns]) in arrival order.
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
    pub fn open(system: &System, config: Option<&Path>) -> Result<Self, String> {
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
                .map_err(|e| e.to_string())?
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
            .map_err(|e| e.to_string())?;
        Ok(Self { session, events, _subscribers: vec![samples, reports] })
    }

    pub fn handshake(&self, system: &System) -> Result<(), String> {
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
fn write_files(system: &System, record: &Record, dir: &Path) -> Result<RunResult, String> {
    if let Some(e) = record.errors.first() {
        return Err(format!("recorder: {e}"));
    }
    let samples = &record.samples;
    // Every sample with its sequence number.
    let recorded: Vec<Recorded> = samples
        .iter()
        .map(|(n, p, r)| Recorded { node: n.clone(), seq: p.seq, t: p.t, stamp_ns: p.stamp_ns, received_ns: *r })
        .collect();
    output::write_csv(&dir.join("samples.csv"), &recorded).map_err(|e| e.to_string())?;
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
    // The Delphin2 loop gets the files of `cosim run`; any other system its per-node records.
    let summary = delphin2::files(system, &find, dir)?;

    // Latency on one clock, the plant's: from its publication of sample k to the arrival of
    // the command computed from it (its own report), so it holds across hosts.
    let report = record.reports.get(PLANT).cloned().unwrap_or_default();
    let mut lat: Vec<f64> = report.answered.iter().map(|(_, l)| *l).collect();
    lat.sort_by(f64::total_cmp);
    let missing = |node: &str| gaps.iter().filter(|g| g.node == node).map(|g| g.last - g.first + 1).sum::<u64>();
    let latency = Latency {
        mode: system.mode,
        speed: system.speed,
        p50: percentile(&lat, 0.5),
        p90: percentile(&lat, 0.9),
        p99: percentile(&lat, 0.99),
        max: lat.last().copied().unwrap_or(f64::NAN),
        samples: n,
        lost: if system.mode == Mode::Lockstep { 0 } else { report.lost },
        late: report.late,
        dropped: report.dropped.len() as u64,
        missed_deadlines: report.missed_deadlines,
        missing_samples: system.nodes.keys().map(|k| (k.clone(), missing(k))).collect(),
        gaps,
        reports_missing: system.nodes.keys().filter(|k| !record.reports.contains_key(*k)).cloned().collect(),
    };
    output::write_json(&dir.join("latency.json"), &latency).map_err(|e| e.to_string())?;
    Ok(RunResult { summary, latency })
}

/// `<node>.csv` for every node: seq, t, stamps and every output it published, one row a sample.
fn write_node_records(samples: &[(String, Payload, u64)], system: &System, dir: &Path) -> Result<(), String> {
    for node in system.nodes.keys() {
        let mine: Vec<&(String, Payload, u64)> = samples.iter().filter(|(n, _, _)| n == node).collect();
        let names: Vec<String> = mine.first().map(|(_, p, _)| p.values.keys().cloned().collect()).unwrap_or_default();
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec!["seq".to_string(), "t".into(), "stamp_ns".into(), "received_ns".into()];
        header.extend(names.iter().cloned());
        w.write_record(&header).map_err(|e| e.to_string())?;
        for (_, p, received) in &mine {
            let mut record = vec![p.seq.to_string(), p.t.to_string(), p.stamp_ns.to_string(), received.to_string()];
            record.extend(names.iter().map(|k| p.values.get(k).map_or(String::new(), |v| v.to_string())));
            w.write_record(&record).map_err(|e| e.to_string())?;
        }
        let bytes = w.into_inner().map_err(|e| e.to_string())?;
        output::write_bytes(&dir.join(format!("{node}.csv")), &bytes).map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn read_report(path: &Path) -> Option<NodeReport> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}
