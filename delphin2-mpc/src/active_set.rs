//! An exact dual active-set QP solver (Goldfarb & Idnani, *A numerically stable dual method for
//! solving strictly convex quadratic programs*, Math. Programming 27, 1983):
//!
//! ```text
//! minimise ½ xᵀ E x + xᵀ f   subject to   M x ≤ γ
//! ```
//!
//! It starts from an optimum of a subproblem (the unconstrained optimum `x* = −E⁻¹ f`, or the
//! optimum on the previous sample's active set when its multipliers are non-negative) and adds
//! the most violated constraint at a time, dropping constraints whose multipliers would turn
//! negative, until nothing is violated. Every iterate is optimal for the constraints it has, so
//! the method ends after finitely many steps with the exact optimum — there is no tolerance on
//! the multipliers, only the feasibility test of floating point (a constraint counts as
//! violated when it is off by more than 1e-12 relative).
//!
//! It works with `J = L⁻ᵀ Q` (E = L Lᵀ) and an upper-triangular `R` with `Jᵀ N_A = [R; 0]`,
//! where N_A holds the active constraints' normals; constraints are added and dropped with
//! Givens rotations, so a step costs O(n²). A constraint whose normal depends linearly on the
//! active ones (the first move's rate and thrust rows are parallel) is handled by the method's
//! partial step. Everything is sized once; a solve allocates nothing.

// Index loops mirror the triangular algebra (R, J by columns) more plainly than iterators.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

use crate::qp::QpReport;
use crate::ControllerError;

/// Relative amount by which a constraint must be violated to be added.
const FEASIBILITY: f64 = 1e-12;
/// Below this fraction of its length, a normal's part outside the active span is zero
/// (the constraint depends linearly on the active ones).
const DEPENDENT: f64 = 1e-13;

#[derive(Debug, Clone)]
pub struct ActiveSet {
    n: usize,
    rows: usize,
    /// M by rows, sparse: row i's non-zeros are `cols/vals[start[i]..start[i+1]]` (the MPC
    /// rows are unit vectors and cumulative sums, mostly zeros).
    start: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    /// L⁻ᵀ, column-major: the J of an empty active set.
    j0: Vec<f64>,
    /// J, column-major.
    j: Vec<f64>,
    /// R, column-major, upper triangular in its first `q` columns.
    r: Vec<f64>,
    /// Active constraints in factorisation order, and their multipliers.
    active: Vec<usize>,
    u: Vec<f64>,
    /// The active set of the last committed sample (the warm start) and of the last solve.
    warm: Vec<usize>,
    last: Vec<usize>,
    max_iterations: usize,
    // Scratch.
    d: Vec<f64>,
    z: Vec<f64>,
    step: Vec<f64>,
    slack: Vec<f64>,
    lambda: Vec<f64>,
}

impl ActiveSet {
    /// `e` is E (symmetric positive definite), `m` the constraint matrix.
    pub fn new(e: &DMatrix<f64>, m: &DMatrix<f64>, max_iterations: usize) -> Option<Self> {
        let n = e.nrows();
        let rows = m.nrows();
        let l = e.clone().cholesky()?.l();
        // J0 = L⁻ᵀ (upper triangular).
        let l_inv = l.try_inverse()?;
        let j0t = l_inv.transpose();
        let mut j0 = vec![0.0; n * n];
        for c in 0..n {
            for r in 0..n {
                j0[c * n + r] = j0t[(r, c)];
            }
        }
        let (mut start, mut cols, mut vals) = (vec![0], Vec::new(), Vec::new());
        for i in 0..rows {
            for k in 0..n {
                if m[(i, k)] != 0.0 {
                    cols.push(k);
                    vals.push(m[(i, k)]);
                }
            }
            start.push(cols.len());
        }
        Some(Self {
            n,
            rows,
            start,
            cols,
            vals,
            j: j0.clone(),
            j0,
            r: vec![0.0; n * n],
            active: Vec::with_capacity(n),
            u: Vec::with_capacity(n + 1),
            warm: Vec::with_capacity(n),
            last: Vec::with_capacity(n),
            max_iterations,
            d: vec![0.0; n],
            z: vec![0.0; n],
            step: vec![0.0; n],
            slack: vec![0.0; rows],
            lambda: vec![0.0; rows],
        })
    }

    pub fn constraints(&self) -> usize {
        self.rows
    }

    /// The active set of the last committed sample, in factorisation order.
    pub fn warm_start(&self) -> &[usize] {
        &self.warm
    }

    /// Makes the last solve's active set the warm start of the next.
    pub fn commit(&mut self) {
        self.warm.clear();
        self.warm.extend_from_slice(&self.last);
    }

    /// Sets the warm start (a restored controller). Indices out of range are refused.
    pub fn set_warm_start(&mut self, set: &[usize]) -> Result<(), ControllerError> {
        if set.len() > self.n || set.iter().any(|&i| i >= self.rows) {
            return Err(ControllerError::BadState(format!(
                "active set {set:?} does not fit {} constraints of {} variables",
                self.rows, self.n
            )));
        }
        self.warm.clear();
        self.warm.extend_from_slice(set);
        Ok(())
    }

