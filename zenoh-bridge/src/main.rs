//! `zenoh-bridge`: FMI 2.0 and 3.0 co-simulation FMUs as Zenoh nodes, each in its own process.
//!
//! ```text
//! zenoh-bridge node   --system S.toml --node NAME [--config zenoh.json5] [--join] [--mode …]
//! [--speed X] [--duration T] [--port-offset N]
//! zenoh-bridge record --system S.toml --out DIR [--config zenoh.json5] [--mode …] [--speed X]
//! [--duration T] [--port-offset N]
//! zenoh-bridge run    --system S.toml [--mode lockstep|realtime] [--speed X] [--duration T] [--out DIR]
//! zenoh-bridge router [--config zenoh.json5] [--listen ENDPOINT] (default tcp/0.0.0.0:7447)
//! zenoh-bridge study  --system S.toml --latency LIST --sigma LIST --seeds N [--jitter LIST --loss
//! LIST --burst LIST --mode realtime]
//!                     [--shard I/N] [--resume] --out DIR
//! zenoh-bridge merge  DIR… --out DIR
//! zenoh-bridge bench  --system S.toml --out DIR
//! ```

#![forbid(unsafe_code)]

mod bench;
mod delphin2;
mod error;
mod fleet;
mod fleet_bench;
mod net;
mod node;
mod run;
mod study;
mod system;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use zenoh::Wait;

use crate::error::{as_failed, failed, invalid, BridgeError};
use crate::system::{Mode, System};

#[derive(Parser)]
#[command(
    name = "zenoh-bridge",
    version,
    about = "FMI 2.0 and 3.0 co-simulation FMUs as Zenoh nodes in separate processes"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Args, Clone)]
struct Overrides {
    /// The system file (TOML).
    #[arg(long, value_name = "S.toml")]
    system: PathBuf,
    /// lockstep (virtual time, deterministic) or realtime (wall clock).
    #[arg(long, value_parser = parse_mode)]
    mode: Option<Mode>,
    /// Real time: simulated seconds per wall-clock second.
    #[arg(long)]
    speed: Option<f64>,
    /// Simulated time \[s\].
    #[arg(long)]
    duration: Option<f64>,
    /// Add this to every endpoint's port (several systems side by side on one machine).
    #[arg(long, default_value_t = 0)]
    port_offset: u16,
}

