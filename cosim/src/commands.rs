//! The body of each `cosim` subcommand, and the progress line the long ones show.

use cosim::output::{self, file};
use cosim::paper;
use cosim::sweep::{self, Grid};
use cosim::{open_loop, plot, shard, summarize, Error};
use delphin2_mpc::Choice;
use indicatif::{ProgressBar, ProgressStyle};

use cosim::cli::Compensation;
use delphin2_mpc::QpSolver;

use crate::args::*;

/// A progress bar with an ETA on a terminal; on a pipe (a batch job's log), one line at every
/// tenth of the runs instead.
pub(crate) struct Progress {
    bar: ProgressBar,
    what: String,
    len: usize,
    done: std::sync::atomic::AtomicUsize,
    pipe: bool,
    start: std::time::Instant,
}

impl Progress {
    pub(crate) fn inc(&self) {
        self.bar.inc(1);
        let k = self.done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if self.pipe && (k * 10 / self.len.max(1) > (k - 1) * 10 / self.len.max(1) || k == self.len) {
            let elapsed = self.start.elapsed().as_secs_f64();
            let eta = elapsed / k as f64 * (self.len - k) as f64;
            eprintln!("{}: {k}/{} runs, {elapsed:.0} s elapsed, ETA {eta:.0} s", self.what, self.len);
        }
    }

    pub(crate) fn finish(&self) {
        self.bar.finish();
    }
}

