//! A scenario: every parameter of both sides and of the loop, readable from TOML.
//!
//! ```toml
//! [run]
//! duration = 120.0
//! z_ref = 1.0
//! delay_steps = 0
//! [plant]
//! sigma_z = 1e-3
//! sigma_theta = 1e-3
//! seed = 0
//! [controller]
//! feedback = "polynomial"
//! ```
//!
//! Unknown keys are errors, so a typo never silently falls back to a default.

use delphin2_mpc::{ControllerParams, Feedback};
use delphin2_plant::PlantParams;
use serde::{Deserialize, Serialize};

use crate::network::Network;

/// Parameters of the closed loop itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunParams {
    /// Simulated time \[s\]; a whole number of controller samples.
    pub duration: f64,
    /// Depth set-point \[m\].
    pub z_ref: f64,
    /// Pitch set-point \[rad\].
    pub theta_ref: f64,
    /// The command computed at sample k reaches the plant at sample k + delay_steps (and
    /// the network's delay after that).
    pub delay_steps: usize,
    /// The network between controller and plant ([`Network`]: delay in seconds, jitter,
    /// loss); left out of written scenarios while it is ideal.
    #[serde(skip_serializing_if = "Network::is_ideal")]
    pub network: Network,
}

impl Default for RunParams {
    fn default() -> Self {
        let run = delphin2_facts::RUN;
        Self {
            duration: run.stop - run.start,
            z_ref: run.z_ref,
            theta_ref: run.theta_ref,
            delay_steps: 0,
            network: Network::default(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    pub run: RunParams,
    pub plant: PlantParams,
    pub controller: ControllerParams,
}

/// Invalid scenario or flag, named by the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error(transparent)]
    Plant(#[from] delphin2_plant::PlantError),
    #[error(transparent)]
    Controller(#[from] delphin2_mpc::ControllerError),
    #[error("run parameter `{name}` = {value} is invalid: {why}")]
    Run { name: &'static str, value: String, why: String },
    #[error("cannot read scenario {path}: {why}")]
    Read { path: String, why: String },
}

/// Longest run accepted, in samples (a typo of a few zeros should not fill the disk).
pub(crate) const MAX_SAMPLES: usize = 10_000_000;
/// The longest command delay a scenario may ask for, in samples: the delay line is allocated
/// whole at the start (a typo of many digits must not exhaust memory), and 10⁴ s at the
/// paper's 0.1 s is far beyond any network.
pub const MAX_DELAY_STEPS: usize = 100_000;

impl Scenario {
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::Read { path: path.display().to_string(), why: e.to_string() })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            ScenarioError::Read { why, .. } => ScenarioError::Read { path: path.display().to_string(), why },
            other => other,
        })
    }

    pub(crate) fn from_toml_str(text: &str) -> Result<Self, ScenarioError> {
        toml::from_str(text).map_err(|e| ScenarioError::Read { path: String::new(), why: toml_error(text, &e) })
    }

    /// Sets the sensor noise of both channels; the Kalman filter is told the same σ (a floor
    /// of 1e-5 keeps its measurement covariance positive definite when σ = 0).
    pub fn set_sigma(&mut self, sigma: f64) {
        self.plant.sigma_z = sigma;
        self.plant.sigma_theta = sigma;
        self.controller.sigma_z_model = sigma.max(KALMAN_SIGMA_FLOOR);
        self.controller.sigma_theta_model = sigma.max(KALMAN_SIGMA_FLOOR);
    }

    pub fn set_feedback(&mut self, feedback: Feedback) {
        self.controller.feedback = feedback;
    }

    /// The noise level of the study: σ_n, the same on depth and pitch.
    pub fn sigma_noise(&self) -> f64 {
        self.plant.sigma_z
    }

    /// Number of closed-loop samples, `duration / dt`.
    pub fn samples(&self) -> usize {
        (self.run.duration / self.controller.dt).round() as usize
    }

    /// Checks both sides and the loop; the first invalid value is named.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.plant.validate()?;
        self.controller.validate()?;
        let r = &self.run;
        let run_err =
            |name, value: f64, why: &str| ScenarioError::Run { name, value: value.to_string(), why: why.into() };
        if !(r.duration.is_finite() && r.duration > 0.0) {
            return Err(run_err("duration", r.duration, "must be finite and > 0"));
        }
        let ratio = r.duration / self.controller.dt;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0) {
            return Err(run_err(
                "duration",
                r.duration,
                &format!("must be a whole number of samples of dt = {}", self.controller.dt),
            ));
        }
        if ratio.round() as usize > MAX_SAMPLES {
            return Err(run_err("duration", r.duration, &format!("gives more than {MAX_SAMPLES} samples")));
        }
        for (name, v) in [("z_ref", r.z_ref), ("theta_ref", r.theta_ref)] {
            if !v.is_finite() {
                return Err(run_err(name, v, "must be finite"));
            }
        }
        // The FMU's `seed` is an fmi2Integer: a larger seed would work in process and fail
        // through the FMU, so every path refuses it alike.
        if self.plant.seed > i32::MAX as u64 {
            return Err(ScenarioError::Run {
                name: "seed",
                value: self.plant.seed.to_string(),
                why: format!("must be <= {} (the FMU's seed is a 32-bit Integer)", i32::MAX),
            });
        }
        if let Some((name, v, why)) = r.network.invalid() {
            return Err(run_err(name, v, &why));
        }
        if r.delay_steps > MAX_DELAY_STEPS {
            return Err(ScenarioError::Run {
                name: "delay_steps",
                value: r.delay_steps.to_string(),
                why: format!("must be <= {MAX_DELAY_STEPS}"),
            });
        }
        Ok(())
    }
}

/// A TOML error on one line: "line L, column C: message", not the multi-line rendering.
pub fn toml_error(text: &str, e: &toml::de::Error) -> String {
    let why = match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!("line {line}, column {column}: {}", e.message().trim())
        }
        None => e.message().trim().to_string(),
    };
    why.replace('\n', " ")
}

/// Smallest measurement σ the Kalman filter is built with.
pub const KALMAN_SIGMA_FLOOR: f64 = 1e-5;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_overrides_defaults_and_rejects_unknown_keys() {
        let s =
            Scenario::from_toml_str("[plant]\nsigma_z = 2e-4\n[controller]\nfeedback = \"kalman\"\nNp = 40\n").unwrap();
        assert_eq!(s.plant.sigma_z, 2e-4);
        assert_eq!(s.controller.Np, 40);
        assert_eq!(s.controller.feedback, Feedback::Kalman);
        assert_eq!(s.controller.Nc, 8);
        let e = Scenario::from_toml_str("[plant]\nsigmaz = 1\n").unwrap_err().to_string();
        assert!(e.contains("sigmaz"), "{e}");
        let e = Scenario::from_toml_str("[controller]\nfeedback = \"observer\"\n").unwrap_err().to_string();
        assert!(e.contains("observer"), "{e}");
    }

    #[test]
    fn validation_names_the_value() {
        let mut s = Scenario::default();
        s.run.duration = 12.05;
        assert!(s.validate().unwrap_err().to_string().contains("`duration`"));
        let mut s = Scenario::default();
        s.controller.Nc = 100;
        assert!(s.validate().unwrap_err().to_string().contains("`Nc`"));
        assert_eq!(Scenario::default().samples(), 1200);
    }
}
