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
mod constraints;
mod controller;
pub mod feedback;
pub mod fmu;
pub mod kalman;
pub mod model;
mod params;
pub mod polynomial;
pub mod qp;

pub use controller::Controller;
pub use feedback::Feedback;
pub use fmu_export::Choice;
pub use params::*;
pub use qp::QpSolver;

#[cfg(test)]
mod tests;
