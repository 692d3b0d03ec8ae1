//! The FMU path against the in-process run: `cargo bench -p cosim --bench via_fmu` (needs
//! `cargo xtask fmus`). For each feedback mode, the same 40 runs (σ_n = 1e-3, seeds 0–39,
//! 120 s) are run in process and through the two FMI 2.0 FMUs, alternately, on one thread;
//! the median of the passes is printed with the ratio (target: ≤ 1.15). Between the two, the
//! same runs go through the FMUs' own Rust layers in process (`layers`: the models' `Model`
//! wrappers, then the `Instance`s, without the C ABI), and each layer's extra is printed in ns
//! a sample: where the FMU path's extra cost sits. Then what one run and one FMI call cost on
//! their own. A JSON copy goes to `target/via_fmu.json`.

use std::path::Path;
use std::time::Instant;

use cosim::scenario::Scenario;
use cosim::via_fmu::FmuPair;
use delphin2_mpc::{Choice, Feedback};
use fmu_host::FmiVersion;

#[path = "via_fmu/layers.rs"]
mod layers;

/// The full sizes under `cargo bench`; under `cargo test` (no `--bench`) each part runs once,
/// small, as a check that it still runs, and writes no figures.
static FULL: std::sync::OnceLock<bool> = std::sync::OnceLock::new();

fn full() -> bool {
    *FULL.get_or_init(|| std::env::args().any(|a| a == "--bench"))
}

fn seeds() -> u64 {
    if full() {
        40
    } else {
        2
    }
}

