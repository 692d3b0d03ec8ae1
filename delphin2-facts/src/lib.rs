//! The facts every crate of the project shares, each written once: the Delphin2 vehicle's
//! constants (the plant's parameters and the controller's prediction model start from the same
//! numbers), the paper's run (duration, sample period, set-points: both FMUs' default
//! experiment and the defaults of every run), and what both FMUs say of themselves.
//!
//! Its own crate because the plant and the controller crates cannot depend on each other:
//! `cargo xtask fmus` builds both shared libraries in one invocation, so a dependency would
//! carry one model's C entry points into the other's library.

#![forbid(unsafe_code)]

/// The Delphin2's constants: Table I of the paper, and z_g, which the paper leaves out, from the
/// vehicle's public controller code (docs/model.md §1). The plant is built from all of them; the
/// controller's linear prediction model starts from the heave mass, the pitch inertia, the
/// weight, the thrusters' positions and z_g.
pub mod vehicle {
    /// Water density [kg/m³].
    pub const RHO: f64 = 1000.0;
    /// Displaced volume \[m³\].
    pub const V: f64 = 0.08;
    /// Heave mass including added mass \[kg\].
    pub const M_Z: f64 = 167.5;
    /// Pitch inertia including added inertia [kg·m²].
    pub const I_Y: f64 = 70.0;
    /// Weight \[N\].
    pub const W: f64 = 540.0;
    /// Buoyancy \[N\].
    pub const B: f64 = 545.0;
    /// Heave drag coefficient [-].
    pub const C_DW: f64 = 3.28;
    /// Pitch drag coefficient [-].
    pub const C_DQ: f64 = 3.0;
    /// Longitudinal position of the front thruster \[m\] (forward positive).
    pub const X_TVF: f64 = 0.55;
    /// Longitudinal position of the rear thruster \[m\].
    pub const X_TVR: f64 = -0.49;
    /// Height of the centre of buoyancy above the centre of gravity \[m\] (not in Table I).
    pub const Z_G: f64 = 0.011;
}

/// The paper's run: from `start` to `stop` (s) at the controller's sample period `step` (s),
/// towards the depth and pitch set-points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Run {
    pub start: f64,
    pub stop: f64,
    pub step: f64,
    /// Depth set-point (m).
    pub z_ref: f64,
    /// Pitch set-point (rad).
    pub theta_ref: f64,
}

/// The paper's depth step: 1 m in 120 s, sampled every 0.1 s, level pitch.
pub const RUN: Run = Run { start: 0.0, stop: 120.0, step: 0.1, z_ref: 1.0, theta_ref: 0.0 };

/// The model description's facts both FMUs share (author, version, variable step size, the
/// paper's run as the default experiment) around each FMU's own identifier (also its model
/// name), description, direct feedthrough and documentation. The version is this crate's,
/// which is every crate's: the workspace's.
#[cfg(feature = "model-info")]
pub const fn model_info(
    model_identifier: &'static str,
    description: &'static str,
    outputs_depend_on_inputs: bool,
    documentation_html: &'static str,
) -> fmu_export::ModelInfo {
    fmu_export::ModelInfo {
        model_name: model_identifier,
        model_identifier,
        description,
        author: "Delphin2 MPC reference implementation",
        version: env!("CARGO_PKG_VERSION"),
        can_handle_variable_communication_step_size: true,
        outputs_depend_on_inputs,
        default_start: RUN.start,
        default_stop: RUN.stop,
        default_step: RUN.step,
        documentation_html,
    }
}
