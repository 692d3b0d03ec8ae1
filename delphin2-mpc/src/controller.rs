//! The controller's pipeline: everything that does not change between samples is built once in
//! [`Controller::new`]; a sample is feedback state → unconstrained optimum → limits → command,
//! evaluated without side effects and committed separately.

use nalgebra::{DMatrix, DVector};

use crate::constraints::{applied_move, ThrustLimits};
use crate::kalman::kalman_gain;
use crate::model::{self, Augmented, Mat6x2, Vec6, N_AUG, N_U, N_Y};
use crate::polynomial::{PolyWeights, SignalHistory};
use crate::{
    invalid, ControllerError, ControllerInputs, ControllerMemory, ControllerOutputs, ControllerParams, Feedback,
    MAX_RESTORED,
};

/// An evaluated, not yet committed sample.
#[derive(Debug, Clone, Copy)]
struct Pending {
    xm: [f64; 4],
    y: [f64; 2],
    x_post: [f64; 6],
    outputs: ControllerOutputs,
}

#[derive(Debug, Clone)]
pub struct Controller {
    params: ControllerParams,
    aug: Augmented,
    /// E⁻¹ΦᵀF: the unconstrained ΔU is `g_r·r − g_x·x(k)`.
    pub(crate) g_x: DMatrix<f64>,
    /// E⁻¹ΦᵀS, with S stacking the 2×2 identity Np times (R_s = S·r).
    pub(crate) g_r: DMatrix<f64>,
    pub(crate) limits: ThrustLimits,
    kalman: Option<Mat6x2>,
    /// A^d and A^j·B (j < d) for the delay compensation over d samples.
    delay_a: model::Mat6,
    delay_ab: Vec<model::Mat6x2>,
    /// Δu of the commands in flight, oldest first; `delay_compensation` long.
    in_flight: std::collections::VecDeque<[f64; 2]>,
    // Committed state.
    u_prev: [f64; 2],
    prev_xm: Option<[f64; 4]>,
    z_hist: SignalHistory,
    theta_hist: SignalHistory,
    x_prior: Option<Vec6>,
    samples: u64,
    pending: Option<Pending>,
    /// Evaluations made (each solves one QP): the FMU's one-solve-per-sample rule is tested on it.
    evaluations: u64,
    // Scratch, sized once.
    pub(crate) x_aug: DVector<f64>,
    pub(crate) r: DVector<f64>,
    du: DVector<f64>,
}

