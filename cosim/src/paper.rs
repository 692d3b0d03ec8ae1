//! `cosim paper`: the paper's Figs. 3–7 as PNG with CSV beside each, and `report.md` with the
//! numbers. Kalman and poly-Kalman feedback (the paper's future work) are extra series; the
//! polynomial filter is also tuned (`cosim tune-filter`) and its best design flown beside the
//! paper's; the report ends with the paper's quantitative claims against what is measured.

use std::fmt::Write as _;
use std::path::Path;

use delphin2_mpc::Feedback;

use crate::closed_loop::Row;
use crate::output::{self, file};
use crate::plot;
use crate::profile::Profile;
use crate::scenario::Scenario;
use crate::stats::{summarize, Summary};
use crate::sweep::{self, Grid, Series, SweepRow, SweepSeries};
use crate::Error;

pub use crate::closed_loop::Runner;

/// The noise levels of the study: 0, 0.1e-3, …, 1.0e-3.
pub fn study_sigmas() -> Vec<f64> {
    crate::cli::list_in::<f64>(&crate::interval::SIGMA).parse("0:1e-3:1e-4").expect("constant range")
}

pub const STUDY_MODES: [Feedback; 4] =
    [Feedback::Difference, Feedback::Polynomial, Feedback::Kalman, Feedback::PolyKalman];
/// The tuned polynomial filter's rows in the sweep.
pub(crate) const TUNED: Series = Series::TunedPolynomial;
/// Where the paper calls σ_Δu linear in σ_n.
pub(crate) const LINEAR_UP_TO: f64 = 0.6e-3;
/// "Unacceptable" depth disturbance for the claims table: 1 cm (1% of the step).
pub(crate) const UNACCEPTABLE_SIGMA_Z: f64 = 0.01;
/// "Unacceptable" pitch disturbance: 0.01 rad (0.57°).
pub(crate) const UNACCEPTABLE_SIGMA_THETA: f64 = 0.01;

/// The filter designs `paper` searches: both lengths 3…30 samples, orders 1…3, at σ_n = 1e-3
/// with one seed (the chosen design is then flown with every seed and noise level).
pub(crate) fn paper_tune_grid() -> crate::tune::TuneGrid {
    crate::tune::TuneGrid {
        sigmas: vec![FIG_SIGMA],
        len_z: (3..=30).collect(),
        len_theta: (3..=30).collect(),
        orders: vec![1, 2, 3],
        seeds: 1,
    }
}

/// Runs `paper` makes (for a progress bar): the sweep, the tuner, the tuned design's sweep, the
/// Kalman filter tuned by theory flown at the figures' noise level.
pub fn runs() -> usize {
    let sweep = study_sigmas().len() * STUDY_SEEDS as usize;
    STUDY_MODES.len() * sweep + paper_tune_grid().runs() + sweep + STUDY_SEEDS as usize
}

/// The Kalman filter tuned by theory ([`crate::predict::tune_kalman`]) and flown.
#[derive(Debug, Clone)]
pub(crate) struct KalmanByTheory {
    pub(crate) design: crate::predict::KalmanDesign,
    /// Mean of the study's seeds at the figures' noise level.
    pub(crate) sigma_z: f64,
    pub(crate) sigma_du: f64,
}
pub const STUDY_SEEDS: u64 = 5;
pub(crate) const FIG_SIGMA: f64 = 1e-3;

/// Mean over seeds of one metric for one series (a feedback mode, or [`TUNED`]) and σ_n.
fn mean_of(rows: &[SweepRow], series: impl Into<Series>, sigma: f64, metric: fn(&SweepRow) -> f64) -> f64 {
    let series = series.into();
    let v: Vec<f64> = rows.iter().filter(|r| r.feedback == series && r.sigma_noise == sigma).map(metric).collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Least-squares line `y = intercept + slope·x` and its R².
pub(crate) fn linear_fit(points: &[(f64, f64)]) -> (f64, f64, f64) {
    let n = points.len() as f64;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / n, sy / n);
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let intercept = my - slope * mx;
    let r2 = if syy > 0.0 { sxy * sxy / (sxx * syy) } else { 1.0 };
    (slope, intercept, r2)
}

struct Figure {
    name: &'static str,
    title: String,
    scenario: Scenario,
}

/// Everything `paper` computed, before any file is written.
pub struct Paper {
    figures: Vec<(Figure, Vec<Row>, Summary)>,
    /// Every mode of [`STUDY_MODES`], then the tuned design's rows labelled [`TUNED`].
    sweep: Vec<SweepRow>,
    tune: crate::tune::Tune,
    /// Where the time went: per phase, per feedback mode, QP sweeps a sample.
    profile: Profile,
    how: String,
    /// The scenario the study ran (its parameters head the report).
    base: Scenario,
    /// The linear prediction of every mode of [`STUDY_MODES`] at every noise level of the study.
    prediction: Vec<crate::predict::PredictRow>,
    /// The tuned polynomial design's prediction at the figures' noise level.
    tuned_prediction: Option<crate::predict::PredictRow>,
    kalman_by_theory: Option<KalmanByTheory>,
}

