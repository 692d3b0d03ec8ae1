//! The delay margin: per feedback mode and noise level, the largest network delay τ (seconds,
//! any fraction of a sample; see [`crate::network`]) for which the loop still meets a bound on
//! σ_z and settles, with and without delay compensation, found by bisection over τ in virtual
//! time.
//!
//! A delay passes when, over the seeds, the mean σ_z (final 75% of each run) is at most the
//! bound and every run ends settled: every value finite and the mean depth of its last
//! quarter within [`SETTLED`] of the set-point (one sample's depth wanders by several σ_z
//! under noise; the mean of a quarter does not, unless the loop drifts or oscillates). The
//! bisection assumes that a delay passing means every
//! shorter one passes (true of these loops: a longer delay only adds phase lag); it brackets
//! the margin to `resolution`. With compensation the controller is told the delay in whole
//! samples, delay_steps + round(τ/dt), the resolution its predictor has.

use delphin2_mpc::Feedback;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::closed_loop::Runner;
use crate::scenario::Scenario;
use crate::stats::summarize;
use crate::Error;

/// How close to the set-point the mean depth of a run's last quarter must be \[m\] for the run
/// to count as settled.
pub const SETTLED: f64 = 0.05;

/// What `cosim margin` searches.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginSearch {
    pub feedback: Vec<Feedback>,
    pub sigma: Vec<f64>,
    pub seeds: Vec<u64>,
    /// Bound on the mean σ_z \[m\].
    pub bound: f64,
    /// The largest delay tried \[s\]: a margin at least this long is reported as this.
    pub max_delay: f64,
    /// The bisection stops when the bracket is this narrow \[s\].
    pub resolution: f64,
    pub compensation: Vec<bool>,
}

/// One `margin.csv` row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarginRow {
    pub feedback: Feedback,
    pub sigma_noise: f64,
    pub compensated: bool,
    /// The largest delay that passes \[s\] (the bracket's lower end); 0 when even no delay fails.
    pub margin: f64,
    /// The shortest delay found to fail \[s\] (the bracket's upper end); empty when none up to
    /// `max_delay` fails.
    pub fails_at: Option<f64>,
    /// Whether the loop meets the bound without any delay.
    pub passes_without_delay: bool,
    /// Mean σ_z at the margin \[m\].
    pub sigma_z_at_margin: f64,
    pub bound: f64,
    pub runs: usize,
    /// The linear delay margin \[s\]: the first whole sample of network delay at which the
    /// linearised loop's spectral radius reaches 1 ([`crate::predict`]); empty when none up to
    /// `max_delay` does. It is the stability edge; `margin` is the σ_z bound's.
    #[serde(default)]
    pub linear_margin: Option<f64>,
}

/// Mean σ_z over the seeds at delay `tau`, and whether the delay passes.
fn trial(
    base: &Scenario,
    search: &MarginSearch,
    tau: f64,
    compensate: bool,
    runner: Runner,
) -> Result<(f64, bool), Error> {
    let mut sum = 0.0;
    let mut settled = true;
    for &seed in &search.seeds {
        let mut s = base.clone();
        s.plant.seed = seed;
        s.run.network.delay = tau;
        // Told the whole delay: the scenario's delay_steps too, as `cosim sweep` tells it.
        let known = crate::network::known_delay_steps(s.run.delay_steps, tau, s.controller.dt);
        s.controller.delay_compensation = if compensate { known } else { 0 };
        let rows = runner(&s)?;
        let summary = summarize(&s, &rows);
        let finite = rows.iter().all(|r| r.z.is_finite() && r.theta.is_finite());
        let last_quarter = &rows[rows.len() - rows.len().div_ceil(4)..];
        let mean_z = last_quarter.iter().map(|r| r.z).sum::<f64>() / last_quarter.len() as f64;
        settled &= finite && (mean_z - s.run.z_ref).abs() <= SETTLED;
        sum += summary.sigma_z;
    }
    let mean = sum / search.seeds.len() as f64;
    Ok((mean, settled && mean <= search.bound))
}

