use super::*;
use nalgebra::DVector;

fn lcg(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// The KKT conditions of min ½xᵀEx + fᵀx, Mx ≤ γ at (x, λ), to `tol`.
pub fn assert_kkt(
    e: &DMatrix<f64>,
    f: &DVector<f64>,
    m: &DMatrix<f64>,
    gamma: &DVector<f64>,
    x: &DVector<f64>,
    lambda: &DVector<f64>,
    tol: f64,
) {
    let slack = gamma - m * x;
    assert!(slack.iter().all(|&s| s > -tol), "primal feasibility: {}", slack.min());
    assert!(lambda.iter().all(|&l| l >= 0.0), "dual feasibility");
    for i in 0..lambda.len() {
        assert!((lambda[i] * slack[i]).abs() < tol, "complementarity at {i}: {} · {}", lambda[i], slack[i]);
    }
    let grad = e * x + f + m.transpose() * lambda;
    assert!(grad.norm() < tol, "stationarity: {}", grad.norm());
}

#[test]
fn random_qps_meet_the_kkt_conditions_cold_and_warm() {
    let (n, rows) = (6, 14);
    let mut active_seen = 0;
    for seed in 0..200u64 {
        let mut s = seed;
        let a = DMatrix::from_fn(n, n, |_, _| lcg(&mut s));
        let e = &a * a.transpose() + DMatrix::identity(n, n) * 0.5;
        let f = DVector::from_fn(n, |_, _| 3.0 * lcg(&mut s));
        let mut m = DMatrix::from_fn(rows, n, |_, _| lcg(&mut s));
        // A duplicate and a parallel row, as the first move's rate and thrust rows are.
        let r0 = m.row(0).clone_owned();
        m.set_row(1, &r0);
        m.set_row(2, &(r0 * 2.0));
        let gamma = DVector::from_fn(rows, |_, _| 0.2 + 0.5 * lcg(&mut s).abs());
        let mut qp = ActiveSet::new(&e, &m, 1000).unwrap();
        for pass in 0..2 {
            let mut x: Vec<f64> = (-e.clone().try_inverse().unwrap() * &f).iter().copied().collect();
            let report = qp.solve(&mut x, gamma.as_slice());
            assert!(report.converged, "seed {seed} pass {pass}");
            let x = DVector::from_vec(x);
            let lambda = DVector::from_row_slice(qp.multipliers());
            assert_kkt(&e, &f, &m, &gamma, &x, &lambda, 1e-9);
            active_seen += report.active;
            qp.commit(); // the second pass starts from the first's active set
        }
    }
    assert!(active_seen > 200, "the test data rarely activated constraints ({active_seen})");
}

#[test]
fn a_simple_box_is_exact() {
    // min ½(x−3)², x ≤ 1  →  x = 1, λ = 2.
    let e = DMatrix::from_element(1, 1, 1.0);
    let mut qp = ActiveSet::new(&e, &DMatrix::from_element(1, 1, 1.0), 10).unwrap();
    let mut x = [3.0];
    let r = qp.solve(&mut x, &[1.0]);
    assert_eq!((x[0], qp.multipliers()[0], r.active, r.sweeps), (1.0, 2.0, 1, 1));
}

#[test]
fn inconsistent_constraints_are_reported_not_looped() {
    // x ≤ −1 and −x ≤ −1 (x ≥ 1) cannot both hold.
    let e = DMatrix::from_element(1, 1, 1.0);
    let m = DMatrix::from_column_slice(2, 1, &[1.0, -1.0]);
    let mut qp = ActiveSet::new(&e, &m, 50).unwrap();
    let mut x = [0.0];
    let r = qp.solve(&mut x, &[-1.0, -1.0]);
    assert!(!r.converged && x[0].is_finite());
}
