//! `cosim`'s flags, one struct a subcommand (clap), and what they amount to: the base scenario
//! and the runner (in process or through the FMUs).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use cosim::scenario::Scenario;
use cosim::sweep;
use cosim::via_fmu::FmuPair;
use cosim::{run_in_process, Error};
use fmu_controller::{Choice, Feedback, QpSolver};

#[derive(Parser)]
#[command(
    name = "cosim",
    version,
    about = "Closed-loop co-simulation of the Delphin2 depth/pitch MPC (Steenson et al.)"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// One closed-loop run: trajectory.csv, summary.json, trajectory.png.
    Run(RunArgs),
    /// Many runs over feedback modes, noise levels, delays and seeds: sweep.csv, sweep.png.
    Sweep(SweepArgs),
    /// The paper's Figs. 3–7 as PNG + CSV, and report.md.
    Paper(PaperArgs),
    /// The plant alone under a thrust table (CSV `t, T_vf, T_vr`, each row held until the
    /// next): plant.csv with the applied thrusts and the outputs at every sample.
    Plant(PlantArgs),
    /// The shards of a sweep (`sweep --shard I/N`) into the sweep.csv and sweep.png of the
    /// whole grid, byte for byte those of a single run.
    Merge(MergeArgs),
    /// One controller sample timed on recorded closed-loop inputs, every feedback mode at
    /// σ_n = 0 and 1e-3, both QP solvers: bench.json (a benchmark, not a test).
    Bench(BenchArgs),
    /// Tune the polynomial filter: a grid of designs, tune.csv, tune.png, best.toml.
    TuneFilter(TuneArgs),
    /// The delay margin: per feedback mode and σ_n, the largest network delay for which the
    /// mean σ_z stays under a bound and the loop settles, with and without compensation,
    /// by bisection in virtual time: margin.csv, margin.png.
    Margin(MarginArgs),
}

#[derive(Args)]
pub(crate) struct MarginArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// Comma-separated feedback modes.
    #[arg(
        long,
        default_value = "full-state,difference,polynomial,kalman,poly-kalman",
        value_parser = sweep::parse_feedback_list
    )]
    pub(crate) feedback: std::vec::Vec<Feedback>,
    /// Noise levels: start:stop:step or a comma-separated list.
    #[arg(long, default_value = "0,0.3e-3,1e-3", value_parser = sweep::parse_sigma_list)]
    pub(crate) sigma: std::vec::Vec<f64>,
    /// Seeds per delay tried (seeds 0..N); the mean σ_z over them is held to the bound.
    #[arg(long, default_value_t = 3)]
    pub(crate) seeds: u64,
    /// Bound on the mean σ_z \[m\].
    #[arg(long, default_value_t = 0.01)]
    pub(crate) bound: f64,
    /// Largest delay tried \[s\].
    #[arg(long, default_value_t = 2.0)]
    pub(crate) max_delay: f64,
    /// Width of the final bracket \[s\].
    #[arg(long, default_value_t = 0.01)]
    pub(crate) resolution: f64,
    /// Also search with delay compensation (the controller told delay_steps + round(τ/dt) samples).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub(crate) compensate: bool,
    /// Simulated time of each run \[s\].
    #[arg(long)]
    pub(crate) duration: Option<f64>,
}

/// The polynomial filter's design grid (the paper's §V-A): tune.csv, tune.png, best.toml.
// `std::vec::Vec` spelled out: clap reads a plain `Vec<T>` field as a repeatable flag, and these
// take one list each.
#[derive(Args)]
pub(crate) struct TuneArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// Noise levels (each > 0); every design also flies once without noise.
    #[arg(long, default_value = "1e-3", value_parser = sweep::parse_sigma_list)]
    pub(crate) sigma: std::vec::Vec<f64>,
    /// Depth window lengths \[samples\]: A, A:B or A:B:STEP.
    #[arg(long, default_value = "3:40", value_parser = cosim::tune::parse_range)]
    pub(crate) len_z: std::vec::Vec<usize>,
    /// Pitch window lengths \[samples\]: A, A:B or A:B:STEP.
    #[arg(long, default_value = "3:40", value_parser = cosim::tune::parse_range)]
    pub(crate) len_theta: std::vec::Vec<usize>,
    /// Polynomial orders: A, A:B or A:B:STEP (a length must exceed the order).
    #[arg(long, default_value = "1:3", value_parser = cosim::tune::parse_range)]
    pub(crate) order: std::vec::Vec<usize>,
    /// Seeds per noisy case (the figures are their means).
    #[arg(long, default_value_t = 1)]
    pub(crate) seeds: u64,
    /// Run length \[s\] (default: the scenario's).
    #[arg(long)]
    pub(crate) duration: Option<f64>,
}

