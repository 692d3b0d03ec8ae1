use super::*;

#[test]
fn a_failed_step_with_changes_nothing() {
    let mut plant = Plant::new(PlantParams { sigma_z: 1e-3, ..Default::default() }).unwrap();
    plant.step_with(1.0, 2.0, 0.1).unwrap();
    let before = plant.clone();
    assert!(plant.step_with(5.0, 6.0, -1.0).is_err(), "a negative step is refused");
    assert!(plant.step_with(f64::NAN, 6.0, 0.1).is_err(), "a NaN thrust is refused");
    assert_eq!(plant, before, "neither the input nor the state moved");
    let mut twin = before.clone();
    twin.set_input(5.0, 6.0).unwrap();
    twin.step(0.1).unwrap();
    plant.step_with(5.0, 6.0, 0.1).unwrap();
    assert_eq!(plant, twin, "a successful step_with is set_input then step");
}

#[test]
fn equilibrium_thrust_balances_buoyancy_and_moment() {
    let p = PlantParams::default();
    for theta in [0.0, 0.05, -0.1] {
        let u = p.equilibrium_thrust(theta);
        let d = Dynamics::new(&p).derivative(&[1.0, 0.0, theta, 0.0], u);
        assert!(d[1].abs() < 1e-12 && d[3].abs() < 1e-12, "theta {theta}: {d:?}");
    }
    // At level trim the two thrusters carry the 5 N of positive buoyancy between them,
    // split so that their moments about the centre of gravity cancel.
    let [f, r] = p.equilibrium_thrust(0.0);
    assert!((f + r - 5.0).abs() < 1e-12);
    assert!((0.55 * f - 0.49 * r).abs() < 1e-12);
    assert!((f - 5.0 * 0.49 / 1.04).abs() < 1e-12);
}

#[test]
fn held_equilibrium_stays_put() {
    let p = PlantParams { z_start: 2.0, ..PlantParams::default() };
    let mut plant = Plant::new(p.clone()).unwrap();
    let [f, r] = p.equilibrium_thrust(0.0);
    plant.set_input(f, r).unwrap();
    for _ in 0..100 {
        plant.step(0.1).unwrap();
    }
    let x = plant.state();
    assert!((x[0] - 2.0).abs() < 1e-12 && x[1].abs() < 1e-12 && x[2].abs() < 1e-12 && x[3].abs() < 1e-12);
}

#[test]
fn without_thrust_the_vehicle_floats_up_to_terminal_velocity() {
    let p = PlantParams::default();
    let mut plant = Plant::new(p.clone()).unwrap();
    for _ in 0..600 {
        plant.step(0.1).unwrap();
    }
    // Terminal velocity: c_w·w² = B − W, upwards (negative z).
    let w_term = -((p.B - p.W) / p.c_w()).sqrt();
    assert!((plant.state()[1] - w_term).abs() < 1e-6, "{} vs {}", plant.state()[1], w_term);
    assert!(plant.state()[0] < 0.0);
}

#[test]
fn restoring_moment_and_damping_stabilise_pitch() {
    let mut plant = Plant::new(PlantParams { theta_start: 0.1, W: 545.0, ..Default::default() }).unwrap();
    let mut peak_late: f64 = 0.0;
    for k in 0..3000 {
        plant.step(0.1).unwrap();
        if k > 2500 {
            peak_late = peak_late.max(plant.state()[2].abs());
        }
    }
    assert!(peak_late < 0.1 * 0.5, "pitch did not decay: {peak_late}");
}

#[test]
fn rk4_is_fourth_order() {
    // Halving the sub-step must cut the error by about 2^4 against a fine reference.
    let d = Dynamics::new(&PlantParams::default());
    let run = |n: usize| {
        let mut x = [0.0, 0.3, 0.2, -0.1];
        for _ in 0..n {
            x = d.rk4(&x, [4.0, 1.0], 1.0 / n as f64);
        }
        x
    };
    let reference = run(4096);
    let e1 = (run(8)[2] - reference[2]).abs();
    let e2 = (run(16)[2] - reference[2]).abs();
    let ratio = e1 / e2;
    assert!(ratio > 12.0 && ratio < 20.0, "convergence ratio {ratio}");
}

#[test]
fn substeps_split_the_step() {
    assert_eq!(substeps(0.1, 0.01), 10.0);
    assert_eq!(substeps(0.3, 0.1), 3.0);
    assert_eq!(substeps(0.105, 0.01), 11.0);
    assert_eq!(substeps(0.001, 0.01), 1.0);
}

#[test]
fn rng_stream_is_stable_for_a_fixed_seed() {
    // Pinned values: a change here means every published trajectory changes.
    let plant = Plant::new(PlantParams { sigma_z: 1.0, sigma_theta: 1.0, seed: 42, ..Default::default() }).unwrap();
    let o = plant.outputs();
    let again = Plant::new(plant.params().clone()).unwrap().outputs();
    assert_eq!(o.z_meas.to_bits(), again.z_meas.to_bits());
    assert_eq!(format!("{:.12} {:.12}", o.z_meas, o.theta_meas), PINNED_SEED_42);
}
const PINNED_SEED_42: &str = "0.832712158318 -0.268972393054";

