//! Wall time of `cosim paper`'s sweep: 4 feedback modes × 11 noise levels × 5 seeds × 1200
//! samples, in process, on all cores. Target: under 10 s (see README). Also a 5 × 5 filter-design
//! grid of `cosim tune-filter` (50 runs), and `cosim predict` with its defaults.

use cosim::paper::{study_sigmas, STUDY_MODES, STUDY_SEEDS};
use cosim::scenario::Scenario;
use cosim::sweep::{run_all, Grid};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let grid = Grid {
        feedback: STUDY_MODES.to_vec(),
        sigma: study_sigmas(),
        seeds: (0..STUDY_SEEDS).collect(),
        delay_steps: vec![0],
        compensation: vec![false],
        delay: vec![],
        jitter: vec![],
        loss: vec![],
        burst: vec![],
    };
    let cases = grid.scenarios(&Scenario::default()).unwrap();
    assert_eq!(cases.len(), 220);
    let mut group = c.benchmark_group("paper");
    group.sample_size(10);
    group.bench_function("sweep_220_runs", |b| b.iter(|| run_all(&cases, cosim::run_in_process, &|| {}).unwrap()));
    group.bench_function("single_run_1200_samples", |b| b.iter(|| cosim::run_in_process(&cases[60]).unwrap()));
    let tune = cosim::tune::TuneGrid {
        sigmas: vec![1e-3],
        len_z: (8..=12).collect(),
        len_theta: (8..=12).collect(),
        orders: vec![2],
        seeds: 1,
    };
    // `cosim predict` with its defaults: 5 modes × 3 noise levels, delays 0–20 both ways, and the
    // 15 noise-free runs. Target: under 1 s.
    let spec = cosim::predict::Prediction {
        feedback: <delphin2_mpc::Feedback as delphin2_mpc::Choice>::ALL.to_vec(),
        sigma: vec![1e-4, 3e-4, 1e-3],
        delay_steps: (0..=20).collect(),
        compensation: vec![false, true],
        max_delay_steps: 20,
    };
    let free = |s: &Scenario| Ok(cosim::summarize(s, &cosim::run_in_process(s)?));
    group.bench_function("predict_defaults", |b| {
        b.iter(|| cosim::predict::compute(&Scenario::default(), &spec, &free).unwrap())
    });
    group.bench_function("tune_filter_25_designs", |b| {
        b.iter(|| cosim::tune::compute(&Scenario::default(), &tune, &cosim::run_in_process, &|| {}).unwrap())
    });
    // The same run through the two FMUs of each FMI version (needs `cargo xtask fmus`).
    let fmus = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu");
    for (name, dir, version) in [
        ("single_run_1200_samples_via_fmu", fmus.clone(), fmu_host::FmiVersion::V2),
        ("single_run_1200_samples_via_fmu3", fmus.join("fmi3"), fmu_host::FmiVersion::V3),
    ] {
        match cosim::via_fmu::FmuPair::load(&dir, version) {
            Ok(pair) => {
                group.bench_function(name, |b| b.iter(|| pair.run(&cases[60]).unwrap()));
            }
            Err(e) => eprintln!("skipping the {version} benchmark: {e}"),
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
