//! Hildreth's quadratic programming procedure (Wang 2009, §2.4):
//!
//! ```text
//! minimise ½ xᵀ E x + xᵀ f   subject to   M x ≤ γ
//! ```
//!
//! The unconstrained optimum `x* = −E⁻¹ f` is tried first. If it violates a constraint, the
//! dual `min ½ λᵀ H λ + λᵀ K, λ ≥ 0` with `H = M E⁻¹ Mᵀ`, `K = γ − M x*` is solved by
//! coordinate descent (one sweep updates every λ_i in turn), and `x = x* − E⁻¹ Mᵀ λ`.
//!
//! Everything that depends only on E and M is built once by [`Hildreth::new`]; a solve
//! allocates nothing.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

#[derive(Debug, Clone)]
pub struct Hildreth {
    /// M, rows are constraints.
    m: DMatrix<f64>,
    /// H = M E⁻¹ Mᵀ.
    h: DMatrix<f64>,
    /// E⁻¹ Mᵀ, to map the multipliers back onto the primal solution.
    einv_mt: DMatrix<f64>,
    max_sweeps: usize,
    tol: f64,
    // Scratch, sized once.
    lambda: DVector<f64>,
    k: DVector<f64>,
    h_lambda: DVector<f64>,
}

/// What a solve did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct QpReport {
    /// Hildreth: dual sweeps taken; active set: constraints added and dropped (0 when the
    /// unconstrained optimum was feasible).
    pub sweeps: usize,
    /// Constraints with a positive multiplier.
    pub active: usize,
    /// False when the sweep limit was reached before the tolerance.
    pub converged: bool,
}

/// Which QP solver enforces the limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum QpSolver {
    /// Hildreth's dual coordinate descent, the paper's method (stops at a tolerance).
    #[default]
    Hildreth = 0,
    /// The exact dual active-set method of Goldfarb and Idnani ([`crate::active_set`]).
    ActiveSet = 1,
}

// By name (`"active-set"`) or index (`1`), as `feedback` is.
fmu_export::choices!(QpSolver, what: "QP solver", type_name: "QpSolver", {
    Hildreth => "hildreth", "Hildreth's dual coordinate descent, the paper's; stops at qp_tol or qp_max_iter";
    ActiveSet => "active-set", "The exact dual active-set method of Goldfarb and Idnani, warm-started from the last sample's active set";
});

impl Hildreth {
    /// `e_inv` is E⁻¹ (E symmetric positive definite), `m` the constraint matrix.
    pub fn new(e_inv: &DMatrix<f64>, m: DMatrix<f64>, max_sweeps: usize, tol: f64) -> Self {
        let einv_mt = e_inv * m.transpose();
        let h = &m * &einv_mt;
        let rows = m.nrows();
        Self {
            m,
            h,
            einv_mt,
            max_sweeps,
            tol,
            lambda: DVector::zeros(rows),
            k: DVector::zeros(rows),
            h_lambda: DVector::zeros(rows),
        }
    }

    pub fn constraints(&self) -> usize {
        self.m.nrows()
    }

    /// Replaces `x` (holding the unconstrained optimum x*) by the constrained solution.
    pub fn solve(&mut self, x: &mut DVector<f64>, gamma: &DVector<f64>) -> QpReport {
        // K = γ − M x*; a negative entry is a violated constraint.
        self.k.copy_from(gamma);
        self.k.gemv(-1.0, &self.m, x, 1.0);
        if self.k.iter().all(|&v| v >= 0.0) {
            return QpReport { sweeps: 0, active: 0, converged: true };
        }
        self.lambda.fill(0.0);
        self.h_lambda.fill(0.0);
        let n = self.lambda.len();
        let mut report = QpReport::default();
        for sweep in 1..=self.max_sweeps {
            let mut change = 0.0;
            for i in 0..n {
                let hii = self.h[(i, i)];
                let old = self.lambda[i];
                // Minimise over λ_i with the others fixed: λ_i = max(0, −(K_i + Σ_{j≠i} H_ij λ_j) / H_ii).
                let others = self.h_lambda[i] - hii * old;
                let new = (-(self.k[i] + others) / hii).max(0.0);
                if new != old {
                    let delta = new - old;
                    self.lambda[i] = new;
                    // Keep Hλ current by its column; zero multipliers that stay zero cost nothing.
                    for (hl, hji) in self.h_lambda.iter_mut().zip(self.h.column(i).iter()) {
                        *hl += delta * hji;
                    }
                    change += delta * delta;
                }
            }
            report.sweeps = sweep;
            if change < self.tol {
                report.converged = true;
                break;
            }
        }
        x.gemv(-1.0, &self.einv_mt, &self.lambda, 1.0);
        report.active = self.lambda.iter().filter(|&&l| l > 0.0).count();
        report
    }

