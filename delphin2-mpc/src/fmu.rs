//! The controller as an FMI 2.0 and FMI 3.0 co-simulation model: its variables, declared once,
//! and the glue to [`Controller`]. No FFI here; the `c-api` feature stamps out both C APIs.
//!
//! The sampling rule that the code below keeps (the outputs hold the last committed command at a
//! grid point until an input is set there, then are the solve that the next doStep commits) is
//! written out once, for users, in docs/fmus.md ("Behaviour a master can rely on").

use fmu_export::units::*;
use fmu_export::{
    choice_parameter, count_output, count_parameter, flag_output, real_input, real_output, real_parameter, Model,
    ModelInfo, Variable,
};
use serde::{Deserialize, Serialize};

use crate::{
    Controller, ControllerError, ControllerInputs, ControllerMemory, ControllerOutputs, ControllerParams, Feedback,
    QpSolver,
};

#[derive(Debug, Clone)]
pub struct ControllerFmu {
    controller: Controller,
    start_time: f64,
    /// The outputs of the last committed sample, held between grid points.
    held: ControllerOutputs,
    /// Whether this run has warned about a QP stopped at its iteration limit (once a run).
    warned: bool,
    warning: Option<String>,
    /// The sample and the inputs of the controller's pending solve, made when the outputs were
    /// read: doStep commits it as it is instead of solving the same QP again, for exactly the
    /// inputs it came from ([`fmu_export::same_inputs`]).
    solved: Option<(u64, ControllerInputs)>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ControllerFmuMemory {
    pub controller: ControllerMemory,
    pub held: ControllerOutputs,
}

/// Relative tolerance on the sample grid (communication points accumulate rounding).
const GRID_TOLERANCE: f64 = 1e-6;

impl ControllerFmu {
    /// The sample index at `time` if it lies on the grid, and the index of the next grid
    /// point strictly after it.
    fn grid(&self, time: f64) -> (Option<u64>, u64) {
        let dt = self.controller.params().dt;
        let x = (time - self.start_time) / dt;
        let k = x.round();
        if (x - k).abs() <= GRID_TOLERANCE && k >= 0.0 {
            (Some(k as u64), k as u64 + 1)
        } else {
            (None, x.ceil().max(0.0) as u64)
        }
    }