#[test]
fn sensor_noise_is_standard_normal_and_independent() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let pairs: Vec<[f64; 2]> = (0..100_000).map(|_| standard_normal_pair(&mut rng)).collect();
    let all: Vec<f64> = pairs.iter().flatten().copied().collect();
    let n = all.len() as f64;
    let mean = all.iter().sum::<f64>() / n;
    let moment = |k: i32| all.iter().map(|x| (x - mean).powi(k)).sum::<f64>() / n;
    let within_one = all.iter().filter(|x| x.abs() < 1.0).count() as f64 / n;
    let correlation = pairs.iter().map(|[a, b]| a * b).sum::<f64>() / pairs.len() as f64;
    // Standard errors at n = 2e5: mean 0.0022, variance 0.0032, kurtosis 0.011.
    assert!(mean.abs() < 0.01, "mean {mean}");
    assert!((moment(2) - 1.0).abs() < 0.015, "variance {}", moment(2));
    assert!(moment(3).abs() < 0.03, "third moment {}", moment(3));
    assert!((moment(4) / moment(2).powi(2) - 3.0).abs() < 0.06, "kurtosis");
    assert!((within_one - 0.682_689).abs() < 0.005, "P(|x| < 1) = {within_one}");
    assert!(correlation.abs() < 0.01, "the two normals of a pair correlate: {correlation}");
}

#[test]
fn noise_stream_position_does_not_depend_on_sigma() {
    let mut a = Plant::new(PlantParams { sigma_z: 1e-3, sigma_theta: 1e-3, seed: 7, ..Default::default() }).unwrap();
    let mut b = Plant::new(PlantParams { sigma_z: 2e-3, sigma_theta: 2e-3, seed: 7, ..Default::default() }).unwrap();
    for _ in 0..5 {
        a.step(0.1).unwrap();
        b.step(0.1).unwrap();
    }
    let (na, nb) = (a.outputs().z_meas - a.outputs().z, b.outputs().z_meas - b.outputs().z);
    assert!((2.0 * na - nb).abs() < 1e-15);
}

#[test]
fn serialised_state_resumes_bit_for_bit() {
    let mut a = Plant::new(PlantParams { sigma_z: 1e-3, sigma_theta: 1e-3, seed: 3, ..Default::default() }).unwrap();
    a.set_input(3.0, 1.0).unwrap();
    for _ in 0..10 {
        a.step(0.1).unwrap();
    }
    let mut b: Plant = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
    for _ in 0..10 {
        a.step(0.1).unwrap();
        b.step(0.1).unwrap();
    }
    assert_eq!(a.outputs().z_meas.to_bits(), b.outputs().z_meas.to_bits());
    assert_eq!(a.state()[3].to_bits(), b.state()[3].to_bits());
}

#[test]
fn invalid_parameters_and_inputs_are_named() {
    let e = Plant::new(PlantParams { m_z: 0.0, ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("`m_z`"), "{e}");
    let e = Plant::new(PlantParams { sigma_z: -1.0, ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("`sigma_z`"), "{e}");
    let mut p = Plant::new(PlantParams::default()).unwrap();
    assert!(p.set_input(f64::NAN, 0.0).unwrap_err().to_string().contains("T_vf"));
    assert!(p.step(0.0).is_err());
    assert!(p.step(f64::NAN).is_err());
}

#[test]
fn a_step_beyond_the_sub_step_bound_is_refused_and_changes_nothing() {
    let mut plant = Plant::new(PlantParams::default()).unwrap();
    let before = plant.clone();
    for h in [1e300, 1e5, f64::MAX] {
        assert!(matches!(plant.step(h), Err(PlantError::StepTooLong { .. })), "h = {h}");
        assert_eq!(plant, before);
    }
    // The largest step allowed at the default max_step is 10⁴ s.
    assert!(plant.step(1e4).is_ok());
}

#[test]
fn max_step_and_sigma_have_bounds() {
    for max_step in [1e-300, 1e-7, 0.0, -1.0, 11.0, f64::NAN] {
        let p = PlantParams { max_step, ..PlantParams::default() };
        assert!(matches!(p.validate(), Err(PlantError::InvalidParameter { name: "max_step", .. })), "{max_step}");
    }
    assert!(PlantParams { max_step: 1e-6, ..PlantParams::default() }.validate().is_ok());
    let p = PlantParams { sigma_z: 1e308, ..PlantParams::default() };
    assert!(matches!(p.validate(), Err(PlantError::InvalidParameter { name: "sigma_z", .. })));
    // At the largest σ the measurement of a finite state stays finite.
    let mut plant =
        Plant::new(PlantParams { sigma_z: MAX_SIGMA, sigma_theta: MAX_SIGMA, ..PlantParams::default() }).unwrap();
    for _ in 0..100 {
        plant.step(0.1).unwrap();
        let o = plant.outputs();
        assert!(o.z_meas.is_finite() && o.theta_meas.is_finite());
    }
}

#[test]
fn a_restored_plant_is_validated_and_its_dynamics_rebuilt() {
    let mut plant = Plant::new(PlantParams::default()).unwrap();
    plant.step(0.1).unwrap();
    let good = plant.clone();
    assert_eq!(Plant::restored(good.clone()).unwrap(), good);
    let mut bad = good.clone();
    bad.params.max_step = -1.0;
    assert!(Plant::restored(bad).is_err());
    let mut bad = good.clone();
    bad.params.m_z = -167.5;
    assert!(Plant::restored(bad).is_err());
    let mut bad = good.clone();
    bad.state[1] = f64::INFINITY;
    assert!(Plant::restored(bad).is_err());
    // Derived coefficients are rebuilt from the parameters, not taken from the bytes.
    let mut tampered = good.clone();
    tampered.dynamics.c_w *= -1e6;
    assert_eq!(Plant::restored(tampered).unwrap(), good);
}
