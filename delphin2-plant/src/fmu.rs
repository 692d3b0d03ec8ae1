//! The plant as an FMI 2.0 and FMI 3.0 co-simulation model: its variables, declared once, and
//! the glue between the FMI step and [`Plant`]. No FFI here; `export` stamps out both C APIs.

use fmu_export::units::*;
use fmu_export::{real_input, real_output, real_parameter, uint64_parameter, Model, ModelInfo, Variable};
use serde::{Deserialize, Serialize};

use crate::{Plant, PlantError, PlantOutputs, PlantParams};

/// The thrusts the master sets.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct PlantInputs {
    pub T_vf: f64,
    pub T_vr: f64,
}

#[derive(Debug, Clone)]
pub struct PlantFmu(pub Plant);

/// The plant's variables, in the order of the model description. The number each line opens
/// with is its value reference: a new variable takes the next number no variable has had
/// (27 today), wherever its line goes. tests/golden/value_references.csv holds them.
static VARIABLES: &[Variable<PlantFmu>] = &[
    real_parameter!(0, rho, DENSITY, "Water density"),
    real_parameter!(1, V, VOLUME, "Displaced volume"),
    real_parameter!(2, m_z, MASS, "Heave mass including added mass"),
    real_parameter!(3, I_y, INERTIA, "Pitch moment of inertia including added inertia"),
    real_parameter!(4, W, FORCE, "Weight"),
    real_parameter!(5, B, FORCE, "Buoyancy (the vehicle is positively buoyant when B > W)"),
    real_parameter!(6, C_Dw, DIMENSIONLESS, "Heave drag coefficient"),
    real_parameter!(7, C_Dq, DIMENSIONLESS, "Pitch drag coefficient"),
    real_parameter!(8, x_Tvf, LENGTH, "Longitudinal position of the front vertical thruster (forward positive)"),
    real_parameter!(9, x_Tvr, LENGTH, "Longitudinal position of the rear vertical thruster (forward positive)"),
    real_parameter!(10, z_g, LENGTH, "Distance of the centre of gravity below the centre of buoyancy"),
    real_parameter!(11, z_start, DEPTH, "Initial depth (positive down)"),
    real_parameter!(12, w_start, VELOCITY, "Initial heave velocity (positive down)"),
    real_parameter!(13, theta_start, ANGLE, "Initial pitch (positive nose up)"),
    real_parameter!(14, q_start, ANGULAR_VELOCITY, "Initial pitch rate"),
    real_parameter!(15, sigma_z, DEPTH, "Standard deviation of the Gaussian depth sensor noise"),
    real_parameter!(16, sigma_theta, ANGLE, "Standard deviation of the Gaussian pitch sensor noise"),
    uint64_parameter!(
        17,
        seed,
        "Seed of the sensor noise generator (ChaCha8); FMI 2.0 takes 0 to 2147483647, FMI 3.0 every 64-bit value"
    ),
    real_parameter!(
        18,
        max_step,
        TIME,
        "Largest internal RK4 step; a communication step is split into ceil(h/max_step) equal sub-steps"
    ),
    real_input!(19, T_vf, FORCE, "Front vertical tunnel thruster force (positive down)"),
    real_input!(20, T_vr, FORCE, "Rear vertical tunnel thruster force (positive down)"),
    real_output!(21, z, DEPTH, discrete = false, "True depth (positive down)"),
    real_output!(22, w, VELOCITY, discrete = false, "True heave velocity (positive down)"),
    real_output!(23, theta, ANGLE, discrete = false, "True pitch (positive nose up)"),
    real_output!(24, q, ANGULAR_VELOCITY, discrete = false, "True pitch rate"),
    real_output!(
        25,
        z_meas,
        DEPTH,
        discrete = false,
        "Measured depth: true depth plus sensor noise drawn at this communication point"
    ),
    real_output!(
        26,
        theta_meas,
        ANGLE,
        discrete = false,
        "Measured pitch: true pitch plus sensor noise drawn at this communication point"
    ),
];

impl Model for PlantFmu {
    type Params = PlantParams;
    type Inputs = PlantInputs;
    type Outputs = PlantOutputs;
    type Memory = Plant;
    type Error = PlantError;

    const INFO: ModelInfo = delphin2_facts::model_info(
        "Delphin2DepthPitch",
        "Nonlinear depth and pitch dynamics of the Delphin2 hover-capable AUV (Steenson et al.) with a \
            seeded Gaussian depth/pitch sensor; RK4 with sub-steps",
        false,
        DOCUMENTATION,
    );

    fn variables() -> &'static [Variable<Self>] {
        VARIABLES
    }

    fn build(params: &PlantParams, _start_time: f64) -> Result<Self, PlantError> {
        Plant::new(params.clone()).map(PlantFmu)
    }

    fn outputs(&mut self, _inputs: &PlantInputs, _time: f64, _inputs_set: bool) -> Result<PlantOutputs, PlantError> {
        Ok(self.0.outputs())
    }

    fn do_step(&mut self, inputs: &PlantInputs, _time: f64, h: f64) -> Result<(), PlantError> {
        // One transaction, without copying the plant (its RNG's buffer included) each step.
        self.0.step_with(inputs.T_vf, inputs.T_vr, h)
    }

    fn memory(&self) -> Plant {
        self.0.clone()
    }

    fn restore(params: &PlantParams, _start_time: f64, memory: Plant) -> Result<Self, PlantError> {
        if memory.params() != params {
            return Err(PlantError::BadState("made with other parameters".into()));
        }
        Plant::restored(memory).map(PlantFmu)
    }
}

/// The model section of `documentation/index.html` (the variable table is generated).
const DOCUMENTATION: &str = "<h2>Model</h2>
<p>States x = [z, w, θ, q]: depth (positive down), heave velocity, pitch (positive nose up), pitch rate. Inputs: front \
and rear vertical tunnel thrusters T_vf, T_vr (positive down).</p>
<pre>
ż = w
ẇ = ((T_vf + T_vr)·cos θ + (W − B) − c_w·|w|·w) / m_z
θ̇ = q
q̇ = (−x_Tvf·T_vf − x_Tvr·T_vr − z_g·W·sin θ − c_q·|q|·q) / I_y
c_w = ½·ρ·V^(2/3)·C_Dw,   c_q = ½·ρ·V^(2/3)·C_Dq
</pre>
<p>The printed eq. (27) of the paper (L. V. Steenson et al., <i>Effect of measurement noise on the performance of a \
depth and pitch controller using MPC</i>) has sign slips that would make the restoring moment and the damping \
destabilising; the signs above agree with the paper's linear model (32) and the vehicle's public controller code. z_g \
= 0.011 m is taken from that code. Integration: classic RK4, a communication step h split into ceil(h/max_step) equal \
sub-steps.</p>
<p>Sensor: z_meas = z + n_z, θ_meas = θ + n_θ, Gaussian with standard deviations sigma_z and sigma_theta. A pair (z \
first) is drawn from one ChaCha8 generator seeded with <code>seed</code> at initialisation and at every communication \
point, so equal parameters, seed and step sequence give bit-identical outputs. The outputs do not depend on the inputs \
at the same communication point.</p>";

#[cfg(feature = "c-api")]
fmu_export::export_fmi!(PlantFmu);

#[cfg(test)]
mod tests;
