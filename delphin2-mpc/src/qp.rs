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
//!
//! Nearly all of a solve is keeping Hλ current, one column of H per changed λ_i. Three things
//! make that cheap without changing a bit of the answer:
//! - The thrust limits come in pairs of opposite rows (`ΔU ≤ max`, `−ΔU ≤ −min`). Where a row of
//!   M is exactly the negation of an earlier one, so is its row of H (checked, not assumed),
//!   and then its entry of Hλ is exactly the negation of the earlier row's at every step:
//!   IEEE rounding is symmetric, `(−a) + δ·(−h) = −(a + δ·h)`. (Zeros excepted: a sum that
//!   starts at +0 is never −0, so the negation is taken as `0 − a`, which is +0 there and
//!   exactly −a elsewhere.) Only the first row of each pair is kept, which halves the work.
//! - H's columns over those rows are stored contiguously, so the update is a plain slice loop
//!   the compiler vectorises (each element is its own multiply and add, as before, so the
//!   order of the floating-point operations is unchanged).
//! - A zero multiplier whose constraint holds skips its division, whose result would be
//!   clipped to zero.

use std::collections::HashMap;

use nalgebra::{DMatrix, DVector};

#[derive(Debug, Clone)]
pub struct Hildreth {
    /// M, rows are constraints.
    m: DMatrix<f64>,
    /// E⁻¹ Mᵀ, to map the multipliers back onto the primal solution.
    einv_mt: DMatrix<f64>,
    /// H's diagonal.
    h_diag: Vec<f64>,
    /// Per constraint: the kept row whose entry of Hλ is its own (`false`) or its negation
    /// (`true`).
    row_of: Vec<(usize, bool)>,
    /// H's columns over the kept rows, column after column (`h_lambda.len()` values each).
    h_kept: Vec<f64>,
    max_sweeps: usize,
    tol: f64,
    // Scratch, sized once.
    lambda: DVector<f64>,
    k: DVector<f64>,
    /// Hλ over the kept rows.
    h_lambda: Vec<f64>,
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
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
    ActiveSet => "active-set", "The exact dual active-set method of Goldfarb and Idnani, warm-started from the last \
                                sample's active set";
});

