//! `cosim`: run the Delphin2 depth/pitch MPC closed loop, sweep noise levels, or regenerate
//! the paper's figures. Invalid input exits with status 2 before anything is written.

#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use cosim::paper;
use cosim::scenario::Scenario;
use cosim::sweep::{self, Grid};
use cosim::via_fmu::FmuPair;
use cosim::{open_loop, output, plot, run_in_process, shard, summarize, Error};
use fmu_controller::Choice;
use fmu_controller::{Feedback, QpSolver};
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Parser)]
#[command(
    name = "cosim",
    version,
    about = "Closed-loop co-simulation of the Delphin2 depth/pitch MPC (Steenson et al.)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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
struct MarginArgs {
    #[command(flatten)]
    common: Common,
    /// Comma-separated feedback modes.
    #[arg(long, default_value = "full-state,difference,polynomial,kalman,poly-kalman", value_parser = sweep::parse_feedback_list)]
    feedback: std::vec::Vec<Feedback>,
    /// Noise levels: start:stop:step or a comma-separated list.
    #[arg(long, default_value = "0,0.3e-3,1e-3", value_parser = sweep::parse_sigma_list)]
    sigma: std::vec::Vec<f64>,
    /// Seeds per delay tried (seeds 0..N); the mean σ_z over them is held to the bound.
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// Bound on the mean σ_z \[m\].
    #[arg(long, default_value_t = 0.01)]
    bound: f64,
    /// Largest delay tried \[s\].
    #[arg(long, default_value_t = 2.0)]
    max_delay: f64,
    /// Width of the final bracket \[s\].
    #[arg(long, default_value_t = 0.01)]
    resolution: f64,
    /// Also search with delay compensation (the controller told delay_steps + round(τ/dt) samples).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    compensate: bool,
    /// Simulated time of each run \[s\].
    #[arg(long)]
    duration: Option<f64>,
}

/// The polynomial filter's design grid (the paper's §V-A): tune.csv, tune.png, best.toml.
// `std::vec::Vec` spelled out: clap reads a plain `Vec<T>` field as a repeatable flag, and these
// take one list each.
#[derive(Args)]
struct TuneArgs {
    #[command(flatten)]
    common: Common,
    /// Noise levels (each > 0); every design also flies once without noise.
    #[arg(long, default_value = "1e-3", value_parser = sweep::parse_sigma_list)]
    sigma: std::vec::Vec<f64>,
    /// Depth window lengths \[samples\]: A, A:B or A:B:STEP.
    #[arg(long, default_value = "3:40", value_parser = cosim::tune::parse_range)]
    len_z: std::vec::Vec<usize>,
    /// Pitch window lengths \[samples\]: A, A:B or A:B:STEP.
    #[arg(long, default_value = "3:40", value_parser = cosim::tune::parse_range)]
    len_theta: std::vec::Vec<usize>,
    /// Polynomial orders: A, A:B or A:B:STEP (a length must exceed the order).
    #[arg(long, default_value = "1:3", value_parser = cosim::tune::parse_range)]
    order: std::vec::Vec<usize>,
    /// Seeds per noisy case (the figures are their means).
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// Run length \[s\] (default: the scenario's).
    #[arg(long)]
    duration: Option<f64>,
}

#[derive(Args)]
struct BenchArgs {
    /// Scenario file (TOML); its controller parameters are the ones timed.
    #[arg(long, value_name = "F.toml")]
    scenario: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/bench")]
    out: PathBuf,
    /// Replays of the 1000 recorded samples per case and solver.
    #[arg(long, default_value_t = 5)]
    passes: usize,
}

