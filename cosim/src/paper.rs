//! `cosim paper`: the paper's Figs. 3–7 as PNG with CSV beside each, and `report.md` with the
//! numbers. Kalman feedback (the paper's future work) is an extra series.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use fmu_controller::Choice;
use fmu_controller::Feedback;

use crate::closed_loop::Row;
use crate::plot::{self, SweepSeries};
use crate::scenario::Scenario;
use crate::stats::{summarize, Summary};
use crate::sweep::{self, Grid, SweepRow};
use crate::{output, Error};

/// A way to run one scenario (in process, or through the FMUs).
pub type Runner<'a> = &'a (dyn Fn(&Scenario) -> Result<Vec<Row>, Error> + Sync);

/// The noise levels of the study: 0, 0.1e-3, …, 1.0e-3.
pub fn study_sigmas() -> Vec<f64> {
    sweep::parse_sigma_list("0:1e-3:1e-4").expect("constant range")
}

pub const STUDY_MODES: [Feedback; 3] = [Feedback::Difference, Feedback::Polynomial, Feedback::Kalman];
pub const STUDY_SEEDS: u64 = 5;
pub const FIG_SIGMA: f64 = 1e-3;

/// Mean over seeds of one metric for one mode and σ_n.
fn mean_of(rows: &[SweepRow], mode: Feedback, sigma: f64, metric: fn(&SweepRow) -> f64) -> f64 {
    let v: Vec<f64> = rows.iter().filter(|r| r.feedback == mode.name() && r.sigma_noise == sigma).map(metric).collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

struct Figure {
    name: &'static str,
    title: String,
    scenario: Scenario,
}

/// Everything `paper` computed, before any file is written.
pub struct Paper {
    figures: Vec<(Figure, Vec<Row>, Summary)>,
    sweep: Vec<SweepRow>,
    sweep_seconds: f64,
    how: String,
    /// The scenario the study ran (its parameters head the report).
    base: Scenario,
}

pub fn compute(base: &Scenario, runner: Runner, how: &str, tick: &(dyn Fn() + Sync)) -> Result<Paper, Error> {
    let figure = |name, feedback: Feedback, sigma: f64, what: &str| {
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
    };
    let cases = grid.scenarios(base)?;
    for f in &figs {
        f.scenario.validate()?;
    }
    let mut figures = Vec::new();
    for f in figs {
        let rows = runner(&f.scenario)?;
        let summary = summarize(&f.scenario, &rows);
        figures.push((f, rows, summary));
    }
    let start = Instant::now();
    let summaries = sweep::run_all(&cases, runner, tick)?;
    let sweep_seconds = start.elapsed().as_secs_f64();
    Ok(Paper {
        figures,
        sweep: summaries.iter().map(SweepRow::from).collect(),
        sweep_seconds,
        how: how.to_string(),
        base: base.clone(),
    })
}

impl Paper {
    pub fn sweep_rows(&self) -> &[SweepRow] {
        &self.sweep
    }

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
        let series = |modes: &[Feedback]| -> Vec<SweepSeries> {
            modes
                .iter()
                .map(|m| SweepSeries {
                    label: m.name().to_string(),
                    rows: self.sweep.iter().filter(|r| r.feedback == m.name()).collect(),
                })
                .collect()
        };
        let fig5: Vec<SweepRow> =
            self.sweep.iter().filter(|r| r.feedback == Feedback::Difference.name()).cloned().collect();
        output::write_csv(&dir.join("fig5.csv"), &fig5)?;
        plot::sweep(
            &dir.join("fig5.png"),
            "fig5: σ of depth, pitch and Δu against measurement noise (difference feedback)",
            &series(&[Feedback::Difference]),
        )?;
        output::write_csv(&dir.join("fig6.csv"), &self.sweep)?;
        plot::sweep(
            &dir.join("fig6.png"),
            "fig6: difference feedback against the polynomial filter (and Kalman)",
            &series(&STUDY_MODES),
        )?;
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
        let _ = writeln!(r, "\n## σ against measurement noise (Figs. 5, 6), mean of seeds 0–{}\n", STUDY_SEEDS - 1);
        let metrics: [(&str, crate::sweep::Metric); 3] =
            [("σ_z [m]", |r| r.sigma_z), ("σ_θ [rad]", |r| r.sigma_theta), ("σ_Δu [N]", |r| r.sigma_du)];
        for (name, metric) in metrics {
            let _ = writeln!(r, "### {name}\n");
            let _ = writeln!(r, "| σ_n | {} |", STUDY_MODES.map(|m| m.name()).join(" | "));
            let _ = writeln!(r, "|---|{}", "---|".repeat(STUDY_MODES.len()));
            for sigma in study_sigmas() {
                let cells: Vec<String> =
                    STUDY_MODES.iter().map(|&m| format!("{:.3e}", mean_of(&self.sweep, m, sigma, metric))).collect();
                let _ = writeln!(r, "| {sigma:.1e} | {} |", cells.join(" | "));
            }
            let _ = writeln!(r);
        }
        let m = |mode, sigma, metric: fn(&SweepRow) -> f64| mean_of(&self.sweep, mode, sigma, metric);
        let (z, du): (crate::sweep::Metric, crate::sweep::Metric) = (|r| r.sigma_z, |r| r.sigma_du);
        let (d, p, k) = (Feedback::Difference, Feedback::Polynomial, Feedback::Kalman);
        let _ = writeln!(r, "## At σ_n = 1e-3\n");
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
        let _ = writeln!(
            r,
            "\nThe sweep ({} runs) took {:.2} s of wall time on this machine.",
            self.sweep.len(),
            self.sweep_seconds
        );
        r
    }
}
