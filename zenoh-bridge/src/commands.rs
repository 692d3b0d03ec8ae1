//! The body of each subcommand: `main` parses the flags and turns the error's kind into the
//! exit status; everything a command does is here, one function each.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use cosim::output::file;

use crate::error::{failed, invalid, BridgeError};
use crate::system::System;
use crate::{fleet, fleet_bench, net, node, run, security, study};

/// `node`: one node of the system in this process, or every node `pattern` matches on one
/// session; each node's report goes to `report` (`{node}` standing for its name).
pub fn node(s: System, pattern: &str, options: &node::NodeOptions, report: Option<&Path>) -> Result<(), BridgeError> {
    let names = fleet::matching(&s, pattern)?;
    if names.len() > 1 && report.is_some_and(|r| !r.to_string_lossy().contains("{node}")) {
        return Err(invalid!("--node {pattern} runs {} nodes: give --report a path with {{node}} in it", names.len()));
    }
    eprintln!("[{pattern}] {}", s.describe());
    if names.len() > 1 {
        eprintln!("[{pattern}] {} nodes in this process on one session: {}", names.len(), names.join(", "));
    }
    let results = node::run_nodes(&s, &names, options)?;
    let mut failures = Vec::new();
    for (name, r) in results {
        match r {
            Ok(r) => {
                if let Some(path) = report {
                    let path = PathBuf::from(path.to_string_lossy().replace("{node}", &name));
                    cosim::output::write_json(&path, &r)?;
                }
            }
            Err(e) => failures.push(format!("{name}: {e}")),
        }
    }
    match failures.is_empty() {
        true => Ok(()),
        false => Err(BridgeError::Failed(failures.join("; "))),
    }
}

/// What `run` and `record` print: the summary of a closed loop, if the system is one, and the
/// latencies.
pub fn print_run(r: &run::RunResult) {
    if let Some(summary) = &r.summary {
        println!("{}", serde_json::to_string_pretty(summary).expect("serialises"));
    }
    println!("{}", serde_json::to_string_pretty(&r.latency).expect("serialises"));
}

/// `router`: a Zenoh router from `config`, or listening on `listen`, for `duration` seconds
/// (until killed without one). With a keystore (`--keystore`, or the system file's) it admits
/// only clients with a certificate of that keystore (QUIC or TLS), under the rules derived from
/// `system`'s wiring, and says what it refused.
pub fn router(
    config: Option<&Path>,
    listen: &[String],
    system: Option<&Path>,
    keystore: Option<&Path>,
    duration: Option<f64>,
) -> Result<(), BridgeError> {
    let secured = match system {
        Some(path) => {
            let mut s = fleet::read(path)?;
            if let Some(k) = keystore {
                let keystore = std::path::absolute(k).map_err(|e| invalid!("--keystore {}: {e}", k.display()))?;
                s.security = Some(crate::system::Security { keystore });
            }
            s.validate().map_err(|e| invalid!("invalid system: {e}"))?;
            s.security.is_some().then_some(s)
        }
        None => None,
    };
    let default = |scheme: &str, port: u16| vec![format!("{scheme}/0.0.0.0:{port}")];
    let (session, secure) = match (&secured, config) {
        (Some(_), Some(path)) => {
            return Err(invalid!(
                "--config {}: the system has a keystore, which makes the router's config",
                path.display()
            ))
        }
        (Some(s), None) => {
            // By default every address of this host, on the port and link of the system's `router`.
            let (scheme, port) = s
                .router
                .as_deref()
                .and_then(|r| Some((r.split_once('/')?.0, r.rsplit_once(':')?.1.parse().ok()?)))
                .unwrap_or(("quic", 7447));
            let listen = if listen.is_empty() { default(scheme, port) } else { listen.to_vec() };
            let keystore = security::Keystore::of(s).expect("secured");
            let router = security::SecureRouter::serve(s, &keystore, &listen, true)?;
            eprintln!(
                "zenoh-bridge router: {} identities, mutual TLS on {}",
                security::identities(s).len(),
                listen.join(", ")
            );
            (router.session.clone(), Some(router))
        }
        (None, Some(path)) => (net::open(net::Endpoints::File(path))?, None),
        (None, None) => {
            let listen = if listen.is_empty() { default("tcp", 7447) } else { listen.to_vec() };
            (net::open(net::Endpoints::Serve { listen: &listen })?, None)
        }
    };
    eprintln!("zenoh-bridge router {} is up", session.zid());
    let until = duration.map(|d| Instant::now() + Duration::from_secs_f64(d));
    while until.is_none_or(|u| Instant::now() < u) {
        std::thread::sleep(Duration::from_millis(100));
    }
    if secure.is_some() {
        let refused = security::refusals::refusals();
        eprintln!("[router] refused {} messages in all", refused.iter().map(|r| r.count).sum::<u64>());
        for r in refused {
            eprintln!("[router] {} × {}: {} on {}", r.count, r.from, r.message, r.key);
        }
    }
    Ok(())
}

