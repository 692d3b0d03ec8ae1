//! `zenoh-bridge`: FMI 2.0 and 3.0 co-simulation FMUs as Zenoh nodes, each in its own process.
//!
//! Run `zenoh-bridge --help` (or `zenoh-bridge COMMAND --help`) for the flags: the help is
//! generated from the definitions below and `cosim::cli`'s shared ones.

#![forbid(unsafe_code)]

mod bench;
mod commands;
mod delphin2;
mod error;
mod fleet;
mod fleet_bench;
mod flown;
mod net;
mod node;
mod run;
mod security;
mod study;
mod system;
mod vehicle;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use cosim::cli;

use crate::error::{invalid, BridgeError};
use crate::flown::Flown;
use crate::system::{Mode, System};
use crate::vehicle::Vehicle;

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
    /// How time runs (default: the system file's).
    #[arg(long, value_parser = cli::named::<Mode>())]
    mode: Option<Mode>,
    /// Real time: simulated seconds per wall-clock second.
    #[arg(long, allow_hyphen_values = true, value_name = "X", value_parser = cli::Number(&cosim::interval::POSITIVE))]
    speed: Option<f64>,
    /// Simulated time of each run in seconds (default: the system file's).
    #[arg(long, allow_hyphen_values = true, value_name = "S", value_parser = cli::Number(&cosim::interval::DURATION))]
    duration: Option<f64>,
    /// Add this to every endpoint's port (several systems side by side on one machine).
    #[arg(long, value_name = "N", default_value_t = 0)]
    port_offset: u16,
    /// Secure the system with this keystore (made by `zenoh-bridge keys`): every process a
    /// client of the router with its own certificate (mutual TLS), and the router's access
    /// rules derived from the wiring (default: the system file's `[security] keystore`).
    #[arg(long, value_name = "DIR")]
    keystore: Option<PathBuf>,
}

impl Overrides {
    /// The system file with the flags applied, validated.
    fn load(&self) -> Result<System, BridgeError> {
        let mut s = fleet::read(&self.system)?;
        self.apply(&mut s);
        system::shift_ports(&mut s, self.port_offset)?;
        s.validate().map_err(|e| invalid!("invalid system: {e}"))?;
        Flown::check_parameters(&s).map_err(|e| invalid!("invalid system: {e}"))?;
        Ok(s)
    }

    /// The one place the flags override a system.
    fn apply(&self, s: &mut System) {
        s.mode = self.mode.unwrap_or(s.mode);
        s.speed = self.speed.unwrap_or(s.speed);
        s.duration = self.duration.unwrap_or(s.duration);
        if let Some(k) = &self.keystore {
            s.security = Some(system::Security { keystore: std::path::absolute(k).unwrap_or_else(|_| k.clone()) });
        }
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
        #[arg(long, value_name = "zenoh.json5", conflicts_with = "keystore")]
        config: Option<PathBuf>,
        /// Endpoints to listen on; `tcp/0.0.0.0:7447` listens on every address of this host
        /// (the default; `quic/0.0.0.0:7447` with a keystore), `tcp/127.0.0.1:7447` on loopback
        /// only.
        #[arg(long)]
        listen: Vec<String>,
        /// The system this router serves: with a keystore its rules come from the system's
        /// wiring.
        #[arg(long, value_name = "S.toml")]
        system: Option<PathBuf>,
        /// Admit only clients with a certificate of this keystore (QUIC or TLS), under the rules
        /// derived from the system's wiring (default: the system file's `[security] keystore`).
        #[arg(long, value_name = "DIR", requires = "system")]
        keystore: Option<PathBuf>,
        /// Stop after this many seconds (default: run until killed).
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Make the keystore of a system: a CA, and a key and a certificate for every node, every
    /// group of nodes that shares a process, the recorder and the router.
    Keys {
        /// The system file (TOML).
        #[arg(long, value_name = "S.toml")]
        system: PathBuf,
        /// A new folder for the keystore.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Another name or address the router is reached by (repeat it for more). Its
        /// certificate always holds the host of the system's `router` and loopback.
        #[arg(long = "router-host", value_name = "HOST")]
        router_hosts: Vec<String>,
        /// Days the certificates are valid, from today.
        #[arg(long, value_name = "N", default_value_t = 365)]
        days: u32,
    },
    /// Real multi-process runs over network delay × jitter × loss × noise, with and without
    /// delay compensation: virtual time in lock-step, the wall clock (checked against the
    /// virtual-time prediction) in real time.
    Study {
        #[command(flatten)]
        system: Overrides,
        #[command(flatten)]
        network: cli::NetworkAxes,
        /// Deprecated: `--delay`.
        #[arg(long, allow_hyphen_values = true, hide = true, value_name = "LIST", conflicts_with = "delay",
              value_parser = cli::list_in::<f64>(&cosim::network::DELAY))]
        latency: Option<cli::List<f64>>,
        /// Noise levels σ_n: a,b,c or start:stop:step.
        #[arg(long, allow_hyphen_values = true, value_name = "LIST", required = true, value_parser = cli::list_in::<f64>(&cosim::interval::SIGMA))]
        sigma: cli::List<f64>,
        /// Seeds per case (seeds 0..N).
        #[arg(long, value_name = "N", default_value_t = 1, value_parser = cli::seeds())]
        seeds: u64,
        /// Runs without delay compensation, with it (the controller told the delay), or both.
        #[arg(long, default_value = "both", value_parser = cli::named::<cli::Compensation>())]
        compensation: cli::Compensation,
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
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "out/study")]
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
        /// late and lost commands, CPU per vehicle-sample, threads and memory for each, and the
        /// knee at each rate (the system file is the template).
        #[arg(long, value_name = "LIST", value_parser = cli::list_in::<usize>(&FLEET))]
        fleet: Option<cli::List<usize>>,
        /// With --fleet: the sample rates in Hz (the wall-clock speed is rate × step).
        #[arg(long, allow_hyphen_values = true, value_name = "LIST", default_value = "10", value_parser = cli::list_in::<f64>(&cosim::interval::POSITIVE))]
        rates: cli::List<f64>,
        #[arg(long, default_value = "out/zenoh-bench")]
        out: PathBuf,
    },
}