impl Hildreth {
    /// `e_inv` is E⁻¹ (E symmetric positive definite), `m` the constraint matrix.
    pub fn new(e_inv: &DMatrix<f64>, m: DMatrix<f64>, max_sweeps: usize, tol: f64) -> Self {
        let einv_mt = e_inv * m.transpose();
        let h = &m * &einv_mt;
        let rows = m.nrows();
        // A row's partner is found by the bit pattern of its negation (one lookup a row, not a
        // search of the rows kept so far), then checked row for row in H as well.
        // −0 and 0 are one key, as they are equal.
        let key = |x: f64| if x == 0.0 { 0 } else { x.to_bits() };
        let bits = |r: usize, sign: f64| m.row(r).iter().map(|x| key(sign * x)).collect::<Vec<u64>>();
        let negates_in_h = |r: usize, p: usize| h.row(r).iter().zip(h.row(p).iter()).all(|(a, b)| *a == -*b);
        let mut kept_by_bits: HashMap<Vec<u64>, usize> = HashMap::with_capacity(rows);
        let mut kept_rows: Vec<usize> = Vec::new();
        let mut row_of = Vec::with_capacity(rows);
        for r in 0..rows {
            match kept_by_bits.get(&bits(r, -1.0)) {
                Some(&slot) if negates_in_h(r, kept_rows[slot]) => row_of.push((slot, true)),
                _ => {
                    kept_by_bits.entry(bits(r, 1.0)).or_insert(kept_rows.len());
                    row_of.push((kept_rows.len(), false));
                    kept_rows.push(r);
                }
            }
        }
        let kept = kept_rows.len();
        let h_kept = (0..rows).flat_map(|i| kept_rows.iter().map(move |&p| (p, i))).map(|(p, i)| h[(p, i)]).collect();
        Self {
            h_diag: (0..rows).map(|i| h[(i, i)]).collect(),
            m,
            einv_mt,
            row_of,
            h_kept,
            max_sweeps,
            tol,
            lambda: DVector::zeros(rows),
            k: DVector::zeros(rows),
            h_lambda: vec![0.0; kept],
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
        let kept = self.h_lambda.len();
        let mut report = QpReport::default();
        for sweep in 1..=self.max_sweeps {
            let mut change = 0.0;
            for (i, (&(row, negated), &hii)) in self.row_of.iter().zip(&self.h_diag).enumerate() {
                let old = self.lambda[i];
                let h_lambda_i = if negated { 0.0 - self.h_lambda[row] } else { self.h_lambda[row] };
                // Minimise over λ_i with the others fixed: λ_i = max(0, −(K_i + Σ_{j≠i} H_ij λ_j) / H_ii).
                let others = h_lambda_i - hii * old;
                let pull = self.k[i] + others;
                // A zero multiplier whose constraint holds stays zero: the division would give
                // −pull/H_ii ≤ 0, clipped to 0 (or −0, equal to 0). Skipping it is exact and
                // spares a division's latency for most constraints in most sweeps.
                if old == 0.0 && pull >= 0.0 && hii > 0.0 {
                    continue;
                }
                let new = (-pull / hii).max(0.0);
                if new != old {
                    let delta = new - old;
                    self.lambda[i] = new;
                    // Keep Hλ current by its column; zero multipliers that stay zero cost nothing.
                    let column = &self.h_kept[i * kept..(i + 1) * kept];
                    for (hl, hji) in self.h_lambda.iter_mut().zip(column) {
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

    /// Hildreth's procedure as written before the paired rows and the contiguous columns: the
    /// whole of H, every row's Hλ kept on its own. Returns the report and the multipliers.
    fn reference_solve(
        e_inv: &DMatrix<f64>,
        m: &DMatrix<f64>,
        x: &mut DVector<f64>,
        gamma: &DVector<f64>,
    ) -> (QpReport, DVector<f64>) {
        let einv_mt = e_inv * m.transpose();
        let h = m * &einv_mt;
        let n = m.nrows();
        let mut k = gamma.clone();
        k.gemv(-1.0, m, x, 1.0);
        let (mut lambda, mut h_lambda) = (DVector::<f64>::zeros(n), DVector::<f64>::zeros(n));
        if k.iter().all(|&v| v >= 0.0) {
            return (QpReport { sweeps: 0, active: 0, converged: true }, lambda);
        }
        let mut report = QpReport::default();
        for sweep in 1..=100 {
            let mut change = 0.0;
            for i in 0..n {
                let (hii, old) = (h[(i, i)], lambda[i]);
                let new = (-(k[i] + (h_lambda[i] - hii * old)) / hii).max(0.0);
                if new != old {
                    let delta = new - old;
                    lambda[i] = new;
                    for (hl, hji) in h_lambda.iter_mut().zip(h.column(i).iter()) {
                        *hl += delta * hji;
                    }
                    change += delta * delta;
                }
            }
            report.sweeps = sweep;
            if change < 1e-8 {
                report.converged = true;
                break;
            }
        }
        x.gemv(-1.0, &einv_mt, &lambda, 1.0);
        report.active = lambda.iter().filter(|&&l| l > 0.0).count();
        (report, lambda)
    }

    fn bits(v: &DVector<f64>) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn paired_rows_give_the_reference_answer_bit_for_bit() {
        // The controller's limits: 4 blocks of rows, the second and fourth the negations of the
        // first and third (and the first move's rate and thrust rows equal). A dense E gives a
        // dense H; E = I a sparse one, whose zeros take the signed-zero and skip paths.
        let m = crate::constraints::constraint_matrix(8, 8);
        let mut solved_constrained = 0;
        for seed in 0..80 {
            let (e, f, _, _) = random_qp(seed, 16, 1);
            let e = if seed % 2 == 0 { e } else { DMatrix::identity(16, 16) };
            let e_inv = e.clone().try_inverse().unwrap();
            let mut s = seed + 1000;
            let gamma = DVector::from_fn(m.nrows(), |_, _| 0.05 + 0.3 * lcg(&mut s).abs());
            let mut qp = Hildreth::new(&e_inv, m.clone(), 100, 1e-8);
            assert_eq!(qp.h_lambda.len(), m.nrows() / 2, "every negated row is paired");
            let (mut x, mut x_ref) = (-&e_inv * &f, -&e_inv * &f);
            let report = qp.solve(&mut x, &gamma);
            let (expected, lambda) = reference_solve(&e_inv, &m, &mut x_ref, &gamma);
            assert_eq!(report, expected, "seed {seed}");
            assert_eq!(bits(&x), bits(&x_ref), "seed {seed}");
            if report.sweeps > 0 {
                assert_eq!(bits(qp.multipliers()), bits(&lambda), "seed {seed}");
                solved_constrained += 1;
            }
        }
        assert!(solved_constrained > 40, "the test data rarely activated constraints: {solved_constrained}");
    }

    #[test]
    fn only_a_row_negating_an_earlier_one_is_paired() {
        // Row 1 negates row 0 in M, so it is paired; row 2 is unrelated and kept; row 3 repeats
        // row 0 and is kept on its own; row 4 negates row 0 (and so row 3) and pairs with the
        // first; a zero with either sign is one key.
        let m = DMatrix::from_row_slice(5, 2, &[1.0, 0.0, -1.0, -0.0, 0.25, 1.0, 1.0, 0.0, -1.0, 0.0]);
        let qp = Hildreth::new(&DMatrix::identity(2, 2), m, 10, 1e-8);
        assert_eq!(qp.row_of, vec![(0, false), (0, true), (1, false), (2, false), (0, true)]);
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
