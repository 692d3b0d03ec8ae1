//! `cosim tune-filter`: the paper's §V-A remark that "an effort must be made to tune the length
//! of the sample vectors and the order of the fitted polynomials", answered by a grid. Every
//! design (order, depth length, pitch length) flies the scenario once without noise (its
//! overshoot and settling time: what the filter's lag costs) and with each noise level and
//! seed (what it filters), in parallel. The best design by a stated criterion is written as a
//! scenario to fly again.

use std::path::Path;

use delphin2_mpc::polynomial::PolyWeights;
use delphin2_mpc::Feedback;
use serde::{Deserialize, Serialize};

use crate::closed_loop::Row;
use crate::output::{self, file};
use crate::scenario::Scenario;
use crate::stats::{summarize, Summary};
use crate::{plot, Error};

/// The largest noise-free overshoot the best design may have.
pub const MAX_OVERSHOOT: f64 = 0.10;

/// The designs to try, and the noise they are tried under.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneGrid {
    /// Noise levels (each > 0); every design also flies once without noise.
    pub sigmas: Vec<f64>,
    pub len_z: Vec<usize>,
    pub len_theta: Vec<usize>,
    pub orders: Vec<usize>,
    pub seeds: u64,
}

/// One filter design.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Design {
    pub order: usize,
    pub len_z: usize,
    pub len_theta: usize,
}

/// One `tune.csv` row: a design under one noise level, figures the mean over seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneRow {
    pub order: usize,
    pub len_z: usize,
    pub len_theta: usize,
    pub sigma_noise: f64,
    /// Runs averaged (1 without noise).
    pub runs: u64,
    pub sigma_z: f64,
    pub sigma_theta: f64,
    pub sigma_du: f64,
    /// Overshoot of this noise level's runs (mean), as a fraction of the step.
    pub overshoot: f64,
    /// Settling time (2% band) of the slowest run; empty if any run never settles.
    pub settling_time: Option<f64>,
    /// The design's overshoot without noise: the criterion's constraint.
    pub overshoot_noise_free: f64,
    /// Phase delay \[s\] at the vehicle's bandwidth of the depth and pitch value estimates and of
    /// the heave- and pitch-rate estimates: what the filter costs in lag.
    pub lag_z: f64,
    pub lag_theta: f64,
    pub lag_w: f64,
    pub lag_q: f64,
}

impl TuneGrid {
    /// Every design with lengths of at least order + 1 samples (the fit needs them), order
    /// first, then the depth length, then the pitch length.
    pub fn designs(&self) -> Vec<Design> {
        let mut out = Vec::new();
        for &order in &self.orders {
            for &len_z in self.len_z.iter().filter(|&&l| l > order) {
                for &len_theta in self.len_theta.iter().filter(|&&l| l > order) {
                    out.push(Design { order, len_z, len_theta });
                }
            }
        }
        out
    }

    pub fn validate(&self) -> Result<(), Error> {
        let bad = |why: String| Err(Error::Argument(why));
        if self.seeds == 0 {
            return bad("--seeds must be at least 1".into());
        }
        if let Some(s) = self.sigmas.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return bad(format!("--sigma {s}: every noise level must be > 0 (each design also flies without noise)"));
        }
        if self.sigmas.is_empty() {
            return bad("--sigma needs at least one noise level".into());
        }
        if self.designs().is_empty() {
            return bad("no design in the grid: every length must exceed the order".into());
        }
        Ok(())
    }

    /// The scenario of `design` at noise `sigma` with `seed`.
    fn case(base: &Scenario, design: Design, sigma: f64, seed: u64) -> Scenario {
        let mut s = base.clone();
        s.set_feedback(Feedback::Polynomial);
        s.controller.poly_order = design.order;
        s.controller.poly_len_z = design.len_z;
        s.controller.poly_len_theta = design.len_theta;
        s.set_sigma(sigma);
        s.plant.seed = seed;
        s
    }

    /// Every run: per design the noise-free one, then each σ_n with each seed.
    fn cases(&self, base: &Scenario) -> Result<Vec<Scenario>, Error> {
        let mut out = Vec::new();
        for d in self.designs() {
            out.push(Self::case(base, d, 0.0, 0));
            for &sigma in &self.sigmas {
                for seed in 0..self.seeds {
                    out.push(Self::case(base, d, sigma, seed));
                }
            }
        }
        for s in &out {
            s.validate()?;
        }
        Ok(out)
    }

    /// Runs the grid makes: per design one without noise, then each σ_n with each seed.
    pub fn runs(&self) -> usize {
        self.designs().len() * (1 + self.sigmas.len() * self.seeds as usize)
    }
}