#[derive(Args)]
struct Common {
    /// Scenario file (TOML) with [run], [plant] and [controller] tables; flags override it.
    #[arg(long, value_name = "F.toml")]
    scenario: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out")]
    out: PathBuf,
    /// Run the plant and the controller as FMUs (bit-identical to the in-process run).
    #[arg(long)]
    via_fmu: bool,
    /// The FMI version of the FMUs `--via-fmu` runs: 2 (target/fmu) or 3 (target/fmu/fmi3).
    #[arg(long, value_enum, default_value = "2")]
    fmi: FmiChoice,
    /// Where Delphin2DepthPitch.fmu and MpcDepthPitch.fmu are (`cargo xtask fmus` puts them in
    /// target/fmu, the FMI 3.0 pair in target/fmu/fmi3); the default follows `--fmi`.
    #[arg(long, value_name = "DIR")]
    fmu_dir: Option<PathBuf>,
    /// QP solver for the thrust limits: hildreth (the paper's) or active-set (exact).
    #[arg(long, value_parser = QpSolver::parse_name)]
    qp_solver: Option<QpSolver>,
}

/// The FMI version of the FMUs.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum FmiChoice {
    #[value(name = "2")]
    V2,
    #[value(name = "3")]
    V3,
}

impl Common {
    /// The FMUs' folder, and the version they must be.
    fn fmus(&self) -> (PathBuf, fmu_host::FmiVersion) {
        let (default, version) = match self.fmi {
            FmiChoice::V2 => ("target/fmu", fmu_host::FmiVersion::V2),
            FmiChoice::V3 => ("target/fmu/fmi3", fmu_host::FmiVersion::V3),
        };
        (self.fmu_dir.clone().unwrap_or_else(|| default.into()), version)
    }
}

/// How runs are executed: in process, or through the FMUs (loaded once).
enum Runner {
    InProcess,
    Fmu(FmuPair),
}

impl Runner {
    fn new(c: &Common) -> Result<Self, Error> {
        if !c.via_fmu {
            return Ok(Runner::InProcess);
        }
        let (dir, version) = c.fmus();
        Ok(Runner::Fmu(FmuPair::load(&dir, version)?))
    }

    fn run(&self, s: &Scenario) -> Result<Vec<cosim::Row>, Error> {
        match self {
            Runner::InProcess => run_in_process(s),
            Runner::Fmu(pair) => pair.run(s),
        }
    }

    fn run_recorded(&self, s: &Scenario) -> Result<(Vec<cosim::Row>, cosim::closed_loop::Record), Error> {
        match self {
            Runner::InProcess => cosim::closed_loop::run_in_process_recorded(s),
            Runner::Fmu(pair) => pair.run_recorded(s),
        }
    }

    fn how(&self) -> &'static str {
        match self {
            Runner::InProcess => "in process",
            Runner::Fmu(_) => "through the FMUs",
        }
    }
}

#[derive(Args)]
struct RunArgs {
    #[command(flatten)]
    common: Common,
    /// Feedback mode: full-state, difference, polynomial, kalman or poly-kalman.
    #[arg(long, value_parser = Feedback::parse_name)]
    feedback: Option<Feedback>,
    #[command(flatten)]
    one: OneRun,
    /// Samples between computing a command and applying it.
    #[arg(long)]
    delay_steps: Option<usize>,
    #[command(flatten)]
    network: NetworkArgs,
}

/// The network between controller and plant, in virtual time (see `applied.csv`).
#[derive(Args)]
struct NetworkArgs {
    /// Delay of every command \[s\], any fraction of a sample (on top of --delay-steps).
    #[arg(long, value_name = "S")]
    delay: Option<f64>,
    /// Jitter on top of the delay \[s\]: a uniform law's width or an exponential's mean.
    #[arg(long, value_name = "S")]
    jitter: Option<f64>,
    /// The jitter's law.
    #[arg(long, value_enum)]
    jitter_kind: Option<cosim::network::JitterKind>,
    /// Long-run fraction of the commands lost, in [0, 1).
    #[arg(long, value_name = "P")]
    loss: Option<f64>,
    /// Mean length of a burst of losses, in commands (1: independent losses).
    #[arg(long, value_name = "N")]
    burst: Option<f64>,
    /// Seed of the network's jitter and losses.
    #[arg(long, value_name = "N")]
    network_seed: Option<u64>,
}