/// `keys`: the keystore of the system at `path` in `out`, and what each identity may do.
pub fn keys(path: &Path, out: &Path, options: &security::KeyOptions) -> Result<(), BridgeError> {
    let s = fleet::read(path)?;
    s.validate().map_err(|e| invalid!("invalid system: {e}"))?;
    let written = security::make_keystore(&s, out, options)?;
    println!(
        "{} files in {}: {}, and a key (mode 600) and a certificate for each of {} identities, valid {} days",
        written.len(),
        out.display(),
        security::CA,
        (written.len() - 1) / 2,
        options.days
    );
    println!("the router's rules (derived from the wiring; everything else is denied):");
    for line in security::describe_rules(&s) {
        println!("  {line}");
    }
    Ok(())
}

/// The axes of a study; every value was checked by its flag's parser.
pub struct StudyAxes {
    pub network: cosim::cli::NetworkGrid,
    pub jitter_kind: cosim::network::JitterKind,
    pub sigma: Vec<f64>,
    pub seeds: u64,
    pub compensation: cosim::cli::Compensation,
}

/// How a study is run: which slice, whether it resumes or keeps each run's folder, and where.
pub struct StudyRun<'a> {
    pub shard: Option<cosim::shard::Shard>,
    pub resume: bool,
    pub keep_runs: bool,
    pub out: &'a Path,
}

/// `study`: the system `s` over the axes; `grid_key` is the system the grid is known by (the
/// ports left out, so shards run at different port offsets still merge).
pub fn study(s: &System, grid_key: &System, axes: StudyAxes, how: StudyRun) -> Result<(), BridgeError> {
    let text = toml::to_string(grid_key).map_err(|e| failed!("cannot write the study's system: {e}"))?;
    let grid = study::StudyGrid {
        system: text,
        latencies: axes.network.delay,
        jitters: axes.network.jitter,
        jitter_kind: axes.jitter_kind,
        losses: axes.network.loss,
        bursts: axes.network.burst,
        sigmas: axes.sigma,
        seeds: axes.seeds,
        compensation: axes.compensation.runs(),
    };
    let ran = study::study(s, &grid, how.shard, how.resume, how.keep_runs, how.out)?;
    println!("{ran} runs done; written to {}", how.out.join(file::STUDY).display());
    Ok(())
}

/// `merge`: the shards in `dirs` into the study of the whole grid in `out`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(), BridgeError> {
    let n = study::merge(dirs, out)?;
    println!("{n} runs written to {}", out.join(file::STUDY).display());
    Ok(())
}

/// `bench --fleet`: fleets of `counts` vehicles at each of `rates`, the system file a template.
pub fn fleet_bench(template: &System, counts: &[usize], rates: &[f64], out: &Path) -> Result<(), BridgeError> {
    let figures = fleet_bench::fleet_bench(template, counts, rates, out)?;
    println!(
        "vehicles  rate   p50 [ms]  p99 [ms]  max [ms]  p99/first  late  lost  CPU/vehicle  \
         CPU/sample: nodes router recorder  load  threads  RSS/vehicle"
    );
    for f in &figures {
        println!(
            "{:>8}  {:>4}  {:>8.2}  {:>8.2}  {:>8.2}  {:>9.2}  {:>4}  {:>4}  {:>10.2}%  \
             {:>11.1} µs {:>6.1} {:>8.1}  {:>4.2}  {:>7}  {:>8.2} MB",
            f.vehicles,
            f.rate_hz,
            f.p50_s * 1e3,
            f.p99_s * 1e3,
            f.max_s * 1e3,
            f.p99_over_first,
            f.late,
            f.lost,
            f.cpu_per_vehicle_percent,
            f.cpu_per_vehicle_sample_us,
            f.router_cpu_per_vehicle_sample_us,
            f.recorder_cpu_per_vehicle_sample_us,
            f.machine_load,
            f.threads_per_process,
            f.rss_per_vehicle as f64 / 1e6
        );
    }
    for k in fleet_bench::knees(&figures) {
        let at = format!("at {} Hz", k.rate_hz);
        match (k.held, k.broke) {
            (Some(h), Some(b)) => {
                println!("knee {at}: between {h} and {b} vehicles (p99 over 2x the first, or late or lost)")
            }
            (None, Some(b)) => println!("knee {at}: before {b} vehicles, the first fleet"),
            (Some(h), None) => println!("knee {at}: none up to {h} vehicles"),
            (None, None) => {}
        }
    }
    println!("written to {}", out.join(file::BENCH).display());
    Ok(())
}
