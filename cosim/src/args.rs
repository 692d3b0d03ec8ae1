//! `cosim`'s flags, one struct a subcommand (clap), and the runner they choose (in process or
//! through the FMUs). The flags both programs share are `cosim::cli`'s.

use std::path::PathBuf;

use clap::builder::RangedU64ValueParser;
use clap::{Args, Parser, Subcommand};
use cosim::cli::{self, Compensation, List, NetworkArgs, NetworkAxes, NoiseArgs, ScenarioArgs};
use cosim::interval;
use cosim::scenario::Scenario;
use cosim::via_fmu::FmuPair;
use cosim::{run_in_process, Error};
use delphin2_mpc::Feedback;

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
    /// The linear-theory answer beside the simulations: per feedback mode and σ_n, the noise's
    /// share of σ_z, σ_θ and σ_Δu from the loop linearised at hover (a Lyapunov equation), and
    /// the loop's spectral radius and linear delay margin: predict.csv, predict_delays.csv.
    Predict(PredictArgs),
}

#[derive(Args)]
pub(crate) struct MarginArgs {
    #[command(flatten)]
    pub(crate) common: LoopArgs,
    /// Feedback modes, comma-separated.
    #[arg(long, value_name = "LIST", default_value = "full-state,difference,polynomial,kalman,poly-kalman",
          value_parser = cli::list::<Feedback>())]
    pub(crate) feedback: List<Feedback>,
    /// Noise levels σ_n: a,b,c or start:stop:step.
    #[arg(long, allow_hyphen_values = true, value_name = "LIST", default_value = "0,0.3e-3,1e-3", value_parser = cli::list_in::<f64>(&interval::SIGMA))]
    pub(crate) sigma: List<f64>,
    /// Seeds per delay tried (seeds 0..N); the mean σ_z over them is held to the bound.
    #[arg(long, value_name = "N", default_value_t = 3, value_parser = cli::seeds())]
    pub(crate) seeds: u64,
    /// Bound on the mean σ_z in metres.
    #[arg(long, allow_hyphen_values = true, value_name = "M", default_value_t = 0.01, value_parser = cli::Number(&interval::POSITIVE))]
    pub(crate) bound: f64,
    /// Largest delay tried in seconds.
    #[arg(long, allow_hyphen_values = true, value_name = "S", default_value_t = 2.0, value_parser = cli::Number(&MAX_DELAY_TRIED))]
    pub(crate) max_delay: f64,
    /// Width of the final bracket in seconds.
    #[arg(long, allow_hyphen_values = true, value_name = "S", default_value_t = 0.01, value_parser = cli::Number(&interval::POSITIVE))]
    pub(crate) resolution: f64,
    /// Search without delay compensation, with it (the controller told delay_steps + round(τ/dt)
    /// samples), or both.
    #[arg(long, default_value = "both", value_parser = cli::named::<Compensation>())]
    pub(crate) compensation: Compensation,
    /// Deprecated: `--compensation both` (true) or `off` (false).
    #[arg(long, hide = true, num_args = 0..=1, default_missing_value = "true", conflicts_with = "compensation")]
    pub(crate) compensate: Option<bool>,
}

/// `--max-delay`'s range: a delay the network takes, above zero.
const MAX_DELAY_TRIED: interval::Interval =
    interval::Interval { low: 0.0, high: cosim::network::MAX_DELAY, open_low: true, open_high: false, unit: "s" };

/// `--len-z`'s and `--len-theta`'s range.
const WINDOW: interval::Interval = interval::Interval::closed(1.0, 1000.0, "samples");
/// `--order`'s range.
const ORDER: interval::Interval = interval::Interval::closed(0.0, 1000.0, "");

/// The polynomial filter's design grid (the paper's §V-A): tune.csv, tune.png, best.toml.
#[derive(Args)]
pub(crate) struct TuneArgs {
    #[command(flatten)]
    pub(crate) common: LoopArgs,
    /// Noise levels σ_n (each > 0): a,b,c or start:stop:step; every design also flies once
    /// without noise.
    #[arg(long, allow_hyphen_values = true, value_name = "LIST", default_value = "1e-3", value_parser = cli::list_in::<f64>(&interval::SIGMA))]
    pub(crate) sigma: List<f64>,
    /// Depth window lengths in samples: A, A:B or A:B:STEP, comma-separated.
    #[arg(long, value_name = "LIST", default_value = "3:40", value_parser = cli::list_in::<usize>(&WINDOW))]
    pub(crate) len_z: List<usize>,
    /// Pitch window lengths in samples: A, A:B or A:B:STEP, comma-separated.
    #[arg(long, value_name = "LIST", default_value = "3:40", value_parser = cli::list_in::<usize>(&WINDOW))]
    pub(crate) len_theta: List<usize>,
    /// Polynomial orders: A, A:B or A:B:STEP (a length must exceed the order).
    #[arg(long, value_name = "LIST", default_value = "1:3", value_parser = cli::list_in::<usize>(&ORDER))]
    pub(crate) order: List<usize>,
    /// Seeds per noisy case (seeds 0..N; the figures are their means).
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = cli::seeds())]
    pub(crate) seeds: u64,
}