#[derive(Args)]
pub(crate) struct BenchArgs {
    /// Scenario file (TOML); its controller parameters are the ones timed.
    #[arg(long, value_name = "F.toml")]
    pub(crate) scenario: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/bench")]
    pub(crate) out: PathBuf,
    /// Replays of the 1000 recorded samples per case and solver.
    #[arg(long, default_value_t = 5)]
    pub(crate) passes: usize,
}

#[derive(Args)]
pub(crate) struct Common {
    /// Scenario file (TOML) with [run], [plant] and [controller] tables; flags override it.
    #[arg(long, value_name = "F.toml")]
    pub(crate) scenario: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub(crate) out: PathBuf,
    /// Run the plant and the controller as FMUs (bit-identical to the in-process run).
    #[arg(long)]
    pub(crate) via_fmu: bool,
    /// The FMI version of the FMUs `--via-fmu` runs: 2 (target/fmu) or 3 (target/fmu/fmi3).
    #[arg(long, value_enum, default_value = "2")]
    pub(crate) fmi: FmiChoice,
    /// Where Delphin2DepthPitch.fmu and MpcDepthPitch.fmu are (`cargo xtask fmus` puts them in
    /// target/fmu, the FMI 3.0 pair in target/fmu/fmi3); the default follows `--fmi`.
    #[arg(long, value_name = "DIR")]
    pub(crate) fmu_dir: Option<PathBuf>,
    /// QP solver for the thrust limits: hildreth (the paper's) or active-set (exact).
    #[arg(long, value_parser = QpSolver::parse_name)]
    pub(crate) qp_solver: Option<QpSolver>,
}

/// The FMI version of the FMUs.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum FmiChoice {
    #[value(name = "2")]
    V2,
    #[value(name = "3")]
    V3,
}

impl Common {
    /// The FMUs' folder, and the version they must be.
    pub(crate) fn fmus(&self) -> (PathBuf, fmu_host::FmiVersion) {
        let (default, version) = match self.fmi {
            FmiChoice::V2 => ("target/fmu", fmu_host::FmiVersion::V2),
            FmiChoice::V3 => ("target/fmu/fmi3", fmu_host::FmiVersion::V3),
        };
        (self.fmu_dir.clone().unwrap_or_else(|| default.into()), version)
    }
}

/// How runs are executed: in process, or through the FMUs (loaded once).
pub(crate) enum Runner {
    InProcess,
    Fmu(FmuPair),
}

impl Runner {
    pub(crate) fn new(c: &Common) -> Result<Self, Error> {
        if !c.via_fmu {
            return Ok(Runner::InProcess);
        }
        let (dir, version) = c.fmus();
        Ok(Runner::Fmu(FmuPair::load(&dir, version)?))
    }

    pub(crate) fn run(&self, s: &Scenario) -> Result<Vec<cosim::Row>, Error> {
        match self {
            Runner::InProcess => run_in_process(s),
            Runner::Fmu(pair) => pair.run(s),
        }
    }

    pub(crate) fn run_recorded(&self, s: &Scenario) -> Result<(Vec<cosim::Row>, cosim::closed_loop::Record), Error> {
        match self {
            Runner::InProcess => cosim::closed_loop::run_in_process_recorded(s),
            Runner::Fmu(pair) => pair.run_recorded(s),
        }
    }

    pub(crate) fn how(&self) -> &'static str {
        match self {
            Runner::InProcess => "in process",
            Runner::Fmu(_) => "through the FMUs",
        }
    }
}

#[derive(Args)]
pub(crate) struct RunArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// Feedback mode: full-state, difference, polynomial, kalman or poly-kalman.
    #[arg(long, value_parser = Feedback::parse_name)]
    pub(crate) feedback: Option<Feedback>,
    #[command(flatten)]
    pub(crate) one: OneRun,
    /// Samples between computing a command and applying it.
    #[arg(long)]
    pub(crate) delay_steps: Option<usize>,
    #[command(flatten)]
    pub(crate) network: NetworkArgs,
}

/// The network between controller and plant, in virtual time (see `applied.csv`).
#[derive(Args)]
pub(crate) struct NetworkArgs {
    /// Delay of every command \[s\], any fraction of a sample (on top of --delay-steps).
    #[arg(long, value_name = "S")]
    pub(crate) delay: Option<f64>,
    /// Jitter on top of the delay \[s\]: a uniform law's width or an exponential's mean.
    #[arg(long, value_name = "S")]
    pub(crate) jitter: Option<f64>,
    /// The jitter's law.
    #[arg(long, value_enum)]
    pub(crate) jitter_kind: Option<cosim::network::JitterKind>,
    /// Long-run fraction of the commands lost, in [0, 1).
    #[arg(long, value_name = "P")]
    pub(crate) loss: Option<f64>,
    /// Mean length of a burst of losses, in commands (1: independent losses).
    #[arg(long, value_name = "N")]
    pub(crate) burst: Option<f64>,
    /// Seed of the network's jitter and losses.
    #[arg(long, value_name = "N")]
    pub(crate) network_seed: Option<u64>,
}

