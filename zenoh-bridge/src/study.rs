//! `zenoh-bridge study`: real multi-process runs over a grid of network delay, jitter, loss
//! (and burst length) and noise, with and without delay compensation; `study.csv`, a heat map
//! of σ_z and σ_Δu, and in real time the comparison with the virtual-time prediction
//! (`validation.csv`, `validation.png`).

use std::path::Path;

use cosim::output::{self, file};
use cosim::shard::{Journal, Shard};
use serde::{Deserialize, Serialize};

use cosim::network::{JitterKind, Network};

use crate::error::{as_failed, failed, invalid, BridgeError};
use crate::flown::Flown;
use crate::system::{Mode, System};
use crate::vehicle::Vehicle;

mod validation;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyRow {
    pub latency: f64,
    pub delay_steps: usize,
    pub sigma_noise: f64,
    pub seed: u64,
    pub compensated: bool,
    pub sigma_z: f64,
    pub sigma_theta: f64,
    pub sigma_du: f64,
    pub lost: u64,
    /// The network's jitter [s of simulated time], long-run loss and mean burst length.
    pub jitter: f64,
    pub loss: f64,
    pub burst: f64,
    /// Real time: σ_z and σ_Δu of the virtual-time run of the same settings and seeds (the
    /// in-process loop with the same network draws); empty in lock-step, whose runs are it.
    pub virtual_sigma_z: Option<f64>,
    pub virtual_sigma_du: Option<f64>,
}

/// The axes of a study around a base system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyGrid {
    /// The base system as TOML (part of the grid's identity).
    pub system: String,
    pub latencies: Vec<f64>,
    pub jitters: Vec<f64>,
    pub jitter_kind: JitterKind,
    pub losses: Vec<f64>,
    pub bursts: Vec<f64>,
    pub sigmas: Vec<f64>,
    pub seeds: u64,
    /// Without (false) and/or with (true) delay compensation; both in a study written before
    /// the field was.
    #[serde(default = "both")]
    pub compensation: Vec<bool>,
}

fn both() -> Vec<bool> {
    vec![false, true]
}

/// One run of a study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub latency: f64,
    pub jitter: f64,
    pub jitter_kind: JitterKind,
    pub loss: f64,
    pub burst: f64,
    pub sigma: f64,
    pub seed: u64,
    pub compensate: bool,
}

impl StudyGrid {
    /// Every run, in the order a single study writes them.
    pub fn cells(&self) -> Vec<Cell> {
        let mut out = Vec::new();
        for &latency in &self.latencies {
            for &jitter in &self.jitters {
                for &loss in &self.losses {
                    for &burst in &self.bursts {
                        for &sigma in &self.sigmas {
                            for &compensate in &self.compensation {
                                for seed in 0..self.seeds {
                                    let jitter_kind = self.jitter_kind;
                                    out.push(Cell {
                                        latency,
                                        jitter,
                                        jitter_kind,
                                        loss,
                                        burst,
                                        sigma,
                                        seed,
                                        compensate,
                                    });
                                }
                            }
                        }
                    }
                }
            }
        }
        out
    }

    /// The hash of the grid: the base system and every cell.
    pub fn hash(&self) -> String {
        let cells: Vec<String> = self.cells().iter().map(|c| format!("{}\n{c:?}", self.system)).collect();
        cosim::shard::grid_hash(&cells)
    }
}

impl Cell {
    pub fn label(&self) -> String {
        format!(
            "latency {} s, jitter {} s, loss {} (bursts of {}), σ_n = {:e}, seed {}{}",
            self.latency,
            self.jitter,
            self.loss,
            self.burst,
            self.sigma,
            self.seed,
            if self.compensate { ", compensated" } else { "" }
        )
    }
}

/// The ports a study's runs cycle through above the system's (`--port-offset` moves the base):
/// studies side by side on one host (array tasks on one node) need bases this far apart.
pub const STUDY_PORTS: u16 = 20;

/// The system for one case: plant sensor σ and seed, the network on the plant's receive side
/// (delay, jitter, loss and bursts, drawn from the case's seed; virtual time in lock-step, the
/// wall clock in real time), the controller told the σ (Kalman) and, if asked, the delay.
fn case(base: &System, c: &Cell, port_shift: u16) -> Result<System, BridgeError> {
    let mut s = base.clone();
    s.compensate_delay = c.compensate;
    Flown::set_noise(&mut s, Flown::PLANT, Flown::CONTROLLER, Some(c.sigma), c.seed).map_err(|e| {
        invalid!("the study needs a vehicle's `{}` and `{}` nodes: {e}", Flown::PLANT, Flown::CONTROLLER)
    })?;
    let plant = s.nodes.get_mut(Flown::PLANT).expect("set_noise found it");
    plant.receive.delay_steps = 0;
    plant.receive.network = Network {
        delay: c.latency,
        jitter: c.jitter,
        jitter_kind: c.jitter_kind,
        loss: c.loss,
        burst: c.burst,
        seed: c.seed,
    };
    // A fresh port for each run of this process, so a run never meets the sockets of the
    // previous one; the cycle stays within STUDY_PORTS of the base.
    crate::system::shift_ports(&mut s, port_shift)?;
    s.validate()?;
    Ok(s)
}