    pub fn multipliers(&self) -> &DVector<f64> {
        &self.lambda
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic pseudo-random generator for test data (no extra dependency).
    fn lcg(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    fn random_qp(seed: u64, n: usize, rows: usize) -> (DMatrix<f64>, DVector<f64>, DMatrix<f64>, DVector<f64>) {
        let mut s = seed;
        let a = DMatrix::from_fn(n, n, |_, _| lcg(&mut s));
        let e = &a * a.transpose() + DMatrix::identity(n, n) * 0.5;
        let f = DVector::from_fn(n, |_, _| 3.0 * lcg(&mut s));
        let m = DMatrix::from_fn(rows, n, |_, _| lcg(&mut s));
        let gamma = DVector::from_fn(rows, |_, _| 0.2 + 0.5 * lcg(&mut s).abs());
        (e, f, m, gamma)
    }

    #[test]
    fn constrained_solution_satisfies_kkt() {
        let mut checked_active = 0;
        for seed in 0..20 {
            let (e, f, m, gamma) = random_qp(seed, 6, 8);
            let e_inv = e.clone().try_inverse().unwrap();
            let mut qp = Hildreth::new(&e_inv, m.clone(), 100_000, 1e-22);
            let mut x = -&e_inv * &f;
            let report = qp.solve(&mut x, &gamma);
            assert!(report.converged, "seed {seed}: {report:?}");
            let lambda = qp.multipliers().clone();
            let slack = &gamma - &m * &x;
            // Primal feasibility, dual feasibility, complementarity, stationarity.
            assert!(slack.iter().all(|&s| s > -1e-7), "seed {seed}: slack {slack}");
            if report.sweeps > 0 {
                assert!(lambda.iter().all(|&l| l >= 0.0));
                for i in 0..lambda.len() {
                    assert!((lambda[i] * slack[i]).abs() < 1e-7, "seed {seed}: complementarity {i}");
                }
                let grad = &e * &x + &f + m.transpose() * &lambda;
                assert!(grad.norm() < 1e-6, "seed {seed}: stationarity {}", grad.norm());
                checked_active += report.active;
            }
        }
        assert!(checked_active > 10, "the test data never activated constraints");
    }

    #[test]
    fn returns_the_unconstrained_optimum_when_nothing_binds() {
        let (e, f, m, _) = random_qp(99, 5, 6);
        let e_inv = e.clone().try_inverse().unwrap();
        let x_star = -&e_inv * &f;
        let gamma = &m * &x_star + DVector::from_element(6, 1.0);
        let mut qp = Hildreth::new(&e_inv, m, 100, 1e-8);
        let mut x = x_star.clone();
        let report = qp.solve(&mut x, &gamma);
        assert_eq!(report, QpReport { sweeps: 0, active: 0, converged: true });
        assert_eq!(x, x_star);
    }

    #[test]
    fn simple_box_is_clipped_exactly() {
        // min ½(x−3)², x ≤ 1  →  x = 1, λ = 2.
        let e_inv = DMatrix::from_element(1, 1, 1.0);
        let mut qp = Hildreth::new(&e_inv, DMatrix::from_element(1, 1, 1.0), 100, 1e-12);
        let mut x = DVector::from_element(1, 3.0);
        let r = qp.solve(&mut x, &DVector::from_element(1, 1.0));
        assert!((x[0] - 1.0).abs() < 1e-12 && (qp.multipliers()[0] - 2.0).abs() < 1e-12);
        assert_eq!(r.active, 1);
    }
}