/// The first network delay, in whole samples up to `max_delay`, at which the linear loop is
/// unstable, in seconds; 0 when some delay up to the scenario's own `delay_steps` already is.
/// Empty when the scenario cannot be linearised ([`crate::predict::linearisable`]) or no delay
/// up to `max_delay` (and [`crate::predict::MAX_LINEAR_DELAY`]) is unstable.
fn linear_margin(base: &Scenario, search: &MarginSearch, compensate: bool) -> Result<Option<f64>, Error> {
    if crate::predict::linearisable(base).is_err() {
        return Ok(None);
    }
    let dt = base.controller.dt;
    let own = base.run.delay_steps;
    let longest = (own + libm::floor(search.max_delay / dt + 1e-9) as usize).min(crate::predict::MAX_LINEAR_DELAY);
    let first = crate::predict::delay_margin(base, compensate, longest)?;
    Ok(first.map(|d| crate::predict::seconds(d.saturating_sub(own), dt)))
}

/// The margin of one (mode, σ_n, compensation) case.
fn margin_of(base: &Scenario, search: &MarginSearch, compensate: bool, runner: Runner) -> Result<MarginRow, Error> {
    let linear_margin = linear_margin(base, search, compensate)?;
    let mut runs = 0;
    let mut trial_at = |tau: f64| {
        runs += search.seeds.len();
        trial(base, search, tau, compensate, runner)
    };
    let row = |margin, fails_at, passes_without_delay, sigma_z_at_margin, runs| MarginRow {
        feedback: base.controller.feedback,
        sigma_noise: base.sigma_noise(),
        compensated: compensate,
        margin,
        fails_at,
        passes_without_delay,
        sigma_z_at_margin,
        bound: search.bound,
        runs,
        linear_margin,
    };
    let (at_zero, passes) = trial_at(0.0)?;
    if !passes {
        return Ok(row(0.0, Some(0.0), false, at_zero, runs));
    }
    let (at_max, passes) = trial_at(search.max_delay)?;
    if passes {
        return Ok(row(search.max_delay, None, true, at_max, runs));
    }
    let (mut lo, mut hi, mut sigma_lo) = (0.0, search.max_delay, at_zero);
    while hi - lo > search.resolution {
        let mid = 0.5 * (lo + hi);
        let (sigma, passes) = trial_at(mid)?;
        if passes {
            (lo, sigma_lo) = (mid, sigma);
        } else {
            hi = mid;
        }
    }
    Ok(row(lo, Some(hi), true, sigma_lo, runs))
}

/// Every case's margin, in parallel over the cases, in the order mode, σ_n, compensation.
pub fn compute(
    base: &Scenario,
    search: &MarginSearch,
    runner: Runner,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<MarginRow>, Error> {
    let mut cases = Vec::new();
    for &f in &search.feedback {
        for &sigma in &search.sigma {
            for &compensate in &search.compensation {
                let mut s = base.clone();
                s.set_feedback(f);
                s.set_sigma(sigma);
                s.validate()?;
                cases.push((s, compensate));
            }
        }
    }
    cases
        .par_iter()
        .map(|(s, compensate)| {
            let row = margin_of(s, search, *compensate, runner);
            tick();
            row
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_loop::run_in_process;

    #[test]
    fn the_bisection_brackets_the_margin_to_the_resolution() {
        let base =
            Scenario { run: crate::scenario::RunParams { duration: 40.0, ..Default::default() }, ..Default::default() };
        let search = MarginSearch {
            feedback: vec![Feedback::FullState],
            sigma: vec![0.0],
            seeds: vec![0],
            bound: 0.3,
            max_delay: 4.0,
            resolution: 0.05,
            compensation: vec![false],
        };
        let rows = compute(&base, &search, &run_in_process, &|| {}).unwrap();
        let r = &rows[0];
        assert!(r.passes_without_delay);
        let fails_at = r.fails_at.expect("a 4 s delay breaks the loop");
        assert!(fails_at - r.margin <= 0.05 && r.margin > 0.0, "{r:?}");
        // The bracket is right: its lower end passes and its upper end fails.
        assert!(trial(&base, &search, r.margin, false, &run_in_process).unwrap().1);
        assert!(!trial(&base, &search, fails_at, false, &run_in_process).unwrap().1);
    }
}
