//! `cosim paper`: the paper's Figs. 3–7 as PNG with CSV beside each, and `report.md` with the
//! numbers. Kalman and poly-Kalman feedback (the paper's future work) are extra series; the
//! polynomial filter is also tuned (`cosim tune-filter`) and its best design flown beside the
//! paper's; the report ends with the paper's quantitative claims against what is measured.

use std::fmt::Write as _;
use std::path::Path;

use fmu_controller::Choice;
use fmu_controller::Feedback;

use crate::closed_loop::Row;
use crate::plot;
use crate::profile::Profile;
use crate::scenario::Scenario;
use crate::stats::{summarize, Summary};
use crate::sweep::{self, Grid, SweepRow, SweepSeries};
use crate::{output, Error};

pub use crate::closed_loop::Runner;

/// The noise levels of the study: 0, 0.1e-3, …, 1.0e-3.
pub fn study_sigmas() -> Vec<f64> {
    sweep::parse_sigma_list("0:1e-3:1e-4").expect("constant range")
}

pub const STUDY_MODES: [Feedback; 4] =
    [Feedback::Difference, Feedback::Polynomial, Feedback::Kalman, Feedback::PolyKalman];
/// The label of the tuned polynomial filter's rows in the sweep.
pub const TUNED: &str = "polynomial-tuned";
/// Where the paper calls σ_Δu linear in σ_n.
pub const LINEAR_UP_TO: f64 = 0.6e-3;
/// "Unacceptable" depth disturbance for the claims table: 1 cm (1% of the step).
pub const UNACCEPTABLE_SIGMA_Z: f64 = 0.01;
/// "Unacceptable" pitch disturbance: 0.01 rad (0.57°).
pub const UNACCEPTABLE_SIGMA_THETA: f64 = 0.01;

/// The filter designs `paper` searches: both lengths 3…30 samples, orders 1…3, at σ_n = 1e-3
/// with one seed (the chosen design is then flown with every seed and noise level).
pub fn paper_tune_grid() -> crate::tune::TuneGrid {
    crate::tune::TuneGrid {
        sigmas: vec![FIG_SIGMA],
        len_z: (3..=30).collect(),
        len_theta: (3..=30).collect(),
        orders: vec![1, 2, 3],
        seeds: 1,
    }
}

/// Runs `paper` makes (for a progress bar): the sweep, the tuner, the tuned design's sweep.
pub fn runs() -> usize {
    let sweep = study_sigmas().len() * STUDY_SEEDS as usize;
    STUDY_MODES.len() * sweep + paper_tune_grid().runs() + sweep
}
pub const STUDY_SEEDS: u64 = 5;
pub const FIG_SIGMA: f64 = 1e-3;

