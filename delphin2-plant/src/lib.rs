#![allow(non_snake_case)] // parameter names follow the paper and the FMU variable names (V, W, I_y, ...)

//! Nonlinear depth-and-pitch dynamics of the Delphin2 hover-capable AUV (docs/model.md §1) and its
//! seeded depth/pitch sensor.
//!
//! Axes: z positive down, pitch θ positive nose-up, thrust positive downward. The state is
//! `[z, w, θ, q]`, the inputs are the front and rear vertical tunnel thrusters `T_vf`, `T_vr`.
//!
//! ```text
//! ż = w
//! ẇ = ((T_vf + T_vr)·cos θ + (W − B) − c_w·|w|·w) / m_z
//! θ̇ = q
//! q̇ = (−x_Tvf·T_vf − x_Tvr·T_vr − z_g·W·sin θ − c_q·|q|·q) / I_y
//! ```
//!
//! The paper's printed eq. (27) has sign slips: as printed both the restoring moment and the
//! quadratic damping would destabilise the vehicle. The signs above are the ones consistent
//! with the paper's own linear model (eq. 32) and with the vehicle's public controller code.
//!
//! This crate is pure: no I/O, no clocks, no global state. Everything a run depends on is in
//! [`PlantParams`] and the step sequence, so equal parameters and seed give bit-identical runs.
//! Its transcendental functions come from the pure-Rust `libm`, never from the platform's C
//! library (glibc and mingw-w64 round some sines differently), so the bits are also the same
//! on every platform the FMU is built for.

pub mod fmu;

use fmu_export::first_failing;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rand_distr::{Distribution, Open01};
use serde::{Deserialize, Serialize};

/// Smallest and largest accepted `max_step` \[s\].
pub const MIN_MAX_STEP: f64 = 1e-6;
pub const MAX_MAX_STEP: f64 = 10.0;
/// Largest accepted sensor noise σ [m or rad]: far beyond any sensor, and small enough that
/// the measurement of a finite state is finite.
pub const MAX_SIGMA: f64 = 1000.0;
/// Largest number of RK4 sub-steps in one communication step. It keeps one `step` call
/// bounded in time (10⁶ sub-steps take well under a second); a longer step is refused.
pub const MAX_SUBSTEPS: u64 = 1_000_000;

/// Every parameter of the plant, with the defaults of docs/model.md §1 (Table I of the paper).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantParams {
    /// Water density [kg/m³].
    pub rho: f64,
    /// Displaced volume \[m³\].
    pub V: f64,
    /// Heave mass including added mass \[kg\].
    pub m_z: f64,
    /// Pitch inertia including added inertia [kg·m²].
    pub I_y: f64,
    /// Weight \[N\].
    pub W: f64,
    /// Buoyancy \[N\].
    pub B: f64,
    /// Heave drag coefficient [-].
    pub C_Dw: f64,
    /// Pitch drag coefficient [-].
    pub C_Dq: f64,
    /// Longitudinal position of the front thruster \[m\] (forward positive).
    pub x_Tvf: f64,
    /// Longitudinal position of the rear thruster \[m\].
    pub x_Tvr: f64,
    /// Height of the centre of buoyancy above the centre of gravity \[m\].
    pub z_g: f64,
    /// Initial depth \[m\].
    pub z_start: f64,
    /// Initial heave velocity \[m/s\].
    pub w_start: f64,
    /// Initial pitch \[rad\].
    pub theta_start: f64,
    /// Initial pitch rate \[rad/s\].
    pub q_start: f64,
    /// Standard deviation of the depth sensor noise \[m\].
    pub sigma_z: f64,
    /// Standard deviation of the pitch sensor noise \[rad\].
    pub sigma_theta: f64,
    /// Seed of the sensor noise generator.
    pub seed: u64,
    /// Largest internal RK4 step \[s\].
    pub max_step: f64,
}

#[allow(non_snake_case)]
impl Default for PlantParams {
    fn default() -> Self {
        use delphin2_facts::vehicle;
        Self {
            rho: vehicle::RHO,
            V: vehicle::V,
            m_z: vehicle::M_Z,
            I_y: vehicle::I_Y,
            W: vehicle::W,
            B: vehicle::B,
            C_Dw: vehicle::C_DW,
            C_Dq: vehicle::C_DQ,
            x_Tvf: vehicle::X_TVF,
            x_Tvr: vehicle::X_TVR,
            z_g: vehicle::Z_G,
            z_start: 0.0,
            w_start: 0.0,
            theta_start: 0.0,
            q_start: 0.0,
            sigma_z: 0.0,
            sigma_theta: 0.0,
            seed: 0,
            max_step: 0.01,
        }
    }
}