impl Controller {
    /// Builds every matrix that does not change between samples.
    pub fn new(params: ControllerParams) -> Result<Self, ControllerError> {
        params.validate()?;
        let (a, b) = model::continuous(&params);
        let (ad, bd) = model::zoh(&a, &b, params.dt);
        let aug = Augmented::new(&ad, &bd);
        let (f, phi) = aug.prediction(params.Np, params.Nc);
        let nu = N_U * params.Nc;
        let phit = phi.transpose();
        let e = &phit * &phi + DMatrix::<f64>::identity(nu, nu) * params.r_w;
        let e_inv = e
            .clone()
            .cholesky()
            .ok_or_else(|| invalid("r_w", params.r_w, "the cost Hessian ΦᵀΦ + r_w·I is not positive definite"))?
            .inverse();
        let g_x = &e_inv * (&phit * &f);
        let s = DMatrix::from_fn(N_Y * params.Np, N_Y, |i, j| if i % N_Y == j { 1.0 } else { 0.0 });
        let g_r = &e_inv * (&phit * s);
        // Extreme but finite parameters (a mass of 1e-300, dt = 1e300) can overflow the
        // prediction model; refuse them here rather than compute NaN commands later.
        if !(aug.a.iter().chain(aug.b.iter()).chain(g_x.iter()).chain(g_r.iter()).all(|v| v.is_finite())) {
            return Err(invalid(
                "dt",
                params.dt,
                "with these model parameters (m_z, I_y, k_z, k_q, W, z_g, r_w) the prediction model is not finite",
            ));
        }
        let limits = ThrustLimits::new(&params, &e, &e_inv)?;
        let kalman = if params.feedback.uses_observer() {
            // Poly-Kalman measures the polynomial filter's values: for white sensor noise of
            // variance σ² their variance is σ²·Σp₀ᵢ² (the weights of the fitted value), which
            // the gain is told. The filtered values are correlated in time, which a steady-state
            // gain cannot express; the reduced R is the honest part of what it knows.
            let reduction = |len: usize| match params.feedback {
                Feedback::PolyKalman => PolyWeights::new(len, params.poly_order, params.dt).value_variance_gain(),
                _ => 1.0,
            };
            let r = [
                params.sigma_z_model * params.sigma_z_model * reduction(params.poly_len_z),
                params.sigma_theta_model * params.sigma_theta_model * reduction(params.poly_len_theta),
            ];
            Some(
                kalman_gain(&aug, r, params.kalman_q_force, params.kalman_q_state)
                    .map_err(|why| invalid("kalman_q_force", params.kalman_q_force, why.to_string()))?,
            )
        } else {
            None
        };
        let d = params.delay_compensation;
        let mut delay_ab = Vec::with_capacity(d);
        let mut a_pow = model::Mat6::identity();
        for _ in 0..d {
            delay_ab.push(a_pow * aug.b);
            a_pow *= aug.a;
        }
        let mut in_flight = std::collections::VecDeque::with_capacity(d + 1);
        in_flight.extend(std::iter::repeat_n([0.0; 2], d));
        Ok(Self {
            delay_a: a_pow,
            delay_ab,
            in_flight,
            aug,
            g_x,
            g_r,
            limits,
            kalman,
            u_prev: [params.u_start; 2],
            prev_xm: None,
            z_hist: SignalHistory::new(params.poly_len_z, params.poly_order, params.dt),
            theta_hist: SignalHistory::new(params.poly_len_theta, params.poly_order, params.dt),
            x_prior: None,
            samples: 0,
            pending: None,
            evaluations: 0,
            x_aug: DVector::zeros(N_AUG),
            r: DVector::zeros(N_Y),
            du: DVector::zeros(nu),
            params,
        })
    }

    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// Samples committed so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    pub fn augmented_model(&self) -> &Augmented {
        &self.aug
    }

    /// The unconstrained plan as a gain on the augmented state, E⁻¹ΦᵀF: while no limit acts,
    /// ΔU(k) = E⁻¹ΦᵀF·([0; r] − x̃(k)), the thrusters inside each move.
    pub fn unconstrained_gain(&self) -> &DMatrix<f64> {
        &self.g_x
    }

    /// The Kalman observer's steady-state gain, in the feedback modes that have one.
    pub fn observer_gain(&self) -> Option<&Mat6x2> {
        self.kalman.as_ref()
    }

    /// The command for the current sample from `inputs`. Nothing persistent changes: call
    /// [`commit`](Self::commit) once the sample is final. Allocation-free.
    pub fn evaluate(&mut self, inputs: &ControllerInputs) -> Result<ControllerOutputs, ControllerError> {
        // A failed evaluation leaves nothing to commit (not an earlier one).
        self.pending = None;
        self.evaluations += 1;
        inputs.validate()?;
        let (xm, x_post) = self.feedback_state(inputs);
        let prev = self.prev_xm.unwrap_or(xm);
        let x = match x_post {
            Some(x) => x,
            None => [xm[0] - prev[0], xm[1] - prev[1], xm[2] - prev[2], xm[3] - prev[3], xm[0], xm[2]],
        };
        let predicted = self.predict_over_delay(&x);
        self.x_aug.as_mut_slice().copy_from_slice(predicted.as_slice());
        self.r[0] = inputs.z_ref;
        self.r[1] = inputs.theta_ref;
        self.du.gemv(1.0, &self.g_r, &self.r, 0.0);
        self.du.gemv(-1.0, &self.g_x, &self.x_aug, 1.0);
        let report = self.limits.solve(&self.params, self.u_prev, &mut self.du);
        let du = applied_move(&self.params, self.u_prev, &self.du);
        let outputs = ControllerOutputs {
            T_vf: self.u_prev[0] + du[0],
            T_vr: self.u_prev[1] + du[1],
            dT_vf: du[0],
            dT_vr: du[1],
            qp_iterations: report.sweeps,
            active_constraints: report.active,
            qp_converged: report.converged,
        };
        let command = [outputs.T_vf, outputs.T_vr, outputs.dT_vf, outputs.dT_vr];
        if command.iter().chain(&xm).chain(&x).any(|v| !v.is_finite()) {
            return Err(ControllerError::NonFiniteResult("command or state estimate"));
        }
        self.pending = Some(Pending { xm, y: [inputs.z_meas, inputs.theta_meas], x_post: x, outputs });
        Ok(outputs)
    }

    /// The augmented state `delay_compensation` samples ahead: x(k+d) = A^d·x(k) +
    /// Σ A^(d−1−i)·B·Δu(k−d+i), over the moves already sent but not yet applied.
    fn predict_over_delay(&self, x: &[f64; 6]) -> Vec6 {
        if self.in_flight.is_empty() {
            return Vec6::from(*x); // no delay to compensate: A^0 = I
        }
        let mut x = self.delay_a * Vec6::from(*x);
        let d = self.delay_ab.len();
        for (i, du) in self.in_flight.iter().enumerate() {
            x += self.delay_ab[d - 1 - i] * nalgebra::Vector2::new(du[0], du[1]);
        }
        x
    }

    /// Makes the last evaluation the sample that happened.
    pub fn commit(&mut self) -> Result<ControllerOutputs, ControllerError> {
        let p = self.pending.ok_or(ControllerError::NothingToCommit)?;
        let sent = [p.outputs.dT_vf, p.outputs.dT_vr];
        // The move that reaches the plant over the coming step: with a known delay, the one
        // sent d samples ago.
        let applied = self.in_flight.front().copied().unwrap_or(sent);
        let x_prior = self
            .kalman
            .as_ref()
            .map(|_| self.aug.a * Vec6::from(p.x_post) + self.aug.b * nalgebra::Vector2::new(applied[0], applied[1]));
        if x_prior.is_some_and(|x| x.iter().any(|v| !v.is_finite())) {
            return Err(ControllerError::NonFiniteResult("observer prediction"));
        }
        self.pending = None;
        self.prev_xm = Some(p.xm);
        self.z_hist.push(p.y[0]);
        self.theta_hist.push(p.y[1]);
        self.u_prev = [p.outputs.T_vf, p.outputs.T_vr];
        if !self.in_flight.is_empty() {
            self.in_flight.push_back(sent);
            self.in_flight.pop_front();
        }
        if x_prior.is_some() {
            self.x_prior = x_prior;
        }
        self.limits.commit();
        self.samples += 1;
        Ok(p.outputs)
    }

    /// Evaluates and commits in one go (an in-process loop that never revises inputs).
    pub fn sample(&mut self, inputs: &ControllerInputs) -> Result<ControllerOutputs, ControllerError> {
        self.evaluate(inputs)?;
        self.commit()
    }

    /// How many evaluations (QP solves) this controller has made.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// Whether an evaluation is waiting for [`commit`](Self::commit).
    pub fn has_pending(&self) -> bool {
        self.pending.is_some()
    }

    /// x_m(k) as the feedback mode sees it, and for the Kalman mode the corrected augmented
    /// state.
    fn feedback_state(&self, inp: &ControllerInputs) -> ([f64; 4], Option<[f64; 6]>) {
        let dt = self.params.dt;
        let difference = |now: f64, before: Option<f64>| before.map_or(0.0, |b| (now - b) / dt);
        match self.params.feedback {
            Feedback::FullState => ([inp.z_meas, inp.w_meas, inp.theta_meas, inp.q_meas], None),
            Feedback::Difference => {
                let w = difference(inp.z_meas, self.z_hist.newest());
                let q = difference(inp.theta_meas, self.theta_hist.newest());
                ([inp.z_meas, w, inp.theta_meas, q], None)
            }
            Feedback::Polynomial => {
                // Eq. 37 directly gives the augmented state; x_m is kept for the warm-up
                // fallback to the difference derivative.
                let z = self.z_hist.poly_state(inp.z_meas);
                let th = self.theta_hist.poly_state(inp.theta_meas);
                let w = difference(inp.z_meas, self.z_hist.newest());
                let q = difference(inp.theta_meas, self.theta_hist.newest());
                let xm = [inp.z_meas, w, inp.theta_meas, q];
                if z.is_none() && th.is_none() {
                    return (xm, None);
                }
                let prev = self.prev_xm.unwrap_or(xm);
                let (dz, dw, zv) =
                    z.map_or((xm[0] - prev[0], xm[1] - prev[1], xm[0]), |s| (s.delta, s.delta_rate, s.value));
                let (dth, dq, thv) =
                    th.map_or((xm[2] - prev[2], xm[3] - prev[3], xm[2]), |s| (s.delta, s.delta_rate, s.value));
                (xm, Some([dz, dw, dth, dq, zv, thv]))
            }
            Feedback::Kalman | Feedback::PolyKalman => {
                let l = self.kalman.as_ref().expect("Kalman gain is built for observer feedback");
                let y = if self.params.feedback == Feedback::PolyKalman {
                    // The filtered values once the filter has its samples, the raw ones before.
                    let value = |h: &SignalHistory, now: f64| h.poly_state(now).map_or(now, |s| s.value);
                    nalgebra::Vector2::new(value(&self.z_hist, inp.z_meas), value(&self.theta_hist, inp.theta_meas))
                } else {
                    nalgebra::Vector2::new(inp.z_meas, inp.theta_meas)
                };
                let prior = self.x_prior.unwrap_or_else(|| Vec6::from([0.0, 0.0, 0.0, 0.0, y[0], y[1]]));
                let post = prior + l * (y - self.aug.c * prior);
                ([inp.z_meas, 0.0, inp.theta_meas, 0.0], Some(post.into()))
            }
        }
    }

    /// The state that persists between samples.
    pub fn memory(&self) -> ControllerMemory {
        ControllerMemory {
            u_prev: self.u_prev,
            prev_xm: self.prev_xm,
            z_history: self.z_hist.to_vec(),
            theta_history: self.theta_hist.to_vec(),
            x_prior: self.x_prior.map(Into::into),
            samples: self.samples,
            in_flight: self.in_flight.iter().copied().collect(),
            qp_active: self.limits.warm_start(),
        }
    }

    /// Restores what [`memory`](Self::memory) saved (from an instance with equal parameters).
    pub fn restore(&mut self, m: &ControllerMemory) -> Result<(), ControllerError> {
        if m.z_history.len() > self.params.poly_len_z || m.theta_history.len() > self.params.poly_len_theta {
            return Err(ControllerError::BadState("history longer than the filter".into()));
        }
        if m.x_prior.is_some() != (self.kalman.is_some() && m.samples > 0) {
            return Err(ControllerError::BadState("observer state does not match the feedback mode".into()));
        }
        if m.in_flight.len() != self.in_flight.len() {
            return Err(ControllerError::BadState(format!(
                "{} moves in flight, delay_compensation is {}",
                m.in_flight.len(),
                self.in_flight.len()
            )));
        }
        let values = m
            .u_prev
            .iter()
            .chain(m.prev_xm.iter().flatten())
            .chain(&m.z_history)
            .chain(&m.theta_history)
            .chain(m.x_prior.iter().flatten())
            .chain(m.in_flight.iter().flatten());
        if let Some(v) = values.into_iter().find(|v| !v.is_finite() || v.abs() > MAX_RESTORED) {
            return Err(ControllerError::BadState(format!("value {v} is not finite or beyond ±{MAX_RESTORED:e}")));
        }
        self.limits.check_warm_start(&m.qp_active)?;
        // Every check is done: nothing is changed unless the whole memory fits.
        self.limits.set_warm_start(&m.qp_active)?;
        self.u_prev = m.u_prev;
        self.prev_xm = m.prev_xm;
        self.z_hist.restore(&m.z_history);
        self.theta_hist.restore(&m.theta_history);
        self.x_prior = m.x_prior.map(Vec6::from);
        self.samples = m.samples;
        self.in_flight = m.in_flight.iter().copied().collect();
        self.pending = None;
        Ok(())
    }
}