    fn initial_outputs(p: &ControllerParams) -> ControllerOutputs {
        ControllerOutputs {
            T_vf: p.u_start,
            T_vr: p.u_start,
            dT_vf: 0.0,
            dT_vr: 0.0,
            qp_iterations: 0,
            active_constraints: 0,
            qp_converged: true,
        }
    }
}

/// The controller's variables, in the order of the model description. The number each line opens
/// with is its value reference: a new variable takes the next number no variable has had
/// (43 today), wherever its line goes. tests/golden/value_references.csv holds them.
static VARIABLES: &[Variable<ControllerFmu>] = &[
    count_parameter!(0, Np: usize, "Prediction horizon [samples]"),
    count_parameter!(1, Nc: usize, "Control horizon [samples], at most Np"),
    count_parameter!(2, constrained_moves: usize, "Number of leading moves of the control horizon the thrust constraints \
        apply to (0: unconstrained, 1: as the vehicle code)"),
    choice_parameter!(3, feedback: Feedback, "How the augmented state is built (the true state, difference derivatives, \
        the paper's polynomial filter of eq. 37, a steady-state Kalman filter, or that filter on the polynomial \
        filter's values)"),
    real_parameter!(4, r_w, DIMENSIONLESS, "Weight on the thrust changes in the MPC cost"),
    real_parameter!(5, dt, TIME, "Controller sample period"),
    real_parameter!(6, du_min, FORCE, "Lower limit of the thrust change per sample and thruster"),
    real_parameter!(7, du_max, FORCE, "Upper limit of the thrust change per sample and thruster"),
    real_parameter!(8, u_min, FORCE, "Lower thrust limit per thruster"),
    real_parameter!(9, u_max, FORCE, "Upper thrust limit per thruster"),
    real_parameter!(10, u_start, FORCE, "Thrust on both thrusters before the first sample"),
    count_parameter!(11, qp_max_iter: usize, "Largest number of Hildreth dual sweeps per sample"),
    real_parameter!(
        12,
        qp_tol,
        DIMENSIONLESS,
        "Hildreth stops when the squared change of the multipliers is below this"
    ),
    count_parameter!(13, poly_len_z: usize, "Depth samples in the polynomial filter"),
    count_parameter!(14, poly_len_theta: usize, "Pitch samples in the polynomial filter"),
    count_parameter!(15, poly_order: usize, "Order of the least-squares polynomial of the filter"),
    real_parameter!(16, m_z, MASS, "Controller model: heave mass including added mass"),
    real_parameter!(17, I_y, INERTIA, "Controller model: pitch moment of inertia"),
    real_parameter!(18, W, FORCE, "Controller model: weight (restoring moment z_g·W)"),
    real_parameter!(19, k_z, LINEAR_DAMPING, "Controller model: linear heave damping"),
    real_parameter!(20, k_q, ANGULAR_DAMPING, "Controller model: linear pitch damping"),
    real_parameter!(21, x_Tvf, LENGTH, "Controller model: position of the front thruster"),
    real_parameter!(22, x_Tvr, LENGTH, "Controller model: position of the rear thruster"),
    real_parameter!(23, z_g, LENGTH, "Controller model: centre of gravity below centre of buoyancy"),
    real_parameter!(24, sigma_z_model, DEPTH, "Kalman filter: assumed depth measurement noise (standard deviation)"),
    real_parameter!(
        25,
        sigma_theta_model,
        ANGLE,
        "Kalman filter: assumed pitch measurement noise (standard deviation)"
    ),
    real_parameter!(
        26,
        kalman_q_force,
        FORCE_VARIANCE,
        "Kalman filter: variance of thrust-like disturbance increments per sample"
    ),
    real_parameter!(
        27,
        kalman_q_state,
        DIMENSIONLESS,
        "Kalman filter: variance floor on every augmented state per sample"
    ),
    real_input!(28, z_meas, DEPTH, "Measured depth (positive down); the true depth for full-state feedback"),
    real_input!(29, theta_meas, ANGLE, "Measured pitch (positive nose up); the true pitch for full-state feedback"),
    real_input!(30, w_meas, VELOCITY, "Heave velocity, used by full-state feedback only"),
    real_input!(31, q_meas, ANGULAR_VELOCITY, "Pitch rate, used by full-state feedback only"),
    real_input!(32, z_ref, DEPTH, "Depth set-point"),
    real_input!(33, theta_ref, ANGLE, "Pitch set-point"),
    real_output!(34, T_vf, FORCE, discrete = true, "Front thruster command (positive down)"),
    real_output!(35, T_vr, FORCE, discrete = true, "Rear thruster command (positive down)"),
    real_output!(36, dT_vf, FORCE, discrete = true, "Change of the front thruster command at this sample"),
    real_output!(37, dT_vr, FORCE, discrete = true, "Change of the rear thruster command at this sample"),
    count_output!(38, qp_iterations, "Hildreth dual sweeps at this sample (0: the unconstrained optimum was feasible)"),
    count_output!(39, active_constraints, "Constraints with a positive multiplier at this sample"),
    count_parameter!(40, delay_compensation: usize, "Known command delay in samples to compensate by predicting the state \
                                                 over the commands in flight (0: off)"),
    choice_parameter!(41, qp_solver: QpSolver, "QP solver for the thrust limits"),
    flag_output!(
        42,
        qp_converged,
        "1 when the QP met its stopping rule at this sample, 0 when it stopped at its iteration limit (the command is \
         then the best iterate, clipped onto the limits)"
    ),
];

/// Why the controller FMU refused a call.
#[derive(Debug, thiserror::Error)]
pub enum ControllerFmuError {
    #[error(transparent)]
    Controller(#[from] ControllerError),
    #[error(
        "a step of {h} s from t = {time} would skip the controller sample at t = {next_time} (dt = {dt} s); make \
         the communication step at most the distance to the next sample"
    )]
    SkipsSample { h: f64, time: f64, next_time: f64, dt: f64 },
    #[error("saved controller state holds a non-finite command {0:?}")]
    NonFiniteCommand(ControllerOutputs),
}

impl Model for ControllerFmu {
    type Params = ControllerParams;
    type Inputs = ControllerInputs;
    type Outputs = ControllerOutputs;
    type Memory = ControllerFmuMemory;
    type Error = ControllerFmuError;

    const INFO: ModelInfo = delphin2_facts::model_info(
        "MpcDepthPitch",
        "Model-predictive depth and pitch controller of the Delphin2 AUV (Steenson et al.): embedded integrator, \
         Hildreth QP for the thrust limits, \
            difference/polynomial/Kalman feedback",
        true,
        DOCUMENTATION,
    );

