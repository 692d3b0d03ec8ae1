//! Where a batch of runs spends its time: per phase its wall time, and per phase and feedback
//! mode the runs, their summed run time (CPU-like: runs overlap on the threads), the samples
//! and a histogram of QP sweeps a sample. `cosim paper` puts it in `report.md`.

use std::fmt::Write as _;
use std::sync::Mutex;
use std::time::Instant;

use delphin2_mpc::{Choice, Feedback};

use crate::closed_loop::{Row, Runner};
use crate::scenario::Scenario;
use crate::Error;

/// Upper ends of the histogram's bins of QP sweeps a sample; the last bin is "at the limit"
/// (`qp_max_iter`), the one before it everything between.
const SWEEP_BINS: [usize; 4] = [0, 2, 10, 30];
const BINS: usize = SWEEP_BINS.len() + 2;

/// The runs of one feedback mode in one phase.
#[derive(Debug, Clone)]
pub(crate) struct ModeCost {
    pub feedback: Feedback,
    pub runs: usize,
    pub samples: usize,
    pub run_seconds: f64,
    /// Samples per bin of `SWEEP_BINS`, then between the last bin and the limit, then at it.
    pub sweeps: [usize; BINS],
    /// The QP's iteration limit of these runs (the largest, if they differ).
    pub limit: usize,
}

#[derive(Debug, Clone)]
pub(crate) struct PhaseCost {
    pub name: &'static str,
    pub wall_seconds: f64,
    pub modes: Vec<ModeCost>,
}

/// Collects [`PhaseCost`]s; shared by the threads of a phase.
#[derive(Debug, Default)]
pub(crate) struct Profile {
    phases: Vec<PhaseCost>,
}

fn bin(sweeps: usize, limit: usize) -> usize {
    if sweeps >= limit {
        return BINS - 1;
    }
    SWEEP_BINS.iter().position(|&top| sweeps <= top).unwrap_or(BINS - 2)
}

impl Profile {
    /// Runs `body` as the phase `name`, handing it a runner that records every run it makes.
    pub fn phase<T>(
        &mut self,
        name: &'static str,
        runner: Runner,
        body: impl FnOnce(Runner) -> Result<T, Error>,
    ) -> Result<T, Error> {
        let modes: Mutex<Vec<ModeCost>> = Mutex::new(Vec::new());
        let timed = |s: &Scenario| -> Result<Vec<Row>, Error> {
            let start = Instant::now();
            let rows = runner(s)?;
            let seconds = start.elapsed().as_secs_f64();
            let limit = s.controller.qp_max_iter;
            let mut modes = modes.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
            let i = match modes.iter().position(|m| m.feedback == s.controller.feedback) {
                Some(i) => i,
                None => {
                    let empty = ModeCost {
                        feedback: s.controller.feedback,
                        runs: 0,
                        samples: 0,
                        run_seconds: 0.0,
                        sweeps: [0; BINS],
                        limit,
                    };
                    modes.push(empty);
                    modes.len() - 1
                }
            };
            let m = &mut modes[i];
            m.runs += 1;
            m.samples += rows.len();
            m.run_seconds += seconds;
            m.limit = m.limit.max(limit);
            for r in &rows {
                m.sweeps[bin(r.qp_iterations, limit)] += 1;
            }
            Ok(rows)
        };
        let start = Instant::now();
        let out = body(&timed)?;
        let wall_seconds = start.elapsed().as_secs_f64();
        let mut modes = modes.into_inner().unwrap_or_else(|poisoned| poisoned.into_inner());
        modes.sort_by_key(|m| Feedback::ALL.iter().position(|f| *f == m.feedback));
        self.phases.push(PhaseCost { name, wall_seconds, modes });
        Ok(out)
    }

    /// Two Markdown tables: the phases, then each phase's modes with the sweeps' histogram.
    pub(crate) fn markdown(&self, how: &str) -> String {
        let mut md = String::new();
        let total: f64 = self.phases.iter().map(|p| p.wall_seconds).sum();
        let _ = writeln!(md, "Runs {how}, on this machine's threads; wall time per phase ({total:.1} s in all):\n");
        let _ = writeln!(md, "| phase | runs | wall [s] | share |\n|---|---|---|---|");
        for p in &self.phases {
            let runs: usize = p.modes.iter().map(|m| m.runs).sum();
            let share = if total > 0.0 { 100.0 * p.wall_seconds / total } else { 0.0 };
            let _ = writeln!(md, "| {} | {runs} | {:.2} | {share:.0}% |", p.name, p.wall_seconds);
        }
        let _ = writeln!(
            md,
            "\nPer feedback mode: the runs' own time summed over the threads, per sample, and the \
             samples by QP sweeps (the last column: stopped at `qp_max_iter`):\n"
        );
        let bins: Vec<String> = std::iter::once("0".to_string())
            .chain(SWEEP_BINS.windows(2).map(|w| format!("{}–{}", w[0] + 1, w[1])))
            .chain([format!("> {}", SWEEP_BINS[SWEEP_BINS.len() - 1]), "at qp_max_iter".into()])
            .collect();
        let _ = writeln!(
            md,
            "| phase | feedback | runs | run time [s] | per sample [µs] | {} |\n|---|---|---|---|---|{}",
            bins.join(" | "),
            "---|".repeat(BINS)
        );
        for p in &self.phases {
            for m in &p.modes {
                let per_sample = 1e6 * m.run_seconds / m.samples.max(1) as f64;
                let shares: Vec<String> =
                    m.sweeps.iter().map(|&n| format!("{:.1}%", 100.0 * n as f64 / m.samples.max(1) as f64)).collect();
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {:.2} | {per_sample:.1} | {} |",
                    p.name,
                    m.feedback.name(),
                    m.runs,
                    m.run_seconds,
                    shares.join(" | ")
                );
            }
        }
        md
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweeps_fall_into_their_bins_and_the_limit_has_its_own() {
        assert_eq!(bin(0, 100), 0);
        assert_eq!([1, 2].map(|s| bin(s, 100)), [1, 1]);
        assert_eq!([3, 10].map(|s| bin(s, 100)), [2, 2]);
        assert_eq!([11, 30].map(|s| bin(s, 100)), [3, 3]);
        assert_eq!([31, 99].map(|s| bin(s, 100)), [4, 4]);
        assert_eq!([100, 250].map(|s| bin(s, 100)), [5, 5]);
        // A low limit wins over the bins.
        assert_eq!(bin(5, 5), 5);
    }

    #[test]
    fn a_phase_counts_every_run_and_sample_by_mode() {
        let mut s = Scenario::default();
        s.run.duration = 1.0;
        let mut profile = Profile::default();
        let runner = |s: &Scenario| crate::closed_loop::run_in_process(s);
        let modes = [Feedback::Difference, Feedback::Kalman, Feedback::Difference];
        profile
            .phase("test", &runner, |run| {
                for f in modes {
                    let mut one = s.clone();
                    one.set_feedback(f);
                    run(&one)?;
                }
                Ok(())
            })
            .unwrap();
        let phase = &profile.phases[0];
        assert_eq!(phase.name, "test");
        let counts: Vec<(Feedback, usize, usize)> =
            phase.modes.iter().map(|m| (m.feedback, m.runs, m.samples)).collect();
        assert_eq!(counts, vec![(Feedback::Difference, 2, 22), (Feedback::Kalman, 1, 11)]);
        for m in &phase.modes {
            assert_eq!(m.sweeps.iter().sum::<usize>(), m.samples);
        }
        assert!(profile.markdown("in process").contains("| test | difference | 2 |"));
    }
}
