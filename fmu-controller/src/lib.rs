//! Model-predictive depth-and-pitch controller for the Delphin2 AUV (paper §II, docs/model.md §2).
//!
//! MPC with an embedded integrator: the prediction model is the ZOH discretisation of the
//! linearised vehicle augmented with its outputs, so the optimiser chooses thrust *changes*
//! ΔU over `Nc` moves to track the set-points over `Np` samples, with the penalty `r_w·‖ΔU‖²`.
//! Thrust and thrust-rate limits are enforced by Hildreth's procedure ([`qp`]).
//!
//! The controller is a pure state machine. [`Controller::evaluate`] computes the command for
//! the inputs of the current sample without changing anything that persists, so it may be
//! called again with corrected inputs; [`Controller::commit`] makes the last evaluation the
//! sample that happened (history, previous thrust, observer). This is what lets the FMU honour
//! "nothing is committed before doStep" (docs/model.md §4).

#![allow(non_snake_case)] // parameter names follow the paper and the FMU variables (Np, Nc, W, I_y, ...)

pub mod active_set;
pub mod feedback;
pub mod fmu;
pub mod model;
pub mod qp;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use active_set::ActiveSet;
pub use feedback::Feedback;
use feedback::{kalman_gain, Mat6x2Gain, SignalHistory, Vec6};
use model::{Augmented, N_AUG, N_U, N_Y};
pub use qp::QpSolver;
use qp::{Hildreth, QpReport};