    /// Multipliers of the last solve, one per constraint.
    pub fn multipliers(&self) -> &[f64] {
        &self.lambda
    }

    /// m_iᵀ v.
    fn dot(&self, i: usize, v: &[f64]) -> f64 {
        let range = self.start[i]..self.start[i + 1];
        self.cols[range.clone()].iter().zip(&self.vals[range]).map(|(&k, a)| a * v[k]).sum()
    }

    /// d = Jᵀ n_p with n_p = −m_p (the constraint written as n_pᵀ x ≥ −γ_p).
    fn transformed_normal(&mut self, p: usize) {
        let n = self.n;
        let range = self.start[p]..self.start[p + 1];
        for c in 0..n {
            let col = &self.j[c * n..(c + 1) * n];
            self.d[c] =
                -self.cols[range.clone()].iter().zip(&self.vals[range.clone()]).map(|(&k, a)| a * col[k]).sum::<f64>();
        }
    }

    /// ‖d₂‖² / ‖d‖²: how much of the normal lies outside the span of the active normals.
    fn independent(&self) -> bool {
        let q = self.active.len();
        let all: f64 = self.d.iter().map(|v| v * v).sum();
        let outside: f64 = self.d[q..].iter().map(|v| v * v).sum();
        outside > DEPENDENT * all
    }

    /// Appends constraint p (its d just computed) to the factorisation.
    fn add(&mut self, p: usize) {
        let n = self.n;
        let q = self.active.len();
        // Rotate d[q+1..] into d[q], applying the same rotations to J's columns.
        for k in (q + 1..n).rev() {
            let (a, b) = (self.d[k - 1], self.d[k]);
            if b == 0.0 {
                continue;
            }
            let h = libm::hypot(a, b);
            let (c, s) = (a / h, b / h);
            self.d[k - 1] = h;
            self.d[k] = 0.0;
            for row in 0..n {
                let (x, y) = (self.j[(k - 1) * n + row], self.j[k * n + row]);
                self.j[(k - 1) * n + row] = c * x + s * y;
                self.j[k * n + row] = -s * x + c * y;
            }
        }
        for row in 0..=q {
            self.r[q * n + row] = self.d[row];
        }
        self.active.push(p);
    }

    /// Removes the active constraint at position l and restores R to triangular form.
    fn drop_at(&mut self, l: usize) {
        let n = self.n;
        let q = self.active.len();
        for c in l..q - 1 {
            for row in 0..n {
                self.r[c * n + row] = self.r[(c + 1) * n + row];
            }
        }
        self.active.remove(l);
        self.u.remove(l);
        let q = q - 1;
        for c in l..q {
            // R is upper Hessenberg from column l on: zero R[c+1, c] by a rotation of rows
            // c, c+1, applied to the following columns and to J's columns c, c+1.
            let (a, b) = (self.r[c * n + c], self.r[c * n + c + 1]);
            if b == 0.0 {
                continue;
            }
            let h = libm::hypot(a, b);
            let (cs, sn) = (a / h, b / h);
            for col in c..q {
                let (x, y) = (self.r[col * n + c], self.r[col * n + c + 1]);
                self.r[col * n + c] = cs * x + sn * y;
                self.r[col * n + c + 1] = -sn * x + cs * y;
            }
            for row in 0..n {
                let (x, y) = (self.j[c * n + row], self.j[(c + 1) * n + row]);
                self.j[c * n + row] = cs * x + sn * y;
                self.j[(c + 1) * n + row] = -sn * x + cs * y;
            }
        }
        for row in 0..n {
            self.r[q * n + row] = 0.0;
        }
    }

    /// Solves R y = v[..q] in place (back substitution).
    fn solve_r(&self, v: &mut [f64]) {
        let n = self.n;
        let q = self.active.len();
        for i in (0..q).rev() {
            let mut s = v[i];
            for k in i + 1..q {
                s -= self.r[k * n + i] * v[k];
            }
            v[i] = s / self.r[i * n + i];
        }
    }

    /// Slack γ_i − m_iᵀ x of every constraint; returns the most violated one.
    fn most_violated(&mut self, x: &[f64], gamma: &[f64]) -> Option<usize> {
        let mut worst: Option<(usize, f64)> = None;
        for i in 0..self.rows {
            let mx = self.dot(i, x);
            let s = gamma[i] - mx;
            self.slack[i] = s;
            let scale = 1.0 + gamma[i].abs() + mx.abs();
            if s < -FEASIBILITY * scale && worst.is_none_or(|(_, w)| s / scale < w) {
                worst = Some((i, s / scale));
            }
        }
        worst.map(|(i, _)| i)
    }