impl NetworkArgs {
    pub(crate) fn apply(&self, n: &mut cosim::network::Network) {
        n.delay = self.delay.unwrap_or(n.delay);
        n.jitter = self.jitter.unwrap_or(n.jitter);
        n.jitter_kind = self.jitter_kind.unwrap_or(n.jitter_kind);
        n.loss = self.loss.unwrap_or(n.loss);
        n.burst = self.burst.unwrap_or(n.burst);
        n.seed = self.network_seed.unwrap_or(n.seed);
    }
}

#[derive(Args)]
pub(crate) struct SweepArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// Comma-separated feedback modes.
    #[arg(long, default_value = "difference,polynomial,kalman", value_parser = sweep::parse_feedback_list)]
    pub(crate) feedback: std::vec::Vec<Feedback>,
    /// Noise levels: start:stop:step or a comma-separated list.
    #[arg(long, default_value = "0:1e-3:1e-4", value_parser = sweep::parse_sigma_list)]
    pub(crate) sigma: std::vec::Vec<f64>,
    /// Number of seeds per case (seeds 0..N).
    #[arg(long, default_value_t = 5)]
    pub(crate) seeds: u64,
    /// Comma-separated delays in samples.
    #[arg(long, value_parser = sweep::parse_delay_list)]
    pub(crate) delay_steps: Option<std::vec::Vec<usize>>,
    /// Sweep with and without delay compensation (the controller told the delay).
    #[arg(long)]
    pub(crate) compensate: bool,
    /// Comma-separated network delays \[s\], any fraction of a sample (see `cosim run --delay`).
    #[arg(long, value_parser = sweep::parse_number_list)]
    pub(crate) delay: Option<std::vec::Vec<f64>>,
    /// Comma-separated network jitters \[s\].
    #[arg(long, value_parser = sweep::parse_number_list)]
    pub(crate) jitter: Option<std::vec::Vec<f64>>,
    /// Comma-separated loss fractions, each in [0, 1).
    #[arg(long, value_parser = sweep::parse_number_list)]
    pub(crate) loss: Option<std::vec::Vec<f64>>,
    /// The jitter's law, the losses' burst length and the network's seed, for every run.
    #[arg(long, value_enum)]
    pub(crate) jitter_kind: Option<cosim::network::JitterKind>,
    #[arg(long, value_name = "N")]
    pub(crate) burst: Option<f64>,
    #[arg(long, value_name = "N")]
    pub(crate) network_seed: Option<u64>,
    /// Simulated time of each run \[s\].
    #[arg(long)]
    pub(crate) duration: Option<f64>,
    /// Run only slice I of N (0-based, balanced by estimated cost): sweep.csv gets a `cell`
    /// column and shard.json says what `cosim merge` needs.
    #[arg(long, value_name = "I/N")]
    pub(crate) shard: Option<cosim::shard::Shard>,
    /// Continue from the rows already in DIR/sweep.journal (after a kill or power loss).
    #[arg(long)]
    pub(crate) resume: bool,
}

#[derive(Args)]
pub(crate) struct MergeArgs {
    /// The shards' output directories.
    #[arg(required = true)]
    pub(crate) dirs: Vec<PathBuf>,
    /// Where sweep.csv and sweep.png of the whole grid go.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub(crate) out: PathBuf,
}

#[derive(Args)]
pub(crate) struct PlantArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// The thrust table (CSV with the columns t, T_vf, T_vr; the first row at t = 0).
    #[arg(long, value_name = "F.csv")]
    pub(crate) thrust: PathBuf,
    #[command(flatten)]
    pub(crate) one: OneRun,
}

/// The flags of one run that override its scenario.
#[derive(Args)]
pub(crate) struct OneRun {
    /// Measurement noise σ_n on depth \[m\] and pitch \[rad\].
    #[arg(long)]
    pub(crate) sigma: Option<f64>,
    /// Seed of the sensor noise.
    #[arg(long)]
    pub(crate) seed: Option<u64>,
    /// Simulated time \[s\].
    #[arg(long)]
    pub(crate) duration: Option<f64>,
}

impl OneRun {
    pub(crate) fn apply(&self, s: &mut Scenario) {
        if let Some(sigma) = self.sigma {
            s.set_sigma(sigma);
        }
        if let Some(seed) = self.seed {
            s.plant.seed = seed;
        }
        if let Some(d) = self.duration {
            s.run.duration = d;
        }
    }
}

#[derive(Args)]
pub(crate) struct PaperArgs {
    #[command(flatten)]
    pub(crate) common: Common,
}

pub(crate) fn base_scenario(c: &Common) -> Result<Scenario, Error> {
    let mut s = match &c.scenario {
        Some(path) => Scenario::from_toml_file(path)?,
        None => Scenario::default(),
    };
    if let Some(q) = c.qp_solver {
        s.controller.qp_solver = q;
    }
    Ok(s)
}