/// Every parameter of the controller with the defaults of docs/model.md §2.
///
/// The model parameters (`m_z` … `z_g`) are the controller's own, independent of the plant's,
/// so that model mismatch can be studied.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerParams {
    /// Prediction horizon [samples].
    pub Np: usize,
    /// Control horizon [samples].
    pub Nc: usize,
    /// Number of leading moves of ΔU the constraints apply to (0: unconstrained).
    pub constrained_moves: usize,
    /// How the augmented state is built.
    pub feedback: Feedback,
    /// Weight on ΔU in the cost.
    pub r_w: f64,
    /// Sample period [s].
    pub dt: f64,
    pub du_min: f64,
    pub du_max: f64,
    pub u_min: f64,
    pub u_max: f64,
    /// Thrust on both thrusters before the first sample [N].
    pub u_start: f64,
    pub qp_max_iter: usize,
    pub qp_tol: f64,
    pub poly_len_z: usize,
    pub poly_len_theta: usize,
    pub poly_order: usize,
    // The internal linear model.
    pub m_z: f64,
    pub I_y: f64,
    pub W: f64,
    /// Linear heave damping [N·s/m].
    pub k_z: f64,
    /// Linear pitch damping [N·m·s/rad].
    pub k_q: f64,
    pub x_Tvf: f64,
    pub x_Tvr: f64,
    pub z_g: f64,
    // Kalman tuning (feedback = kalman).
    /// Depth measurement noise the filter assumes [m].
    pub sigma_z_model: f64,
    /// Pitch measurement noise the filter assumes [rad].
    pub sigma_theta_model: f64,
    /// Variance of thrust-like disturbance increments per sample [N²].
    pub kalman_q_force: f64,
    /// Variance floor on every augmented state per sample.
    pub kalman_q_state: f64,
    /// Known command delay [samples] to compensate (0: off): the state is predicted forward
    /// over the commands still in flight before the QP is solved.
    pub delay_compensation: usize,
    /// Which QP solver enforces the limits (Hildreth, the paper's, by default).
    pub qp_solver: QpSolver,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            Np: 80,
            Nc: 8,
            constrained_moves: 8,
            feedback: Feedback::FullState,
            r_w: 4.0,
            dt: 0.1,
            du_min: -2.0,
            du_max: 2.0,
            u_min: 0.7,
            u_max: 10.0,
            u_start: 0.0,
            qp_max_iter: 100,
            qp_tol: 1e-8,
            poly_len_z: 8,
            poly_len_theta: 5,
            poly_order: 2,
            m_z: 167.5,
            I_y: 70.0,
            W: 540.0,
            k_z: 27.1,
            k_q: 2.3,
            x_Tvf: 0.55,
            x_Tvr: -0.49,
            z_g: 0.011,
            sigma_z_model: 1e-3,
            sigma_theta_model: 1e-3,
            kalman_q_force: 1e-2,
            kalman_q_state: 1e-12,
            delay_compensation: 0,
            qp_solver: QpSolver::Hildreth,
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    #[error("controller parameter `{name}` = {value} is invalid: {why}")]
    InvalidParameter { name: &'static str, value: String, why: String },
    #[error("controller input `{name}` = {value} is not a finite number")]
    NonFiniteInput { name: &'static str, value: f64 },
    #[error("controller input `{name}` = {value} is outside ±1e6 (not a measurement of this vehicle)")]
    InputOutOfRange { name: &'static str, value: f64 },
    #[error("the sample from these inputs is not finite ({0}); nothing was committed")]
    NonFiniteResult(&'static str),
    #[error("nothing to commit: evaluate the sample first")]
    NothingToCommit,
    #[error("saved controller state does not fit these parameters: {0}")]
    BadState(String),
}

fn invalid(name: &'static str, value: impl ToString, why: impl Into<String>) -> ControllerError {
    ControllerError::InvalidParameter { name, value: value.to_string(), why: why.into() }
}

/// Largest magnitude of a value in restored memory (inputs are at most [`MAX_INPUT`]; thrusts,
/// rates and observer states built from them stay far below this).
const MAX_RESTORED: f64 = 1e12;

/// Bounds that exist only to keep every call bounded in time (about a second at most on a
/// small machine): the prediction and control horizons (initialisation is cubic in Nc and
/// linear in Np) and Hildreth's sweeps per sample.
pub const MAX_NP: usize = 500;
pub const MAX_NC: usize = 50;
pub const MAX_QP_ITER: usize = 1000;
/// Largest magnitude of an input (depth in m, pitch in rad, rates, set-points). Far beyond
/// any vehicle, and small enough that every difference, filter sum and observer update built
/// from inputs stays finite.
pub const MAX_INPUT: f64 = 1e6;

impl ControllerParams {
    /// Checks every parameter; the first invalid one is named in the error.
    pub fn validate(&self) -> Result<(), ControllerError> {
        if self.Np == 0 || self.Np > MAX_NP {
            return Err(invalid(
                "Np",
                self.Np,
                format!("must be in 1..={MAX_NP} (the bound keeps initialisation under a second)"),
            ));
        }
        if self.Nc == 0 || self.Nc > self.Np || self.Nc > MAX_NC {
            return Err(invalid(
                "Nc",
                self.Nc,
                format!(
                    "must be in 1..=min(Np, {MAX_NC}) (Np = {}; the bound keeps a constrained sample under a second)",
                    self.Np
                ),
            ));
        }
        if self.constrained_moves > self.Nc {
            return Err(invalid(
                "constrained_moves",
                self.constrained_moves,
                format!("must be <= Nc (Nc = {})", self.Nc),
            ));
        }
        let positive =
            [("r_w", self.r_w), ("dt", self.dt), ("qp_tol", self.qp_tol), ("m_z", self.m_z), ("I_y", self.I_y)];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(name, v, "must be finite and > 0"));
            }
        }
        let finite = [
            ("du_min", self.du_min),
            ("du_max", self.du_max),
            ("u_min", self.u_min),
            ("u_max", self.u_max),
            ("u_start", self.u_start),
            ("x_Tvf", self.x_Tvf),
            ("x_Tvr", self.x_Tvr),
            ("z_g", self.z_g),
        ];
        for (name, v) in finite {
            if !(v.is_finite() && v.abs() <= MAX_INPUT) {
                return Err(invalid(name, v, "must be finite and within ±1e6"));
            }
        }
        let non_negative =
            [("W", self.W), ("k_z", self.k_z), ("k_q", self.k_q), ("kalman_q_force", self.kalman_q_force)];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(name, v, "must be finite and >= 0"));
            }
        }
        if self.du_min > self.du_max {
            return Err(invalid("du_min", self.du_min, format!("must be <= du_max ({})", self.du_max)));
        }
        if self.u_min > self.u_max {
            return Err(invalid("u_min", self.u_min, format!("must be <= u_max ({})", self.u_max)));
        }
        if self.delay_compensation > 1000 {
            return Err(invalid("delay_compensation", self.delay_compensation, "must be <= 1000 samples"));
        }
        if self.qp_max_iter == 0 || self.qp_max_iter > MAX_QP_ITER {
            return Err(invalid(
                "qp_max_iter",
                self.qp_max_iter,
                format!("must be in 1..={MAX_QP_ITER} (the bound keeps one sample under a second)"),
            ));
        }
        if self.poly_order == 0 || self.poly_order > 10 {
            return Err(invalid("poly_order", self.poly_order, "must be in 1..=10 (the filter needs a slope)"));
        }
        for (name, len) in [("poly_len_z", self.poly_len_z), ("poly_len_theta", self.poly_len_theta)] {
            if len < self.poly_order + 1 || len > 1000 {
                return Err(invalid(
                    name,
                    len,
                    format!("must be in poly_order+1 ..= 1000 (poly_order = {})", self.poly_order),
                ));
            }
        }
        if self.feedback == Feedback::Kalman {
            for (name, v) in [
                ("sigma_z_model", self.sigma_z_model),
                ("sigma_theta_model", self.sigma_theta_model),
                ("kalman_q_state", self.kalman_q_state),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(invalid(name, v, "must be finite and > 0 for Kalman feedback"));
                }
            }
        }
        Ok(())
    }
}

