use super::*;
use crate::active_set::ActiveSet;
use crate::constraints::constraint_matrix;
use crate::model::N_U;
use crate::qp::Hildreth;
use delphin2_plant::{Dynamics, Plant, PlantParams};
use nalgebra::{DMatrix, DVector};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts allocations per thread, so a test can assert that a sample allocates nothing.
struct Counting;
thread_local! { static ALLOCS: Cell<usize> = const { Cell::new(0) }; }
// SAFETY: every call goes to the system allocator with the arguments it was given; the count
// is a thread-local cell, which allocates nothing.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
        unsafe { System.dealloc(ptr, layout) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

fn inputs_from(o: &delphin2_plant::PlantOutputs, feedback: Feedback) -> ControllerInputs {
    let (z, th) = if feedback == Feedback::FullState { (o.z, o.theta) } else { (o.z_meas, o.theta_meas) };
    ControllerInputs { z_meas: z, theta_meas: th, w_meas: o.w, q_meas: o.q, z_ref: 1.0, theta_ref: 0.0 }
}

/// A closed loop of `n` samples; returns the plant and the largest QP sweep count.
fn closed_loop(feedback: Feedback, sigma: f64, n: usize) -> (Plant, Vec<[f64; 2]>) {
    let mut plant = Plant::new(PlantParams { sigma_z: sigma, sigma_theta: sigma, ..Default::default() }).unwrap();
    let mut ctl = Controller::new(ControllerParams { feedback, ..Default::default() }).unwrap();
    let mut u = Vec::new();
    for _ in 0..n {
        let out = ctl.sample(&inputs_from(&plant.outputs(), feedback)).unwrap();
        plant.set_input(out.T_vf, out.T_vr).unwrap();
        plant.step(0.1).unwrap();
        u.push([out.T_vf, out.T_vr]);
    }
    (plant, u)
}

#[test]
fn discrete_model_matches_the_jacobian_of_the_plant_at_hover() {
    // With the linear damping removed the controller's model must be exactly the ZOH of the
    // nonlinear plant's Jacobian at the hover equilibrium (w = q = 0, where the quadratic
    // damping has zero slope).
    let pp = PlantParams::default();
    let cp = ControllerParams { k_z: 0.0, k_q: 0.0, ..Default::default() };
    let dynamics = Dynamics::new(&pp);
    let x0 = [1.0, 0.0, 0.0, 0.0];
    let u0 = pp.equilibrium_thrust(0.0);
    // Central differences of |w|·w are off by exactly c_w·eps (the term is not smooth at 0),
    // so two step sizes and a Richardson step give the one-sided-limit slope, zero.
    let central = |j: usize, eps: f64| {
        let (mut xp, mut xm) = (x0, x0);
        xp[j] += eps;
        xm[j] -= eps;
        let (fp, fm) = (dynamics.derivative(&xp, u0), dynamics.derivative(&xm, u0));
        [0, 1, 2, 3].map(|i| (fp[i] - fm[i]) / (2.0 * eps))
    };
    let eps = 1e-5;
    let mut jac_x = model::Mat4::zeros();
    let mut jac_u = model::Mat4x2::zeros();
    for j in 0..4 {
        let (coarse, fine) = (central(j, eps), central(j, eps / 2.0));
        for i in 0..4 {
            jac_x[(i, j)] = 2.0 * fine[i] - coarse[i];
        }
    }
    for j in 0..2 {
        let (mut up, mut um) = (u0, u0);
        up[j] += eps;
        um[j] -= eps;
        let (fp, fm) = (dynamics.derivative(&x0, up), dynamics.derivative(&x0, um));
        for i in 0..4 {
            jac_u[(i, j)] = (fp[i] - fm[i]) / (2.0 * eps);
        }
    }
    let (a, b) = model::continuous(&cp);
    assert!((a - jac_x).abs().max() < 1e-7, "A_m {a} vs Jacobian {jac_x}");
    assert!((b - jac_u).abs().max() < 1e-7, "B_m {b} vs Jacobian {jac_u}");
    let (ad, bd) = model::zoh(&a, &b, cp.dt);
    let (jd, jbd) = model::zoh(&jac_x, &jac_u, cp.dt);
    assert!((ad - jd).abs().max() < 1e-8 && (bd - jbd).abs().max() < 1e-8);
    // The linear damping enters as −k/m on the rate.
    let (a_damped, _) = model::continuous(&ControllerParams::default());
    assert!((a_damped[(1, 1)] + 27.1 / 167.5).abs() < 1e-15);
    assert!((a_damped[(3, 3)] + 2.3 / 70.0).abs() < 1e-15);
}

#[test]
fn noise_free_full_state_step_reaches_one_metre() {
    let (plant, u) = closed_loop(Feedback::FullState, 0.0, 600);
    let x = plant.state();
    assert!((x[0] - 1.0).abs() < 1e-3, "z = {}", x[0]);
    assert!(x[2].abs() < 1e-3, "theta = {}", x[2]);
    // The held thrusts approach the equilibrium that balances the 5 N of buoyancy.
    let last = u.last().unwrap();
    let eq = PlantParams::default().equilibrium_thrust(0.0);
    assert!((last[0] - eq[0]).abs() < 0.05 && (last[1] - eq[1]).abs() < 0.05, "{last:?} vs {eq:?}");
    // Constraints hold on every sample.
    let p = ControllerParams::default();
    let mut prev = [0.0, 0.0];
    for s in &u {
        for j in 0..2 {
            assert!(s[j] >= p.u_min && s[j] <= p.u_max, "{s:?}");
            assert!(s[j] - prev[j] <= p.du_max + 1e-12 && s[j] - prev[j] >= p.du_min - 1e-12);
        }
        prev = *s;
    }
}

#[test]
fn every_feedback_mode_settles_without_noise() {
    for &feedback in Feedback::ALL {
        let (plant, _) = closed_loop(feedback, 0.0, 900);
        let x = plant.state();
        assert!((x[0] - 1.0).abs() < 5e-3 && x[2].abs() < 5e-3, "{feedback}: {x:?}");
    }
}

#[test]
fn evaluate_is_repeatable_and_commits_nothing() {
    let mut ctl = Controller::new(ControllerParams { feedback: Feedback::Polynomial, ..Default::default() }).unwrap();
    let a = ControllerInputs { z_meas: 0.1, ..Default::default() };
    let b = ControllerInputs { z_meas: 0.3, ..Default::default() };
    for _ in 0..4 {
        ctl.sample(&a).unwrap();
    }
    let first = ctl.evaluate(&a).unwrap();
    let other = ctl.evaluate(&b).unwrap();
    let again = ctl.evaluate(&a).unwrap();
    assert_ne!(first, other);
    assert_eq!(first, again);
    assert_eq!(ctl.samples(), 4);
    assert_eq!(ctl.commit().unwrap(), first);
    assert_eq!(ctl.commit(), Err(ControllerError::NothingToCommit));
}

#[test]
fn a_sample_allocates_nothing() {
    for (feedback, qp_solver) in Feedback::ALL.iter().flat_map(|&f| QpSolver::ALL.iter().map(move |&q| (f, q))) {
        let mut ctl = Controller::new(ControllerParams { feedback, qp_solver, ..Default::default() }).unwrap();
        let mut inputs = ControllerInputs::default();
        // Far from the set-point the constraints are active; near it they are not.
        for k in 0..50 {
            inputs.z_meas = 0.02 * k as f64;
            let before = allocations();
            let out = ctl.sample(&inputs).unwrap();
            assert_eq!(allocations(), before, "{feedback}, {qp_solver}: sample {k} allocated ({out:?})");
        }
    }
}

#[test]
fn constraints_are_active_on_the_dive() {
    let mut ctl = Controller::new(ControllerParams::default()).unwrap();
    let out = ctl.sample(&ControllerInputs::default()).unwrap();
    assert!(out.qp_iterations > 0 && out.active_constraints > 0, "{out:?}");
    // u_start = 0 lies below u_min, so the first move is lifted onto the lower thrust bound.
    assert!((out.T_vf - 0.7).abs() < 1e-6 && (out.T_vr - 0.7).abs() < 1e-6, "{out:?}");
}

#[test]
fn memory_restores_bit_for_bit() {
    for &feedback in Feedback::ALL {
        let params = ControllerParams { feedback, ..Default::default() };
        let mut a = Controller::new(params.clone()).unwrap();
        let inputs = |k: usize| ControllerInputs {
            z_meas: 0.01 * k as f64 + 1e-4 * (k as f64).sin(),
            theta_meas: 1e-3 * (k as f64).cos(),
            ..Default::default()
        };
        for k in 0..12 {
            a.sample(&inputs(k)).unwrap();
        }
        let mut b = Controller::new(params).unwrap();
        b.restore(&a.memory()).unwrap();
        for k in 12..30 {
            let (oa, ob) = (a.sample(&inputs(k)).unwrap(), b.sample(&inputs(k)).unwrap());
            assert_eq!(oa.T_vf.to_bits(), ob.T_vf.to_bits(), "{feedback} at {k}");
            assert_eq!(oa.T_vr.to_bits(), ob.T_vr.to_bits());
        }
    }
}

#[test]
fn invalid_parameters_are_named() {
    let cases: Vec<(ControllerParams, &str)> = vec![
        (ControllerParams { Nc: 81, ..Default::default() }, "`Nc`"),
        (ControllerParams { dt: 0.0, ..Default::default() }, "`dt`"),
        (ControllerParams { dt: -0.1, ..Default::default() }, "`dt`"),
        (ControllerParams { u_min: 11.0, ..Default::default() }, "`u_min`"),
        (ControllerParams { du_min: 3.0, ..Default::default() }, "`du_min`"),
        (ControllerParams { poly_len_theta: 2, ..Default::default() }, "`poly_len_theta`"),
        (ControllerParams { constrained_moves: 9, ..Default::default() }, "`constrained_moves`"),
        (ControllerParams { r_w: f64::NAN, ..Default::default() }, "`r_w`"),
        (ControllerParams { feedback: Feedback::Kalman, sigma_z_model: 0.0, ..Default::default() }, "`sigma_z_model`"),
    ];
    for (p, name) in cases {
        let e = Controller::new(p).unwrap_err().to_string();
        assert!(e.contains(name), "expected {name} in: {e}");
    }
    let mut ctl = Controller::new(ControllerParams::default()).unwrap();
    let e = ctl.evaluate(&ControllerInputs { z_meas: f64::NAN, ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("z_meas"));
}

/// The closed loop with the command reaching the plant `delay` samples late.
fn delayed_loop(delay: usize, compensate: bool, n: usize) -> Vec<f64> {
    let mut plant = Plant::new(PlantParams::default()).unwrap();
    let mut ctl = Controller::new(ControllerParams {
        delay_compensation: if compensate { delay } else { 0 },
        ..Default::default()
    })
    .unwrap();
    let mut queue = std::collections::VecDeque::new();
    let mut z = Vec::new();
    for _ in 0..n {
        let o = plant.outputs();
        z.push(o.z);
        let out = ctl.sample(&inputs_from(&o, Feedback::FullState)).unwrap();
        queue.push_back([out.T_vf, out.T_vr]);
        let u = if queue.len() > delay { queue.pop_front().unwrap() } else { [0.0, 0.0] };
        plant.set_input(u[0], u[1]).unwrap();
        plant.step(0.1).unwrap();
    }
    z
}

#[test]
fn delay_compensation_predicts_over_the_commands_in_flight() {
    // One sample of delay: compensation acts (the prediction changes the commands).
    assert_ne!(delayed_loop(1, true, 300), delayed_loop(1, false, 300));
    // With 15 samples (1.5 s) of delay the uncompensated loop still oscillates after a minute;
    // the compensated one settles within 30 s like the undelayed loop.
    let settled_at = |z: &[f64]| z.iter().rposition(|v| (v - 1.0).abs() > 0.02).map_or(0.0, |i| (i + 1) as f64 * 0.1);
    let (raw, comp) = (delayed_loop(15, false, 900), delayed_loop(15, true, 900));
    assert!(settled_at(&raw) > 60.0, "uncompensated settles at {}", settled_at(&raw));
    assert!(settled_at(&comp) < 30.0, "compensated settles at {}", settled_at(&comp));
}

#[test]
fn inputs_beyond_the_bound_are_refused_and_nothing_non_finite_is_committed() {
    for &feedback in Feedback::ALL {
        let mut ctl = Controller::new(ControllerParams { feedback, ..Default::default() }).unwrap();
        let before = ctl.memory();
        let huge = ControllerInputs { theta_meas: 1e308, q_meas: -1e308, ..Default::default() };
        assert!(matches!(ctl.evaluate(&huge), Err(ControllerError::InputOutOfRange { name: "theta_meas", .. })));
        assert!(ctl.commit().is_err(), "a refused evaluation leaves nothing to commit");
        assert_eq!(ctl.memory(), before);
        // Inputs at the bound, then back to zero: every command stays finite.
        let edge = ControllerInputs {
            z_meas: MAX_INPUT,
            theta_meas: -MAX_INPUT,
            w_meas: MAX_INPUT,
            q_meas: -MAX_INPUT,
            ..Default::default()
        };
        for inputs in [edge, ControllerInputs::default(), edge, ControllerInputs::default()] {
            let o = ctl.sample(&inputs).unwrap();
            assert!([o.T_vf, o.T_vr, o.dT_vf, o.dT_vr].iter().all(|v| v.is_finite()), "{feedback:?}: {o:?}");
        }
    }
}

#[test]
fn a_mismatched_restore_changes_nothing() {
    let params = ControllerParams { feedback: Feedback::Polynomial, delay_compensation: 2, ..Default::default() };
    let mut ctl = Controller::new(params.clone()).unwrap();
    for k in 0..5 {
        ctl.sample(&ControllerInputs { z_meas: 0.1 * k as f64, ..Default::default() }).unwrap();
    }
    let before = ctl.memory();
    let mut other = Controller::new(ControllerParams { delay_compensation: 0, ..params }).unwrap();
    other.sample(&ControllerInputs { z_meas: 0.7, ..Default::default() }).unwrap();
    let mut wrong = other.memory();
    wrong.u_prev = [9.0, 9.0];
    assert!(matches!(ctl.restore(&wrong), Err(ControllerError::BadState(_))));
    assert_eq!(ctl.memory(), before, "a refused restore must leave the memory as it was");
}

#[test]
fn horizon_and_sweep_bounds_are_named() {
    for (p, name) in [
        (ControllerParams { Np: MAX_NP + 1, ..Default::default() }, "Np"),
        (ControllerParams { Np: 200, Nc: MAX_NC + 1, constrained_moves: 1, ..Default::default() }, "Nc"),
        (ControllerParams { qp_max_iter: MAX_QP_ITER + 1, ..Default::default() }, "qp_max_iter"),
    ] {
        match p.validate() {
            Err(ControllerError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }
}

/// The QPs of a noisy closed loop (difference feedback, σ_n = 1e-3, the regime where most
/// samples have active constraints): E, M and per sample (x*, γ).
type RecordedQps = (DMatrix<f64>, DMatrix<f64>, Vec<(DVector<f64>, DVector<f64>)>);

fn recorded_noisy_qps(samples: usize) -> RecordedQps {
    let params = ControllerParams { feedback: Feedback::Difference, ..Default::default() };
    let mut ctl = Controller::new(params.clone()).unwrap();
    let (_, phi) = ctl.augmented_model().prediction(params.Np, params.Nc);
    let nu = N_U * params.Nc;
    let e = phi.transpose() * &phi + DMatrix::<f64>::identity(nu, nu) * params.r_w;
    let m = constraint_matrix(params.Nc, params.constrained_moves);
    let mut plant = Plant::new(PlantParams { sigma_z: 1e-3, sigma_theta: 1e-3, ..Default::default() }).unwrap();
    let mut qps = Vec::new();
    for _ in 0..samples {
        let out = ctl.evaluate(&inputs_from(&plant.outputs(), Feedback::Difference)).unwrap();
        let x_star = &ctl.g_r * &ctl.r - &ctl.g_x * &ctl.x_aug;
        qps.push((x_star, ctl.limits.gamma.clone()));
        ctl.commit().unwrap();
        plant.set_input(out.T_vf, out.T_vr).unwrap();
        plant.step(0.1).unwrap();
    }
    (e, m, qps)
}

/// Checks the KKT conditions at (x, λ); returns the largest violation of each.
fn kkt(
    e: &DMatrix<f64>,
    m: &DMatrix<f64>,
    x_star: &DVector<f64>,
    gamma: &DVector<f64>,
    x: &DVector<f64>,
    lambda: &DVector<f64>,
) -> [f64; 3] {
    let f = -(e * x_star);
    let slack = gamma - m * x;
    let primal = slack.iter().fold(0.0f64, |a, &s| a.max(-s));
    let complementarity = lambda.iter().zip(slack.iter()).fold(0.0f64, |a, (l, s)| a.max((l * s).abs()));
    let stationarity = (e * x + f + m.transpose() * lambda).amax();
    assert!(lambda.iter().all(|&l| l >= 0.0), "dual feasibility");
    [primal, complementarity, stationarity]
}

#[test]
fn both_solvers_meet_the_kkt_conditions_on_noisy_closed_loop_qps() {
    let (e, m, qps) = recorded_noisy_qps(400);
    let e_inv = e.clone().try_inverse().unwrap();
    let mut exact = ActiveSet::new(&e, &m, 1000).unwrap();
    let mut hildreth = Hildreth::new(&e_inv, m.clone(), 100, 1e-8);
    let (mut constrained, mut worst_hildreth, mut worst_gap) = (0, [0.0f64; 3], 0.0f64);
    for (x_star, gamma) in &qps {
        let mut x = x_star.clone();
        let report = exact.solve(x.as_mut_slice(), gamma.as_slice());
        exact.commit();
        assert!(report.converged);
        let lambda = DVector::from_row_slice(exact.multipliers());
        let [p, c, s] = kkt(&e, &m, x_star, gamma, &x, &lambda);
        assert!(
            p <= 1e-9 && c <= 1e-9 && s <= 1e-9,
            "active set: primal {p:e}, complementarity {c:e}, stationarity {s:e}"
        );
        // An independent certificate: the equality-constrained optimum on the active rows,
        // from a dense LU of the KKT system, is the same point.
        let act: Vec<usize> = (0..m.nrows()).filter(|&i| lambda[i] > 0.0).collect();
        if !act.is_empty() {
            constrained += 1;
            let (n, q) = (e.nrows(), act.len());
            let mut k = DMatrix::zeros(n + q, n + q);
            let mut rhs = DVector::zeros(n + q);
            k.view_mut((0, 0), (n, n)).copy_from(&e);
            rhs.rows_mut(0, n).copy_from(&(&e * x_star));
            for (j, &i) in act.iter().enumerate() {
                for c in 0..n {
                    k[(n + j, c)] = m[(i, c)];
                    k[(c, n + j)] = m[(i, c)];
                }
                rhs[n + j] = gamma[i];
            }
            let sol = k.lu().solve(&rhs).expect("the active rows are independent");
            let gap = (sol.rows(0, n) - &x).amax();
            assert!(gap <= 1e-9, "active set differs from the reference optimum by {gap:e}");
        }
        let mut xh = x_star.clone();
        hildreth.solve(&mut xh, gamma);
        let lh = hildreth.multipliers().clone();
        let kh = kkt(&e, &m, x_star, gamma, &xh, &lh);
        for i in 0..3 {
            worst_hildreth[i] = worst_hildreth[i].max(kh[i]);
        }
        worst_gap = worst_gap.max((&xh - &x).amax());
    }
    assert!(constrained > 300, "only {constrained} of 400 noisy QPs had active constraints");
    // Hildreth stops at ‖Δλ‖² < 1e-8 or 100 sweeps: close to, not at, the optimum.
    assert!(worst_hildreth[0] < 1e-3 && worst_gap < 1e-2, "Hildreth: KKT {worst_hildreth:?}, gap {worst_gap:e}");
}

#[test]
fn the_active_set_controller_is_bit_identical_after_a_restore() {
    let params =
        ControllerParams { feedback: Feedback::Difference, qp_solver: QpSolver::ActiveSet, ..Default::default() };
    let mut plant = Plant::new(PlantParams { sigma_z: 1e-3, sigma_theta: 1e-3, ..Default::default() }).unwrap();
    let mut ctl = Controller::new(params.clone()).unwrap();
    for _ in 0..50 {
        let o = ctl.sample(&inputs_from(&plant.outputs(), Feedback::Difference)).unwrap();
        plant.set_input(o.T_vf, o.T_vr).unwrap();
        plant.step(0.1).unwrap();
    }
    assert!(!ctl.memory().qp_active.is_empty(), "the warm start is part of the memory");
    let mut copy = Controller::new(params).unwrap();
    copy.restore(&ctl.memory()).unwrap();
    for _ in 0..50 {
        let inputs = inputs_from(&plant.outputs(), Feedback::Difference);
        let (a, b) = (ctl.sample(&inputs).unwrap(), copy.sample(&inputs).unwrap());
        assert_eq!(a, b);
        plant.set_input(a.T_vf, a.T_vr).unwrap();
        plant.step(0.1).unwrap();
    }
}
