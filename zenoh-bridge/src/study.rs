//! `zenoh-bridge study`: real multi-process runs over a grid of latency and noise, with and
//! without delay compensation; `study.csv` and a heat map of σ_z and σ_Δu.

use std::path::Path;

use cosim::output;
use cosim::shard::{Journal, Shard};
use serde::{Deserialize, Serialize};

use crate::delphin2::{CONTROLLER, PLANT};
use crate::system::{Mode, System};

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
    /// Real time: the injected jitter [s of simulated time] and loss probability.
    pub jitter: f64,
    pub loss: f64,
}

/// The axes of a study around a base system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyGrid {
    /// The base system as TOML (part of the grid's identity).
    pub system: String,
    pub latencies: Vec<f64>,
    pub jitters: Vec<f64>,
    pub losses: Vec<f64>,
    pub sigmas: Vec<f64>,
    pub seeds: u64,
}

/// One run of a study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub latency: f64,
    pub jitter: f64,
    pub loss: f64,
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
                    for &sigma in &self.sigmas {
                        for compensate in [false, true] {
                            for seed in 0..self.seeds {
                                out.push(Cell { latency, jitter, loss, sigma, seed, compensate });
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
            "latency {} s, jitter {} s, loss {}, σ_n = {:e}, seed {}{}",
            self.latency,
            self.jitter,
            self.loss,
            self.sigma,
            self.seed,
            if self.compensate { ", compensated" } else { "" }
        )
    }
}

/// The system for one case: plant sensor σ and seed, command latency (and in real time jitter
/// and loss) on the plant's receive side, the controller told the σ (Kalman) and, if asked,
/// the delay.
fn case(base: &System, c: &Cell, index: usize) -> Result<System, String> {
    let mut s = base.clone();
    s.compensate_delay = c.compensate;
    let plant = s.nodes.get_mut(PLANT).ok_or("the study needs a `plant` node")?;
    plant.parameters.insert("sigma_z".into(), toml::Value::Float(c.sigma));
    plant.parameters.insert("sigma_theta".into(), toml::Value::Float(c.sigma));
    plant.parameters.insert("seed".into(), toml::Value::Integer(c.seed as i64));
    match s.mode {
        Mode::Lockstep => {
            if c.jitter > 0.0 || c.loss > 0.0 {
                return Err("--jitter and --loss are real-time conditions: add --mode realtime".into());
            }
            plant.receive.delay_steps = (c.latency / s.step).round() as usize
        }
        Mode::Realtime => {
            plant.receive.delay = c.latency / s.speed;
            plant.receive.jitter = c.jitter / s.speed;
            plant.receive.loss = c.loss;
        }
    }
    let floor = cosim::scenario::KALMAN_SIGMA_FLOOR;
    let controller = s.nodes.get_mut(CONTROLLER).ok_or("the study needs a `controller` node")?;
    controller.parameters.insert("sigma_z_model".into(), toml::Value::Float(c.sigma.max(floor)));
    controller.parameters.insert("sigma_theta_model".into(), toml::Value::Float(c.sigma.max(floor)));
    // A fresh port per run, so a run never meets the sockets of the previous one.
    crate::system::shift_ports(&mut s, index as u16 % 500)?;
    s.validate()?;
    Ok(s)
}