fn passes() -> usize {
    if full() {
        7
    } else {
        1
    }
}
const MODES: [Feedback; 4] = [Feedback::FullState, Feedback::Difference, Feedback::Polynomial, Feedback::Kalman];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds of one call of `f`, the median of `passes`.
fn time(passes: usize, mut f: impl FnMut()) -> f64 {
    median(
        (0..passes)
            .map(|_| {
                let start = Instant::now();
                f();
                start.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn cases(feedback: Feedback) -> Vec<Scenario> {
    (0..seeds())
        .map(|seed| {
            let mut s = Scenario::default();
            s.set_feedback(feedback);
            s.set_sigma(1e-3);
            s.plant.seed = seed;
            s
        })
        .collect()
}

fn main() {
    // `cargo bench` passes `--bench`; a word names the parts to run (`sweep`, `run`, `calls`),
    // and feedback names narrow the sweep to those modes.
    let words: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let (modes, parts): (Vec<&String>, Vec<&String>) =
        words.iter().partition(|w| MODES.iter().any(|m| m.name() == w.as_str()));
    let part = |name: &str| parts.is_empty() || parts.iter().any(|p| *p == name);
    let chosen = |m: &Feedback| modes.is_empty() || modes.iter().any(|w| *w == m.name());
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu");
    let pair = match FmuPair::load(&dir, FmiVersion::V2) {
        Ok(pair) => pair,
        Err(e) => {
            eprintln!("via_fmu: skipped: {e}");
            return;
        }
    };
    let mut report = serde_json::Map::new();
    println!(
        "{:<12} {:>12} {:>12} {:>12} {:>12} {:>7} {:>8} {:>8} {:>8}",
        "feedback", "in process", "Model", "Instance", "via FMU", "ratio", "+Model", "+Inst.", "+C/host"
    );
    for feedback in MODES.into_iter().filter(|m| part("sweep") && chosen(m)) {
        let cases = cases(feedback);
        let samples = cases.iter().map(|s| s.samples() as f64).sum::<f64>();
        // The layers run the same loop: their rows are the in-process rows, bit for bit.
        for s in cases.iter().take(1) {
            let rows = cosim::run_in_process(s).expect("in-process run");
            assert_eq!(layers::run_models(s).expect("Model run"), rows, "{}: the Model layer", feedback.name());
            assert_eq!(
                layers::run_instances(s).expect("Instance run"),
                rows,
                "{}: the Instance layer",
                feedback.name()
            );
        }
        let mut passes_of: [Vec<f64>; 4] = Default::default();
        for _ in 0..passes() {
            passes_of[0]
                .push(time(1, || cases.iter().for_each(|s| drop(cosim::run_in_process(s).expect("in-process run")))));
            passes_of[1].push(time(1, || cases.iter().for_each(|s| drop(layers::run_models(s).expect("Model run")))));
            passes_of[2]
                .push(time(1, || cases.iter().for_each(|s| drop(layers::run_instances(s).expect("Instance run")))));
            passes_of[3].push(time(1, || cases.iter().for_each(|s| drop(pair.run(s).expect("FMU run")))));
        }
        let ratios: Vec<f64> = passes_of[0].iter().zip(&passes_of[3]).map(|(a, b)| b / a).collect();
        let r = median(ratios);
        let [a, m, i, b] = passes_of.map(median);
        // The extra of each layer over the one inside it, in ns a sample.
        let ns = |x: f64| x / samples * 1e9;
        println!(
            "{:<12} {:>9.1} ms {:>9.1} ms {:>9.1} ms {:>9.1} ms {:>7.3} {:>8.0} {:>8.0} {:>8.0}",
            feedback.name(),
            a * 1e3,
            m * 1e3,
            i * 1e3,
            b * 1e3,
            r,
            ns(m - a),
            ns(i - m),
            ns(b - i)
        );
        report.insert(
            feedback.name().into(),
            serde_json::json!({
                "in_process_s": a, "model_layer_s": m, "instance_layer_s": i, "via_fmu_s": b, "ratio": r,
                "runs": seeds(), "samples": samples
            }),
        );
    }
    // A run without its samples: what instantiating, setting the parameters and initialising
    // both FMUs costs beside building the two models in process.
    if part("run") {
        one_sample_run(&pair, &mut report);
    }
    if part("calls") {
        // One FMI call of each kind a sample makes, alone, on instances in step mode.
        for (name, seconds) in per_call(&pair) {
            println!("{name}: {:.1} ns", seconds * 1e9);
            report.insert(format!("call_s {name}"), serde_json::json!(seconds));
        }
    }
    if !full() {
        return;
    }
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/via_fmu.json");
    let text = serde_json::to_string_pretty(&report).expect("report serialises");
    if let Err(e) = std::fs::write(&out, text + "\n") {
        eprintln!("via_fmu: {}: {e}", out.display());
    }
}

/// A run without its samples: what instantiating, setting the parameters and initialising
/// both FMUs costs beside building the two models in process.
fn one_sample_run(pair: &FmuPair, report: &mut serde_json::Map<String, serde_json::Value>) {
    let mut short = Scenario::default();
    short.run.duration = short.controller.dt;
    let setup_in = time(passes(), || {
        for _ in 0..100 {
            cosim::run_in_process(&short).expect("in-process run");
        }
    }) / 100.0;
    let setup_fmu = time(passes(), || {
        for _ in 0..100 {
            pair.run(&short).expect("FMU run");
        }
    }) / 100.0;
    println!("one run of one sample: {:.1} µs in process, {:.1} µs through the FMUs", setup_in * 1e6, setup_fmu * 1e6);
    report.insert("one_sample_run_s".into(), serde_json::json!({"in_process": setup_in, "via_fmu": setup_fmu}));
}

/// The cost of each call a sample makes through the FMUs, timed alone (the reads after the
/// first hit the FMU's cache of its outputs, so they time the call, not the model).
fn per_call(pair: &FmuPair) -> Vec<(String, f64)> {
    use cosim::closed_loop::{ControllerUnit, PlantUnit};
    use delphin2_plant::fmu::PlantFmu;
    let n: usize = if full() { 200_000 } else { 1_000 };
    let s = Scenario::default();
    let mut plant = pair.start_plant("bench-plant", &s).expect("plant");
    let mut controller = pair.start_controller("bench-controller", &s).expect("controller");
    let o = plant.outputs().expect("plant outputs");
    let inputs = cosim::closed_loop::wire(&o, s.controller.feedback, s.run.z_ref, s.run.theta_ref);
    let each = |f: &mut dyn FnMut()| {
        time(passes(), || {
            for _ in 0..n {
                f();
            }
        }) / n as f64
    };
    let mut out = Vec::new();
    let binding = fmu_host::Binding::<PlantFmu>::new(&pair.plant).expect("plant binding");
    let mut bare =
        pair.plant.start_with("bench-bare", 0.0, |fmu| binding.set_parameters(fmu, &s.plant)).expect("plant");
    out.push(("a call of no value (fmi2GetReal, 0)".into(), each(&mut || bare.get_reals(&[], &mut []).unwrap())));
    out.push((
        "plant outputs (fmi2GetReal, 6)".into(),
        each(&mut || {
            std::hint::black_box(plant.outputs().unwrap());
        }),
    ));
    out.push(("plant inputs (fmi2SetReal, 2)".into(), each(&mut || plant.set_input([1.0, 2.0]).unwrap())));
    out.push(("controller inputs (fmi2SetReal, 6)".into(), each(&mut || controller.set_inputs(&inputs).unwrap())));
    controller.outputs().expect("controller outputs");
    out.push((
        "controller outputs, cached (fmi2GetReal 4 + fmi2GetInteger 3)".into(),
        each(&mut || {
            std::hint::black_box(controller.outputs().unwrap());
        }),
    ));
    // A solve: the inputs alternate between two values, so every read evaluates the model.
    let mut other = inputs;
    other.z_meas += 1e-3;
    let mut flip = false;
    out.push((
        "controller solve through the FMU (set 6 + get 4 + 3)".into(),
        each(&mut || {
            flip = !flip;
            controller.set_inputs(if flip { &other } else { &inputs }).unwrap();
            std::hint::black_box(controller.outputs().unwrap());
        }),
    ));
    let mut c = delphin2_mpc::Controller::new(s.controller.clone()).expect("controller");
    out.push((
        "controller solve in process (evaluate)".into(),
        each(&mut || {
            flip = !flip;
            std::hint::black_box(c.evaluate(if flip { &other } else { &inputs }).unwrap());
        }),
    ));
    out
}