    /// Starts from the last committed active set: factorise it, take the optimum on it as
    /// equalities, and drop constraints until its multipliers are non-negative.
    fn warm(&mut self, x: &mut [f64], gamma: &[f64]) {
        let n = self.n;
        for k in 0..self.warm.len() {
            let p = self.warm[k];
            // Only what the unconstrained optimum violates: a constraint it satisfies was
            // usually released by this sample's new state (the method stays exact either way).
            if gamma[p] - self.dot(p, x) >= 0.0 {
                continue;
            }
            self.transformed_normal(p);
            if self.independent() {
                self.add(p);
            }
        }
        loop {
            let q = self.active.len();
            if q == 0 {
                return;
            }
            // u = −R⁻¹ R⁻ᵀ s_A(x*): forward substitution with Rᵀ, then back with R.
            self.u.clear();
            for i in 0..q {
                let mut s = -(gamma[self.active[i]] - self.dot(self.active[i], x));
                for k in 0..i {
                    s -= self.r[i * n + k] * self.u[k];
                }
                self.u.push(s / self.r[i * n + i]);
            }
            let mut u = std::mem::take(&mut self.u);
            self.solve_r(&mut u);
            self.u = u;
            match (0..q).filter(|&i| self.u[i] < 0.0).min_by(|&a, &b| self.u[a].total_cmp(&self.u[b])) {
                Some(l) => self.drop_at(l),
                None => break,
            }
        }
        // x = x* + J₁ R u.
        let q = self.active.len();
        for i in 0..q {
            let mut v = 0.0;
            for k in i..q {
                v += self.r[k * n + i] * self.u[k];
            }
            for (xr, jr) in x.iter_mut().zip(&self.j[i * n..(i + 1) * n]) {
                *xr += jr * v;
            }
        }
    }

    /// The primal direction z = J₂ d₂ (zero when the normal of the new constraint depends on
    /// the active ones: `full` is false).
    fn primal_direction(&mut self, q: usize, full: bool) {
        let n = self.n;
        self.z.iter_mut().for_each(|v| *v = 0.0);
        if full {
            for c in q..n {
                let dc = self.d[c];
                for (zr, jr) in self.z.iter_mut().zip(&self.j[c * n..(c + 1) * n]) {
                    *zr += jr * dc;
                }
            }
        }
    }

    /// The partial step: the largest t keeping every active multiplier >= 0 along the dual
    /// direction `r`, and the active constraint whose multiplier it brings to zero.
    fn partial_step(&self, r: &[f64]) -> (f64, Option<usize>) {
        let mut t1 = f64::INFINITY;
        let mut drop = None;
        for (i, &ri) in r.iter().enumerate() {
            if ri > 0.0 {
                let t = self.u[i] / ri;
                if t < t1 {
                    t1 = t;
                    drop = Some(i);
                }
            }
        }
        (t1, drop)
    }

    /// Replaces `x` (holding the unconstrained optimum x*) by the constrained optimum.
    pub fn solve(&mut self, x: &mut [f64], gamma: &[f64]) -> QpReport {
        self.j.copy_from_slice(&self.j0);
        self.active.clear();
        self.u.clear();
        self.lambda.iter_mut().for_each(|l| *l = 0.0);
        self.warm(x, gamma);
        let mut iterations = 0;
        let mut converged = true;
        'outer: while let Some(p) = self.most_violated(x, gamma) {
            self.u.push(0.0); // the multiplier of p, growing from 0
            loop {
                if iterations == self.max_iterations {
                    self.u.pop();
                    converged = false;
                    break 'outer;
                }
                iterations += 1;
                let q = self.active.len();
                self.transformed_normal(p);
                // Primal direction z = J₂ d₂, dual direction r = R⁻¹ d₁.
                let full = self.independent();
                self.primal_direction(q, full);
                let mut r = std::mem::take(&mut self.step);
                r[..q].copy_from_slice(&self.d[..q]);
                self.solve_r(&mut r);
                let (t1, drop) = self.partial_step(&r[..q]);
                // Full step: the t that makes p hold with equality.
                let s_p = gamma[p] - self.dot(p, x);
                let znp: f64 = if full { -self.dot(p, &self.z) } else { 0.0 };
                let t2 = if full && znp > 0.0 { -s_p / znp } else { f64::INFINITY };
                let t = t1.min(t2);
                if !t.is_finite() {
                    // No step helps: the constraints are inconsistent. Keep the best iterate.
                    self.step = r;
                    self.u.pop();
                    converged = false;
                    break 'outer;
                }
                for i in 0..q {
                    self.u[i] -= t * r[i];
                }
                self.u[q] += t;
                self.step = r;
                if t2.is_finite() {
                    for (xr, zr) in x.iter_mut().zip(&self.z) {
                        *xr += t * zr;
                    }
                }
                if t2 <= t1 {
                    self.add(p);
                    break;
                }
                // Drop the constraint whose multiplier reached zero; p's multiplier moves to
                // the end with the active set's.
                let l = drop.expect("a finite partial step names a constraint");
                let up = self.u.pop().expect("p's multiplier");
                self.drop_at(l);
                self.u.push(up);
            }
        }
        for (i, &c) in self.active.iter().enumerate() {
            self.lambda[c] = self.u[i];
        }
        self.last.clear();
        self.last.extend_from_slice(&self.active);
        QpReport { sweeps: iterations, active: self.active.len(), converged }
    }
}

#[cfg(test)]
mod tests;
