//! Files a command writes. Each file is written whole to a temporary name beside its target
//! and renamed into place, so a failure never leaves half a file behind.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::Error;

/// The name of every file the two programs write, each written here once, and the commands of
/// both take them from here. (The paper's figure files are named by their figures, in
/// `paper.rs`; the tests spell the names out, so that a renamed file is a failing test.)
pub mod file {
    /// `cosim run`, `zenoh-bridge run`: one row a sample (time, plant outputs, set-points, command).
    pub const TRAJECTORY: &str = "trajectory.csv";
    /// `cosim run`: the trajectory's plot.
    pub const TRAJECTORY_PLOT: &str = "trajectory.png";
    /// `cosim run`: the command the plant was given at each step (after any delay or loss).
    pub const APPLIED: &str = "applied.csv";
    /// `cosim run` with a network model: what the link did to each command.
    pub const NETWORK: &str = "network.json";
    /// `cosim run`, `zenoh-bridge run`: the run's statistics.
    pub const SUMMARY: &str = "summary.json";
    /// `cosim sweep` (and each shard's, with a `cell` column): one row a run.
    pub const SWEEP: &str = "sweep.csv";
    /// `cosim sweep`: σ against the measurement noise.
    pub const SWEEP_PLOT: &str = "sweep.png";
    /// `cosim sweep` over delays: σ against the delay.
    pub const SWEEP_DELAY_PLOT: &str = "sweep_delay.png";
    /// A shard's directory: which cells of which grid it ran.
    pub const SHARD: &str = "shard.json";
    /// `cosim plant`: the applied thrusts and the plant's outputs at every sample.
    pub const PLANT: &str = "plant.csv";
    /// `cosim margin`: one row a delay.
    pub const MARGIN: &str = "margin.csv";
    /// `cosim margin`: its plot.
    pub const MARGIN_PLOT: &str = "margin.png";
    /// `cosim predict`: one row a feedback mode and noise level.
    pub const PREDICT: &str = "predict.csv";
    /// `cosim predict`: one row a feedback mode, noise level, delay and compensation.
    pub const PREDICT_DELAYS: &str = "predict_delays.csv";
    /// `cosim predict --tune-kalman`: one row a Kalman design.
    pub const KALMAN_TUNE: &str = "kalman_tune.csv";
    /// `cosim predict --tune-kalman`: the best Kalman design as a scenario.
    pub const KALMAN_BEST: &str = "kalman_best.toml";
    /// `cosim tune-filter`: one row a design and noise level.
    pub const TUNE: &str = "tune.csv";
    /// `cosim tune-filter`: its heat maps.
    pub const TUNE_PLOT: &str = "tune.png";
    /// `cosim bench`, `zenoh-bridge bench` and `fleet-bench`: the timings.
    pub const BENCH: &str = "bench.json";
    /// `zenoh-bridge bench --keystore`: the latency with plain TCP, TLS, and TLS and the rules.
    pub const SECURITY_BENCH: &str = "security_bench.json";
    /// `zenoh-bridge study`: one row a run.
    pub const STUDY: &str = "study.csv";
    /// `zenoh-bridge study`: its heat map.
    pub const STUDY_PLOT: &str = "study.png";
    /// `zenoh-bridge study` with validation: the network model against the real link.
    pub const VALIDATION: &str = "validation.csv";
    /// Its plot.
    pub const VALIDATION_PLOT: &str = "validation.png";
    /// `zenoh-bridge run`: every published sample of every node.
    pub const SAMPLES: &str = "samples.csv";
    /// `zenoh-bridge run` of a fleet: one row a vehicle.
    pub const FLEET_SUMMARY: &str = "summary.csv";
    /// `zenoh-bridge run`: the messages' latencies and losses.
    pub const LATENCY: &str = "latency.json";
    /// `zenoh-bridge run`: the nodes' process ids while they run.
    pub const PIDS: &str = "pids.json";

    /// `cosim tune-filter`: the best design as a scenario, when one meets the criterion.
    pub const BEST: &str = "best.toml";
    /// `cosim paper`: the figures' claims against the measurements, and where the time went.
    pub const REPORT: &str = "report.md";
    /// `zenoh-bridge run`: the system file the nodes were given (ports and fleet expanded).
    pub const SYSTEM: &str = "system.toml";
    /// `zenoh-bridge run` of a secured system: the Zenoh config of each process, beside
    /// system.toml (its files' paths, never a key).
    pub const ZENOH_CONFIGS: &str = "zenoh";
    /// `cosim sweep`: the rows done so far, to resume from.
    pub const SWEEP_JOURNAL: &str = "sweep.journal";
    /// `zenoh-bridge study`: the rows done so far, to resume from.
    pub const STUDY_JOURNAL: &str = "study.journal";

    /// `zenoh-bridge run`: what node `node` says of its run when it ends.
    pub fn node_report(node: &str) -> String {
        format!("{node}.report.json")
    }

    /// `zenoh-bridge run`: every output node `node` published, one row a sample.
    pub fn node_samples(node: &str) -> String {
        format!("{node}.csv")
    }

    /// The file a `cosim` subcommand writes its samples to: what a golden file holds.
    pub fn samples_of(subcommand: &str) -> Option<&'static str> {
        match subcommand {
            "run" => Some(TRAJECTORY),
            "plant" => Some(PLANT),
            "tune-filter" => Some(TUNE),
            _ => None,
        }
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |e| Error::Io { path: path.display().to_string(), why: e.to_string() }
}

/// A temporary name in the same directory that keeps the extension (the PNG encoder picks
/// the format from it).
fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".partial-{}-{name}", std::process::id()))
}

pub fn create_dir(dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))
}

/// Writes through `write` into a temporary file, then renames it onto `path`.
pub(crate) fn write_with(path: &Path, write: impl FnOnce(&Path) -> Result<(), Error>) -> Result<(), Error> {
    let tmp = temp_path(path);
    match write(&tmp) {
        Ok(()) => std::fs::rename(&tmp, path).map_err(io_err(path)),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    write_with(path, |tmp| std::fs::write(tmp, bytes).map_err(io_err(path)))
}

pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), Error> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::Io { path: path.display().to_string(), why: e.to_string() })?;
    text.push('\n');
    write_bytes(path, text.as_bytes())
}

/// CSV with a header from the row type's field names; floats are written in the shortest
/// form that reads back to the same bits, so files can be compared exactly.
pub fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| Error::Io { path: path.display().to_string(), why: e.to_string() })?;
    }
    let bytes = w.into_inner().map_err(|e| Error::Io { path: path.display().to_string(), why: e.to_string() })?;
    write_bytes(path, &bytes)
}