/// A parameter set that cannot describe a vehicle, named by the offending parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    #[error("plant parameter `{name}` = {value} is invalid: {why}")]
    InvalidParameter { name: &'static str, value: f64, why: String },
    #[error("plant input `{name}` = {value} is not a finite number")]
    NonFiniteInput { name: &'static str, value: f64 },
    #[error("communication step h = {0} must be finite and > 0")]
    InvalidStep(f64),
    #[error("the plant state became non-finite; the step was rejected and the state kept")]
    Diverged,
    #[error(
        "a step of h = {h} s needs {needed} sub-steps of at most max_step = {max_step} s; at most {MAX_SUBSTEPS} \
             are allowed per step (it keeps one call bounded): make the step shorter or max_step larger"
    )]
    StepTooLong { h: f64, max_step: f64, needed: f64 },
    #[error("saved plant state is invalid: {0}")]
    BadState(String),
}

impl PlantParams {
    /// Checks every parameter; the first invalid one is named in the error.
    pub fn validate(&self) -> Result<(), PlantError> {
        let refuse = |name, value, why: &str| Err(PlantError::InvalidParameter { name, value, why: why.into() });
        let positive = fmu_export::named!(self.{rho, V, m_z, I_y});
        if let Some((name, value)) = first_failing(&positive, |v| v.is_finite() && v > 0.0) {
            return refuse(name, value, "must be finite and > 0");
        }
        let non_negative = fmu_export::named!(self.{W, B, C_Dw, C_Dq, sigma_z, sigma_theta});
        if let Some((name, value)) = first_failing(&non_negative, |v| v.is_finite() && v >= 0.0) {
            return refuse(name, value, "must be finite and >= 0");
        }
        if !(self.max_step.is_finite() && (MIN_MAX_STEP..=MAX_MAX_STEP).contains(&self.max_step)) {
            return refuse(
                "max_step",
                self.max_step,
                &format!(
                    "must be in {MIN_MAX_STEP:e} ..= {MAX_MAX_STEP} s (smaller sub-steps add no accuracy and \
                          would make a step take unbounded time)"
                ),
            );
        }
        let sigmas = fmu_export::named!(self.{sigma_z, sigma_theta});
        if let Some((name, value)) = first_failing(&sigmas, |v| v <= MAX_SIGMA) {
            return refuse(name, value, &format!("must be <= {MAX_SIGMA} (so that the measurement stays finite)"));
        }
        let finite = fmu_export::named!(self.{x_Tvf, x_Tvr, z_g, z_start, w_start, theta_start, q_start});
        if let Some((name, value)) = first_failing(&finite, f64::is_finite) {
            return refuse(name, value, "must be finite");
        }
        // The coefficients the equations of motion use must be finite too (a drag coefficient
        // of 1e307 overflows c_w, a mass of 1e-320 overflows 1/m_z).
        let derived = [
            ("C_Dw", self.C_Dw, self.c_w()),
            ("C_Dq", self.C_Dq, self.c_q()),
            ("m_z", self.m_z, 1.0 / self.m_z),
            ("I_y", self.I_y, 1.0 / self.I_y),
            ("z_g", self.z_g, self.z_g * self.W),
            ("W", self.W, self.W - self.B),
        ];
        if let Some((name, value, _)) = derived.into_iter().find(|(_, _, coefficient)| !coefficient.is_finite()) {
            return refuse(name, value, "gives a non-finite coefficient of the equations of motion");
        }
        Ok(())
    }

    /// Quadratic heave damping coefficient c_w = ½·ρ·V^(2/3)·C_Dw [N·s²/m²].
    pub fn c_w(&self) -> f64 {
        0.5 * self.rho * libm::pow(self.V, 2.0 / 3.0) * self.C_Dw
    }

    /// Quadratic pitch damping coefficient c_q = ½·ρ·V^(2/3)·C_Dq [N·m·s²/rad²].
    pub fn c_q(&self) -> f64 {
        0.5 * self.rho * libm::pow(self.V, 2.0 / 3.0) * self.C_Dq
    }

