//! The controller's parameters with their defaults and validation, the errors, and the values it
//! is given and returns at a sample.

use delphin2_facts::{vehicle, RUN};
use fmu_export::first_failing;
use serde::{Deserialize, Serialize};

use crate::{Feedback, QpSolver};

/// Every parameter of the controller with the defaults of docs/model.md §2.
///
/// The model parameters (`m_z` … `z_g`) are the controller's own, independent of the plant's,
/// so that model mismatch can be studied.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerParams {
    /// Prediction horizon \[samples\].
    pub Np: usize,
    /// Control horizon \[samples\].
    pub Nc: usize,
    /// Number of leading moves of ΔU the constraints apply to (0: unconstrained).
    pub constrained_moves: usize,
    /// How the augmented state is built.
    pub feedback: Feedback,
    /// Weight on ΔU in the cost.
    pub r_w: f64,
    /// Sample period \[s\].
    pub dt: f64,
    pub du_min: f64,
    pub du_max: f64,
    pub u_min: f64,
    pub u_max: f64,
    /// Thrust on both thrusters before the first sample \[N\].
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
    /// Depth measurement noise the filter assumes \[m\].
    pub sigma_z_model: f64,
    /// Pitch measurement noise the filter assumes \[rad\].
    pub sigma_theta_model: f64,
    /// Variance of thrust-like disturbance increments per sample \[N²\].
    pub kalman_q_force: f64,
    /// Variance floor on every augmented state per sample.
    pub kalman_q_state: f64,
    /// Known command delay \[samples\] to compensate (0: off): the state is predicted forward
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
            dt: RUN.step,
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
            m_z: vehicle::M_Z,
            I_y: vehicle::I_Y,
            W: vehicle::W,
            k_z: 27.1,
            k_q: 2.3,
            x_Tvf: vehicle::X_TVF,
            x_Tvr: vehicle::X_TVR,
            z_g: vehicle::Z_G,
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
    #[error("controller input `{name}` = {value} is outside ±{max:e} (not a measurement of this \
             vehicle)", max = MAX_INPUT)]
    InputOutOfRange { name: &'static str, value: f64 },
    #[error("the sample from these inputs is not finite ({0}); nothing was committed")]
    NonFiniteResult(&'static str),
    #[error("nothing to commit: evaluate the sample first")]
    NothingToCommit,
    #[error("saved controller state does not fit these parameters: {0}")]
    BadState(String),
}

pub(crate) fn invalid(name: &'static str, value: impl ToString, why: impl Into<String>) -> ControllerError {
    ControllerError::InvalidParameter { name, value: value.to_string(), why: why.into() }
}

/// Largest magnitude of a value in restored memory (inputs are at most [`MAX_INPUT`]; thrusts,
/// rates and observer states built from them stay far below this).
pub(crate) const MAX_RESTORED: f64 = 1e12;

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

/// Further bounds on the parameters, each in the message that enforces it.
pub const MAX_DELAY_COMPENSATION: usize = 1000;
pub const MAX_POLY_ORDER: usize = 10;
pub const MAX_POLY_LEN: usize = 1000;

impl ControllerParams {
    /// Checks every parameter; the first invalid one is named in the error.
    pub fn validate(&self) -> Result<(), ControllerError> {
        self.validate_horizons()?;
        self.validate_reals()?;
        self.validate_qp_and_filter()
    }

    /// Np, Nc and the constrained moves.
    fn validate_horizons(&self) -> Result<(), ControllerError> {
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
        Ok(())
    }

    /// The weight, the sample period, the limits and the model's constants.
    fn validate_reals(&self) -> Result<(), ControllerError> {
        let positive = fmu_export::named!(self.{r_w, dt, qp_tol, m_z, I_y});
        if let Some((name, v)) = first_failing(&positive, |v| v.is_finite() && v > 0.0) {
            return Err(invalid(name, v, "must be finite and > 0"));
        }
        let finite = fmu_export::named!(self.{du_min, du_max, u_min, u_max, u_start, x_Tvf, x_Tvr, z_g});
        if let Some((name, v)) = first_failing(&finite, |v| v.is_finite() && v.abs() <= MAX_INPUT) {
            return Err(invalid(name, v, format!("must be finite and within ±{MAX_INPUT:e}")));
        }
        let non_negative = fmu_export::named!(self.{W, k_z, k_q, kalman_q_force});
        if let Some((name, v)) = first_failing(&non_negative, |v| v.is_finite() && v >= 0.0) {
            return Err(invalid(name, v, "must be finite and >= 0"));
        }
        if self.du_min > self.du_max {
            return Err(invalid("du_min", self.du_min, format!("must be <= du_max ({})", self.du_max)));
        }
        if self.u_min > self.u_max {
            return Err(invalid("u_min", self.u_min, format!("must be <= u_max ({})", self.u_max)));
        }
        Ok(())
    }

    /// The delay compensation, the QP's sweeps, the polynomial filter and the observer.
    fn validate_qp_and_filter(&self) -> Result<(), ControllerError> {
        if self.delay_compensation > MAX_DELAY_COMPENSATION {
            return Err(invalid(
                "delay_compensation",
                self.delay_compensation,
                format!("must be <= {MAX_DELAY_COMPENSATION} samples"),
            ));
        }
        if self.qp_max_iter == 0 || self.qp_max_iter > MAX_QP_ITER {
            return Err(invalid(
                "qp_max_iter",
                self.qp_max_iter,
                format!("must be in 1..={MAX_QP_ITER} (the bound keeps one sample under a second)"),
            ));
        }
        if self.poly_order == 0 || self.poly_order > MAX_POLY_ORDER {
            return Err(invalid(
                "poly_order",
                self.poly_order,
                format!("must be in 1..={MAX_POLY_ORDER} (the filter needs a slope)"),
            ));
        }
        let lengths = fmu_export::named!(self.{poly_len_z, poly_len_theta});
        if let Some((name, len)) = first_failing(&lengths, |n| n > self.poly_order && n <= MAX_POLY_LEN) {
            return Err(invalid(
                name,
                len,
                format!("must be in poly_order+1 ..= {MAX_POLY_LEN} (poly_order = {})", self.poly_order),
            ));
        }
        let observer = fmu_export::named!(self.{sigma_z_model, sigma_theta_model, kalman_q_state});
        if self.feedback.uses_observer() {
            if let Some((name, v)) = first_failing(&observer, |v| v.is_finite() && v > 0.0) {
                return Err(invalid(name, v, "must be finite and > 0 for Kalman and poly-Kalman feedback"));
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
        Self { z_meas: 0.0, theta_meas: 0.0, w_meas: 0.0, q_meas: 0.0, z_ref: RUN.z_ref, theta_ref: RUN.theta_ref }
    }
}

impl ControllerInputs {
    pub fn validate(&self) -> Result<(), ControllerError> {
        let all = fmu_export::named!(self.{z_meas, theta_meas, w_meas, q_meas, z_ref, theta_ref});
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
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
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
    /// Thrust applied over the last sample \[N\].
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