/// `cosim predict`: the linear-theory answer.
#[derive(Args)]
pub(crate) struct PredictArgs {
    /// Its plant and controller are the ones linearised.
    #[command(flatten)]
    pub(crate) scenario: cli::ScenarioFile,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/predict")]
    pub(crate) out: PathBuf,
    /// Feedback modes, comma-separated.
    #[arg(long, value_name = "LIST", default_value = "full-state,difference,polynomial,kalman,poly-kalman",
          value_parser = cli::list::<Feedback>())]
    pub(crate) feedback: List<Feedback>,
    /// Noise levels σ_n: a,b,c or start:stop:step.
    #[arg(long, allow_hyphen_values = true, value_name = "LIST", default_value = "1e-4,3e-4,1e-3", value_parser = cli::list_in::<f64>(&interval::SIGMA))]
    pub(crate) sigma: List<f64>,
    /// Delays in whole samples whose spectral radius goes to predict_delays.csv.
    #[arg(long, value_name = "LIST", default_value = "0:20", value_parser = cli::list_in::<usize>(&PREDICT_DELAY_STEPS))]
    pub(crate) delay_steps: List<usize>,
    /// Delays without compensation, with it (the controller told the delay), or both.
    #[arg(long, default_value = "both", value_parser = cli::named::<Compensation>())]
    pub(crate) compensation: Compensation,
    /// Also tune the Kalman filter's noise weights by theory at this σ_n: kalman_tune.csv and
    /// kalman_best.toml.
    #[arg(long, allow_hyphen_values = true, value_name = "SIGMA", value_parser = cli::Number(&interval::POSITIVE))]
    pub(crate) tune_kalman: Option<f64>,
    /// Longest delay the linear delay margin is searched to, in samples.
    #[arg(long, value_name = "N", default_value_t = 20, value_parser = RangedU64ValueParser::<usize>::new().range(0..=PREDICT_MAX_DELAY as u64))]
    pub(crate) max_delay_steps: usize,
}

/// The longest delay `cosim predict` builds a loop for, in samples.
const PREDICT_MAX_DELAY: usize = cosim::predict::MAX_LINEAR_DELAY;
/// `cosim predict --delay-steps`' range.
const PREDICT_DELAY_STEPS: interval::Interval = interval::Interval::closed(0.0, PREDICT_MAX_DELAY as f64, "samples");

#[derive(Args)]
pub(crate) struct BenchArgs {
    /// Its controller parameters are the ones timed.
    #[command(flatten)]
    pub(crate) scenario: cli::ScenarioFile,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/bench")]
    pub(crate) out: PathBuf,
    /// Replays of the 1000 recorded samples per case and solver.
    #[arg(long, value_name = "N", default_value_t = 5, value_parser = RangedU64ValueParser::<usize>::new().range(1..))]
    pub(crate) passes: usize,
}

/// What every command that runs the loop takes: the scenario and its overrides, where the
/// results go, and how the runs are made.
#[derive(Args)]
pub(crate) struct LoopArgs {
    #[command(flatten)]
    pub(crate) scenario: ScenarioArgs,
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
}

/// The FMI version of the FMUs.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum FmiChoice {
    #[value(name = "2")]
    V2,
    #[value(name = "3")]
    V3,
}

impl LoopArgs {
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
pub(crate) enum Backend {
    InProcess,
    Fmu(FmuPair),
}

impl Backend {
    pub(crate) fn new(c: &LoopArgs) -> Result<Self, Error> {
        if !c.via_fmu {
            return Ok(Backend::InProcess);
        }
        let (dir, version) = c.fmus();
        Ok(Backend::Fmu(FmuPair::load(&dir, version)?))
    }

    pub(crate) fn run(&self, s: &Scenario) -> Result<Vec<cosim::Row>, Error> {
        match self {
            Backend::InProcess => run_in_process(s),
            Backend::Fmu(pair) => pair.run(s),
        }
    }