    /// The thrusts that hold the vehicle still at pitch θ: they cancel the net buoyancy
    /// (B − W, along z) and the restoring moment −z_g·W·sin θ.
    pub fn equilibrium_thrust(&self, theta: f64) -> [f64; 2] {
        // (T_f + T_r)·cos θ = B − W;  x_f·T_f + x_r·T_r = −z_g·W·sin θ
        let sum = (self.B - self.W) / libm::cos(theta);
        let moment = -self.z_g * self.W * libm::sin(theta);
        let t_f = (moment - self.x_Tvr * sum) / (self.x_Tvf - self.x_Tvr);
        [t_f, sum - t_f]
    }
}

/// State of the rigid body, `[z, w, θ, q]`.
pub type State = [f64; 4];

/// Precomputed right-hand side of the equations of motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dynamics {
    inv_m_z: f64,
    inv_i_y: f64,
    net_weight: f64,
    c_w: f64,
    c_q: f64,
    x_f: f64,
    x_r: f64,
    restoring: f64,
}

impl Dynamics {
    pub fn new(p: &PlantParams) -> Self {
        Self {
            inv_m_z: 1.0 / p.m_z,
            inv_i_y: 1.0 / p.I_y,
            net_weight: p.W - p.B,
            c_w: p.c_w(),
            c_q: p.c_q(),
            x_f: p.x_Tvf,
            x_r: p.x_Tvr,
            restoring: p.z_g * p.W,
        }
    }

    /// dx/dt at state `x` under thrusts `u = [T_vf, T_vr]`.
    #[inline]
    pub fn derivative(&self, x: &State, u: [f64; 2]) -> State {
        let [_, w, theta, q] = *x;
        let (sin, cos) = libm::sincos(theta);
        let w_dot = ((u[0] + u[1]) * cos + self.net_weight - self.c_w * w.abs() * w) * self.inv_m_z;
        let q_dot = (-self.x_f * u[0] - self.x_r * u[1] - self.restoring * sin - self.c_q * q.abs() * q) * self.inv_i_y;
        [w, w_dot, q, q_dot]
    }

    /// One classic fourth-order Runge–Kutta step of length `h` with the input held.
    #[inline]
    pub fn rk4(&self, x: &State, u: [f64; 2], h: f64) -> State {
        let add = |a: &State, k: &State, s: f64| [a[0] + s * k[0], a[1] + s * k[1], a[2] + s * k[2], a[3] + s * k[3]];
        let k1 = self.derivative(x, u);
        let k2 = self.derivative(&add(x, &k1, 0.5 * h), u);
        let k3 = self.derivative(&add(x, &k2, 0.5 * h), u);
        let k4 = self.derivative(&add(x, &k3, h), u);
        let mut out = *x;
        for i in 0..4 {
            out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out
    }
}

/// Number of equal RK4 sub-steps for a communication step `h`: `ceil(h / max_step)`.
///
/// The quotient is rounded first when it is within 1e-9 of an integer, so that a step of
/// 0.1 s with `max_step` 0.01 s gives 10 sub-steps even though 0.1/0.01 is not exactly 10
/// in binary floating point.
pub fn substeps(h: f64, max_step: f64) -> f64 {
    let ratio = h / max_step;
    let nearest = ratio.round();
    let n = if (ratio - nearest).abs() <= 1e-9 * nearest.max(1.0) { nearest } else { ratio.ceil() };
    n.max(1.0)
}

/// The plant's outputs at the current communication point.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantOutputs {
    pub z: f64,
    pub w: f64,
    pub theta: f64,
    pub q: f64,
    pub z_meas: f64,
    pub theta_meas: f64,
}

/// The complete, serialisable state of a plant instance: restoring it resumes the run bit
/// for bit, noise stream included.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plant {
    params: PlantParams,
    dynamics: Dynamics,
    state: State,
    input: [f64; 2],
    noise: [f64; 2],
    rng: ChaCha8Rng,
    time: f64,
}

impl Plant {
    /// A plant at its initial state with the first sensor noise pair drawn.
    pub fn new(params: PlantParams) -> Result<Self, PlantError> {
        params.validate()?;
        let mut plant = Self {
            dynamics: Dynamics::new(&params),
            state: [params.z_start, params.w_start, params.theta_start, params.q_start],
            input: [0.0, 0.0],
            noise: [0.0, 0.0],
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            time: 0.0,
            params,
        };
        plant.draw_noise();
        Ok(plant)
    }

    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    pub fn state(&self) -> State {
        self.state
    }

    pub fn input(&self) -> [f64; 2] {
        self.input
    }