pub fn compute(base: &Scenario, runner: Runner, how: &str, tick: &(dyn Fn() + Sync)) -> Result<Paper, Error> {
    let figure = |name: &'static str, feedback: Feedback, sigma: f64, what: &str| {
        let mut s = base.clone();
        s.set_feedback(feedback);
        s.set_sigma(sigma);
        s.plant.seed = 0;
        Figure { name, title: format!("{name}: {what} ({feedback} feedback, σ_n = {sigma:e}, seed 0)"), scenario: s }
    };
    let figs = vec![
        figure("fig3", Feedback::FullState, 0.0, "MPC step response without measurement noise"),
        figure("fig4", Feedback::Difference, FIG_SIGMA, "measurement noise, difference derivatives"),
        figure("fig7", Feedback::Polynomial, FIG_SIGMA, "measurement noise, polynomial filter"),
        figure("fig7_kalman", Feedback::Kalman, FIG_SIGMA, "measurement noise, steady-state Kalman filter"),
    ];
    let grid = Grid {
        feedback: STUDY_MODES.to_vec(),
        sigma: study_sigmas(),
        seeds: (0..STUDY_SEEDS).collect(),
        delay_steps: vec![base.run.delay_steps],
        compensation: vec![base.controller.delay_compensation > 0],
        delay: vec![],
        jitter: vec![],
        loss: vec![],
        burst: vec![],
    };
    let cases = grid.scenarios(base)?;
    for f in &figs {
        f.scenario.validate()?;
    }
    let mut profile = Profile::default();
    let mut figures = Vec::new();
    profile.phase("figures 3, 4, 7, 7_kalman", runner, |runner| {
        for f in figs {
            let rows = runner(&f.scenario)?;
            let summary = summarize(&f.scenario, &rows);
            figures.push((f, rows, summary));
        }
        Ok(())
    })?;
    let summaries = profile.phase("sweep (figs. 5, 6)", runner, |runner| sweep::run_all(&cases, runner, tick))?;
    let mut sweep: Vec<SweepRow> = summaries.iter().map(SweepRow::from).collect();
    let spec = crate::predict::Prediction {
        feedback: STUDY_MODES.to_vec(),
        sigma: study_sigmas(),
        delay_steps: vec![],
        compensation: vec![],
        max_delay_steps: 0,
    };
    // A scenario the linear loop cannot stand for (θ_ref ≠ 0, a long delay) gets no prediction:
    // the report says why.
    let linear = crate::predict::linearisable(base).is_ok();
    let prediction = match linear {
        true => profile.phase("the linear prediction (fig6)", runner, |runner| {
            let free = |s: &Scenario| Ok(summarize(s, &runner(s)?));
            crate::predict::compute(base, &spec, &free).map(|(rows, _)| rows)
        })?,
        false => Vec::new(),
    };
    // The paper's open question: a better length and order, flown like the paper's design.
    let tune = profile
        .phase("filter design search", runner, |runner| crate::tune::compute(base, &paper_tune_grid(), runner, tick))?;
    // No design may meet the criterion (a short run, another vehicle): the report says so and
    // the tuned series are left out.
    let mut tuned_prediction = None;
    let at_fig_sigma = |feedback| crate::predict::Prediction {
        feedback: vec![feedback],
        sigma: vec![FIG_SIGMA],
        delay_steps: vec![],
        compensation: vec![],
        max_delay_steps: 0,
    };
    let kalman_grid = Grid { feedback: vec![Feedback::Kalman], sigma: vec![FIG_SIGMA], ..grid.clone() };
    if let (Some(tuned), Some(b)) = (tune.best_scenario(), tune.best.as_ref()) {
        let tuned_cases = Grid { feedback: vec![Feedback::Polynomial], ..grid }.scenarios(&tuned)?;
        let mut f = figure("fig7_tuned", Feedback::Polynomial, FIG_SIGMA, "measurement noise, tuned polynomial filter");
        f.scenario = Scenario { plant: f.scenario.plant.clone(), ..tuned.clone() };
        f.scenario.set_sigma(FIG_SIGMA);
        f.scenario.plant.seed = 0;
        f.title = format!(
            "fig7_tuned: measurement noise, tuned polynomial filter (order {}, lengths {} and {}; σ_n = {FIG_SIGMA:e}, \
             seed 0)",
            b.order, b.len_z, b.len_theta
        );
        profile.phase("the tuned design (fig6_tuned, fig7_tuned)", runner, |runner| {
            for s in sweep::run_all(&tuned_cases, runner, tick)? {
                sweep.push(SweepRow { feedback: TUNED, ..SweepRow::from(&s) });
            }
            let rows = runner(&f.scenario)?;
            let summary = summarize(&f.scenario, &rows);
            figures.push((f, rows, summary));
            if linear {
                let free = |s: &Scenario| Ok(summarize(s, &runner(s)?));
                let (mut rows, _) = crate::predict::compute(&tuned, &at_fig_sigma(Feedback::Polynomial), &free)?;
                tuned_prediction = rows.pop();
            }
            Ok(())
        })?;
    }
    let kalman_by_theory = match linear {
        true => profile.phase("the Kalman filter tuned by theory", runner, |runner| {
            let free = |s: &Scenario| Ok(summarize(s, &runner(s)?));
            let grid = crate::predict::KalmanGrid { sigma: FIG_SIGMA, ..Default::default() };
            let (designs, best) = crate::predict::tune_kalman(base, &grid, &free)?;
            let Some(best) = best else { return Ok(None) };
            let (q_force, q_state) = (best.controller.kalman_q_force, best.controller.kalman_q_state);
            let Some(design) = designs.into_iter().find(|d| d.kalman_q_force == q_force && d.kalman_q_state == q_state)
            else {
                return Ok(None);
            };
            let flown = sweep::run_all(&kalman_grid.scenarios(&best)?, runner, tick)?;
            let mean = |m: fn(&Summary) -> f64| flown.iter().map(m).sum::<f64>() / flown.len().max(1) as f64;
            Ok(Some(KalmanByTheory { design, sigma_z: mean(|s| s.sigma_z), sigma_du: mean(|s| s.sigma_du) }))
        })?,
        false => None,
    };
    Ok(Paper {
        figures,
        sweep,
        tune,
        profile,
        how: how.to_string(),
        base: base.clone(),
        prediction,
        tuned_prediction,
        kalman_by_theory,
    })
}