/// What the controller is given at a sample instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerInputs {
    pub z_meas: f64,
    pub theta_meas: f64,
    /// Heave rate, used by full-state feedback only.
    pub w_meas: f64,
    /// Pitch rate, used by full-state feedback only.
    pub q_meas: f64,
    pub z_ref: f64,
    pub theta_ref: f64,
}

impl Default for ControllerInputs {
    fn default() -> Self {
        Self { z_meas: 0.0, theta_meas: 0.0, w_meas: 0.0, q_meas: 0.0, z_ref: 1.0, theta_ref: 0.0 }
    }
}

impl ControllerInputs {
    pub fn validate(&self) -> Result<(), ControllerError> {
        let all = [
            ("z_meas", self.z_meas),
            ("theta_meas", self.theta_meas),
            ("w_meas", self.w_meas),
            ("q_meas", self.q_meas),
            ("z_ref", self.z_ref),
            ("theta_ref", self.theta_ref),
        ];
        for (name, value) in all {
            if !value.is_finite() {
                return Err(ControllerError::NonFiniteInput { name, value });
            }
            if value.abs() > MAX_INPUT {
                return Err(ControllerError::InputOutOfRange { name, value });
            }
        }
        Ok(())
    }
}

/// The controller's command for the sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerOutputs {
    pub T_vf: f64,
    pub T_vr: f64,
    pub dT_vf: f64,
    pub dT_vr: f64,
    pub qp_iterations: usize,
    pub active_constraints: usize,
    /// False when the QP stopped at its iteration limit (Hildreth's `qp_max_iter`) or found
    /// the limits inconsistent; the command is then the best iterate, clipped onto the limits.
    #[serde(default = "yes")]
    pub qp_converged: bool,
}

fn yes() -> bool {
    true
}

/// What persists from one sample to the next; with the parameters it is the whole state of
/// a controller instance (FMU state save/restore and serialisation use it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerMemory {
    /// Thrust applied over the last sample [N].
    pub u_prev: [f64; 2],
    /// x_m(k−1) as the feedback mode built it; None before the first sample.
    pub prev_xm: Option<[f64; 4]>,
    /// Measured depth and pitch, newest first (polynomial feedback).
    pub z_history: Vec<f64>,
    pub theta_history: Vec<f64>,
    /// Kalman prediction x̂⁻(k) (kalman feedback); None before the first sample.
    pub x_prior: Option<[f64; 6]>,
    /// Samples committed so far.
    pub samples: u64,
    /// Δu of the last `delay_compensation` commits, oldest first (commands still in flight).
    #[serde(default)]
    pub in_flight: Vec<[f64; 2]>,
    /// The active set of the last committed sample (the active-set solver's warm start).
    #[serde(default)]
    pub qp_active: Vec<usize>,
}