/// Runs the study (or slice `shard` of it), resuming from `dir`'s journal when asked; writes
/// study.csv and study.png, or for a shard study.csv with a `cell` column and shard.json. Each
/// run's own folder (`run-NNN`: trajectory, samples, logs) is kept only with `keep_runs`.
pub fn study(
    base: &System,
    grid: &StudyGrid,
    shard: Option<Shard>,
    resume: bool,
    keep_runs: bool,
    dir: &Path,
) -> Result<usize, BridgeError> {
    output::create_dir(dir)?;
    let cells = grid.cells();
    for c in &cells {
        // Validate every case before running any, at the highest port a run will take.
        case(base, c, STUDY_PORTS - 1)?;
    }
    // Every run costs about its wall time: the same in lock-step, duration/speed in real time.
    let shard_cells = cosim::shard::cells_of(&vec![1.0; cells.len()], shard);
    let hash = grid.hash();
    let (journal, done) =
        Journal::open::<StudyRow>(&dir.join(file::STUDY_JOURNAL), &hash, shard, resume).map_err(as_failed)?;
    let mut rows: std::collections::BTreeMap<usize, StudyRow> = done.into_iter().collect();
    if resume {
        eprintln!(
            "resuming: {} of {} runs are in the journal",
            shard_cells.iter().filter(|c| rows.contains_key(c)).count(),
            shard_cells.len()
        );
    }
    let remaining: Vec<usize> = shard_cells.iter().copied().filter(|c| !rows.contains_key(c)).collect();
    let start = std::time::Instant::now();
    for (k, &i) in remaining.iter().enumerate() {
        let c = cells[i];
        let s = case(base, &c, (k % STUDY_PORTS as usize) as u16)?;
        let eta = if k == 0 {
            String::new()
        } else {
            format!(", ETA {:.0} s", start.elapsed().as_secs_f64() / k as f64 * (remaining.len() - k) as f64)
        };
        eprintln!("study {}/{}{eta}: {}", k + 1, remaining.len(), c.label());
        let run_dir = dir.join(format!("run-{i:03}"));
        let row = run_cell(&s, &c, &run_dir)?;
        journal.append(i, &row).map_err(as_failed)?;
        // The row is in the journal: the run's own files (about 1 MB) go unless asked for.
        if !keep_runs {
            std::fs::remove_dir_all(&run_dir).map_err(|e| failed!("{}: {e}", run_dir.display()))?;
        }
        rows.insert(i, row);
    }
    let rows: Vec<(usize, StudyRow)> = shard_cells.iter().map(|c| (*c, rows[c].clone())).collect();
    match shard {
        Some(sh) => write_shard(dir, grid, sh, cells.len(), hash, shard_cells, &rows)?,
        None => write_study(dir, grid, &rows.into_iter().map(|(_, r)| r).collect::<Vec<_>>())?,
    }
    Ok(remaining.len())
}

/// One cell's run in `run_dir`, summarised as its row; a real-time run beside its prediction
/// (the same settings and draws in virtual time).
fn run_cell(s: &System, c: &Cell, run_dir: &Path) -> Result<StudyRow, BridgeError> {
    let r = crate::run::run(s, run_dir)?;
    let summary = r.summary.ok_or_else(|| invalid!("the study needs the plant and controller nodes"))?;
    let predicted = match s.mode {
        Mode::Lockstep => None,
        Mode::Realtime => Some(Flown::simulate(s)?),
    };
    Ok(StudyRow {
        latency: c.latency,
        delay_steps: s.delay_into(Flown::PLANT),
        sigma_noise: c.sigma,
        seed: c.seed,
        compensated: c.compensate,
        sigma_z: summary.sigma_z,
        sigma_theta: summary.sigma_theta,
        sigma_du: summary.sigma_du,
        lost: r.latency.lost,
        jitter: c.jitter,
        loss: c.loss,
        burst: c.burst,
        virtual_sigma_z: predicted.as_ref().map(|p| p.sigma_z),
        virtual_sigma_du: predicted.as_ref().map(|p| p.sigma_du),
    })
}