    /// Simulated time since the start \[s\] (sum of the steps taken).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Sets both thrusts \[N\]; held constant over the next step. Non-finite values are refused.
    pub fn set_input(&mut self, t_vf: f64, t_vr: f64) -> Result<(), PlantError> {
        if !t_vf.is_finite() {
            return Err(PlantError::NonFiniteInput { name: "T_vf", value: t_vf });
        }
        if !t_vr.is_finite() {
            return Err(PlantError::NonFiniteInput { name: "T_vr", value: t_vr });
        }
        self.input = [t_vf, t_vr];
        Ok(())
    }

    /// [`Plant::set_input`] and [`Plant::step`] as one transaction: nothing changes unless
    /// both succeed (the step commits nothing on failure; the input is put back).
    pub fn step_with(&mut self, t_vf: f64, t_vr: f64, h: f64) -> Result<(), PlantError> {
        let previous = self.input;
        self.set_input(t_vf, t_vr)?;
        self.step(h).inspect_err(|_| self.input = previous)
    }

    /// Advances by `h` seconds in `substeps(h, max_step)` RK4 steps, then draws the sensor
    /// noise of the new communication point (z first, then θ).
    pub fn step(&mut self, h: f64) -> Result<(), PlantError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(PlantError::InvalidStep(h));
        }
        let n = substeps(h, self.params.max_step);
        // (n is finite and >= 1 here: h and max_step are finite and positive.)
        if n > MAX_SUBSTEPS as f64 {
            return Err(PlantError::StepTooLong { h, max_step: self.params.max_step, needed: n });
        }
        let dt = h / n;
        let mut x = self.state;
        for _ in 0..n as u64 {
            x = self.dynamics.rk4(&x, self.input, dt);
        }
        // Nothing is committed unless the new state and its measurement are finite.
        let mut rng = self.rng.clone();
        let noise = self.params.noise(&mut rng);
        if x.iter().any(|v| !v.is_finite())
            || !(x[0] + noise[0]).is_finite()
            || !(x[2] + noise[1]).is_finite()
            || !(self.time + h).is_finite()
        {
            return Err(PlantError::Diverged);
        }
        self.state = x;
        self.time += h;
        self.rng = rng;
        self.noise = noise;
        Ok(())
    }

    /// A plant from saved memory, checked like a new one: the parameters are validated, the
    /// derived dynamics rebuilt from them (never trusted from the saved bytes), and every
    /// saved value must be finite.
    pub fn restored(saved: Plant) -> Result<Self, PlantError> {
        saved.params.validate()?;
        let values = saved.state.iter().chain(&saved.input).chain(&saved.noise).chain([&saved.time]);
        if let Some(v) = values.into_iter().find(|v| !v.is_finite()) {
            return Err(PlantError::BadState(format!("non-finite value {v}")));
        }
        for (name, noise, sigma) in
            [("depth", saved.noise[0], saved.params.sigma_z), ("pitch", saved.noise[1], saved.params.sigma_theta)]
        {
            if sigma == 0.0 && noise != 0.0 {
                return Err(PlantError::BadState(format!("{name} noise {noise} with sigma 0")));
            }
        }
        Ok(Self { dynamics: Dynamics::new(&saved.params), ..saved })
    }

    pub fn outputs(&self) -> PlantOutputs {
        let [z, w, theta, q] = self.state;
        PlantOutputs { z, w, theta, q, z_meas: z + self.noise[0], theta_meas: theta + self.noise[1] }
    }

    fn draw_noise(&mut self) {
        self.noise = self.params.noise(&mut self.rng);
    }
}

impl PlantParams {
    /// The sensor noise of one communication point, depth first.
    fn noise(&self, rng: &mut ChaCha8Rng) -> [f64; 2] {
        // Both normals are always drawn, even with σ = 0, so the stream position depends
        // only on the number of communication points, never on the noise level.
        let [n_z, n_theta] = standard_normal_pair(rng);
        [self.sigma_z * n_z, self.sigma_theta * n_theta]
    }
}

/// Two independent standard normals from two uniforms on (0, 1), by the Box–Muller transform.
/// Not `rand_distr::StandardNormal`: its ziggurat calls the platform's `exp` and `ln`, whose
/// last bits differ between C libraries, and it draws a varying number of words. This one
/// goes through `libm` and always takes exactly two words of the stream.
fn standard_normal_pair(rng: &mut ChaCha8Rng) -> [f64; 2] {
    let u1: f64 = Open01.sample(rng);
    let u2: f64 = Open01.sample(rng);
    let radius = libm::sqrt(-2.0 * libm::log(u1));
    let (sin, cos) = libm::sincos(std::f64::consts::TAU * u2);
    [radius * cos, radius * sin]
}

#[cfg(test)]
mod tests;
