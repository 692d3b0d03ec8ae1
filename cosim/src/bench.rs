//! `cosim bench`: one controller sample (feedback + QP) timed on the regime that costs.
//!
//! For every feedback mode at σ_n = 0 and 1e-3, the controller inputs of 1000 consecutive
//! samples of a closed loop (seed 0, Hildreth) are recorded once, then replayed through
//! `Controller::evaluate` + `commit` with each QP solver, timing every sample. The replay feeds
//! both solvers the same inputs, so their figures compare the same QPs.

use std::collections::BTreeMap;
use std::time::Instant;

use delphin2_mpc::Choice;
use delphin2_mpc::{Controller, ControllerInputs, ControllerOutputs, Feedback, QpSolver};
use serde::Serialize;

use crate::closed_loop::{in_process_units, run_recorded, ControllerUnit, InProcessController, UnitError};
use crate::scenario::Scenario;
use crate::Error;

/// Samples recorded per case.
pub const SAMPLES: usize = 1000;
/// The noise levels, keyed as in bench.json.
pub(crate) const SIGMAS: [(&str, f64); 2] = [("0", 0.0), ("1e-3", 1e-3)];

/// Timings of one solver on one case, the fields in the (alphabetical) order of `bench.json`'s
/// keys.
#[derive(Debug, Clone, Serialize)]
pub struct Figures {
    /// Samples with any active constraint.
    pub constrained_samples: usize,
    /// Most constraints active at once.
    pub max_active: usize,
    pub max_us: f64,
    pub median_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    /// Samples where the QP stopped at its iteration limit.
    pub unconverged: usize,
}

/// One case of the table: both solvers on the same recorded inputs, and how far apart their
/// commands came (fields in the order of the keys `bench.json` has always had).
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    #[serde(rename = "active-set")]
    pub active_set: Figures,
    pub hildreth: Figures,
    /// The largest difference of a thrust command between the two solvers \[N\].
    #[serde(rename = "max_command_difference_N")]
    pub max_command_difference: f64,
}

impl Cell {
    pub fn of(&self, solver: QpSolver) -> &Figures {
        match solver {
            QpSolver::Hildreth => &self.hildreth,
            QpSolver::ActiveSet => &self.active_set,
        }
    }
}

/// mode → σ_n key → the case.
pub type Report = BTreeMap<String, BTreeMap<String, Cell>>;

/// A controller that keeps every input it is given: the bench records its cases through the
/// one closed loop, not a copy of it.
struct Recording {
    inner: InProcessController,
    inputs: Vec<ControllerInputs>,
}

impl ControllerUnit for Recording {
    fn set_inputs(&mut self, inputs: &ControllerInputs) -> Result<(), UnitError> {
        self.inputs.push(*inputs);
        self.inner.set_inputs(inputs)
    }
    fn outputs(&mut self) -> Result<ControllerOutputs, UnitError> {
        self.inner.outputs()
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), UnitError> {
        self.inner.do_step(t, h)
    }
}

/// The controller inputs of the first `SAMPLES` samples of the base scenario's closed loop.
fn record(base: &Scenario, feedback: Feedback, sigma: f64) -> Result<Vec<ControllerInputs>, Error> {
    let mut s = base.clone();
    s.set_feedback(feedback);
    s.set_sigma(sigma);
    s.plant.seed = 0;
    s.controller.qp_solver = QpSolver::Hildreth;
    // SAMPLES − 1 steps: the loop sets the inputs of its last point too.
    s.run.duration = (SAMPLES - 1) as f64 * s.controller.dt;
    s.validate()?;
    let (mut plant, controller) = in_process_units(&s)?;
    let mut recording = Recording { inner: controller, inputs: Vec::with_capacity(SAMPLES) };
    run_recorded(&s, &mut plant, &mut recording)?;
    recording.inputs.truncate(SAMPLES);
    Ok(recording.inputs)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

/// Replays `inputs` `passes` times through a fresh controller with `solver`.
fn replay(
    base: &Scenario,
    feedback: Feedback,
    sigma: f64,
    solver: QpSolver,
    inputs: &[ControllerInputs],
    passes: usize,
) -> Result<(Figures, Vec<[f64; 2]>), Error> {
    let mut params = base.controller.clone();
    params.feedback = feedback;
    params.qp_solver = solver;
    let mut s = base.clone();
    s.set_sigma(sigma);
    params.sigma_z_model = s.controller.sigma_z_model;
    params.sigma_theta_model = s.controller.sigma_theta_model;
    let mut times = Vec::with_capacity(inputs.len() * passes);
    let mut commands = Vec::with_capacity(inputs.len());
    let (mut max_active, mut constrained, mut unconverged) = (0, 0, 0);
    for pass in 0..passes {
        // The parameters were validated with the scenario: a failure here is the controller's.
        let failed = |e: delphin2_mpc::ControllerError| {
            Error::Sim(crate::SimError { unit: "controller", t: 0.0, message: e.to_string() })
        };
        let mut c = Controller::new(params.clone()).map_err(failed)?;
        for i in inputs {
            let start = Instant::now();
            let o = c.evaluate(i).and_then(|_| c.commit()).map_err(failed)?;
            times.push(start.elapsed().as_secs_f64() * 1e6);
            if pass == 0 {
                commands.push([o.T_vf, o.T_vr]);
                max_active = max_active.max(o.active_constraints);
                constrained += usize::from(o.active_constraints > 0);
                unconverged += usize::from(!o.qp_converged);
            }
        }
    }
    times.sort_by(f64::total_cmp);
    let figures = Figures {
        median_us: percentile(&times, 0.5),
        p90_us: percentile(&times, 0.9),
        p99_us: percentile(&times, 0.99),
        max_us: *times.last().unwrap_or(&0.0),
        max_active,
        constrained_samples: constrained,
        unconverged,
    };
    Ok((figures, commands))
}

/// The whole table, `passes` replays per case.
pub fn run(base: &Scenario, passes: usize) -> Result<Report, Error> {
    let mut report = Report::new();
    for feedback in [Feedback::Difference, Feedback::Polynomial, Feedback::Kalman, Feedback::FullState] {
        let by_sigma = report.entry(feedback.name().to_string()).or_default();
        for (key, sigma) in SIGMAS {
            let inputs = record(base, feedback, sigma)?;
            let (hildreth, h) = replay(base, feedback, sigma, QpSolver::Hildreth, &inputs, passes)?;
            let (active_set, a) = replay(base, feedback, sigma, QpSolver::ActiveSet, &inputs, passes)?;
            let gap = h.iter().zip(&a).map(|(h, a)| (h[0] - a[0]).abs().max((h[1] - a[1]).abs())).fold(0.0, f64::max);
            by_sigma.insert(key.to_string(), Cell { active_set, hildreth, max_command_difference: gap });
        }
    }
    Ok(report)
}
