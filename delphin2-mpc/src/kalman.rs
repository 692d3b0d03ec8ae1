//! The steady-state Kalman filter on the augmented model (the paper's future work): its gain
//! from the discrete Riccati equation.

use nalgebra::SMatrix;

use crate::model::{Augmented, Mat6, Mat6x2};

/// Why [`kalman_gain`] found no gain.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum KalmanError {
    #[error("singular innovation covariance")]
    Singular,
    #[error("the Riccati iteration did not converge; check the Kalman tuning")]
    NotConverged,
}

/// Steady-state Kalman gain for the augmented model: the predictor `x̂⁻(k+1) = A x̂ + B Δu`,
/// corrector `x̂ = x̂⁻ + L (y − C x̂⁻)`, with measurement covariance R and process covariance
/// Q = q_force·B Bᵀ + q_state·I (thrust-like disturbance increments plus a small floor that
/// keeps every mode excited).
pub fn kalman_gain(aug: &Augmented, r: [f64; 2], q_force: f64, q_state: f64) -> Result<Mat6x2, KalmanError> {
    let a: Mat6 = aug.a;
    let b: Mat6x2 = aug.b;
    let c = aug.c;
    let q = b * b.transpose() * q_force + Mat6::identity() * q_state;
    let r_mat = SMatrix::<f64, 2, 2>::from_diagonal(&nalgebra::Vector2::new(r[0], r[1]));
    // Iterate the a-priori Riccati recursion to its fixed point.
    let mut p = q;
    for _ in 0..200_000 {
        let s = c * p * c.transpose() + r_mat;
        let s_inv = s.try_inverse().ok_or(KalmanError::Singular)?;
        let k = p * c.transpose() * s_inv;
        let next = a * (p - k * c * p) * a.transpose() + q;
        let next = (next + next.transpose()) * 0.5;
        let diff = (next - p).abs().max();
        let scale = next.abs().max().max(f64::MIN_POSITIVE);
        p = next;
        if diff <= 1e-13 * scale {
            let s_inv = (c * p * c.transpose() + r_mat).try_inverse().ok_or(KalmanError::Singular)?;
            return Ok(p * c.transpose() * s_inv);
        }
    }
    Err(KalmanError::NotConverged)
}