/// The vehicle's bandwidth \[rad/s\]: 1/t₆₃ of the noise-free full-state step response, t₆₃ the
/// first time the depth covers 63.2% of the step (the time constant of a first-order fit).
pub fn bandwidth(rows: &[Row], z_ref: f64) -> Result<f64, Error> {
    let z0 = rows.first().map_or(0.0, |r| r.z);
    if (z_ref - z0).abs() < 1e-6 {
        return Err(Error::Argument(format!(
            "the scenario starts at its depth set-point (z = {z0} m): there is no step to take the vehicle's bandwidth \
             from"
        )));
    }
    let t63 = rows
        .iter()
        .find(|r| (r.z - z0) / (z_ref - z0) >= 1.0 - libm::exp(-1.0))
        .map(|r| r.t)
        .filter(|t| *t > 0.0)
        .ok_or_else(|| Error::Argument("the noise-free step response never covers 63% of the step".into()))?;
    Ok(1.0 / t63)
}

/// What `tune-filter` found.
pub struct Tune {
    pub grid: TuneGrid,
    pub rows: Vec<TuneRow>,
    /// The vehicle's bandwidth the lags are taken at \[rad/s\].
    pub omega_b: f64,
    pub best: Option<TuneRow>,
    pub base: Scenario,
}

/// The criterion in words (for best.toml and the report).
pub fn criterion(sigma: f64) -> String {
    format!(
        "the smallest σ_z at σ_n = {sigma:e} among the designs whose noise-free overshoot is at most {:.0}%",
        100.0 * MAX_OVERSHOOT
    )
}

/// Runs the grid around `base` with `runner`, in parallel; `tick` once per finished run.
pub fn compute(
    base: &Scenario,
    grid: &TuneGrid,
    runner: crate::closed_loop::Runner,
    tick: &(dyn Fn() + Sync),
) -> Result<Tune, Error> {
    grid.validate()?;
    base.validate()?;
    let mut reference = base.clone();
    reference.set_feedback(Feedback::FullState);
    reference.set_sigma(0.0);
    let omega_b = bandwidth(&runner(&reference)?, base.run.z_ref)?;
    let cases = grid.cases(base)?;
    // The designs come ordered by window length, and short windows cost the QP many times
    // more sweeps: run them spread so the progress line's ETA holds.
    let summaries: Vec<Summary> = crate::sweep::in_spread_order(cases.len(), |i| {
        let rows = runner(&cases[i])?;
        tick();
        Ok(summarize(&cases[i], &rows))
    })?;
    let per_design = 1 + grid.sigmas.len() * grid.seeds as usize;
    let dt = base.controller.dt;
    let mut rows = Vec::new();
    for (d, runs) in grid.designs().into_iter().zip(summaries.chunks(per_design)) {
        let (quiet, noisy) = runs.split_first().expect("a noise-free run per design");
        let wz = PolyWeights::new(d.len_z, d.order, dt);
        let wt = PolyWeights::new(d.len_theta, d.order, dt);
        let row = |sigma: f64, runs: &[Summary]| {
            let mean = |f: fn(&Summary) -> f64| runs.iter().map(f).sum::<f64>() / runs.len() as f64;
            let settling = runs.iter().map(|s| s.settling_time).collect::<Option<Vec<f64>>>();
            TuneRow {
                order: d.order,
                len_z: d.len_z,
                len_theta: d.len_theta,
                sigma_noise: sigma,
                runs: runs.len() as u64,
                sigma_z: mean(|s| s.sigma_z),
                sigma_theta: mean(|s| s.sigma_theta),
                sigma_du: mean(|s| s.sigma_du),
                overshoot: mean(|s| s.overshoot),
                settling_time: settling.map(|t| t.into_iter().fold(0.0, f64::max)),
                overshoot_noise_free: quiet.overshoot,
                lag_z: wz.value_delay(omega_b, dt),
                lag_theta: wt.value_delay(omega_b, dt),
                lag_w: wz.rate_delay(omega_b, dt),
                lag_q: wt.rate_delay(omega_b, dt),
            }
        };
        rows.push(row(0.0, std::slice::from_ref(quiet)));
        for (sigma, seeds) in grid.sigmas.iter().zip(noisy.chunks(grid.seeds as usize)) {
            rows.push(row(*sigma, seeds));
        }
    }
    let at = grid.sigmas.iter().copied().fold(0.0, f64::max);
    let best = rows
        .iter()
        .filter(|r| r.sigma_noise == at && r.overshoot_noise_free <= MAX_OVERSHOOT && r.sigma_z.is_finite())
        .min_by(|a, b| a.sigma_z.total_cmp(&b.sigma_z))
        .cloned();
    Ok(Tune { grid: grid.clone(), rows, omega_b, best, base: base.clone() })
}

impl Tune {
    /// The base scenario flying the best design (polynomial feedback); None if no design
    /// meets the criterion.
    pub(crate) fn best_scenario(&self) -> Option<Scenario> {
        self.best.as_ref().map(|b| {
            let mut s = self.base.clone();
            s.set_feedback(Feedback::Polynomial);
            s.controller.poly_order = b.order;
            s.controller.poly_len_z = b.len_z;
            s.controller.poly_len_theta = b.len_theta;
            s
        })
    }

    pub fn criterion_sigma(&self) -> f64 {
        self.grid.sigmas.iter().copied().fold(0.0, f64::max)
    }