impl Overrides {
    /// The system file with the flags applied, validated.
    fn load(&self) -> Result<System, BridgeError> {
        let mut s = System::from_file(&self.system)?;
        if let Some(m) = self.mode {
            s.mode = m;
        }
        if let Some(x) = self.speed {
            s.speed = x;
        }
        if let Some(d) = self.duration {
            s.duration = d;
        }
        system::shift_ports(&mut s, self.port_offset)?;
        s.validate().map_err(|e| invalid!("invalid system: {e}"))?;
        delphin2::check_parameters(&s).map_err(|e| invalid!("invalid system: {e}"))?;
        Ok(s)
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a node of the system in this process (on any host); `--node 'plant*'` runs every
    /// node whose name starts with `plant` here, on one Zenoh session.
    Node {
        #[command(flatten)]
        system: Overrides,
        #[arg(long)]
        node: String,
        /// A Zenoh json5 config for this node (router or peer mode, TLS, authentication).
        #[arg(long, value_name = "zenoh.json5")]
        config: Option<PathBuf>,
        /// Join a running system (no start handshake).
        #[arg(long)]
        join: bool,
        /// Write what the node saw (latencies, drops, log) to this JSON file (`{node}` in the
        /// path stands for each node's name).
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// The recorder alone (on any host): joins the start handshake, records every sample and
    /// writes the files `run` writes.
    Record {
        #[command(flatten)]
        system: Overrides,
        /// A Zenoh json5 config for the recorder.
        #[arg(long, value_name = "zenoh.json5")]
        config: Option<PathBuf>,
        #[arg(long, default_value = "out/zenoh")]
        out: PathBuf,
    },
    /// Start every node as its own process on loopback, record, and write the run's files.
    Run {
        #[command(flatten)]
        system: Overrides,
        #[arg(long, default_value = "out/zenoh")]
        out: PathBuf,
    },
    /// A Zenoh router, for set-ups across hosts.
    Router {
        #[arg(long, value_name = "zenoh.json5")]
        config: Option<PathBuf>,
        /// Endpoints to listen on; `tcp/0.0.0.0:7447` listens on every address of this host
        /// (the default), `tcp/127.0.0.1:7447` on loopback only.
        #[arg(long, default_value = "tcp/0.0.0.0:7447")]
        listen: Vec<String>,
        /// Stop after this many seconds (default: run until killed).
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Real multi-process runs over network delay × jitter × loss × noise, with and without
    /// delay compensation: virtual time in lock-step, the wall clock (checked against the
    /// virtual-time prediction) in real time.
    Study {
        #[command(flatten)]
        system: Overrides,
        /// Network delays of the commands [s of simulated time, any fraction of a step],
        /// comma-separated.
        #[arg(long, value_delimiter = ',')]
        latency: Vec<f64>,
        /// Noise levels σ_n: start:stop:step or comma-separated.
        #[arg(long, value_parser = cosim::sweep::parse_sigma_list)]
        sigma: std::vec::Vec<f64>,
        #[arg(long, default_value_t = 1)]
        seeds: u64,
        /// Jitter on top of the delay [s of simulated time], comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "0")]
        jitter: Vec<f64>,
        /// How the jitter is drawn: uniform on [0, jitter) or exponential with that mean.
        #[arg(long, value_enum, default_value_t)]
        jitter_kind: cosim::network::JitterKind,
        /// Long-run fractions of the commands lost, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "0")]
        loss: Vec<f64>,
        /// Mean lengths of a burst of losses \[commands\] (1: independent losses), comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "1")]
        burst: Vec<f64>,
        /// Run only slice I of N (0-based): study.csv gets a `cell` column, shard.json what
        /// `zenoh-bridge merge` needs.
        #[arg(long, value_name = "I/N")]
        shard: Option<cosim::shard::Shard>,
        /// Continue from the runs already in OUT/study.journal.
        #[arg(long)]
        resume: bool,
        /// Keep each run's own folder (OUT/run-NNN: trajectory, samples, logs, about 1 MB).
        #[arg(long)]
        keep_runs: bool,
        #[arg(long, default_value = "out/study")]
        out: PathBuf,
    },
    /// The shards of a study (`study --shard I/N`) into the study.csv and study.png of the
    /// whole grid, byte for byte those of a single study.
    Merge {
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[arg(long, default_value = "out/study")]
        out: PathBuf,
    },
    /// The echoing end of the benchmark's ping-pong (used by `bench`).
    #[command(hide = true)]
    Pong {
        #[arg(long)]
        listen: String,
        #[arg(long, default_value_t = 30.0)]
        seconds: f64,
    },
    /// Loopback round trip of the closed loop against a bare Zenoh ping-pong, and a 1 kHz loop.
    Bench {
        #[command(flatten)]
        system: Overrides,
        /// Fleets of these many vehicles instead, in real time through one router: latency,
        /// late and lost commands and CPU per vehicle for each (the system file is the template).
        #[arg(long, value_delimiter = ',')]
        fleet: Option<Vec<usize>>,
        /// With --fleet: the sample rates \[Hz\] (the wall-clock speed is rate × step).
        #[arg(long, value_delimiter = ',', default_value = "10")]
        rates: Vec<f64>,
        #[arg(long, default_value = "out/zenoh-bench")]
        out: PathBuf,
    },
}

fn parse_mode(s: &str) -> Result<Mode, fmu_export::ExportError> {
    <Mode as fmu_export::Choice>::parse_name(s)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Cmd::Node { system, node, config, join, report } => (|| -> Result<(), BridgeError> {
            let s = system.load()?;
            let names = fleet::matching(&s, &node)?;
            if names.len() > 1 && report.as_ref().is_some_and(|r| !r.to_string_lossy().contains("{node}")) {
                return Err(BridgeError::Invalid(format!(
                    "--node {node} runs {} nodes: give --report a path with {{node}} in it",
                    names.len()
                )));
            }
            eprintln!("[{node}] {}", s.describe());
            let options = node::NodeOptions { join, zenoh_config: config };
            let results = if names.len() == 1 {
                vec![(names[0].clone(), node::Node::new(s, &names[0], &options)?.run(&options))]
            } else {
                eprintln!("[{node}] {} nodes in this process on one session: {}", names.len(), names.join(", "));
                node::run_nodes(&s, &names, &options)?
            };
            let mut failed = Vec::new();
            for (name, r) in results {
                match r {
                    Ok(r) => {
                        if let Some(path) = &report {
                            let path = PathBuf::from(path.to_string_lossy().replace("{node}", &name));
                            cosim::output::write_json(&path, &r)?;
                        }
                    }
                    Err(e) => failed.push(format!("{name}: {e}")),
                }
            }
            match failed.is_empty() {
                true => Ok(()),
                false => Err(BridgeError::Failed(failed.join("; "))),
            }
        })(),
        Cmd::Run { system, out } => system.load().and_then(|s| {
            let r = run::run(&s, &out)?;
            if let Some(summary) = &r.summary {
                println!("{}", serde_json::to_string_pretty(summary).expect("serialises"));
            }
            println!("{}", serde_json::to_string_pretty(&r.latency).expect("serialises"));
            Ok(())
        }),
        Cmd::Record { system, config, out } => system.load().and_then(|s| {
            let r = run::record(&s, config.as_deref(), &out)?;
            if let Some(summary) = &r.summary {
                println!("{}", serde_json::to_string_pretty(summary).expect("serialises"));
            }
            println!("{}", serde_json::to_string_pretty(&r.latency).expect("serialises"));
            Ok(())
        }),
        Cmd::Router { config, listen, duration } => (|| -> Result<(), BridgeError> {
            let config = match config {
                Some(path) => {
                    zenoh::Config::from_file(&path).map_err(|e| invalid!("zenoh config {}: {e}", path.display()))?
                }
                None => {
                    let mut c = zenoh::Config::default();
                    c.insert_json5("mode", "\"router\"").map_err(as_failed)?;
                    c.insert_json5("scouting/multicast/enabled", "false").map_err(as_failed)?;
                    c.insert_json5("listen/endpoints", &serde_json::to_string(&listen).expect("serialises"))
                        .map_err(as_failed)?;
                    c
                }
            };
            let session = zenoh::open(config).wait().map_err(|e| failed!("cannot start the router: {e}"))?;
            eprintln!("zenoh-bridge router {} is up", session.zid());
            let until = duration.map(|d| std::time::Instant::now() + std::time::Duration::from_secs_f64(d));
            while until.is_none_or(|u| std::time::Instant::now() < u) {
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
            Ok(())
        })(),
        Cmd::Study {
            system,
            latency,
            sigma,
            seeds,
            jitter,
            jitter_kind,
            loss,
            burst,
            shard,
            resume,
            keep_runs,
            out,
        } => {
            system.load().and_then(|s| {
                let max = cosim::network::MAX_DELAY;
                for (flag, values) in [("--latency", &latency), ("--jitter", &jitter)] {
                    if values.is_empty() || values.iter().any(|l| !(l.is_finite() && (0.0..=max).contains(l))) {
                        return Err(BridgeError::Invalid(format!("{flag} needs values within 0 … {max} s")));
                    }
                }
                if loss.is_empty() || loss.iter().any(|l| !(0.0..1.0).contains(l)) {
                    return Err(BridgeError::Invalid("--loss needs values in [0, 1)".into()));
                }
                if burst.is_empty() || burst.iter().any(|b| !(1.0..=1e6).contains(b)) {
                    return Err(BridgeError::Invalid("--burst needs values within 1 … 1e6 commands".into()));
                }
                if seeds == 0 {
                    return Err(BridgeError::Invalid("--seeds must be at least 1".into()));
                }
                // The grid's identity leaves the ports out: shards on one host run at different
                // --port-offset and still merge.
                let identity = Overrides { port_offset: 0, ..system.clone() }.load()?;
                let text = toml::to_string(&identity).map_err(as_failed)?;
                let grid = study::StudyGrid {
                    system: text,
                    latencies: latency,
                    jitters: jitter,
                    jitter_kind,
                    losses: loss,
                    bursts: burst,
                    sigmas: sigma,
                    seeds,
                };
                let ran = study::study(&s, &grid, shard, resume, keep_runs, &out)?;
                println!("{ran} runs done; written to {}", out.join("study.csv").display());
                Ok(())
            })
        }
        Cmd::Merge { dirs, out } => {
            study::merge(&dirs, &out).map(|n| println!("{n} runs written to {}", out.join("study.csv").display()))
        }
        Cmd::Bench { system, fleet: Some(counts), rates, out } => (|| -> Result<(), BridgeError> {
            if counts.is_empty() || counts.iter().any(|&n| !(1..=fleet::MAX_VEHICLES).contains(&n)) {
                return Err(BridgeError::Invalid(format!("--fleet needs counts within 1 … {}", fleet::MAX_VEHICLES)));
            }
            if rates.is_empty() || rates.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
                return Err(BridgeError::Invalid("--rates needs rates > 0".into()));
            }
            let mut template = System::template(&system.system)?;
            if let Some(d) = system.duration {
                template.duration = d;
            }
            let figures = fleet_bench::fleet_bench(&template, &counts, &rates, &out)?;
            println!("vehicles  rate   p50 [ms]  p99 [ms]  max [ms]  p99/first  late  lost  CPU/vehicle");
            for f in &figures {
                println!(
                    "{:>8}  {:>4}  {:>8.2}  {:>8.2}  {:>8.2}  {:>9.2}  {:>4}  {:>4}  {:>9.2}%",
                    f.vehicles,
                    f.rate_hz,
                    f.p50_s * 1e3,
                    f.p99_s * 1e3,
                    f.max_s * 1e3,
                    f.p99_over_first,
                    f.late,
                    f.lost,
                    f.cpu_per_vehicle_percent
                );
            }
            println!("written to {}", out.join("bench.json").display());
            Ok(())
        })(),
        Cmd::Bench { system, fleet: None, out, .. } => system.load().and_then(|s| bench::bench(&s, &out)),
        Cmd::Pong { listen, seconds } => bench::pong(&listen, seconds),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