impl NetworkArgs {
    fn apply(&self, n: &mut cosim::network::Network) {
        n.delay = self.delay.unwrap_or(n.delay);
        n.jitter = self.jitter.unwrap_or(n.jitter);
        n.jitter_kind = self.jitter_kind.unwrap_or(n.jitter_kind);
        n.loss = self.loss.unwrap_or(n.loss);
        n.burst = self.burst.unwrap_or(n.burst);
        n.seed = self.network_seed.unwrap_or(n.seed);
    }
}

#[derive(Args)]
struct SweepArgs {
    #[command(flatten)]
    common: Common,
    /// Comma-separated feedback modes.
    #[arg(long, default_value = "difference,polynomial,kalman", value_parser = sweep::parse_feedback_list)]
    feedback: std::vec::Vec<Feedback>,
    /// Noise levels: start:stop:step or a comma-separated list.
    #[arg(long, default_value = "0:1e-3:1e-4", value_parser = sweep::parse_sigma_list)]
    sigma: std::vec::Vec<f64>,
    /// Number of seeds per case (seeds 0..N).
    #[arg(long, default_value_t = 5)]
    seeds: u64,
    /// Comma-separated delays in samples.
    #[arg(long, value_parser = sweep::parse_delay_list)]
    delay_steps: Option<std::vec::Vec<usize>>,
    /// Sweep with and without delay compensation (the controller told the delay).
    #[arg(long)]
    compensate: bool,
    /// Comma-separated network delays \[s\], any fraction of a sample (see `cosim run --delay`).
    #[arg(long, value_parser = sweep::parse_number_list)]
    delay: Option<std::vec::Vec<f64>>,
    /// Comma-separated network jitters \[s\].
    #[arg(long, value_parser = sweep::parse_number_list)]
    jitter: Option<std::vec::Vec<f64>>,
    /// Comma-separated loss fractions, each in [0, 1).
    #[arg(long, value_parser = sweep::parse_number_list)]
    loss: Option<std::vec::Vec<f64>>,
    /// The jitter's law, the losses' burst length and the network's seed, for every run.
    #[arg(long, value_enum)]
    jitter_kind: Option<cosim::network::JitterKind>,
    #[arg(long, value_name = "N")]
    burst: Option<f64>,
    #[arg(long, value_name = "N")]
    network_seed: Option<u64>,
    /// Simulated time of each run \[s\].
    #[arg(long)]
    duration: Option<f64>,
    /// Run only slice I of N (0-based, balanced by estimated cost): sweep.csv gets a `cell`
    /// column and shard.json says what `cosim merge` needs.
    #[arg(long, value_name = "I/N")]
    shard: Option<cosim::shard::Shard>,
    /// Continue from the rows already in DIR/sweep.journal (after a kill or power loss).
    #[arg(long)]
    resume: bool,
}

#[derive(Args)]
struct MergeArgs {
    /// The shards' output directories.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Where sweep.csv and sweep.png of the whole grid go.
    #[arg(long, value_name = "DIR", default_value = "out")]
    out: PathBuf,
}

#[derive(Args)]
struct PlantArgs {
    #[command(flatten)]
    common: Common,
    /// The thrust table (CSV with the columns t, T_vf, T_vr; the first row at t = 0).
    #[arg(long, value_name = "F.csv")]
    thrust: PathBuf,
    #[command(flatten)]
    one: OneRun,
}

/// The flags of one run that override its scenario.
#[derive(Args)]
struct OneRun {
    /// Measurement noise σ_n on depth \[m\] and pitch \[rad\].
    #[arg(long)]
    sigma: Option<f64>,
    /// Seed of the sensor noise.
    #[arg(long)]
    seed: Option<u64>,
    /// Simulated time \[s\].
    #[arg(long)]
    duration: Option<f64>,
}