    /// `tune.csv`, `tune.png` and, if a design meets the criterion, `best.toml`.
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        output::create_dir(dir)?;
        output::write_csv(&dir.join(file::TUNE), &self.rows)?;
        heatmaps(&dir.join(file::TUNE_PLOT), self)?;
        let best = dir.join(file::BEST);
        match self.best_scenario() {
            Some(s) => {
                let b = self.best.as_ref().expect("a best design");
                let text = format!(
                    "# The best polynomial filter of `cosim tune-filter`: {}.\n# order {}, poly_len_z {}, \
                     poly_len_theta {}: σ_z = {:.4e} m, σ_Δu = {:.4e} N at σ_n = {:e}; noise-free overshoot {:.1}%.\n# \
                     Fly it with `cosim run --scenario best.toml --sigma {:e}`.\n\n{}",
                    criterion(self.criterion_sigma()),
                    b.order,
                    b.len_z,
                    b.len_theta,
                    b.sigma_z,
                    b.sigma_du,
                    b.sigma_noise,
                    100.0 * b.overshoot_noise_free,
                    b.sigma_noise,
                    toml::to_string(&s).map_err(|e| Error::Argument(e.to_string()))?
                );
                output::write_bytes(&best, text.as_bytes())
            }
            None => {
                // A stale best.toml from an earlier grid would be read as this grid's answer.
                let _ = std::fs::remove_file(&best);
                Ok(())
            }
        }
    }

    /// The figures of one design at one noise level.
    pub fn row(&self, d: Design, sigma: f64) -> Option<&TuneRow> {
        self.rows
            .iter()
            .find(|r| r.order == d.order && r.len_z == d.len_z && r.len_theta == d.len_theta && r.sigma_noise == sigma)
    }
}

/// `tune.png`: σ_z over depth length × pitch length, a panel per order (columns) and noise
/// level (rows); the best design outlined.
fn heatmaps(path: &Path, tune: &Tune) -> Result<(), Error> {
    let g = &tune.grid;
    let (cols, rows) = (g.orders.len(), g.sigmas.len());
    let size = ((560 * cols).max(1000) as u32, (60 + 520 * rows) as u32);
    plot::figure(
        path,
        size,
        "Polynomial filter designs: σ_z (mean of seeds, log colour scale; best outlined)",
        |body| {
            let panels = body.split_evenly((rows, cols));
            for (si, &sigma) in g.sigmas.iter().enumerate() {
                for (oi, &order) in g.orders.iter().enumerate() {
                    let lz: Vec<usize> = g.len_z.iter().copied().filter(|&l| l > order).collect();
                    let lt: Vec<usize> = g.len_theta.iter().copied().filter(|&l| l > order).collect();
                    let area = &panels[si * cols + oi];
                    if lz.is_empty() || lt.is_empty() {
                        continue;
                    }
                    let mut values = Vec::with_capacity(lz.len() * lt.len());
                    for &len_z in &lz {
                        for &len_theta in &lt {
                            let d = Design { order, len_z, len_theta };
                            values.push(tune.row(d, sigma).map_or(f64::NAN, |r| r.sigma_z));
                        }
                    }
                    let mark =
                        tune.best.as_ref().filter(|b| b.order == order && b.sigma_noise == sigma).and_then(|b| {
                            Some((lz.iter().position(|&l| l == b.len_z)?, lt.iter().position(|&l| l == b.len_theta)?))
                        });
                    let names = |v: &[usize]| v.iter().map(|l| l.to_string()).collect::<Vec<_>>();
                    plot::heat_panel(
                        area,
                        &format!("σ_z [m], order {order}, σ_n = {sigma:e}"),
                        (&names(&lz), "poly_len_z [samples]"),
                        (&names(&lt), "poly_len_theta [samples]"),
                        &values,
                        mark,
                    )?;
                }
            }
            Ok(())
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_designs() {
        let g = TuneGrid { sigmas: vec![1e-3], len_z: vec![3, 4], len_theta: vec![3, 4], orders: vec![2, 3], seeds: 2 };
        // Order 3 needs four samples: only (4, 4) is left of its four.
        assert_eq!(g.designs().len(), 4 + 1);
        assert_eq!(g.runs(), 5 * 3);
        assert!(TuneGrid { seeds: 0, ..g.clone() }.validate().is_err());
        assert!(TuneGrid { sigmas: vec![0.0], ..g.clone() }.validate().is_err());
        assert!(TuneGrid { orders: vec![5], ..g }.validate().is_err());
    }

    #[test]
    fn bandwidth_is_the_inverse_time_constant() {
        let rows: Vec<Row> = (0..100)
            .map(|k| {
                let t = k as f64 * 0.1;
                let z = 1.0 - (-t / 2.0).exp();
                Row::new(t, &delphin2_plant::PlantOutputs { z, ..Default::default() }, [1.0, 0.0], &Default::default())
            })
            .collect();
        let w = bandwidth(&rows, 1.0).unwrap();
        assert!((1.0 / w - 2.0).abs() <= 0.1, "{w}");
    }
}