impl Paper {
    pub(crate) fn figure_summary(&self, name: &str) -> Option<&Summary> {
        self.figures.iter().find(|(f, _, _)| f.name == name).map(|(_, _, s)| s)
    }

    /// Writes every figure, CSV and `report.md` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        output::create_dir(dir)?;
        for (f, rows, _) in &self.figures {
            output::write_csv(&dir.join(format!("{}.csv", f.name)), rows)?;
            plot::trajectory(&dir.join(format!("{}.png", f.name)), &f.title, rows)?;
        }
        let series = |of: &[Series]| -> Vec<SweepSeries> {
            of.iter()
                .map(|&s| SweepSeries {
                    label: s.label().to_string(),
                    rows: self.sweep.iter().filter(|r| r.feedback == s).collect(),
                })
                .collect()
        };
        let study: Vec<Series> = STUDY_MODES.map(Series::Mode).to_vec();
        let difference = Series::Mode(Feedback::Difference);
        let fig5: Vec<SweepRow> = self.sweep.iter().filter(|r| r.feedback == difference).cloned().collect();
        output::write_csv(&dir.join("fig5.csv"), &fig5)?;
        plot::sweep(
            &dir.join("fig5.png"),
            "fig5: σ of depth, pitch and Δu against measurement noise (difference feedback)",
            &series(&[difference]),
        )?;
        let (slope, intercept, _) = self.du_fit();
        plot::fig5_fit(
            &dir.join("fig5_fit.png"),
            "fig5_fit: is σ_Δu linear in σ_n, and where do the constraints bind? (difference feedback)",
            &self.difference_means(),
            (slope, intercept),
            LINEAR_UP_TO,
        )?;
        let paper_rows: Vec<SweepRow> = self.sweep.iter().filter(|r| r.feedback != TUNED).cloned().collect();
        output::write_csv(&dir.join("fig6.csv"), &paper_rows)?;
        output::write_csv(&dir.join("fig6_predicted.csv"), &self.prediction)?;
        let predicted: Vec<plot::Predicted> = STUDY_MODES
            .iter()
            .map(|&f| {
                let rows = self.prediction.iter().filter(|p| p.feedback == f);
                rows.map(|p| (p.sigma_n, [p.sigma_z, p.sigma_theta, p.sigma_du])).collect()
            })
            .collect();
        plot::sweep_with_prediction(
            &dir.join("fig6.png"),
            "fig6: difference feedback against the polynomial filter (and Kalman, poly-Kalman)",
            &series(&study),
            &predicted,
        )?;
        output::write_csv(&dir.join("fig6_tuned.csv"), &self.sweep)?;
        plot::sweep(
            &dir.join("fig6_tuned.png"),
            "fig6_tuned: the paper's and the tuned polynomial filter against difference, Kalman, poly-Kalman",
            &series(&[
                difference,
                Feedback::Polynomial.into(),
                TUNED,
                Feedback::Kalman.into(),
                Feedback::PolyKalman.into(),
            ]),
        )?;
        self.tune.write(&dir.join("tune"))?;
        output::write_bytes(&dir.join(file::REPORT), self.report().as_bytes())
    }
}

mod report;
#[cfg(test)]
mod tests;