    pub(crate) fn run_recorded(&self, s: &Scenario) -> Result<(Vec<cosim::Row>, cosim::closed_loop::Record), Error> {
        match self {
            Backend::InProcess => cosim::closed_loop::run_in_process_recorded(s),
            Backend::Fmu(pair) => pair.run_recorded(s),
        }
    }

    pub(crate) fn how(&self) -> &'static str {
        match self {
            Backend::InProcess => "in process",
            Backend::Fmu(_) => "through the FMUs",
        }
    }
}

#[derive(Args)]
pub(crate) struct RunArgs {
    #[command(flatten)]
    pub(crate) common: LoopArgs,
    /// Feedback mode.
    #[arg(long, value_name = "MODE", value_parser = cli::named::<Feedback>())]
    pub(crate) feedback: Option<Feedback>,
    #[command(flatten)]
    pub(crate) noise: NoiseArgs,
    /// Samples between computing a command and applying it.
    #[arg(long, value_name = "N", value_parser = RangedU64ValueParser::<usize>::new().range(0..=MAX_DELAY_STEPS as u64))]
    pub(crate) delay_steps: Option<usize>,
    #[command(flatten)]
    pub(crate) network: NetworkArgs,
}

/// The most samples of delay a run may have.
const MAX_DELAY_STEPS: usize = cosim::scenario::MAX_DELAY_STEPS;

#[derive(Args)]
pub(crate) struct SweepArgs {
    #[command(flatten)]
    pub(crate) common: LoopArgs,
    /// Feedback modes, comma-separated.
    #[arg(long, value_name = "LIST", default_value = "difference,polynomial,kalman", value_parser = cli::list::<Feedback>())]
    pub(crate) feedback: List<Feedback>,
    /// Noise levels σ_n: a,b,c or start:stop:step.
    #[arg(long, allow_hyphen_values = true, value_name = "LIST", default_value = "0:1e-3:1e-4", value_parser = cli::list_in::<f64>(&interval::SIGMA))]
    pub(crate) sigma: List<f64>,
    /// Seeds per case (seeds 0..N).
    #[arg(long, value_name = "N", default_value_t = 5, value_parser = cli::seeds())]
    pub(crate) seeds: u64,
    /// Delays in whole samples, comma-separated (default: the scenario's).
    #[arg(long, value_name = "LIST", value_parser = cli::list_in::<usize>(&DELAY_STEPS))]
    pub(crate) delay_steps: Option<List<usize>>,
    /// Runs without delay compensation, with it (the controller told the delay), or both
    /// (default: the scenario's).
    #[arg(long, value_parser = cli::named::<Compensation>())]
    pub(crate) compensation: Option<Compensation>,
    /// Deprecated: `--compensation both`.
    #[arg(long, hide = true, num_args = 0..=1, default_missing_value = "true", conflicts_with = "compensation")]
    pub(crate) compensate: Option<bool>,
    #[command(flatten)]
    pub(crate) network: NetworkAxes,
    /// Run only slice I of N (0-based, balanced by estimated cost): sweep.csv gets a `cell`
    /// column and shard.json says what `cosim merge` needs.
    #[arg(long, value_name = "I/N")]
    pub(crate) shard: Option<cosim::shard::Shard>,
    /// Continue from the rows already in DIR/sweep.journal (after a kill or power loss).
    #[arg(long)]
    pub(crate) resume: bool,
}

/// `--delay-steps`' range in a sweep.
const DELAY_STEPS: interval::Interval = interval::Interval::closed(0.0, MAX_DELAY_STEPS as f64, "samples");

#[derive(Args)]
pub(crate) struct MergeArgs {
    /// The shards' output directories.
    #[arg(required = true, value_name = "DIR")]
    pub(crate) dirs: Vec<PathBuf>,
    /// Where sweep.csv and sweep.png of the whole grid go.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub(crate) out: PathBuf,
}

#[derive(Args)]
pub(crate) struct PlantArgs {
    #[command(flatten)]
    pub(crate) common: LoopArgs,
    /// The thrust table (CSV with the columns t, T_vf, T_vr; the first row at t = 0).
    #[arg(long, value_name = "F.csv")]
    pub(crate) thrust: PathBuf,
    #[command(flatten)]
    pub(crate) noise: NoiseArgs,
}

#[derive(Args)]
pub(crate) struct PaperArgs {
    #[command(flatten)]
    pub(crate) common: LoopArgs,
}