/// `--fleet`'s range: vehicles in one fleet.
const FLEET: cosim::interval::Interval = cosim::interval::Interval::closed(1.0, fleet::MAX_VEHICLES as f64, "vehicles");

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
        Cmd::Router { config, listen, system, keystore, duration } => {
            commands::router(config.as_deref(), &listen, system.as_deref(), keystore.as_deref(), duration)
        }
        Cmd::Keys { system, out, router_hosts, days } => {
            commands::keys(&system, &out, &security::KeyOptions { hosts: router_hosts, days })
        }
        Cmd::Study { system, mut network, latency, sigma, seeds, compensation, shard, resume, keep_runs, out } => {
            if latency.is_some() {
                cli::deprecated("--latency", "--delay");
                network.delay = latency;
            }
            // The study's runs start from the ideal network; each run's seed seeds its network.
            let mut base = cosim::network::Network::default();
            let axes = commands::StudyAxes {
                network: network.grid(&mut base),
                jitter_kind: base.jitter_kind,
                sigma: sigma.into(),
                seeds,
                compensation,
            };
            match network.law.network_seed {
                Some(_) => Err(invalid!("--network-seed: a study seeds each run's network with the run's seed")),
                None => system.load().and_then(|s| {
                    let grid_key = Overrides { port_offset: 0, ..system.clone() }.load()?;
                    commands::study(&s, &grid_key, axes, commands::StudyRun { shard, resume, keep_runs, out: &out })
                }),
            }
        }
        Cmd::Merge { dirs, out } => commands::merge(&dirs, &out),
        Cmd::Bench { system, fleet: Some(counts), rates, out } => {
            System::template(&system.system).and_then(|mut template| {
                system.apply(&mut template);
                match template.security {
                    // A keystore names the nodes of one fleet size; the fleets here are many.
                    Some(_) => Err(invalid!(
                        "--fleet with a keystore: the fleet bench runs plain TCP; `bench --keystore` (without \
                         --fleet) measures what security costs"
                    )),
                    None => commands::fleet_bench(&template, &counts, &rates, &out),
                }
            })
        }
        Cmd::Bench { system, fleet: None, out, .. } => system.load().and_then(|s| match s.security {
            Some(_) => bench::security(&s, &out),
            None => bench::bench(&s, &out),
        }),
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

/// The docs against the real flag definitions (see `cosim::cli::reference`).
#[cfg(test)]
mod docs {
    use cosim::cli::reference;

    fn root() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    /// Its part of docs/cli.md is current, and every line of it the docs show parses.
    #[test]
    fn the_docs_show_this_program_as_it_is() {
        reference::check_program_docs::<crate::Cli>(&root()).unwrap_or_else(|e| panic!("{e}"));
    }
}
