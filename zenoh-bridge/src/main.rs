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
mod commands;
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

use crate::error::{invalid, BridgeError};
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
        let mut s = fleet::read(&self.system)?;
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
    let result = match Cli::parse().command {
        Cmd::Node { system, node, config, join, report } => system.load().and_then(|s| {
            let options = node::NodeOptions { join, zenoh_config: config };
            commands::node(s, &node, &options, report.as_deref())
        }),
        Cmd::Run { system, out } => system.load().and_then(|s| run::run(&s, &out)).map(|r| commands::print_run(&r)),
        Cmd::Record { system, config, out } => {
            system.load().and_then(|s| run::record(&s, config.as_deref(), &out)).map(|r| commands::print_run(&r))
        }
        Cmd::Router { config, listen, duration } => commands::router(config.as_deref(), &listen, duration),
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
        } => system.load().and_then(|s| {
            let identity = Overrides { port_offset: 0, ..system.clone() }.load()?;
            let axes = commands::StudyAxes { latency, jitter, jitter_kind, loss, burst, sigma, seeds };
            commands::study(&s, &identity, axes, commands::StudyRun { shard, resume, keep_runs, out: &out })
        }),
        Cmd::Merge { dirs, out } => commands::merge(&dirs, &out),
        Cmd::Bench { system, fleet: Some(counts), rates, out } => {
            System::template(&system.system).and_then(|mut template| {
                if let Some(d) = system.duration {
                    template.duration = d;
                }
                commands::fleet_bench(&template, &counts, &rates, &out)
            })
        }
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