    fn variables() -> &'static [Variable<Self>] {
        VARIABLES
    }

    fn build(params: &ControllerParams, start_time: f64) -> Result<Self, ControllerFmuError> {
        let controller = Controller::new(params.clone())?;
        Ok(Self {
            controller,
            start_time,
            held: Self::initial_outputs(params),
            warned: false,
            warning: None,
            solved: None,
        })
    }

    fn outputs(
        &mut self,
        inputs: &ControllerInputs,
        time: f64,
        inputs_set: bool,
    ) -> Result<ControllerOutputs, ControllerFmuError> {
        match self.grid(time).0 {
            Some(k) if inputs_set && k == self.controller.samples() => {
                self.solved = None;
                let outputs = self.controller.evaluate(inputs)?;
                self.solved = Some((k, *inputs));
                Ok(outputs)
            }
            _ => Ok(self.held),
        }
    }

    fn do_step(&mut self, inputs: &ControllerInputs, time: f64, h: f64) -> Result<(), ControllerFmuError> {
        let dt = self.controller.params().dt;
        let (here, next) = self.grid(time);
        let next_time = self.start_time + next as f64 * dt;
        if time + h > next_time + GRID_TOLERANCE * dt {
            return Err(ControllerFmuError::SkipsSample { h, time, next_time, dt });
        }
        if let Some(k) = here {
            if k == self.controller.samples() {
                // The solve behind the outputs a master read, if the inputs are still those.
                let solved = matches!(self.solved.take(), Some((s, i)) if s == k && fmu_export::same_inputs::<Self>(&i, inputs))
                    && self.controller.has_pending();
                if !solved {
                    self.controller.evaluate(inputs)?;
                }
                self.held = self.controller.commit()?;
                if !self.held.qp_converged && !self.warned {
                    self.warned = true;
                    let p = self.controller.params();
                    let why = match p.qp_solver {
                        QpSolver::Hildreth => {
                            format!("stopped at its iteration limit (qp_max_iter = {})", p.qp_max_iter)
                        }
                        QpSolver::ActiveSet => "found the limits inconsistent or stopped at its step limit".to_string(),
                    };
                    self.warning = Some(format!(
                        "the QP {why} at t = {time}; the command is its best iterate clipped onto the limits \
                         (qp_converged = 0 marks each such sample; this is said once a run)"
                    ));
                }
            }
        }
        Ok(())
    }

    fn warning(&mut self) -> Option<String> {
        self.warning.take()
    }

    fn memory(&self) -> ControllerFmuMemory {
        ControllerFmuMemory { controller: self.controller.memory(), held: self.held }
    }

    fn restore(
        params: &ControllerParams,
        start_time: f64,
        memory: ControllerFmuMemory,
    ) -> Result<Self, ControllerFmuError> {
        let mut fmu = Self::build(params, start_time)?;
        fmu.controller.restore(&memory.controller)?;
        let h = memory.held;
        if [h.T_vf, h.T_vr, h.dT_vf, h.dT_vr].iter().any(|v| !v.is_finite()) {
            return Err(ControllerFmuError::NonFiniteCommand(h));
        }
        fmu.held = memory.held;
        Ok(fmu)
    }
}

/// The model section of `documentation/index.html` (the variable table is generated).
const DOCUMENTATION: &str = "<h2>Model</h2>
<p>MPC with an embedded integrator (paper §II): the linear model A_m, B_m with linear damping k_z, k_q is discretised \
with a zero-order hold at dt, augmented with the outputs (eqs. 7–8), and the cost (R_s − Y)ᵀ(R_s − Y) + r_w·ΔUᵀΔU over \
Np samples and Nc moves is minimised. Thrust limits u_min ≤ u ≤ u_max and rate limits du_min ≤ Δu ≤ du_max on the \
first constrained_moves moves are enforced with Hildreth's procedure.</p>
<p>Feedback (parameter <code>feedback</code>): 0 full state (z_meas, w_meas, theta_meas, q_meas are the true states); \
1 difference derivatives of z_meas and theta_meas; 2 the paper's least-squares polynomial filter (order poly_order \
over poly_len_z / poly_len_theta samples, eq. 37); 3 a steady-state Kalman filter on the augmented model; 4 \
poly-Kalman: that Kalman filter fed the polynomial filter's values of depth and pitch, with a measurement variance \
reduced by the filter's Σp₀ᵢ².</p>
<p>Sampling: the controller samples at communication points on its grid t0 + k·dt. At a grid point its outputs are the \
command of the sample it will commit. Until an input is set at that point (in step mode) they hold the last committed \
command, the zero-order hold of a digital controller: u_start before the first sample, and inputs set during \
initialisation mode do not count. Once an input is set there, the outputs are the solve from the inputs then current \
(direct feedthrough; setting inputs again recomputes them), and the next fmi2DoStep commits exactly that solve. If no \
input was set, fmi2DoStep commits the solve from the inputs it has. Between grid points the outputs hold. A doStep \
that would skip a grid point is refused with fmi2Error.</p>
<p>What a master gets: a Gauss–Seidel master (read the plant, set the controller's inputs, read its outputs, step \
both) flies each command in the sample it was computed for. A Jacobi master (step every FMU, then read all outputs and \
set all inputs; libcosim's fixed-step algorithm) reads the controller before its inputs of the new sample are set, so \
it flies the held command of the previous sample: the loop has exactly one sample of command delay, and never flies a \
command computed from stale inputs.</p>";

#[cfg(feature = "c-api")]
fmu_export::export_fmi!(ControllerFmu);

#[cfg(test)]
mod tests;
