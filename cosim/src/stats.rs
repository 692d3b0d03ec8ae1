//! The study's statistics (docs/model.md §3): population standard deviations over the final 75% of a
//! run, and the step-response figures of `summary.json`.

use delphin2_mpc::{Feedback, QpSolver};
use serde::{Deserialize, Serialize};

use crate::closed_loop::Row;
use crate::scenario::Scenario;

/// Population standard deviation (divides by n); 0 for fewer than one value.
pub fn population_std(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let (n, sum) = values.clone().fold((0usize, 0.0), |(n, s), v| (n + 1, s + v));
    if n == 0 {
        return 0.0;
    }
    let mean = sum / n as f64;
    (values.map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64).sqrt()
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub feedback: Feedback,
    pub sigma_noise: f64,
    pub seed: u64,
    pub duration: f64,
    pub delay_steps: usize,
    /// Samples of delay the controller compensates (0: none).
    pub delay_compensation: usize,
    pub sigma_z: f64,
    pub sigma_theta: f64,
    /// Both thrusters' Δu pooled.
    pub sigma_du: f64,
    pub sigma_du_front: f64,
    pub sigma_du_rear: f64,
    pub z_final: f64,
    pub theta_final: f64,
    /// Largest excursion beyond the depth set-point, as a fraction of the step.
    pub overshoot: f64,
    /// First time after which z stays within 2% of the step of the set-point; None if never.
    pub settling_time: Option<f64>,
    pub max_qp_iterations: usize,
    /// The QP solver, and the samples where it stopped at its iteration limit.
    pub qp_solver: QpSolver,
    pub qp_unconverged: usize,
    /// Share of the samples in the statistics window with at least one active constraint
    /// (where the limits, not the unconstrained optimum, set the command).
    #[serde(default)]
    pub constrained_fraction: f64,
    /// The network between controller and plant; left out while it is ideal.
    #[serde(default, skip_serializing_if = "crate::network::Network::is_ideal")]
    pub network: crate::network::Network,
}

/// Rows inside the statistics window, t ≥ 0.25·duration (by index, so no rounding of t).
pub fn window(rows: &[Row]) -> &[Row] {
    let n = rows.len().saturating_sub(1);
    let first = n.div_ceil(4); // the first k with 4k ≥ n
    &rows[first.min(rows.len())..]
}

pub fn summarize(s: &Scenario, rows: &[Row]) -> Summary {
    let w = window(rows);
    let last = rows.last().copied();
    let z0 = rows.first().map_or(0.0, |r| r.z);
    let step = s.run.z_ref - z0;
    let (overshoot, settling_time) = if step != 0.0 {
        let over = rows.iter().map(|r| (r.z - s.run.z_ref) / step).fold(0.0f64, f64::max);
        let band = 0.02 * step.abs();
        let last_outside = rows.iter().rposition(|r| (r.z - s.run.z_ref).abs() > band);
        let settle = match last_outside {
            None => Some(0.0),
            Some(i) if i + 1 < rows.len() => Some(rows[i + 1].t),
            Some(_) => None,
        };
        (over, settle)
    } else {
        (0.0, None)
    };
    Summary {
        feedback: s.controller.feedback,
        sigma_noise: s.sigma_noise(),
        seed: s.plant.seed,
        duration: s.run.duration,
        delay_steps: s.run.delay_steps,
        delay_compensation: s.controller.delay_compensation,
        sigma_z: population_std(w.iter().map(|r| r.z)),
        sigma_theta: population_std(w.iter().map(|r| r.theta)),
        sigma_du: population_std(w.iter().flat_map(|r| [r.dT_vf, r.dT_vr])),
        sigma_du_front: population_std(w.iter().map(|r| r.dT_vf)),
        sigma_du_rear: population_std(w.iter().map(|r| r.dT_vr)),
        z_final: last.map_or(f64::NAN, |r| r.z),
        theta_final: last.map_or(f64::NAN, |r| r.theta),
        overshoot,
        settling_time,
        max_qp_iterations: rows.iter().map(|r| r.qp_iterations).max().unwrap_or(0),
        qp_solver: s.controller.qp_solver,
        qp_unconverged: rows.iter().filter(|r| !r.qp_converged).count(),
        constrained_fraction: w.iter().filter(|r| r.active_constraints > 0).count() as f64 / w.len().max(1) as f64,
        network: s.run.network,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn population_std_divides_by_n() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert!((population_std(v.iter().copied()) - 1.25f64.sqrt()).abs() < 1e-15);
        assert_eq!(population_std(std::iter::empty()), 0.0);
    }

    #[test]
    fn window_starts_at_a_quarter_of_the_duration() {
        let rows: Vec<Row> = (0..=1200).map(|k| Row { t: k as f64 * 0.1, ..zero_row() }).collect();
        let w = window(&rows);
        assert_eq!(w.len(), 901);
        assert!((w[0].t - 30.0).abs() < 1e-9);
    }

    #[test]
    fn overshoot_and_settling() {
        let s = Scenario::default();
        let zs = [0.0, 0.5, 1.1, 1.05, 1.01, 1.0, 1.0];
        let rows: Vec<Row> = zs.iter().enumerate().map(|(k, &z)| Row { t: k as f64, z, ..zero_row() }).collect();
        let sum = summarize(&s, &rows);
        assert!((sum.overshoot - 0.1).abs() < 1e-12);
        assert_eq!(sum.settling_time, Some(4.0));
    }

    fn zero_row() -> Row {
        Row {
            t: 0.0,
            z: 0.0,
            w: 0.0,
            theta: 0.0,
            q: 0.0,
            z_meas: 0.0,
            theta_meas: 0.0,
            z_ref: 1.0,
            theta_ref: 0.0,
            T_vf: 0.0,
            T_vr: 0.0,
            dT_vf: 0.0,
            dT_vr: 0.0,
            qp_iterations: 0,
            qp_converged: true,
            active_constraints: 0,
        }
    }
}