/// A shard's study.csv (with its `cell` column) and shard.json, for `merge`.
fn write_shard(
    dir: &Path,
    grid: &StudyGrid,
    shard: Shard,
    cells: usize,
    grid_hash: String,
    shard_cells: Vec<usize>,
    rows: &[(usize, StudyRow)],
) -> Result<(), BridgeError> {
    cosim::shard::write_rows_with_cell(&dir.join(file::STUDY), rows)?;
    let info = cosim::shard::ShardInfo { grid_hash, shard, cells, shard_cells, grid: grid.clone() };
    Ok(output::write_json(&dir.join(file::SHARD), &info)?)
}

/// study.csv and the heat map of a whole study; for a real-time study also validation.csv and
/// validation.png (each setting against its virtual-time prediction).
pub fn write_study(dir: &Path, grid: &StudyGrid, rows: &[StudyRow]) -> Result<(), BridgeError> {
    output::write_csv(&dir.join(file::STUDY), rows)?;
    // The heat map is latency × σ_n at the first jitter, loss and burst length of the grid.
    let plotted: Vec<StudyRow> = rows
        .iter()
        .filter(|r| r.jitter == grid.jitters[0] && r.loss == grid.losses[0] && r.burst == grid.bursts[0])
        .cloned()
        .collect();
    let base: System = toml::from_str(&grid.system).map_err(|e| invalid!("the study's system: {e}"))?;
    let network = if grid.jitters[0] > 0.0 || grid.losses[0] > 0.0 {
        format!("; jitter {} s, loss {} (bursts of {})", grid.jitters[0], grid.losses[0], grid.bursts[0])
    } else {
        String::new()
    };
    let title = format!(
        "{}: latency × noise (mean of {} seeds{network}; log colour scale)",
        Flown::describe(&base)?,
        grid.seeds
    );
    heatmap(&dir.join(file::STUDY_PLOT), &title, &plotted, (&grid.latencies, &grid.sigmas), &grid.compensation)?;
    if rows.iter().any(|r| r.virtual_sigma_z.is_some()) {
        let v = validation::rows_of(rows);
        output::write_csv(&dir.join(file::VALIDATION), &v)?;
        validation::figure(&dir.join(file::VALIDATION_PLOT), &v)?;
    }
    Ok(())
}

/// `zenoh-bridge merge`: the shards of a study into the study.csv and study.png of the whole.
pub fn merge(dirs: &[std::path::PathBuf], out: &Path) -> Result<usize, BridgeError> {
    let (grid, rows) = cosim::shard::merge::<StudyGrid, StudyRow>(
        dirs,
        |d| cosim::shard::read_rows_with_cell(&d.join(file::STUDY)),
        |g, c| g.cells().get(c).map(Cell::label).unwrap_or_default(),
    )?;
    output::create_dir(out)?;
    write_study(out, &grid, &rows)?;
    Ok(rows.len())
}

fn mean(rows: &[StudyRow], latency: f64, sigma: f64, compensated: bool, metric: fn(&StudyRow) -> f64) -> f64 {
    let v: Vec<f64> = rows
        .iter()
        .filter(|r| r.latency == latency && r.sigma_noise == sigma && r.compensated == compensated)
        .map(metric)
        .collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

type StudyMetric = fn(&StudyRow) -> f64;

/// Panels (σ_z, σ_Δu) × (without, with compensation, as the study ran them): cells coloured
/// by log10 of the mean over seeds, value written in each.
fn heatmap(
    path: &Path,
    title: &str,
    rows: &[StudyRow],
    (latencies, sigmas): (&[f64], &[f64]),
    compensation: &[bool],
) -> Result<(), BridgeError> {
    cosim::plot::figure(path, (1300, 900), title, |body| {
        let n = compensation.len();
        let panels = body.split_evenly((2, n));
        let metrics: [(&str, StudyMetric); 2] = [("σ_z [m]", |r| r.sigma_z), ("σ_Δu [N]", |r| r.sigma_du)];
        for (i, area) in panels.iter().enumerate() {
            let (name, metric) = metrics[i / n];
            let compensated = compensation[i % n];
            let values: Vec<f64> = latencies
                .iter()
                .flat_map(|&l| sigmas.iter().map(move |&s| (l, s)))
                .map(|(l, s)| mean(rows, l, s, compensated, metric))
                .collect();
            let x_names: Vec<String> = latencies.iter().map(|l| format!("{l} s")).collect();
            let y_names: Vec<String> = sigmas.iter().map(|s| format!("{s:.0e}")).collect();
            let caption =
                format!("{name}, {}", if compensated { "with delay compensation" } else { "without compensation" });
            cosim::plot::heat_panel(
                area,
                &caption,
                (&x_names, "network delay of the commands (simulated time)"),
                (&y_names, "σ_n"),
                &values,
                None,
            )?;
        }
        Ok(())
    })
    .map_err(as_failed)
}
