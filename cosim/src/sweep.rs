//! The σ-vs-noise study: one run per (feedback, σ_n, delay, seed), in parallel on all cores.

use delphin2_mpc::Choice;
use delphin2_mpc::Feedback;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::scenario::Scenario;
use crate::stats::{summarize, Summary};
use crate::Error;

/// One series of a sweep plot: the mean over seeds per σ_n, with every seed as a dot.
pub struct SweepSeries<'a> {
    pub label: String,
    pub rows: Vec<&'a SweepRow>,
}

/// A statistic read off a sweep row (for tables and plots).
pub(crate) type Metric = fn(&SweepRow) -> f64;

/// What a sweep row's runs flew: a feedback mode as its parameters say, or the polynomial
/// filter of the design the tuner found (`cosim paper`'s own series). Written by its label, the
/// `feedback` column of `sweep.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Series {
    Mode(Feedback),
    TunedPolynomial,
}

impl Series {
    /// The label of [`Series::TunedPolynomial`]; a mode's is its name.
    pub(crate) const TUNED_LABEL: &'static str = "polynomial-tuned";

    pub fn label(self) -> &'static str {
        match self {
            Series::Mode(f) => f.name(),
            Series::TunedPolynomial => Self::TUNED_LABEL,
        }
    }
}

impl From<Feedback> for Series {
    fn from(f: Feedback) -> Self {
        Series::Mode(f)
    }
}

impl std::fmt::Display for Series {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.label())
    }
}

impl Serialize for Series {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.label())
    }
}

impl<'de> Deserialize<'de> for Series {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let label = String::deserialize(d)?;
        if label == Self::TUNED_LABEL {
            return Ok(Series::TunedPolynomial);
        }
        Feedback::parse_name(&label).map(Series::Mode).map_err(serde::de::Error::custom)
    }
}

/// One `sweep.csv` row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    pub feedback: Series,
    pub sigma_noise: f64,
    pub seed: u64,
    pub sigma_z: f64,
    pub sigma_theta: f64,
    pub sigma_du: f64,
    pub delay_steps: usize,
    /// The controller predicted over the delay.
    pub compensated: bool,
    /// Share of the window's samples with an active constraint.
    #[serde(default)]
    pub constrained_fraction: f64,
    /// The network's delay \[s\], jitter \[s\] and loss fraction (see `cosim run --delay`):
    /// columns only in a sweep with a network ([`network_columns`]), so the files of the
    /// others stay as they were.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jitter: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss: Option<f64>,
    /// The mean burst of losses, a column only in a sweep over several (`--burst a,b`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub burst: Option<f64>,
}

impl SweepRow {
    /// (delay, jitter, loss, burst), the ideal network's without a network.
    pub fn network(&self) -> (f64, f64, f64, f64) {
        (self.delay.unwrap_or(0.0), self.jitter.unwrap_or(0.0), self.loss.unwrap_or(0.0), self.burst.unwrap_or(1.0))
    }
}

/// Gives every row the network columns if any row has them (a CSV has one header): call it
/// before writing a sweep's rows.
pub fn network_columns(rows: &mut [SweepRow]) {
    if rows.iter().any(|r| r.delay.is_some()) {
        for r in rows {
            let (delay, jitter, loss, _) = r.network();
            (r.delay, r.jitter, r.loss) = (Some(delay), Some(jitter), Some(loss));
        }
    }
}

impl From<&Summary> for SweepRow {
    fn from(s: &Summary) -> Self {
        Self {
            feedback: s.feedback.into(),
            sigma_noise: s.sigma_noise,
            seed: s.seed,
            sigma_z: s.sigma_z,
            sigma_theta: s.sigma_theta,
            sigma_du: s.sigma_du,
            delay_steps: s.delay_steps,
            compensated: s.delay_compensation > 0,
            constrained_fraction: s.constrained_fraction,
            delay: (!s.network.is_ideal()).then_some(s.network.delay),
            jitter: (!s.network.is_ideal()).then_some(s.network.jitter),
            loss: (!s.network.is_ideal()).then_some(s.network.loss),
            burst: None,
        }
    }
}

/// The grid of a sweep around a base scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub feedback: Vec<Feedback>,
    pub sigma: Vec<f64>,
    pub seeds: Vec<u64>,
    pub delay_steps: Vec<usize>,
    /// With (true) and/or without (false) delay compensation.
    pub compensation: Vec<bool>,
    /// The network's delays \[s\], jitters \[s\] and losses; empty: the base scenario's.
    #[serde(default)]
    pub delay: Vec<f64>,
    #[serde(default)]
    pub jitter: Vec<f64>,
    #[serde(default)]
    pub loss: Vec<f64>,
    /// The mean bursts of losses; left out of the file when empty (the base's).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub burst: Vec<f64>,
}