/// Mean over seeds of one metric for one series (a feedback mode's name, or [`TUNED`]) and σ_n.
fn mean_of(rows: &[SweepRow], label: &str, sigma: f64, metric: fn(&SweepRow) -> f64) -> f64 {
    let v: Vec<f64> = rows.iter().filter(|r| r.feedback == label && r.sigma_noise == sigma).map(metric).collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Least-squares line `y = intercept + slope·x` and its R².
pub fn linear_fit(points: &[(f64, f64)]) -> (f64, f64, f64) {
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
    // The paper's open question: a better length and order, flown like the paper's design.
    let tune = profile
        .phase("filter design search", runner, |runner| crate::tune::compute(base, &paper_tune_grid(), runner, tick))?;
    // No design may meet the criterion (a short run, another vehicle): the report says so and
    // the tuned series are left out.
    if let (Some(tuned), Some(b)) = (tune.best_scenario(), tune.best.as_ref()) {
        let tuned_cases = Grid { feedback: vec![Feedback::Polynomial], ..grid }.scenarios(&tuned)?;
        let mut f = figure("fig7_tuned", Feedback::Polynomial, FIG_SIGMA, "measurement noise, tuned polynomial filter");
        f.scenario = Scenario { plant: f.scenario.plant.clone(), ..tuned };
        f.scenario.set_sigma(FIG_SIGMA);
        f.scenario.plant.seed = 0;
        f.title = format!(
            "fig7_tuned: measurement noise, tuned polynomial filter (order {}, lengths {} and {}; σ_n = {FIG_SIGMA:e}, seed 0)",
            b.order, b.len_z, b.len_theta
        );
        profile.phase("the tuned design (fig6_tuned, fig7_tuned)", runner, |runner| {
            for s in sweep::run_all(&tuned_cases, runner, tick)? {
                sweep.push(SweepRow { feedback: TUNED.to_string(), ..SweepRow::from(&s) });
            }
            let rows = runner(&f.scenario)?;
            let summary = summarize(&f.scenario, &rows);
            figures.push((f, rows, summary));
            Ok(())
        })?;
    }
    Ok(Paper { figures, sweep, tune, profile, how: how.to_string(), base: base.clone() })
}

impl Paper {
    pub fn figure_summary(&self, name: &str) -> Option<&Summary> {
        self.figures.iter().find(|(f, _, _)| f.name == name).map(|(_, _, s)| s)
    }

    /// Writes every figure, CSV and `report.md` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        output::create_dir(dir)?;
        for (f, rows, _) in &self.figures {
            output::write_csv(&dir.join(format!("{}.csv", f.name)), rows)?;
            plot::trajectory(&dir.join(format!("{}.png", f.name)), &f.title, rows)?;
        }
        let series = |labels: &[&str]| -> Vec<SweepSeries> {
            labels
                .iter()
                .map(|&l| SweepSeries {
                    label: l.to_string(),
                    rows: self.sweep.iter().filter(|r| r.feedback == l).collect(),
                })
                .collect()
        };
        let study: Vec<&str> = STUDY_MODES.iter().map(|m| m.name()).collect();
        let fig5: Vec<SweepRow> =
            self.sweep.iter().filter(|r| r.feedback == Feedback::Difference.name()).cloned().collect();
        output::write_csv(&dir.join("fig5.csv"), &fig5)?;
        plot::sweep(
            &dir.join("fig5.png"),
            "fig5: σ of depth, pitch and Δu against measurement noise (difference feedback)",
            &series(&[Feedback::Difference.name()]),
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
        plot::sweep(
            &dir.join("fig6.png"),
            "fig6: difference feedback against the polynomial filter (and Kalman, poly-Kalman)",
            &series(&study),
        )?;
        output::write_csv(&dir.join("fig6_tuned.csv"), &self.sweep)?;
        plot::sweep(
            &dir.join("fig6_tuned.png"),
            "fig6_tuned: the paper's and the tuned polynomial filter against difference, Kalman, poly-Kalman",
            &series(&[
                Feedback::Difference.name(),
                Feedback::Polynomial.name(),
                TUNED,
                Feedback::Kalman.name(),
                Feedback::PolyKalman.name(),
            ]),
        )?;
        self.tune.write(&dir.join("tune"))?;
        output::write_bytes(&dir.join("report.md"), self.report().as_bytes())
    }

    pub fn report(&self) -> String {
        let mut r = String::new();
        let _ = writeln!(r, "# Effect of measurement noise on the Delphin2 depth and pitch MPC — reproduction\n");
        let (c, run) = (&self.base.controller, &self.base.run);
        let solver = if c.qp_solver == fmu_controller::QpSolver::Hildreth {
            String::new()
        } else {
            format!(", QP solver {}", c.qp_solver)
        };
        let _ = writeln!(
            r,
            "Generated by `cosim paper` ({}). Np = {}, Nc = {}, r_w = {}, dt = {} s{solver}, {} s runs, set-points z = {} m, θ = {}. Statistics are population standard deviations of the true depth, true pitch and Δu (both thrusters pooled) over t ≥ {} s.\n",
            self.how,
            c.Np,
            c.Nc,
            c.r_w,
            c.dt,
            run.duration,
            run.z_ref,
            run.theta_ref,
            0.25 * run.duration
        );
        self.step_responses(&mut r);
        self.sigma_tables(&mut r);
        self.at_fig_sigma(&mut r);
        self.tune_section(&mut r);
        self.claims(&mut r);
        let _ = writeln!(r, "\n## Where the time went\n\n{}", self.profile.markdown(&self.how));
        r
    }

    /// The table of the figures' step responses.
    fn step_responses(&self, r: &mut String) {
        let _ = writeln!(r, "## Step responses (Figs. 3, 4, 7)\n");
        let _ = writeln!(r, "| figure | feedback | σ_n | z_final [m] | θ_final [rad] | overshoot | settling time [s] | σ_z [m] | σ_θ [rad] | σ_Δu [N] | max QP sweeps |");
        let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|---|---|");
        for (f, _, s) in &self.figures {
            let settle = s.settling_time.map_or("never".to_string(), |t| format!("{t:.1}"));
            let _ = writeln!(
                r,
                "| {} | {} | {:e} | {:.5} | {:.2e} | {:.2}% | {} | {:.3e} | {:.3e} | {:.3e} | {} |",
                f.name,
                s.feedback,
                s.sigma_noise,
                s.z_final,
                s.theta_final,
                100.0 * s.overshoot,
                settle,
                s.sigma_z,
                s.sigma_theta,
                s.sigma_du,
                s.max_qp_iterations
            );
        }
    }

    /// σ_z, σ_θ and σ_Δu against σ_n, one table each, a column a series.
    fn sigma_tables(&self, r: &mut String) {
        let _ = writeln!(r, "\n## σ against measurement noise (Figs. 5, 6), mean of seeds 0–{}\n", STUDY_SEEDS - 1);
        let metrics: [(&str, crate::sweep::Metric); 3] =
            [("σ_z [m]", |r| r.sigma_z), ("σ_θ [rad]", |r| r.sigma_theta), ("σ_Δu [N]", |r| r.sigma_du)];
        for (name, metric) in metrics {
            let _ = writeln!(r, "### {name}\n");
            let labels = self.labels();
            let _ = writeln!(r, "| σ_n | {} |", labels.join(" | "));
            let _ = writeln!(r, "|---|{}", "---|".repeat(labels.len()));
            for sigma in study_sigmas() {
                let cells: Vec<String> =
                    labels.iter().map(|&l| format!("{:.3e}", mean_of(&self.sweep, l, sigma, metric))).collect();
                let _ = writeln!(r, "| {sigma:.1e} | {} |", cells.join(" | "));
            }
            let _ = writeln!(r);
        }
    }

    /// What the modes do at the figures' noise level.
    fn at_fig_sigma(&self, r: &mut String) {
        let m = |mode: Feedback, sigma, metric: fn(&SweepRow) -> f64| mean_of(&self.sweep, mode.name(), sigma, metric);
        let (z, du): (crate::sweep::Metric, crate::sweep::Metric) = (|r| r.sigma_z, |r| r.sigma_du);
        let (d, p, k) = (Feedback::Difference, Feedback::Polynomial, Feedback::Kalman);
        let _ = writeln!(r, "## At σ_n = {FIG_SIGMA:e}\n");
        let _ = writeln!(
            r,
            "- Difference feedback is erratic: σ_z = {:.3e} m, {:.0} times its noise-free value ({:.3e} m).",
            m(d, FIG_SIGMA, z),
            m(d, FIG_SIGMA, z) / m(d, 0.0, z),
            m(d, 0.0, z)
        );
        let _ = writeln!(
            r,
            "- The polynomial filter cuts σ_z {:.1} times and σ_Δu {:.1} times against difference feedback.",
            m(d, FIG_SIGMA, z) / m(p, FIG_SIGMA, z),
            m(d, FIG_SIGMA, du) / m(p, FIG_SIGMA, du)
        );
        let _ = writeln!(r, "- The Kalman filter: σ_z {:.3e} m ({:.1} times below difference, {:.2} times below polynomial), σ_Δu {:.3e} N ({:.1} times below difference, {:.2} times below polynomial).", m(k, FIG_SIGMA, z), m(d, FIG_SIGMA, z) / m(k, FIG_SIGMA, z), m(p, FIG_SIGMA, z) / m(k, FIG_SIGMA, z), m(k, FIG_SIGMA, du), m(d, FIG_SIGMA, du) / m(k, FIG_SIGMA, du), m(p, FIG_SIGMA, du) / m(k, FIG_SIGMA, du));
        let pk = Feedback::PolyKalman;
        let _ = writeln!(r, "- Poly-Kalman (the Kalman filter on the polynomial filter's values): σ_z {:.3e} m, σ_Δu {:.3e} N ({:.2} and {:.2} times the Kalman filter's).", m(pk, FIG_SIGMA, z), m(pk, FIG_SIGMA, du), m(pk, FIG_SIGMA, z) / m(k, FIG_SIGMA, z), m(pk, FIG_SIGMA, du) / m(k, FIG_SIGMA, du));
    }

    /// The series of the σ tables: every study mode, then the tuned filter.
    fn labels(&self) -> Vec<&'static str> {
        let tuned = self.tune.best.is_some().then_some(TUNED);
        STUDY_MODES.iter().map(|m| m.name()).chain(tuned).collect()
    }

    fn mean(&self, label: &str, sigma: f64, metric: fn(&SweepRow) -> f64) -> f64 {
        mean_of(&self.sweep, label, sigma, metric)
    }

    /// Per σ_n of difference feedback: (σ_n, mean σ_Δu, mean share of constrained samples).
    fn difference_means(&self) -> Vec<(f64, f64, f64)> {
        let d = Feedback::Difference.name();
        study_sigmas()
            .into_iter()
            .map(|s| (s, self.mean(d, s, |r| r.sigma_du), self.mean(d, s, |r| r.constrained_fraction)))
            .collect()
    }

    /// The line through difference feedback's σ_Δu on σ_n ≤ [`LINEAR_UP_TO`]: slope, intercept, R².
    fn du_fit(&self) -> (f64, f64, f64) {
        let points: Vec<(f64, f64)> = self
            .difference_means()
            .into_iter()
            .filter(|m| m.0 <= LINEAR_UP_TO * (1.0 + 1e-9))
            .map(|m| (m.0, m.1))
            .collect();
        linear_fit(&points)
    }

    fn tune_section(&self, r: &mut String) {
        let t = &self.tune;
        let Some(b) = &t.best else {
            let _ = writeln!(
                r,
                "\n## Tuning the polynomial filter (§V-A)\n\nNo design meets {}.",
                crate::tune::criterion(t.criterion_sigma())
            );
            return;
        };
        let g = &t.grid;
        let _ = writeln!(r, "\n## Tuning the polynomial filter (§V-A)\n");
        let _ = writeln!(
            r,
            "{} designs (orders {}…{}, depth and pitch lengths {}…{} samples) flown once without noise and at σ_n = {:e} (seed 0); criterion: {}. Lags are phase delays at the vehicle's bandwidth ω_b = {:.4} rad/s (1/t₆₃ of the noise-free full-state step).\n",
            g.designs().len(),
            g.orders.first().unwrap_or(&0),
            g.orders.last().unwrap_or(&0),
            g.len_z.first().unwrap_or(&0),
            g.len_z.last().unwrap_or(&0),
            t.criterion_sigma(),
            crate::tune::criterion(t.criterion_sigma()),
            t.omega_b
        );
        let paper = crate::tune::Design {
            order: self.base.controller.poly_order,
            len_z: self.base.controller.poly_len_z,
            len_theta: self.base.controller.poly_len_theta,
        };
        let _ = writeln!(r, "| design | order | len_z | len_θ | σ_z [m] | σ_θ [rad] | σ_Δu [N] | overshoot, noisy | overshoot, noise-free | lag of z, w [s] |");
        let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|---|");
        let best = crate::tune::Design { order: b.order, len_z: b.len_z, len_theta: b.len_theta };
        for (name, d) in [("the paper's", paper), ("tuned", best)] {
            if let Some(x) = t.row(d, t.criterion_sigma()) {
                let _ = writeln!(
                    r,
                    "| {name} | {} | {} | {} | {:.3e} | {:.3e} | {:.3e} | {:.1}% | {:.1}% | {:.2e}, {:.2e} |",
                    x.order,
                    x.len_z,
                    x.len_theta,
                    x.sigma_z,
                    x.sigma_theta,
                    x.sigma_du,
                    100.0 * x.overshoot,
                    100.0 * x.overshoot_noise_free,
                    x.lag_z,
                    x.lag_w
                );
            }
        }
        let (dz, tz) = (
            self.mean(Feedback::Difference.name(), FIG_SIGMA, |r| r.sigma_z),
            self.mean(TUNED, FIG_SIGMA, |r| r.sigma_z),
        );
        let _ = writeln!(
            r,
            "\nFlown with seeds 0–{} (fig6_tuned): σ_z = {:.3e} m at σ_n = 1e-3, {:.0} times below difference feedback and {:.1} times below the paper's design; σ_Δu = {:.3e} N.",
            STUDY_SEEDS - 1,
            tz,
            dz / tz,
            self.mean(Feedback::Polynomial.name(), FIG_SIGMA, |r| r.sigma_z) / tz,
            self.mean(TUNED, FIG_SIGMA, |r| r.sigma_du)
        );
    }

    /// "The paper says / we measure", one row per quantitative claim.
    fn claims(&self, r: &mut String) {
        let (d, p) = (Feedback::Difference.name(), Feedback::Polynomial.name());
        let z: fn(&SweepRow) -> f64 = |r| r.sigma_z;
        let th: fn(&SweepRow) -> f64 = |r| r.sigma_theta;
        let du: fn(&SweepRow) -> f64 = |r| r.sigma_du;
        let sigmas = study_sigmas();
        let fig = |name: &str| self.figure_summary(name);
        let settle = |s: &Summary| {
            s.settling_time.map_or("never settles (2% band)".to_string(), |t| format!("settles in {t:.1} s"))
        };
        let _ = writeln!(r, "\n## The paper says / we measure\n");
        let _ = writeln!(r, "| § / figure | the paper says | we measure |");
        let _ = writeln!(r, "|---|---|---|");
        if let Some(s) = fig("fig3") {
            let _ = writeln!(r, "| §IV, Fig. 3 | depth \"converges quickly and smoothly to the set-point with minimal overshoot\" | overshoot {:.1}%, {}, z = {:.4} m at the end |", 100.0 * s.overshoot, settle(s), s.z_final);
        }
        let first_above = |label: &str, metric: fn(&SweepRow) -> f64, limit: f64| {
            sigmas.iter().copied().find(|&s| self.mean(label, s, metric) > limit)
        };
        let fmt = |s: Option<f64>| s.map_or("never, up to 1e-3".to_string(), |s| format!("{s:.1e}"));
        let _ = writeln!(r, "| §IV-B, Fig. 5 | σ_z and σ_θ \"start to increase to unacceptable levels when σ_n is above approximately 0.4×10⁻³\" | σ_z exceeds 1 cm from σ_n = {}, σ_θ exceeds 0.01 rad from {} (difference feedback, mean of seeds) |", fmt(first_above(d, z, UNACCEPTABLE_SIGMA_Z)), fmt(first_above(d, th, UNACCEPTABLE_SIGMA_THETA)));
        let (slope, intercept, r2) = self.du_fit();
        let means = self.difference_means();
        let at = |s: f64| means.iter().find(|m| (m.0 - s).abs() < 1e-12).map_or(f64::NAN, |m| m.2);
        let _ = writeln!(r, "| §IV-B, Fig. 5 | σ_Δu \"appears to be linearly proportional to σ_n for values from zero to 0.6×10⁻³. Above this the constraints start to restrict\" | on σ_n ≤ 0.6e-3: σ_Δu = {intercept:.3} N + {:.0} N·σ_n, R² = {r2:.3}; samples with an active constraint: {:.0}% at 0, {:.0}% at 0.3e-3, {:.0}% at 0.6e-3, {:.0}% at 1e-3 (fig5_fit) |", slope, 100.0 * at(0.0), 100.0 * at(0.3e-3), 100.0 * at(0.6e-3), 100.0 * at(1e-3));
        // From the smallest σ_n > 0 up, as long as the paper's filter is the worse of the two.
        let worse_up_to = |metric: fn(&SweepRow) -> f64| {
            let worse = |s: &f64| self.mean(p, *s, metric) > self.mean(d, *s, metric);
            let run: Vec<f64> = sigmas.iter().copied().filter(|s| *s > 0.0).take_while(worse).collect();
            match (run.last(), sigmas.iter().find(|s| **s > 0.0)) {
                (Some(s), _) => format!("from the smallest σ_n > 0 up to {s:.1e}"),
                (None, Some(first)) => format!("not even at the smallest σ_n > 0 ({first:.1e})"),
                (None, None) => "at no σ_n > 0".to_string(),
            }
        };
        let _ = writeln!(r, "| §V-A, Fig. 6 | with the filter σ_z and σ_θ \"are higher than the unfiltered case with σ_n below approximately 0.3×10⁻³\" | the paper's filter has the larger σ_z {}, the larger σ_θ {} |", worse_up_to(z), worse_up_to(th));
        let ratio = |label: &str, metric: fn(&SweepRow) -> f64| {
            self.mean(d, FIG_SIGMA, metric) / self.mean(label, FIG_SIGMA, metric)
        };
        let tuned_ratio = if self.tune.best.is_some() {
            format!(
                "; {:.0}× and {:.1}× with the tuned design ({:.1} and {:.1} orders)",
                ratio(TUNED, z),
                ratio(TUNED, du),
                ratio(TUNED, z).log10(),
                ratio(TUNED, du).log10()
            )
        } else {
            String::new()
        };
        let _ = writeln!(r, "| §VI | the filter \"is several orders of magnitude better than\" no filter | at σ_n = 1e-3, σ_z {:.1}× and σ_Δu {:.1}× lower with the paper's design ({:.1} and {:.1} orders of magnitude){tuned_ratio} |", ratio(p, z), ratio(p, du), ratio(p, z).log10(), ratio(p, du).log10());
        if let (Some(f3), Some(f7)) = (fig("fig3"), fig("fig7")) {
            let tuned = fig("fig7_tuned").map_or(String::new(), |t7| {
                format!(
                    "; tuned design: overshoot {:.1}%, {}, z = {:.3} m",
                    100.0 * t7.overshoot,
                    settle(t7),
                    t7.z_final
                )
            });
            let _ = writeln!(r, "| §V-A, Fig. 7 | at σ_n = 1e-3 the filtered controller \"is not substantially worse than the simulation without measurement noise\" | Fig. 3: overshoot {:.1}%, {}; Fig. 7 (paper's design): overshoot {:.1}%, {}, z = {:.3} m at the end{tuned} |", 100.0 * f3.overshoot, settle(f3), 100.0 * f7.overshoot, settle(f7), f7.z_final);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::linear_fit;

    #[test]
    fn the_fit_recovers_a_line_and_measures_its_quality() {
        let line: Vec<(f64, f64)> = (0..7).map(|i| (i as f64 * 1e-4, 0.05 + 900.0 * i as f64 * 1e-4)).collect();
        let (slope, intercept, r2) = linear_fit(&line);
        assert!((slope - 900.0).abs() < 1e-9 && (intercept - 0.05).abs() < 1e-12 && (r2 - 1.0).abs() < 1e-12);
        let bent: Vec<(f64, f64)> = (0..7).map(|i| (i as f64, (i as f64).sqrt())).collect();
        assert!(linear_fit(&bent).2 < 0.99);
    }
}
