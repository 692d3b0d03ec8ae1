//! The thrust and thrust-rate limits as the QP constraint `M·ΔU ≤ γ(u(k−1))` on the first
//! `constrained_moves` moves, and the solver that enforces them (Hildreth's, the paper's, or the
//! exact dual active set). `M` is built once; only γ changes with the previous thrust.

use nalgebra::{DMatrix, DVector};

use crate::active_set::ActiveSet;
use crate::model::N_U;
use crate::qp::{Hildreth, QpReport};
use crate::{invalid, ControllerError, ControllerParams, QpSolver};

/// The QP solver a controller was built with.
#[derive(Debug, Clone)]
enum Qp {
    Hildreth(Box<Hildreth>),
    ActiveSet(Box<ActiveSet>),
}

/// The limits of one controller: the solver with `M` inside it, and γ's storage.
#[derive(Debug, Clone)]
pub(crate) struct ThrustLimits {
    qp: Qp,
    pub(crate) gamma: DVector<f64>,
}

impl ThrustLimits {
    /// `e` is the cost Hessian ΦᵀΦ + r_w·I and `e_inv` its inverse.
    pub(crate) fn new(
        params: &ControllerParams,
        e: &DMatrix<f64>,
        e_inv: &DMatrix<f64>,
    ) -> Result<Self, ControllerError> {
        let nu = e.nrows();
        let m = constraint_matrix(params.Nc, params.constrained_moves);
        let qp = match params.qp_solver {
            QpSolver::Hildreth => Qp::Hildreth(Box::new(Hildreth::new(e_inv, m, params.qp_max_iter, params.qp_tol))),
            // At most one add or drop per constraint and variable per pass, with margin.
            QpSolver::ActiveSet => {
                Qp::ActiveSet(Box::new(ActiveSet::new(e, &m, 4 * (m.nrows() + nu)).ok_or_else(|| {
                    invalid("r_w", params.r_w, "the cost Hessian ΦᵀΦ + r_w·I is not positive definite")
                })?))
            }
        };
        let rows = match &qp {
            Qp::Hildreth(h) => h.constraints(),
            Qp::ActiveSet(a) => a.constraints(),
        };
        Ok(Self { qp, gamma: DVector::zeros(rows) })
    }

    /// Applies the limits to `du` (holding the unconstrained optimum) for the previous thrust
    /// `u_prev`. Allocation-free.
    pub(crate) fn solve(&mut self, p: &ControllerParams, u_prev: [f64; 2], du: &mut DVector<f64>) -> QpReport {
        let cm = p.constrained_moves;
        if cm == 0 {
            return QpReport { sweeps: 0, active: 0, converged: true };
        }
        let block = N_U * cm;
        for i in 0..block {
            let j = i % N_U;
            self.gamma[i] = p.du_max;
            self.gamma[block + i] = -p.du_min;
            self.gamma[2 * block + i] = p.u_max - u_prev[j];
            self.gamma[3 * block + i] = u_prev[j] - p.u_min;
        }
        match &mut self.qp {
            Qp::Hildreth(h) => h.solve(du, &self.gamma),
            Qp::ActiveSet(a) => a.solve(du.as_mut_slice(), self.gamma.as_slice()),
        }
    }

    /// Makes the last solve's active set the warm start of the next sample.
    pub(crate) fn commit(&mut self) {
        if let Qp::ActiveSet(a) = &mut self.qp {
            a.commit();
        }
    }

    /// The warm-start active set (empty for Hildreth, which keeps none).
    pub(crate) fn warm_start(&self) -> Vec<usize> {
        match &self.qp {
            Qp::ActiveSet(a) => a.warm_start().to_vec(),
            Qp::Hildreth(_) => Vec::new(),
        }
    }

    /// Whether [`set_warm_start`](Self::set_warm_start) would accept `active`, changing nothing.
    pub(crate) fn check_warm_start(&self, active: &[usize]) -> Result<(), ControllerError> {
        match &self.qp {
            Qp::ActiveSet(a) => a.clone().set_warm_start(active),
            Qp::Hildreth(_) if !active.is_empty() => {
                Err(ControllerError::BadState("an active set for the Hildreth solver".into()))
            }
            Qp::Hildreth(_) => Ok(()),
        }
    }

    pub(crate) fn set_warm_start(&mut self, active: &[usize]) -> Result<(), ControllerError> {
        match &mut self.qp {
            Qp::ActiveSet(a) => a.set_warm_start(active),
            Qp::Hildreth(_) => Ok(()),
        }
    }
}

/// The first move of ΔU as applied. Hildreth's iteration stops at a tolerance, so its
/// answer can sit a hair (~1e-7 N) outside the limits; the thrusters are physically
/// limited, so the applied move is clipped onto the rate and thrust limits (thrust last).
pub(crate) fn applied_move(p: &ControllerParams, u_prev: [f64; 2], du: &DVector<f64>) -> [f64; 2] {
    let mut du = [du[0], du[1]];
    if p.constrained_moves > 0 {
        for (j, d) in du.iter_mut().enumerate() {
            let u = (u_prev[j] + d.clamp(p.du_min, p.du_max)).clamp(p.u_min, p.u_max);
            *d = u - u_prev[j];
        }
    }
    du
}

/// M for the limits on the first `cm` moves, rows in four blocks of 2·cm:
/// `ΔU ≤ du_max`, `−ΔU ≤ −du_min`, `u(k−1) + ΣΔU ≤ u_max`, `−u(k−1) − ΣΔU ≤ −u_min`,
/// where the sums run over the moves up to each row's move, per thruster.
pub(crate) fn constraint_matrix(nc: usize, cm: usize) -> DMatrix<f64> {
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