impl OneRun {
    fn apply(&self, s: &mut Scenario) {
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
struct PaperArgs {
    #[command(flatten)]
    common: Common,
}

fn base_scenario(c: &Common) -> Result<Scenario, Error> {
    let mut s = match &c.scenario {
        Some(path) => Scenario::from_toml_file(path)?,
        None => Scenario::default(),
    };
    if let Some(q) = c.qp_solver {
        s.controller.qp_solver = q;
    }
    Ok(s)
}

/// A progress bar with an ETA on a terminal; on a pipe (a batch job's log), one line at every
/// tenth of the runs instead.
struct Progress {
    bar: ProgressBar,
    what: String,
    len: usize,
    done: std::sync::atomic::AtomicUsize,
    pipe: bool,
    start: std::time::Instant,
}

impl Progress {
    fn inc(&self) {
        self.bar.inc(1);
        let k = self.done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if self.pipe && (k * 10 / self.len.max(1) > (k - 1) * 10 / self.len.max(1) || k == self.len) {
            let elapsed = self.start.elapsed().as_secs_f64();
            let eta = elapsed / k as f64 * (self.len - k) as f64;
            eprintln!("{}: {k}/{} runs, {elapsed:.0} s elapsed, ETA {eta:.0} s", self.what, self.len);
        }
    }

    fn finish(&self) {
        self.bar.finish();
    }
}

fn progress(len: usize, what: &str) -> Progress {
    use std::io::IsTerminal;
    let pipe = !std::io::stderr().is_terminal();
    let bar = if pipe { ProgressBar::hidden() } else { ProgressBar::new(len as u64) };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, ETA {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    Progress { bar, what: what.to_string(), len, done: 0.into(), pipe, start: std::time::Instant::now() }
}

fn run(args: RunArgs) -> Result<(), Error> {
    let mut s = base_scenario(&args.common)?;
    if let Some(f) = args.feedback {
        s.set_feedback(f);
    }
    args.one.apply(&mut s);
    if let Some(d) = args.delay_steps {
        s.run.delay_steps = d;
    }
    args.network.apply(&mut s.run.network);
    s.validate()?;
    let runner = Runner::new(&args.common)?;
    let (rows, record) = runner.run_recorded(&s)?;
    let summary = summarize(&s, &rows);
    let out = &args.common.out;
    output::create_dir(out)?;
    output::write_csv(&out.join("trajectory.csv"), &rows)?;
    // Each change of the command the plant flies, at the instant it took effect.
    output::write_csv(&out.join("applied.csv"), &record.applied)?;
    if !s.run.network.is_ideal() {
        output::write_json(&out.join("network.json"), &record.network)?;
    }
    output::write_json(&out.join("summary.json"), &summary)?;
    let title = format!(
        "{} feedback, σ_n = {:e}, seed {}, delay {} samples",
        summary.feedback, summary.sigma_noise, summary.seed, summary.delay_steps
    );
    plot::trajectory(&out.join("trajectory.png"), &title, &rows)?;
    println!("{}", serde_json::to_string_pretty(&summary).expect("summary serialises"));
    Ok(())
}

fn sweep_cmd(args: SweepArgs) -> Result<(), Error> {
    let mut base = base_scenario(&args.common)?;
    if let Some(d) = args.duration {
        base.run.duration = d;
    }
    if args.seeds == 0 {
        return Err(Error::Argument("--seeds must be at least 1".into()));
    }
    let net = &mut base.run.network;
    net.jitter_kind = args.jitter_kind.unwrap_or(net.jitter_kind);
    net.burst = args.burst.unwrap_or(net.burst);
    net.seed = args.network_seed.unwrap_or(net.seed);
    let grid = Grid {
        feedback: args.feedback.clone(),
        sigma: args.sigma.clone(),
        seeds: (0..args.seeds).collect(),
        delay_steps: args.delay_steps.clone().unwrap_or_else(|| vec![base.run.delay_steps]),
        compensation: if args.compensate { vec![false, true] } else { vec![base.controller.delay_compensation > 0] },
        delay: args.delay.clone().unwrap_or_default(),
        jitter: args.jitter.clone().unwrap_or_default(),
        loss: args.loss.clone().unwrap_or_default(),
    };
    let sweep_grid = sweep::SweepGrid { base, grid };
    let cases = sweep_grid.cases()?;
    let hash = sweep_grid.hash(&cases);
    let mine = shard::cells_of(&cases.iter().map(sweep::cost).collect::<Vec<_>>(), args.shard);
    let out = &args.common.out;
    output::create_dir(out)?;
    let (journal, done) =
        shard::Journal::open::<sweep::SweepRow>(&out.join("sweep.journal"), &hash, args.shard, args.resume)?;
    let have: std::collections::BTreeSet<usize> = done.iter().map(|(c, _)| *c).collect();
    let todo: Vec<usize> = mine.iter().copied().filter(|c| !have.contains(c)).collect();
    if args.resume {
        eprintln!(
            "resuming: {} of {} runs are in the journal, {} to go",
            mine.len() - todo.len(),
            mine.len(),
            todo.len()
        );
    }
    let runner = Runner::new(&args.common)?;
    let bar = progress(todo.len(), "sweep");
    let finished = sweep::run_cells(&cases, &todo, |s| runner.run(s), &|c, row| journal.append(c, row), &|| bar.inc())?;
    bar.finish();
    let mut rows: std::collections::BTreeMap<usize, sweep::SweepRow> = done.into_iter().collect();
    rows.extend(finished);
    let mut rows: Vec<(usize, sweep::SweepRow)> = mine.iter().map(|c| (*c, rows[c].clone())).collect();
    let mut only_rows: Vec<sweep::SweepRow> = rows.iter().map(|(_, r)| r.clone()).collect();
    sweep::network_columns(&mut only_rows);
    for ((_, r), n) in rows.iter_mut().zip(only_rows) {
        *r = n;
    }
    match args.shard {
        Some(sh) => {
            shard::write_rows_with_cell(&out.join("sweep.csv"), &rows)?;
            let info = shard::ShardInfo {
                grid_hash: hash,
                shard: sh,
                cells: cases.len(),
                shard_cells: mine,
                grid: sweep_grid,
            };
            output::write_json(&out.join("shard.json"), &info)?;
            println!(
                "shard {sh}: {} runs written to {} (merge the shards with `cosim merge`)",
                rows.len(),
                out.join("sweep.csv").display()
            );
        }
        None => {
            let rows: Vec<sweep::SweepRow> = rows.into_iter().map(|(_, r)| r).collect();
            write_sweep(out, &sweep_grid.grid, &rows)?;
        }
    }
    Ok(())
}

/// sweep.csv and sweep.png of a whole grid.
fn write_sweep(out: &std::path::Path, grid: &Grid, rows: &[sweep::SweepRow]) -> Result<(), Error> {
    // The shards of a merge each have the network columns or not; the whole has them if any does.
    let mut rows = rows.to_vec();
    sweep::network_columns(&mut rows);
    let rows = &rows[..];
    output::write_csv(&out.join("sweep.csv"), rows)?;
    let series = sweep::series(grid, rows);
    plot::sweep(&out.join("sweep.png"), "σ of depth, pitch and Δu against measurement noise", &series)?;
    let mut delays: Vec<f64> = rows.iter().map(|r| r.network().0).collect();
    delays.dedup();
    if rows.iter().any(|r| r.delay.is_some()) && delays.len() > 1 {
        plot::sweep_delay(&out.join("sweep_delay.png"), "σ of depth and Δu against the network delay", rows)?;
    }
    println!("{} runs written to {}", rows.len(), out.join("sweep.csv").display());
    Ok(())
}

fn merge_cmd(args: MergeArgs) -> Result<(), Error> {
    let (sweep_grid, rows) = shard::merge::<sweep::SweepGrid, sweep::SweepRow>(
        &args.dirs,
        |d| shard::read_rows_with_cell(&d.join("sweep.csv")),
        |g, c| g.cases().ok().and_then(|cases| cases.get(c).map(sweep::label)).unwrap_or_default(),
    )?;
    // The grid rebuilt from the shards' description must be the one they ran.
    let cases = sweep_grid.cases()?;
    let hash = sweep_grid.hash(&cases);
    let stated: shard::ShardInfo<serde_json::Value> = serde_json::from_str(
        &std::fs::read_to_string(args.dirs[0].join("shard.json"))
            .map_err(|e| Error::Io { path: args.dirs[0].display().to_string(), why: e.to_string() })?,
    )
    .map_err(|e| Error::Argument(e.to_string()))?;
    if hash != stated.grid_hash {
        return Err(Error::Argument(format!(
            "the shards' grid rebuilds to hash {hash}, not the {} they ran (another version of cosim?)",
            stated.grid_hash
        )));
    }
    output::create_dir(&args.out)?;
    write_sweep(&args.out, &sweep_grid.grid, &rows)
}

fn plant_cmd(args: PlantArgs) -> Result<(), Error> {
    let mut s = base_scenario(&args.common)?;
    args.one.apply(&mut s);
    s.validate()?;
    let table = open_loop::read_thrust_table(&args.thrust)?;
    let rows = match Runner::new(&args.common)? {
        Runner::InProcess => open_loop::drive_in_process(&s, &table)?,
        Runner::Fmu(pair) => pair.drive_plant(&s, &table)?,
    };
    let out = &args.common.out;
    output::create_dir(out)?;
    output::write_csv(&out.join("plant.csv"), &rows)?;
    println!("{} samples written to {}", rows.len(), out.join("plant.csv").display());
    Ok(())
}

fn bench_cmd(args: BenchArgs) -> Result<(), Error> {
    let base = match &args.scenario {
        Some(path) => Scenario::from_toml_file(path)?,
        None => Scenario::default(),
    };
    base.validate()?;
    if args.passes == 0 {
        return Err(Error::Argument("--passes must be at least 1".into()));
    }
    let report = cosim::bench::run(&base, args.passes)?;
    output::create_dir(&args.out)?;
    output::write_json(&args.out.join("bench.json"), &report)?;
    println!("{:<11} {:>5} {:>10} {:>8} {:>8} {:>8} {:>6}", "mode", "σ_n", "solver", "median", "p90", "p99", "active");
    for (mode, by_sigma) in &report {
        for (sigma, cell) in by_sigma {
            for &solver in QpSolver::ALL {
                let f = &cell[solver.name()];
                println!(
                    "{mode:<11} {sigma:>5} {:>10} {:>6.2}µs {:>6.2}µs {:>6.2}µs {:>6}",
                    solver.name(),
                    f["median_us"].as_f64().unwrap_or(0.0),
                    f["p90_us"].as_f64().unwrap_or(0.0),
                    f["p99_us"].as_f64().unwrap_or(0.0),
                    f["max_active"]
                );
            }
        }
    }
    println!("written to {}", args.out.join("bench.json").display());
    Ok(())
}

fn margin_cmd(args: MarginArgs) -> Result<(), Error> {
    let mut base = base_scenario(&args.common)?;
    if let Some(d) = args.duration {
        base.run.duration = d;
    }
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(Error::Argument(format!("--{name} = {v} must be finite and > 0")))
        }
    };
    positive("bound", args.bound)?;
    positive("resolution", args.resolution)?;
    positive("max-delay", args.max_delay)?;
    if args.max_delay > cosim::network::MAX_DELAY || args.seeds == 0 {
        return Err(Error::Argument(format!(
            "--max-delay must be at most {} s and --seeds at least 1",
            cosim::network::MAX_DELAY
        )));
    }
    let search = cosim::margin::MarginSearch {
        feedback: args.feedback.clone(),
        sigma: args.sigma.clone(),
        seeds: (0..args.seeds).collect(),
        bound: args.bound,
        max_delay: args.max_delay,
        resolution: args.resolution,
        compensation: if args.compensate { vec![false, true] } else { vec![false] },
    };
    let runner = Runner::new(&args.common)?;
    let cases = search.feedback.len() * search.sigma.len() * search.compensation.len();
    let bar = progress(cases, "margin");
    let rows = cosim::margin::compute(&base, &search, &|s| runner.run(s), &|| bar.inc())?;
    bar.finish();
    let out = &args.common.out;
    output::create_dir(out)?;
    output::write_csv(&out.join("margin.csv"), &rows)?;
    let title = format!("Delay margin: mean σ_z ≤ {} m and settled ({} seeds)", args.bound, args.seeds);
    plot::margin(&out.join("margin.png"), &title, &rows)?;
    for r in &rows {
        let fate = match (r.passes_without_delay, r.fails_at) {
            (false, _) => format!("fails the bound without delay (σ_z = {:.4} m)", r.sigma_z_at_margin),
            (true, None) => format!("≥ {} s (nothing up to it fails)", r.margin),
            (true, Some(f)) => format!("{:.3} s (fails at {f:.3} s)", r.margin),
        };
        let comp = if r.compensated { ", compensated" } else { "" };
        println!("{:<12} σ_n = {:<7e}{comp}: {fate}", r.feedback, r.sigma_noise);
    }
    Ok(())
}

fn tune_cmd(args: TuneArgs) -> Result<(), Error> {
    let mut base = base_scenario(&args.common)?;
    if let Some(d) = args.duration {
        base.run.duration = d;
    }
    let grid = cosim::tune::TuneGrid {
        sigmas: args.sigma,
        len_z: args.len_z,
        len_theta: args.len_theta,
        orders: args.order,
        seeds: args.seeds,
    };
    grid.validate()?;
    let runner = Runner::new(&args.common)?;
    let bar = progress(grid.runs(), "tune-filter");
    let tune = cosim::tune::compute(&base, &grid, &|s| runner.run(s), &|| bar.inc())?;
    bar.finish();
    tune.write(&args.common.out)?;
    println!(
        "{} designs, bandwidth {:.4} rad/s; criterion: {}",
        grid.designs().len(),
        tune.omega_b,
        cosim::tune::criterion(tune.criterion_sigma())
    );
    match &tune.best {
        Some(b) => println!(
            "best: order {}, poly_len_z {}, poly_len_theta {}: σ_z = {:.4e} m, σ_Δu = {:.4e} N, noise-free overshoot {:.1}% (best.toml)",
            b.order, b.len_z, b.len_theta, b.sigma_z, b.sigma_du, 100.0 * b.overshoot_noise_free
        ),
        None => println!("no design meets the criterion (no best.toml)"),
    }
    println!("written to {}", args.common.out.display());
    Ok(())
}

fn paper_cmd(args: PaperArgs) -> Result<(), Error> {
    let base = base_scenario(&args.common)?;
    base.validate()?;
    let runner = Runner::new(&args.common)?;
    let bar = progress(paper::runs(), "paper");
    let result = paper::compute(&base, &|s| runner.run(s), runner.how(), &|| bar.inc())?;
    bar.finish();
    result.write(&args.common.out)?;
    println!("{}", result.report());
    println!("Figures, CSV and report.md written to {}", args.common.out.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => run(a),
        Command::Sweep(a) => sweep_cmd(a),
        Command::Paper(a) => paper_cmd(a),
        Command::Plant(a) => plant_cmd(a),
        Command::Bench(a) => bench_cmd(a),
        Command::Merge(a) => merge_cmd(a),
        Command::TuneFilter(a) => tune_cmd(a),
        Command::Margin(a) => margin_cmd(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
