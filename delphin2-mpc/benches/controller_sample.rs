//! One controller sample (feedback + QP) with the thrust constraints active and inactive.
//! Target: under 5 µs median on the development machine (see README).

use criterion::{criterion_group, criterion_main, Criterion};
use delphin2_mpc::Choice;
use delphin2_mpc::{Controller, ControllerInputs, ControllerParams, Feedback};
use delphin2_plant::{Plant, PlantParams};

/// A controller that has flown `settle` samples of the closed loop, and the inputs of the
/// next sample.
fn flown(feedback: Feedback, settle: usize) -> (Controller, ControllerInputs) {
    let mut plant = Plant::new(PlantParams::default()).unwrap();
    let mut ctl = Controller::new(ControllerParams { feedback, ..Default::default() }).unwrap();
    let inputs = |o: delphin2_plant::PlantOutputs| ControllerInputs {
        z_meas: o.z_meas,
        theta_meas: o.theta_meas,
        w_meas: o.w,
        q_meas: o.q,
        z_ref: 1.0,
        theta_ref: 0.0,
    };
    for _ in 0..settle {
        let u = ctl.sample(&inputs(plant.outputs())).unwrap();
        plant.set_input(u.T_vf, u.T_vr).unwrap();
        plant.step(0.1).unwrap();
    }
    (ctl, inputs(plant.outputs()))
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("controller_sample");
    for &feedback in Feedback::ALL {
        // At the first sample u_start = 0 lies below u_min: the QP must lift it (active).
        let (mut ctl, inputs) = flown(feedback, 0);
        let out = ctl.evaluate(&inputs).unwrap();
        assert!(out.active_constraints > 0);
        group.bench_function(format!("{feedback}/constraints_active"), |b| {
            b.iter(|| ctl.evaluate(std::hint::black_box(&inputs)).unwrap())
        });
        // Hovering at the set-point nothing binds.
        let (mut ctl, inputs) = flown(feedback, 600);
        let out = ctl.evaluate(&inputs).unwrap();
        assert_eq!(out.active_constraints, 0);
        group.bench_function(format!("{feedback}/constraints_inactive"), |b| {
            b.iter(|| ctl.evaluate(std::hint::black_box(&inputs)).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