pub(crate) fn progress(len: usize, what: &str) -> Progress {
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

pub(crate) fn run(args: RunArgs) -> Result<(), Error> {
    let mut s = args.common.scenario.load()?;
    if let Some(f) = args.feedback {
        s.set_feedback(f);
    }
    args.noise.apply(&mut s);
    if let Some(d) = args.delay_steps {
        s.run.delay_steps = d;
    }
    args.network.apply(&mut s.run.network);
    s.validate()?;
    let runner = Backend::new(&args.common)?;
    let (rows, record) = runner.run_recorded(&s)?;
    let summary = summarize(&s, &rows);
    let out = &args.common.out;
    output::create_dir(out)?;
    output::write_csv(&out.join(file::TRAJECTORY), &rows)?;
    // Each change of the command the plant flies, at the instant it took effect.
    output::write_csv(&out.join(file::APPLIED), &record.applied)?;
    if !s.run.network.is_ideal() {
        output::write_json(&out.join(file::NETWORK), &record.network)?;
    }
    output::write_json(&out.join(file::SUMMARY), &summary)?;
    let title = format!(
        "{} feedback, σ_n = {:e}, seed {}, delay {} samples",
        summary.feedback, summary.sigma_noise, summary.seed, summary.delay_steps
    );
    plot::trajectory(&out.join(file::TRAJECTORY_PLOT), &title, &rows)?;
    println!("{}", serde_json::to_string_pretty(&summary).expect("summary serialises"));
    Ok(())
}

pub(crate) fn sweep_cmd(args: SweepArgs) -> Result<(), Error> {
    let mut base = args.common.scenario.load()?;
    let compensation = match args.compensate {
        Some(c) => Compensation::from_deprecated(c, args.compensation),
        None => args.compensation,
    };
    args.network.law.apply(&mut base.run.network);
    // A list left out is the base's one value (`Grid::scenarios`); the grid holds only the lists
    // given, so a sweep without a network describes itself as before.
    let given = |l: &Option<cosim::cli::List<f64>>| l.clone().map(Vec::from).unwrap_or_default();
    let grid = Grid {
        feedback: args.feedback.to_vec(),
        sigma: args.sigma.to_vec(),
        seeds: (0..args.seeds).collect(),
        delay_steps: args.delay_steps.as_ref().map_or_else(|| vec![base.run.delay_steps], |d| d.to_vec()),
        compensation: compensation.map_or_else(|| vec![base.controller.delay_compensation > 0], Compensation::runs),
        delay: given(&args.network.delay),
        jitter: given(&args.network.jitter),
        loss: given(&args.network.loss),
        burst: given(&args.network.burst),
    };
    let sweep_grid = sweep::SweepGrid { base, grid };
    let cases = sweep_grid.cases()?;
    let hash = sweep_grid.hash(&cases);
    let shard_cells = shard::cells_of(&cases.iter().map(sweep::cost).collect::<Vec<_>>(), args.shard);
    let out = &args.common.out;
    output::create_dir(out)?;
    let (journal, done) = shard::Journal::open::<sweep::SweepRow>(
        &out.join(output::file::SWEEP_JOURNAL),
        &hash,
        args.shard,
        args.resume,
    )?;
    let done_cells: std::collections::BTreeSet<usize> = done.iter().map(|(c, _)| *c).collect();
    let remaining: Vec<usize> = shard_cells.iter().copied().filter(|c| !done_cells.contains(c)).collect();
    if args.resume {
        eprintln!(
            "resuming: {} of {} runs are in the journal, {} to go",
            shard_cells.len() - remaining.len(),
            shard_cells.len(),
            remaining.len()
        );
    }
    let runner = Backend::new(&args.common)?;
    let bar = progress(remaining.len(), "sweep");
    let finished =
        sweep::run_cells(&cases, &remaining, |s| runner.run(s), &|c, row| journal.append(c, row), &|| bar.inc())?;
    bar.finish();
    let mut rows: std::collections::BTreeMap<usize, sweep::SweepRow> = done.into_iter().collect();
    rows.extend(finished);
    let mut rows: Vec<(usize, sweep::SweepRow)> = shard_cells.iter().map(|c| (*c, rows[c].clone())).collect();
    // A sweep over bursts says each row's (the journal keeps the rows as the runs gave them).
    if !sweep_grid.grid.burst.is_empty() {
        for (c, r) in rows.iter_mut() {
            r.burst = Some(cases[*c].run.network.burst);
        }
    }
    let mut only_rows: Vec<sweep::SweepRow> = rows.iter().map(|(_, r)| r.clone()).collect();
    sweep::network_columns(&mut only_rows);
    for ((_, r), n) in rows.iter_mut().zip(only_rows) {
        *r = n;
    }
    match args.shard {
        Some(sh) => {
            shard::write_rows_with_cell(&out.join(file::SWEEP), &rows)?;
            let info =
                shard::ShardInfo { grid_hash: hash, shard: sh, cells: cases.len(), shard_cells, grid: sweep_grid };
            output::write_json(&out.join(file::SHARD), &info)?;
            println!(
                "shard {sh}: {} runs written to {} (merge the shards with `cosim merge`)",
                rows.len(),
                out.join(file::SWEEP).display()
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
pub(crate) fn write_sweep(out: &std::path::Path, grid: &Grid, rows: &[sweep::SweepRow]) -> Result<(), Error> {
    // The shards of a merge each have the network columns or not; the whole has them if any does.
    let mut rows = rows.to_vec();
    sweep::network_columns(&mut rows);
    let rows = &rows[..];
    output::write_csv(&out.join(file::SWEEP), rows)?;
    let series = sweep::series(grid, rows);
    plot::sweep(&out.join(file::SWEEP_PLOT), "σ of depth, pitch and Δu against measurement noise", &series)?;
    let mut delays: Vec<f64> = rows.iter().map(|r| r.network().0).collect();
    delays.dedup();
    if rows.iter().any(|r| r.delay.is_some()) && delays.len() > 1 {
        plot::sweep_delay(&out.join(file::SWEEP_DELAY_PLOT), "σ of depth and Δu against the network delay", rows)?;
    }
    println!("{} runs written to {}", rows.len(), out.join(file::SWEEP).display());
    Ok(())
}

pub(crate) fn merge_cmd(args: MergeArgs) -> Result<(), Error> {
    let (sweep_grid, rows) = shard::merge::<sweep::SweepGrid, sweep::SweepRow>(
        &args.dirs,
        |d| shard::read_rows_with_cell(&d.join(file::SWEEP)),
        |g, c| g.cases().ok().and_then(|cases| cases.get(c).map(sweep::label)).unwrap_or_default(),
    )?;
    // The grid rebuilt from the shards' description must be the one they ran.
    let cases = sweep_grid.cases()?;
    let hash = sweep_grid.hash(&cases);
    let stated: shard::ShardInfo<serde_json::Value> = serde_json::from_str(
        &std::fs::read_to_string(args.dirs[0].join(file::SHARD))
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

pub(crate) fn plant_cmd(args: PlantArgs) -> Result<(), Error> {
    let mut s = args.common.scenario.load()?;
    args.noise.apply(&mut s);
    s.validate()?;
    let table = open_loop::read_thrust_table(&args.thrust)?;
    let rows = match Backend::new(&args.common)? {
        Backend::InProcess => open_loop::drive_in_process(&s, &table)?,
        Backend::Fmu(pair) => pair.drive_plant(&s, &table)?,
    };
    let out = &args.common.out;
    output::create_dir(out)?;
    output::write_csv(&out.join(file::PLANT), &rows)?;
    println!("{} samples written to {}", rows.len(), out.join(file::PLANT).display());
    Ok(())
}

pub(crate) fn bench_cmd(args: BenchArgs) -> Result<(), Error> {
    let base = args.scenario.read()?;
    base.validate()?;
    let report = cosim::bench::run(&base, args.passes)?;
    output::create_dir(&args.out)?;
    output::write_json(&args.out.join(file::BENCH), &report)?;
    println!("{:<11} {:>5} {:>10} {:>8} {:>8} {:>8} {:>6}", "mode", "σ_n", "solver", "median", "p90", "p99", "active");
    for (mode, by_sigma) in &report {
        for (sigma, cell) in by_sigma {
            for &solver in QpSolver::ALL {
                let f = cell.of(solver);
                println!(
                    "{mode:<11} {sigma:>5} {:>10} {:>6.2}µs {:>6.2}µs {:>6.2}µs {:>6}",
                    solver.name(),
                    f.median_us,
                    f.p90_us,
                    f.p99_us,
                    f.max_active
                );
            }
        }
    }
    println!("written to {}", args.out.join(file::BENCH).display());
    Ok(())
}

pub(crate) fn margin_cmd(args: MarginArgs) -> Result<(), Error> {
    let base = args.common.scenario.load()?;
    let compensation = match args.compensate {
        Some(c) => Compensation::from_deprecated(c, Some(Compensation::Off)).unwrap_or(args.compensation),
        None => args.compensation,
    };
    let search = cosim::margin::MarginSearch {
        feedback: args.feedback.to_vec(),
        sigma: args.sigma.to_vec(),
        seeds: (0..args.seeds).collect(),
        bound: args.bound,
        max_delay: args.max_delay,
        resolution: args.resolution,
        compensation: compensation.runs(),
    };
    let runner = Backend::new(&args.common)?;
    let cases = search.feedback.len() * search.sigma.len() * search.compensation.len();
    let bar = progress(cases, "margin");
    let rows = cosim::margin::compute(&base, &search, &|s| runner.run(s), &|| bar.inc())?;
    bar.finish();
    let out = &args.common.out;
    output::create_dir(out)?;
    output::write_csv(&out.join(file::MARGIN), &rows)?;
    let title = format!("Delay margin: mean σ_z ≤ {} m and settled ({} seeds)", args.bound, args.seeds);
    plot::margin(&out.join(file::MARGIN_PLOT), &title, &rows)?;
    for r in &rows {
        let fate = match (r.passes_without_delay, r.fails_at) {
            (false, _) => format!("fails the bound without delay (σ_z = {:.4} m)", r.sigma_z_at_margin),
            (true, None) => format!("≥ {} s (nothing up to it fails)", r.margin),
            (true, Some(f)) => format!("{:.3} s (fails at {f:.3} s)", r.margin),
        };
        let comp = if r.compensated { ", compensated" } else { "" };
        let linear = r.linear_margin.map_or_else(|| format!("> {} s", args.max_delay), |m| format!("{m} s"));
        println!("{:<12} σ_n = {:<7e}{comp}: {fate}; linear {linear}", r.feedback, r.sigma_noise);
    }
    Ok(())
}

pub(crate) fn predict_cmd(args: PredictArgs) -> Result<(), Error> {
    let base = args.scenario.read()?;
    let spec = cosim::predict::Prediction {
        feedback: args.feedback.to_vec(),
        sigma: args.sigma.to_vec(),
        delay_steps: args.delay_steps.to_vec(),
        compensation: args.compensation.runs(),
        max_delay_steps: args.max_delay_steps,
    };
    let free = |s: &cosim::scenario::Scenario| Ok(summarize(s, &cosim::run_in_process(s)?));
    let (rows, delays) = cosim::predict::compute(&base, &spec, &free)?;
    output::create_dir(&args.out)?;
    output::write_csv(&args.out.join(file::PREDICT), &rows)?;
    output::write_csv(&args.out.join(file::PREDICT_DELAYS), &delays)?;
    let longest = cosim::predict::seconds(args.max_delay_steps, base.controller.dt);
    let margin = |d: Option<f64>| d.map_or_else(|| format!("> {longest} s"), |d| format!("{d} s"));
    for r in &rows {
        println!(
            "{:<12} σ_n = {:<7e} σ_z = {:.3e} m (noise {:.3e}), σ_Δu = {:.3e} N, ρ = {:.4}, delay margin {} ({} compensated)",
            r.feedback,
            r.sigma_n,
            r.sigma_z,
            r.sigma_z_noise,
            r.sigma_du,
            r.spectral_radius,
            margin(r.delay_margin),
            margin(r.delay_margin_compensated)
        );
    }
    // A tuning of an earlier run must not be read as this run's.
    for stale in [file::KALMAN_TUNE, file::KALMAN_BEST] {
        let _ = std::fs::remove_file(args.out.join(stale));
    }
    if let Some(sigma) = args.tune_kalman {
        let grid = cosim::predict::KalmanGrid { sigma, ..Default::default() };
        let (designs, best) = cosim::predict::tune_kalman(&base, &grid, &free)?;
        output::write_csv(&args.out.join(file::KALMAN_TUNE), &designs)?;
        let path = args.out.join(file::KALMAN_BEST);
        match best {
            Some(s) => {
                let text = format!(
                    "# The Kalman filter tuned by theory (`cosim predict --tune-kalman {sigma:e}`): the smallest \
                     predicted σ_z at σ_n = {sigma:e}\n# with a noise-free overshoot of at most {:.0}% and limits \
                     acting in at most {:.0}% of the samples.\n# kalman_q_force {:e}, kalman_q_state {:e}.\n\n{}",
                    100.0 * cosim::tune::MAX_OVERSHOOT,
                    100.0 * cosim::predict::LINEAR_REGIME,
                    s.controller.kalman_q_force,
                    s.controller.kalman_q_state,
                    toml::to_string(&s).map_err(|e| Error::Argument(e.to_string()))?
                );
                output::write_bytes(&path, text.as_bytes())?;
                println!(
                    "Kalman tuned by theory at σ_n = {sigma:e}: kalman_q_force {:e}, kalman_q_state {:e} ({})",
                    s.controller.kalman_q_force,
                    s.controller.kalman_q_state,
                    path.display()
                );
            }
            None => println!("no Kalman design meets the criterion at σ_n = {sigma:e}"),
        }
    }
    println!("written to {}", args.out.join(file::PREDICT).display());
    Ok(())
}

pub(crate) fn tune_cmd(args: TuneArgs) -> Result<(), Error> {
    let base = args.common.scenario.load()?;
    let grid = cosim::tune::TuneGrid {
        sigmas: args.sigma.into(),
        len_z: args.len_z.into(),
        len_theta: args.len_theta.into(),
        orders: args.order.into(),
        seeds: args.seeds,
    };
    grid.validate()?;
    let runner = Backend::new(&args.common)?;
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
        Some(b) => {
            println!(
            "best: order {}, poly_len_z {}, poly_len_theta {}: σ_z = {:.4e} m, σ_Δu = {:.4e} N, noise-free overshoot \
             {:.1}% (best.toml)",
            b.order, b.len_z, b.len_theta, b.sigma_z, b.sigma_du, 100.0 * b.overshoot_noise_free
        )
        }
        None => println!("no design meets the criterion (no best.toml)"),
    }
    println!("written to {}", args.common.out.display());
    Ok(())
}

pub(crate) fn paper_cmd(args: PaperArgs) -> Result<(), Error> {
    let base = args.common.scenario.load()?;
    base.validate()?;
    let runner = Backend::new(&args.common)?;
    let bar = progress(paper::runs(), "paper");
    let result = paper::compute(&base, &|s| runner.run(s), runner.how(), &|| bar.inc())?;
    bar.finish();
    result.write(&args.common.out)?;
    println!("{}", result.report());
    println!("Figures, CSV and report.md written to {}", args.common.out.display());
    Ok(())
}