/// An evaluated, not yet committed sample.
#[derive(Debug, Clone, Copy)]
struct Pending {
    xm: [f64; 4],
    y: [f64; 2],
    x_post: [f64; 6],
    outputs: ControllerOutputs,
}

/// The QP solver a controller was built with.
#[derive(Debug, Clone)]
enum Qp {
    Hildreth(Box<Hildreth>),
    ActiveSet(Box<ActiveSet>),
}

#[derive(Debug, Clone)]
pub struct Controller {
    params: ControllerParams,
    aug: Augmented,
    /// E⁻¹ΦᵀF: the unconstrained ΔU is `g_r·r − g_x·x(k)`.
    g_x: DMatrix<f64>,
    /// E⁻¹ΦᵀS, with S stacking the 2×2 identity Np times (R_s = S·r).
    g_r: DMatrix<f64>,
    qp: Qp,
    kalman: Option<Mat6x2Gain>,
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
    // Scratch, sized once.
    x_aug: DVector<f64>,
    r: DVector<f64>,
    du: DVector<f64>,
    gamma: DVector<f64>,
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
        let m = constraint_matrix(params.Nc, params.constrained_moves);
        let qp = match params.qp_solver {
            QpSolver::Hildreth => Qp::Hildreth(Box::new(Hildreth::new(&e_inv, m, params.qp_max_iter, params.qp_tol))),
            // At most one add or drop per constraint and variable per pass, with margin.
            QpSolver::ActiveSet => {
                Qp::ActiveSet(Box::new(ActiveSet::new(&e, &m, 4 * (m.nrows() + nu)).ok_or_else(|| {
                    invalid("r_w", params.r_w, "the cost Hessian ΦᵀΦ + r_w·I is not positive definite")
                })?))
            }
        };
        let kalman = match params.feedback {
            Feedback::Kalman => Some(
                kalman_gain(
                    &aug,
                    [params.sigma_z_model.powi(2), params.sigma_theta_model.powi(2)],
                    params.kalman_q_force,
                    params.kalman_q_state,
                )
                .map_err(|why| invalid("kalman_q_force", params.kalman_q_force, why))?,
            ),
            _ => None,
        };
        let rows = match &qp {
            Qp::Hildreth(h) => h.constraints(),
            Qp::ActiveSet(a) => a.constraints(),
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
            qp,
            kalman,
            u_prev: [params.u_start; 2],
            prev_xm: None,
            z_hist: SignalHistory::new(params.poly_len_z, params.poly_order, params.dt),
            theta_hist: SignalHistory::new(params.poly_len_theta, params.poly_order, params.dt),
            x_prior: None,
            samples: 0,
            pending: None,
            x_aug: DVector::zeros(N_AUG),
            r: DVector::zeros(N_Y),
            du: DVector::zeros(nu),
            gamma: DVector::zeros(rows),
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

    /// The command for the current sample from `inputs`. Nothing persistent changes: call
    /// [`commit`](Self::commit) once the sample is final. Allocation-free.
    pub fn evaluate(&mut self, inputs: &ControllerInputs) -> Result<ControllerOutputs, ControllerError> {
        // A failed evaluation leaves nothing to commit (not an earlier one).
        self.pending = None;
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
        let report = self.solve_constraints();
        let du = self.applied_move();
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
        if let Qp::ActiveSet(a) = &mut self.qp {
            a.commit();
        }
        self.samples += 1;
        Ok(p.outputs)
    }

    /// Evaluates and commits in one go (an in-process loop that never revises inputs).
    pub fn sample(&mut self, inputs: &ControllerInputs) -> Result<ControllerOutputs, ControllerError> {
        self.evaluate(inputs)?;
        self.commit()
    }

    /// Discards an evaluation that was not committed.
    pub fn discard(&mut self) {
        self.pending = None;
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
            Feedback::Kalman => {
                let l = self.kalman.as_ref().expect("Kalman gain is built for Kalman feedback");
                let y = nalgebra::Vector2::new(inp.z_meas, inp.theta_meas);
                let prior = self.x_prior.unwrap_or_else(|| Vec6::from([0.0, 0.0, 0.0, 0.0, y[0], y[1]]));
                let post = prior + l * (y - self.aug.c * prior);
                ([inp.z_meas, 0.0, inp.theta_meas, 0.0], Some(post.into()))
            }
        }
    }