/// A list, or the base's one value when it is empty.
fn or_base(list: &[f64], base: f64) -> Vec<f64> {
    if list.is_empty() {
        vec![base]
    } else {
        list.to_vec()
    }
}

impl Grid {
    /// Every case as a scenario, validated before anything runs.
    pub fn scenarios(&self, base: &Scenario) -> Result<Vec<Scenario>, Error> {
        let net = &base.run.network;
        let (delays, jitters, losses, bursts) = (
            or_base(&self.delay, net.delay),
            or_base(&self.jitter, net.jitter),
            or_base(&self.loss, net.loss),
            or_base(&self.burst, net.burst),
        );
        let mut out = Vec::new();
        for &f in &self.feedback {
            for &sigma in &self.sigma {
                for &d in &self.delay_steps {
                    for &delay in &delays {
                        for &jitter in &jitters {
                            for &loss in &losses {
                                for &burst in &bursts {
                                    for &compensate in &self.compensation {
                                        let known = crate::network::known_delay_steps(d, delay, base.controller.dt);
                                        if compensate && known == 0 && self.compensation.contains(&false) {
                                            continue; // nothing to compensate: the same run as without
                                        }
                                        for &seed in &self.seeds {
                                            let mut s = base.clone();
                                            s.set_feedback(f);
                                            s.set_sigma(sigma);
                                            s.plant.seed = seed;
                                            s.run.delay_steps = d;
                                            s.run.network.delay = delay;
                                            s.run.network.jitter = jitter;
                                            s.run.network.loss = loss;
                                            s.run.network.burst = burst;
                                            s.controller.delay_compensation = if compensate { known } else { 0 };
                                            s.validate()?;
                                            out.push(s);
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        Ok(out)
    }
}

/// Runs every scenario with `run` (in process or through FMUs), in parallel; the summaries in
/// input order; `tick` is called once per finished run (the progress bar).
pub fn run_all<F>(scenarios: &[Scenario], run: F, tick: &(dyn Fn() + Sync)) -> Result<Vec<Summary>, Error>
where
    F: Fn(&Scenario) -> Result<Vec<crate::closed_loop::Row>, Error> + Sync,
{
    in_spread_order(scenarios.len(), |i| {
        let s = &scenarios[i];
        let rows = run(s)?;
        tick();
        Ok(summarize(s, &rows))
    })
}

/// The indices 0..n in an order that visits every part of a grid evenly: i·p mod n, for a p
/// coprime with n near n/φ. Runs of a grid differ in cost by 20× and more (noisy difference
/// feedback, a filter design search's short windows) and come grouped; taken in this order, a
/// count-based ETA is right on average from the first tenth on, and the threads' shares hold
/// the same mix of cheap and costly runs.
pub fn spread(n: usize) -> Vec<usize> {
    if n < 3 {
        return (0..n).collect();
    }
    let gcd = |mut a: usize, mut b: usize| {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    };
    let mut p = (n as f64 / 1.618_033_988_749_895) as usize | 1;
    while gcd(p, n) != 1 {
        p += 1;
    }
    (0..n).map(|i| (i as u128 * p as u128 % n as u128) as usize).collect()
}

/// `job(i)` for every i in 0..n, in parallel and in [`spread`] order; the results in index
/// order, or an error of a job that failed (the others may still have run).
pub(crate) fn in_spread_order<T: Send>(
    n: usize,
    job: impl Fn(usize) -> Result<T, Error> + Sync,
) -> Result<Vec<T>, Error> {
    let mut done: Vec<(usize, T)> =
        spread(n).into_par_iter().map(|i| job(i).map(|t| (i, t))).collect::<Result<_, Error>>()?;
    done.sort_unstable_by_key(|(i, _)| *i);
    Ok(done.into_iter().map(|(_, t)| t).collect())
}

/// A sweep as a shard describes it: the base scenario and the grid around it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepGrid {
    pub base: Scenario,
    pub grid: Grid,
}

impl SweepGrid {
    pub fn cases(&self) -> Result<Vec<Scenario>, Error> {
        self.grid.scenarios(&self.base)
    }
}

impl SweepGrid {
    /// The grid's hash: the base scenario in full, then what each cell changes in it (the
    /// cells are built from the two, so this names them as well as their full text would,
    /// at a fraction of the cost for 10⁵ cells).
    pub fn hash(&self, cases: &[Scenario]) -> String {
        let mut cells = vec![toml::to_string(&self.base).expect("scenarios serialise")];
        cells.extend(cases.iter().map(|s| {
            let mut cell = format!(
                "{:?} {:?} {:?} {} {} {}",
                s.controller.feedback,
                s.plant.sigma_z,
                s.plant.sigma_theta,
                s.plant.seed,
                s.run.delay_steps,
                s.controller.delay_compensation
            );
            // Only a network cell says more, so the hashes of sweeps without one stay as they were.
            if !s.run.network.is_ideal() {
                cell.push_str(&format!(" {:?}", s.run.network));
            }
            cell
        }));
        crate::shard::grid_hash(&cells)
    }
}

/// A cell in words, for errors.
pub fn label(s: &Scenario) -> String {
    format!(
        "{}, σ_n = {:e}, seed {}, delay {}{}",
        s.controller.feedback,
        s.sigma_noise(),
        s.plant.seed,
        s.run.delay_steps,
        if s.controller.delay_compensation > 0 { ", compensated" } else { "" }
    )
}

/// The estimated cost of a run, for balanced shards: its samples, weighted by how hard its
/// QPs are (noisy difference feedback keeps the constraints active; see `cosim bench`).
pub fn cost(s: &Scenario) -> f64 {
    let noisy = s.sigma_noise() > 0.0;
    let weight = match s.controller.feedback {
        Feedback::Difference if noisy => 20.0,
        Feedback::Polynomial if noisy => 3.0,
        _ => 1.0,
    };
    s.samples() as f64 * weight
}

/// Runs the `cells` of `cases` in parallel (in [`spread`] order); `done` gets each finished
/// cell's row as it finishes (the journal), `tick` counts it; the rows in the order of `cells`.
pub fn run_cells<F>(
    cases: &[Scenario],
    cells: &[usize],
    run: F,
    done: &(dyn Fn(usize, &SweepRow) -> Result<(), Error> + Sync),
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<(usize, SweepRow)>, Error>
where
    F: Fn(&Scenario) -> Result<Vec<crate::closed_loop::Row>, Error> + Sync,
{
    in_spread_order(cells.len(), |k| {
        let c = cells[k];
        let rows = run(&cases[c])?;
        let row = SweepRow::from(&summarize(&cases[c], &rows));
        done(c, &row)?;
        tick();
        Ok((c, row))
    })
}

#[cfg(test)]
mod tests;

/// The plotted series of a sweep: one per feedback mode, delay and compensation that has rows.
/// (At delay 0 there is nothing to compensate, so "compensated" has no rows there and no
/// legend entry.)
pub fn series<'a>(grid: &Grid, rows: &'a [SweepRow]) -> Vec<SweepSeries<'a>> {
    // The network settings the rows have, in order of first appearance.
    let mut networks: Vec<(f64, f64, f64, f64)> = Vec::new();
    for r in rows {
        if !networks.contains(&r.network()) {
            networks.push(r.network());
        }
    }
    let mut series = Vec::new();
    for f in &grid.feedback {
        for &d in &grid.delay_steps {
            for &network in &networks {
                for &c in &grid.compensation {
                    let mut label = f.to_string();
                    if grid.delay_steps.len() > 1 {
                        label.push_str(&format!(", delay {d}"));
                    }
                    if networks.len() > 1 {
                        let (delay, jitter, loss, burst) = network;
                        label.push_str(&format!(", τ {delay} s"));
                        if jitter > 0.0 {
                            label.push_str(&format!(" ± {jitter} s"));
                        }
                        if loss > 0.0 {
                            label.push_str(&format!(", loss {loss}"));
                        }
                        if burst != 1.0 {
                            label.push_str(&format!(" (bursts of {burst})"));
                        }
                    }
                    if grid.compensation.len() > 1 {
                        label.push_str(if c { ", compensated" } else { ", uncompensated" });
                    }
                    let in_series: Vec<&SweepRow> = rows
                        .iter()
                        .filter(|r| {
                            r.feedback == Series::Mode(*f)
                                && r.delay_steps == d
                                && r.network() == network
                                && r.compensated == c
                        })
                        .collect();
                    if !in_series.is_empty() {
                        series.push(SweepSeries { label, rows: in_series });
                    }
                }
            }
        }
    }
    series
}

#[cfg(test)]
mod series_tests;