/// Runs the study (or slice `shard` of it), resuming from `dir`'s journal when asked; writes
/// study.csv and study.png, or for a shard study.csv with a `cell` column and shard.json.
pub fn study(base: &System, grid: &StudyGrid, shard: Option<Shard>, resume: bool, dir: &Path) -> Result<usize, String> {
    output::create_dir(dir).map_err(|e| e.to_string())?;
    let cells = grid.cells();
    for (i, c) in cells.iter().enumerate() {
        case(base, c, i)?; // validate every case before running any
    }
    // Every run costs about its wall time: the same in lock-step, duration/speed in real time.
    let mine = cosim::shard::cells_of(&vec![1.0; cells.len()], shard);
    let hash = grid.hash();
    let (journal, done) =
        Journal::open::<StudyRow>(&dir.join("study.journal"), &hash, shard, resume).map_err(|e| e.to_string())?;
    let mut rows: std::collections::BTreeMap<usize, StudyRow> = done.into_iter().collect();
    if resume {
        eprintln!(
            "resuming: {} of {} runs are in the journal",
            mine.iter().filter(|c| rows.contains_key(c)).count(),
            mine.len()
        );
    }
    let todo: Vec<usize> = mine.iter().copied().filter(|c| !rows.contains_key(c)).collect();
    let start = std::time::Instant::now();
    for (k, &i) in todo.iter().enumerate() {
        let c = cells[i];
        let s = case(base, &c, i)?;
        let eta = if k == 0 {
            String::new()
        } else {
            format!(", ETA {:.0} s", start.elapsed().as_secs_f64() / k as f64 * (todo.len() - k) as f64)
        };
        eprintln!("study {}/{}{eta}: {}", k + 1, todo.len(), c.label());
        let r = crate::run::run(&s, &dir.join(format!("run-{i:03}")))?;
        let summary = r.summary.ok_or("the study needs the plant and controller nodes")?;
        let row = StudyRow {
            latency: c.latency,
            delay_steps: s.delay_into(PLANT),
            sigma_noise: c.sigma,
            seed: c.seed,
            compensated: c.compensate,
            sigma_z: summary.sigma_z,
            sigma_theta: summary.sigma_theta,
            sigma_du: summary.sigma_du,
            lost: r.latency.lost,
            jitter: c.jitter,
            loss: c.loss,
        };
        journal.append(i, &row).map_err(|e| e.to_string())?;
        rows.insert(i, row);
    }
    let rows: Vec<(usize, StudyRow)> = mine.iter().map(|c| (*c, rows[c].clone())).collect();
    match shard {
        Some(sh) => {
            cosim::shard::write_rows_with_cell(&dir.join("study.csv"), &rows).map_err(|e| e.to_string())?;
            let info = cosim::shard::ShardInfo {
                grid_hash: hash,
                shard: sh,
                cells: cells.len(),
                shard_cells: mine,
                grid: grid.clone(),
            };
            output::write_json(&dir.join("shard.json"), &info).map_err(|e| e.to_string())?;
        }
        None => write_study(dir, grid, &rows.into_iter().map(|(_, r)| r).collect::<Vec<_>>())?,
    }
    Ok(todo.len())
}

/// study.csv and the heat map of a whole study.
pub fn write_study(dir: &Path, grid: &StudyGrid, rows: &[StudyRow]) -> Result<(), String> {
    output::write_csv(&dir.join("study.csv"), rows).map_err(|e| e.to_string())?;
    // The heat map is latency × σ_n at the first jitter and loss of the grid.
    let plotted: Vec<StudyRow> =
        rows.iter().filter(|r| r.jitter == grid.jitters[0] && r.loss == grid.losses[0]).cloned().collect();
    heatmap(&dir.join("study.png"), &plotted, &grid.latencies, &grid.sigmas)
}

/// `zenoh-bridge merge`: the shards of a study into the study.csv and study.png of the whole.
pub fn merge(dirs: &[std::path::PathBuf], out: &Path) -> Result<usize, String> {
    let (grid, rows) = cosim::shard::merge::<StudyGrid, StudyRow>(
        dirs,
        |d| cosim::shard::read_rows_with_cell(&d.join("study.csv")),
        |g, c| g.cells().get(c).map(Cell::label).unwrap_or_default(),
    )
    .map_err(|e| e.to_string())?;
    output::create_dir(out).map_err(|e| e.to_string())?;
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

/// Four panels (σ_z, σ_Δu) × (without, with compensation): cells coloured by log10 of the
/// mean over seeds, value written in each.
fn heatmap(path: &Path, rows: &[StudyRow], latencies: &[f64], sigmas: &[f64]) -> Result<(), String> {
    cosim::plot::figure(path, (1200, 900), "Latency and noise study (mean of seeds, log colour scale)", |body| {
        let panels = body.split_evenly((2, 2));
        let metrics: [(&str, StudyMetric); 2] = [("σ_z [m]", |r| r.sigma_z), ("σ_Δu [N]", |r| r.sigma_du)];
        for (i, area) in panels.iter().enumerate() {
            let (name, metric) = metrics[i / 2];
            let compensated = i % 2 == 1;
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
                (&x_names, "command latency (simulated time)"),
                (&y_names, "σ_n"),
                &values,
                None,
            )?;
        }
        Ok(())
    })
    .map_err(|e| e.to_string())
}