    /// Applies the thrust and thrust-rate limits to `self.du` (holding the unconstrained
    /// optimum) over the first `constrained_moves` moves.
    fn solve_constraints(&mut self) -> QpReport {
        let p = &self.params;
        let cm = p.constrained_moves;
        if cm == 0 {
            return QpReport { sweeps: 0, active: 0, converged: true };
        }
        let block = N_U * cm;
        for i in 0..block {
            let j = i % N_U;
            self.gamma[i] = p.du_max;
            self.gamma[block + i] = -p.du_min;
            self.gamma[2 * block + i] = p.u_max - self.u_prev[j];
            self.gamma[3 * block + i] = self.u_prev[j] - p.u_min;
        }
        match &mut self.qp {
            Qp::Hildreth(h) => h.solve(&mut self.du, &self.gamma),
            Qp::ActiveSet(a) => a.solve(self.du.as_mut_slice(), self.gamma.as_slice()),
        }
    }

    /// The first move of ΔU as applied. Hildreth's iteration stops at a tolerance, so its
    /// answer can sit a hair (~1e-7 N) outside the limits; the thrusters are physically
    /// limited, so the applied move is clipped onto the rate and thrust limits (thrust last).
    fn applied_move(&self) -> [f64; 2] {
        let p = &self.params;
        let mut du = [self.du[0], self.du[1]];
        if p.constrained_moves > 0 {
            for (j, d) in du.iter_mut().enumerate() {
                let u = (self.u_prev[j] + d.clamp(p.du_min, p.du_max)).clamp(p.u_min, p.u_max);
                *d = u - self.u_prev[j];
            }
        }
        du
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
            qp_active: match &self.qp {
                Qp::ActiveSet(a) => a.warm_start().to_vec(),
                Qp::Hildreth(_) => Vec::new(),
            },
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
        match &mut self.qp {
            Qp::ActiveSet(a) => {
                let mut check = a.clone();
                check.set_warm_start(&m.qp_active).map_err(ControllerError::BadState)?;
            }
            Qp::Hildreth(_) if !m.qp_active.is_empty() => {
                return Err(ControllerError::BadState("an active set for the Hildreth solver".into()))
            }
            Qp::Hildreth(_) => {}
        }
        // Every check is done: nothing is changed unless the whole memory fits.
        if let Qp::ActiveSet(a) = &mut self.qp {
            a.set_warm_start(&m.qp_active).map_err(ControllerError::BadState)?;
        }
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

/// M for the limits on the first `cm` moves, rows in four blocks of 2·cm:
/// `ΔU ≤ du_max`, `−ΔU ≤ −du_min`, `u(k−1) + ΣΔU ≤ u_max`, `−u(k−1) − ΣΔU ≤ −u_min`,
/// where the sums run over the moves up to each row's move, per thruster.
fn constraint_matrix(nc: usize, cm: usize) -> DMatrix<f64> {
    let nu = N_U * nc;
    let block = N_U * cm;
    let mut m = DMatrix::zeros(4 * block, nu);
    for i in 0..block {
        let (mv, j) = (i / N_U, i % N_U);
        m[(i, i)] = 1.0;
        m[(block + i, i)] = -1.0;
        for l in 0..=mv {
            m[(2 * block + i, N_U * l + j)] = 1.0;
            m[(3 * block + i, N_U * l + j)] = -1.0;
        }
    }
    m
}

#[cfg(test)]
mod tests;
