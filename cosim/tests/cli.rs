//! Runs the real `cosim` binary and checks what it writes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn cosim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cosim")).args(args).output().expect("cosim starts")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cosim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn column(csv_path: &Path, name: &str) -> Vec<f64> {
    let mut r = csv::Reader::from_path(csv_path).unwrap();
    let idx = r.headers().unwrap().iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    r.records().map(|rec| rec.unwrap()[idx].parse().unwrap()).collect()
}

#[test]
fn noise_free_full_state_step_meets_the_spec() {
    let out = temp_dir("fullstate");
    let o = cosim(&["run", "--feedback", "full-state", "--sigma", "0", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = read_json(&out.join("summary.json"));
    let overshoot = s["overshoot"].as_f64().unwrap();
    let settling = s["settling_time"].as_f64().unwrap();
    let z_final = s["z_final"].as_f64().unwrap();
    assert!(overshoot < 0.10, "overshoot {overshoot}");
    assert!(settling < 30.0, "settling {settling}");
    assert!((z_final - 1.0).abs() < 1e-3, "z_final {z_final}");
    let theta = column(&out.join("trajectory.csv"), "theta");
    assert_eq!(theta.len(), 1201);
    let max_theta = theta.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(max_theta < 0.02, "max |theta| {max_theta}");
    for key in [
        "feedback",
        "sigma_noise",
        "seed",
        "duration",
        "sigma_z",
        "sigma_theta",
        "sigma_du",
        "sigma_du_front",
        "sigma_du_rear",
        "z_final",
        "theta_final",
        "overshoot",
        "settling_time",
        "max_qp_iterations",
    ] {
        assert!(s.get(key).is_some(), "summary.json lacks {key}");
    }
    let png = std::fs::read(out.join("trajectory.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let header = std::fs::read_to_string(out.join("trajectory.csv")).unwrap().lines().next().unwrap().to_string();
    assert_eq!(header, "t,z,w,theta,q,z_meas,theta_meas,z_ref,theta_ref,T_vf,T_vr,dT_vf,dT_vr,qp_iterations");
}

#[test]
fn the_polynomial_filter_and_kalman_beat_difference_feedback_at_high_noise() {
    let out = temp_dir("sweep");
    let o = cosim(&[
        "sweep",
        "--feedback",
        "difference,polynomial,kalman",
        "--sigma",
        "0,1e-3",
        "--seeds",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(&header[..6], ["feedback", "sigma_noise", "seed", "sigma_z", "sigma_theta", "sigma_du"]);
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 3 * 2 * 5);
    let mean = |mode: &str, sigma: f64, col: usize| {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| &r[0] == mode && r[1].parse::<f64>().unwrap() == sigma)
            .map(|r| r[col].parse::<f64>().unwrap())
            .collect();
        assert_eq!(v.len(), 5);
        v.iter().sum::<f64>() / 5.0
    };
    let (z, du) = (3, 5);
    let erratic = mean("difference", 1e-3, z) / mean("difference", 0.0, z);
    assert!(erratic >= 50.0, "difference σ_z only {erratic} times its noise-free value");
    let cut_z = mean("difference", 1e-3, z) / mean("polynomial", 1e-3, z);
    let cut_du = mean("difference", 1e-3, du) / mean("polynomial", 1e-3, du);
    assert!(cut_z >= 3.0, "polynomial cuts σ_z only {cut_z} times");
    assert!(cut_du >= 2.0, "polynomial cuts σ_Δu only {cut_du} times");
    assert!(mean("kalman", 1e-3, z) < mean("polynomial", 1e-3, z));
    assert!(mean("kalman", 1e-3, du) < mean("polynomial", 1e-3, du));
    assert!(out.join("sweep.png").exists());
}

#[test]
fn equal_seeds_give_identical_files_and_other_seeds_do_not() {
    let (a, b, c) = (temp_dir("det-a"), temp_dir("det-b"), temp_dir("det-c"));
    for (dir, seed) in [(&a, "3"), (&b, "3"), (&c, "4")] {
        let o = cosim(&[
            "run",
            "--feedback",
            "polynomial",
            "--sigma",
            "1e-3",
            "--seed",
            seed,
            "--duration",
            "20",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(o.status.success());
    }
    let read = |d: &PathBuf| std::fs::read(d.join("trajectory.csv")).unwrap();
    assert_eq!(read(&a), read(&b));
    assert_ne!(read(&a), read(&c));
}

#[test]
fn delay_holds_the_initial_thrust_then_applies_old_commands() {
    let (a, b) = (temp_dir("delay-0"), temp_dir("delay-3"));
    for (dir, d) in [(&a, "0"), (&b, "3")] {
        assert!(cosim(&["run", "--delay-steps", d, "--duration", "10", "--out", dir.to_str().unwrap()])
            .status
            .success());
    }
    let (w0, w3) = (column(&a.join("trajectory.csv"), "w"), column(&b.join("trajectory.csv"), "w"));
    // With no thrust for three samples the buoyant vehicle rises faster at first.
    assert!(w3[3] < w0[3], "{} vs {}", w3[3], w0[3]);
    assert!(read_json(&b.join("summary.json"))["delay_steps"] == 3);
}

#[test]
fn invalid_input_exits_2_names_the_value_and_writes_nothing() {
    let cases: [(&str, &str); 6] = [
        ("[controller]\nNc = 100\n", "`Nc`"),
        ("[controller]\ndt = 0.0\n", "`dt`"),
        ("[controller]\nu_min = 12.0\n", "`u_min`"),
        ("[controller]\npoly_len_z = 2\n", "`poly_len_z`"),
        ("[controller]\nfeedback = \"observer\"\n", "observer"),
        ("[plant\nrho = 1000\n", "cannot read scenario"),
    ];
    for (i, (toml, needle)) in cases.iter().enumerate() {
        let dir = temp_dir(&format!("bad-{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        let scenario = dir.join("s.toml");
        std::fs::write(&scenario, toml).unwrap();
        let out = dir.join("out");
        for cmd in ["run", "sweep", "paper"] {
            let o = cosim(&[cmd, "--scenario", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{cmd} {toml}: {err}");
            assert!(err.contains(needle), "{cmd}: expected {needle} in {err}");
            assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
            assert!(!out.exists(), "{cmd} wrote output for invalid input");
        }
    }
    let out = temp_dir("bad-flag");
    for args in [
        vec!["run", "--feedback", "magic"],
        vec!["run", "--sigma", "-1"],
        vec!["run", "--duration", "0"],
        vec!["run", "--scenario", "/nonexistent/s.toml"],
        vec!["sweep", "--sigma", "1:0:1"],
    ] {
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = cosim(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(!out.exists());
    }
}

#[test]
fn via_fmu_without_the_fmus_is_a_clear_input_error() {
    let out = temp_dir("no-fmu");
    let o = cosim(&["run", "--via-fmu", "--fmu-dir", "/nonexistent/fmu", "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("Delphin2DepthPitch.fmu not found") && err.contains("cargo xtask fmus"), "{err}");
    assert!(!out.exists());
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn an_fmu_whose_binary_lacks_the_fmi_functions_is_refused_by_name_without_a_panic() {
    let fmus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu");
    assert!(fmus.join("Delphin2DepthPitch.fmu").exists(), "run `cargo xtask fmus` first (cargo xtask test does)");
    let dir = temp_dir("broken-fmu");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(fmus.join("MpcDepthPitch.fmu"), dir.join("MpcDepthPitch.fmu")).unwrap();
    // The plant FMU with a real shared library in its place that exports no FMI function.
    let mut original = zip::ZipArchive::new(std::fs::File::open(fmus.join("Delphin2DepthPitch.fmu")).unwrap()).unwrap();
    let mut broken = zip::ZipWriter::new(std::fs::File::create(dir.join("Delphin2DepthPitch.fmu")).unwrap());
    for i in 0..original.len() {
        let entry = original.by_index_raw(i).unwrap();
        if entry.name() == "binaries/linux64/Delphin2DepthPitch.so" {
            drop(entry);
            broken
                .start_file("binaries/linux64/Delphin2DepthPitch.so", zip::write::SimpleFileOptions::default())
                .unwrap();
            std::io::Write::write_all(&mut broken, &std::fs::read("/lib/x86_64-linux-gnu/libm.so.6").unwrap()).unwrap();
        } else {
            broken.raw_copy_file(entry).unwrap();
        }
    }
    broken.finish().unwrap();
    let out = dir.join("out");
    let o = cosim(&["run", "--via-fmu", "--fmu-dir", dir.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("does not export fmi2Instantiate, fmi2FreeInstance"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "files were written");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_report_states_the_scenario_that_ran() {
    let dir = temp_dir("report-scenario");
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("short.toml");
    std::fs::write(&scenario, "[run]\nduration = 12.0\n[controller]\nNp = 40\nNc = 4\nconstrained_moves = 4\n")
        .unwrap();
    let out = dir.join("paper");
    let o = cosim(&["paper", "--scenario", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Np = 40, Nc = 4, r_w = 4, dt = 0.1 s, 12 s runs"), "{}", &report[..400.min(report.len())]);
    assert!(report.contains("over t ≥ 3 s"));
    // In 12 s no filter design settles within the overshoot limit: said, not failed.
    assert!(report.contains("No design meets the smallest σ_z at σ_n = 1e-3"), "{report}");
    assert!(!out.join("fig7_tuned.csv").exists() && !out.join("tune/best.toml").exists());
    // The linear prediction of every study mode at every noise level, in the report and beside Fig. 6.
    assert!(report.contains("## The linear prediction (Fig. 6, dashed)"), "{report}");
    assert!(report.contains("| §IV-B (linear theory; the paper only simulates) |"), "{report}");
    let predicted = std::fs::read_to_string(out.join("fig6_predicted.csv")).unwrap();
    assert_eq!(predicted.lines().count(), 1 + 4 * 11, "{predicted}");
}

#[test]
fn a_seed_the_fmu_cannot_take_is_refused_on_every_path() {
    for via in [&[][..], &["--via-fmu"][..]] {
        let out = temp_dir("bigseed");
        let mut args = vec!["run", "--seed", "3000000000", "--duration", "1", "--out", out.to_str().unwrap()];
        args.extend_from_slice(via);
        let o = cosim(&args);
        assert_eq!(o.status.code(), Some(2), "{via:?}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stderr).contains("`seed`"), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(!out.exists());
    }
}

/// `applied.csv`: (t, T_vf, sent) of each change of the command the plant flies.
fn applied(dir: &Path) -> Vec<(f64, f64, i64)> {
    let mut r = csv::Reader::from_path(dir.join("applied.csv")).unwrap();
    r.records()
        .map(|rec| rec.unwrap())
        .map(|r| (r[0].parse().unwrap(), r[1].parse().unwrap(), r[3].parse().unwrap()))
        .collect()
}

fn run_ok(args: &[&str], out: &Path) {
    let o = cosim(&[args, &["--out", out.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_network_delay_of_one_sample_is_delay_steps_1_bit_for_bit() {
    let (seconds, samples) = (temp_dir("delay-seconds"), temp_dir("delay-samples"));
    let base = ["run", "--feedback", "polynomial", "--sigma", "1e-3", "--duration", "30"];
    run_ok(&[&base[..], &["--delay", "0.1"]].concat(), &seconds);
    run_ok(&[&base[..], &["--delay-steps", "1"]].concat(), &samples);
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    assert!(read(&seconds, "trajectory.csv") == read(&samples, "trajectory.csv"));
    assert!(read(&seconds, "applied.csv") == read(&samples, "applied.csv"));
    // Every command acts from the next sample on, for a whole period.
    let changes = applied(&seconds);
    assert_eq!(changes.len(), 300, "u_start, then the commands of samples 0 … 298");
    for (i, (t, _, sent)) in changes.iter().enumerate().skip(1) {
        assert_eq!((*t, *sent), (i as f64 * 0.1, i as i64 - 1));
    }
}

#[test]
fn half_a_sample_of_delay_switches_the_thrust_half_way_through_each_period() {
    let out = temp_dir("delay-half");
    run_ok(&["run", "--feedback", "polynomial", "--sigma", "1e-3", "--duration", "20", "--delay", "0.05"], &out);
    let commands = column(&out.join("trajectory.csv"), "T_vf");
    let changes = applied(&out);
    assert_eq!(changes[0], (0.0, 0.0, -1), "u_start until the first command arrives");
    assert_eq!(changes.len(), 201);
    for (k, (t, thrust, sent)) in changes.iter().skip(1).enumerate() {
        // The command of sample k takes effect at t_k + 0.05 s, the very command computed.
        assert!((t - (k as f64 * 0.1 + 0.05)).abs() < 1e-12, "sample {k} at {t}");
        assert_eq!((*thrust, *sent), (commands[k], k as i64));
    }
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_lossy_jittery_network_gives_the_same_bits_in_process_and_through_both_fmi_versions() {
    let fmus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu");
    assert!(fmus.join("fmi3/MpcDepthPitch.fmu").exists(), "run `cargo xtask fmus` first (cargo xtask test does)");
    let args = [
        "run",
        "--feedback",
        "kalman",
        "--sigma",
        "1e-3",
        "--duration",
        "30",
        "--delay",
        "0.03",
        "--jitter",
        "0.2",
        "--jitter-kind",
        "exponential",
        "--loss",
        "0.2",
        "--burst",
        "3",
        "--network-seed",
        "4",
    ];
    let dirs = [temp_dir("net-in-process"), temp_dir("net-fmi2"), temp_dir("net-fmi3")];
    run_ok(&args, &dirs[0]);
    for (dir, fmi) in [(&dirs[1], "2"), (&dirs[2], "3")] {
        let via = ["--via-fmu", "--fmi", fmi, "--fmu-dir"];
        let fmu_dir = if fmi == "2" { fmus.clone() } else { fmus.join("fmi3") };
        run_ok(&[&args[..], &via, &[fmu_dir.to_str().unwrap()]].concat(), dir);
    }
    for file in ["trajectory.csv", "applied.csv", "network.json"] {
        let first = std::fs::read(dirs[0].join(file)).unwrap();
        for d in &dirs[1..] {
            assert!(std::fs::read(d.join(file)).unwrap() == first, "{file} differs in {}", d.display());
        }
    }
    // The network did what it was told: some commands lost, some overtaken and dropped.
    let counts = read_json(&dirs[0].join("network.json"));
    let (sent, lost, stale) =
        (counts["sent"].as_u64().unwrap(), counts["lost"].as_u64().unwrap(), counts["stale"].as_u64().unwrap());
    assert_eq!(sent, 300);
    assert!((30..=95).contains(&lost), "lost {lost} of 300 at a loss of 0.2");
    assert!(stale > 0, "exponential jitter of twice the period reorders some commands");
    let changes = applied(&dirs[0]);
    assert_eq!(changes.len() as u64, 1 + sent - lost - stale - counts["in_flight"].as_u64().unwrap());
    assert!(changes.windows(2).all(|w| w[1].0 >= w[0].0 && w[1].2 > w[0].2), "newest first, in time order");
}

#[test]
fn an_invalid_network_in_a_scenario_file_is_refused_with_its_setting_named() {
    for (line, name) in [("loss = 1.0", "loss"), ("delay = -0.1", "delay"), ("burst = 0.5", "burst")] {
        let dir = temp_dir(&format!("bad-net-{name}"));
        std::fs::create_dir_all(&dir).unwrap();
        let scenario = dir.join("s.toml");
        std::fs::write(&scenario, format!("[run.network]\n{line}\n")).unwrap();
        let out = dir.join("out");
        let o = cosim(&[
            "run",
            "--scenario",
            scenario.to_str().unwrap(),
            "--duration",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{line}");
        assert!(String::from_utf8_lossy(&o.stderr).contains(&format!("`{name}`")), "{line}");
        assert!(!out.exists(), "nothing written");
    }
}

/// A bad value of each flag the two programs share (and of cosim's own checked ones): clap
/// refuses it, exit status 2, with the flag named, before anything is written.
#[test]
fn a_bad_value_of_each_shared_flag_exits_2_with_the_flag_named_and_writes_nothing() {
    let shared = [
        ("--delay", "-0.1"),
        ("--delay", "3601"),
        ("--jitter", "nan"),
        ("--jitter-kind", "gaussian"),
        ("--loss", "1"),
        ("--burst", "0.5"),
        ("--network-seed", "x"),
        ("--sigma", "-1"),
        ("--duration", "0"),
        ("--feedback", "magic"),
        ("--qp-solver", "simplex"),
        ("--out", ""),
    ];
    let sweep_only = [
        ("--sigma", "1:0:1"),
        ("--sigma", "0:1"),
        ("--loss", "0,1"),
        ("--seeds", "0"),
        ("--compensation", "sometimes"),
        ("--delay-steps", "-1"),
        ("--feedback", "difference,magic"),
    ];
    let margin_only =
        [("--seeds", "0"), ("--bound", "0"), ("--resolution", "-1"), ("--max-delay", "3601"), ("--compensation", "x")];
    let predict_only = [
        ("--sigma", "-1"),
        ("--feedback", "magic"),
        ("--delay-steps", "201"),
        ("--max-delay-steps", "201"),
        ("--compensation", "x"),
        ("--tune-kalman", "0"),
        ("--out", ""),
    ];
    let cases = shared
        .iter()
        .map(|f| ("run", f))
        .chain(shared.iter().map(|f| ("sweep", f)))
        .chain(sweep_only.iter().map(|f| ("sweep", f)))
        .chain(margin_only.iter().map(|f| ("margin", f)))
        .chain(predict_only.iter().map(|f| ("predict", f)))
        .chain([("tune-filter", &("--len-z", "0:3")), ("bench", &("--passes", "0"))]);
    for (i, (command, (flag, value))) in cases.enumerate() {
        let out = temp_dir(&format!("bad-shared-{i}"));
        let value_flag = format!("{flag}={value}");
        let args: Vec<&str> = if *flag == "--out" {
            vec![command, &value_flag]
        } else {
            vec![command, &value_flag, "--out", out.to_str().unwrap()]
        };
        let o = cosim(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?} names {flag}: {err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

#[test]
fn the_old_spellings_still_work_with_a_note_and_give_the_same_files() {
    let base = ["sweep", "--feedback", "full-state", "--sigma", "0", "--seeds", "1", "--duration", "5"];
    let (old, new) = (temp_dir("old-compensate"), temp_dir("new-compensation"));
    let o = cosim(&[&base[..], &["--delay-steps", "2", "--compensate", "--out", old.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let note = String::from_utf8_lossy(&o.stderr);
    assert!(note.contains("`--compensate` is deprecated") && note.contains("--compensation both"), "{note}");
    run_ok(&[&base[..], &["--delay-steps", "2", "--compensation", "both"]].concat(), &new);
    let sweep = |d: &Path| std::fs::read(d.join("sweep.csv")).unwrap();
    assert_eq!(sweep(&old), sweep(&new));
    assert_eq!(sweep(&new).iter().filter(|b| **b == b'\n').count(), 1 + 2, "with and without compensation");
    // margin's `--compensate false` is `--compensation off`.
    let margin = ["margin", "--feedback", "full-state", "--sigma", "0", "--seeds", "1", "--duration", "10"];
    let margin = [&margin[..], &["--max-delay", "0.5", "--resolution", "0.25"]].concat();
    let (old, new) = (temp_dir("old-margin"), temp_dir("new-margin"));
    let o = cosim(&[&margin[..], &["--compensate", "false", "--out", old.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--compensation off"));
    run_ok(&[&margin[..], &["--compensation", "off"]].concat(), &new);
    let csv = |d: &Path| std::fs::read(d.join("margin.csv")).unwrap();
    assert_eq!(csv(&old), csv(&new));
    assert_eq!(csv(&new).iter().filter(|b| **b == b'\n').count(), 1 + 1, "one row: without compensation");
    // The old and the new name together are refused.
    let o = cosim(&["sweep", "--compensate", "--compensation", "off", "--out", old.join("x").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_sweep_over_burst_lengths_has_a_burst_column_and_a_row_for_each() {
    let out = temp_dir("sweep-bursts");
    let args = ["sweep", "--feedback", "full-state", "--sigma", "0", "--seeds", "1", "--duration", "5"];
    run_ok(&[&args[..], &["--loss", "0.3", "--burst", "1,4", "--network-seed", "2"]].concat(), &out);
    let mut r = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header.last().map(String::as_str), Some("burst"), "{header:?}");
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    let bursts: Vec<&str> = rows.iter().map(|r| &r[header.len() - 1]).collect();
    assert_eq!(bursts, ["1.0", "4.0"]);
    assert_ne!(&rows[0][3], &rows[1][3], "bursts of 4 lose other commands than single losses");
}

#[test]
fn margin_writes_a_row_per_mode_noise_and_compensation_with_a_bracket_of_the_resolution() {
    let out = temp_dir("margin");
    let o = cosim(&[
        "margin",
        "--feedback",
        "full-state,kalman",
        "--sigma",
        "0,1e-3",
        "--seeds",
        "1",
        "--duration",
        "40",
        "--resolution",
        "0.05",
        "--bound",
        "0.05",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("margin.png").exists());
    let mut r = csv::Reader::from_path(out.join("margin.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(&header[..5], ["feedback", "sigma_noise", "compensated", "margin", "fails_at"]);
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 2 * 2 * 2);
    for row in &rows {
        let margin: f64 = row[3].parse().unwrap();
        if !row[4].is_empty() {
            let fails_at: f64 = row[4].parse().unwrap();
            assert!(fails_at > margin && fails_at - margin <= 0.05 + 1e-12, "{row:?}");
        }
    }
    // Without compensation about a second and a half of delay breaks the noise-free loop.
    let margin_of = |mode: &str, comp: &str| -> f64 {
        rows.iter().find(|r| &r[0] == mode && &r[1] == "0.0" && &r[2] == comp).unwrap()[3].parse().unwrap()
    };
    assert!((1.0..2.0).contains(&margin_of("full-state", "false")));
    assert!(rows.iter().all(|r| &r[5] == "true"), "every case meets a 5 cm bound without delay");
}

#[test]
fn a_sweep_over_network_delays_has_its_one_sample_row_equal_to_delay_steps_1() {
    let (net, steps) = (temp_dir("sweep-delay"), temp_dir("sweep-steps"));
    let base = ["sweep", "--feedback", "polynomial", "--sigma", "1e-3", "--seeds", "2", "--duration", "30"];
    run_ok(&[&base[..], &["--delay", "0,0.05,0.1"]].concat(), &net);
    run_ok(&[&base[..], &["--delay-steps", "1"]].concat(), &steps);
    let rows = |d: &Path| -> Vec<csv::StringRecord> {
        csv::Reader::from_path(d.join("sweep.csv")).unwrap().records().map(|r| r.unwrap()).collect()
    };
    let (net_rows, step_rows) = (rows(&net), rows(&steps));
    assert_eq!(net_rows.len(), 6);
    let one_sample: Vec<&csv::StringRecord> = net_rows.iter().filter(|r| &r[9] == "0.1").collect();
    assert_eq!(one_sample.len(), 2);
    for (a, b) in one_sample.iter().zip(&step_rows) {
        // feedback … sigma_du, as written (the shortest form that reads back to the same bits).
        assert_eq!(&a.iter().take(6).collect::<Vec<_>>(), &b.iter().take(6).collect::<Vec<_>>());
    }
    // A sweep without a network keeps the columns it always had.
    let header = csv::Reader::from_path(steps.join("sweep.csv")).unwrap().headers().unwrap().clone();
    assert_eq!(header.len(), 9);
}

/// `cosim predict` writes both files, one row a mode and σ_n and one a delay, and refuses
/// a scenario it cannot linearise the same way a run does.
#[test]
fn predict_writes_a_row_per_mode_and_noise_level_and_per_delay() {
    let out = temp_dir("predict");
    let o = cosim(&[
        "predict",
        "--feedback",
        "difference,kalman",
        "--sigma",
        "1e-4,1e-3",
        "--delay-steps",
        "0,5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = std::fs::read_to_string(out.join("predict.csv")).unwrap();
    let lines: Vec<&str> = rows.lines().collect();
    assert_eq!(lines.len(), 1 + 2 * 2, "{rows}");
    assert!(lines[0].starts_with("feedback,sigma_n,sigma_z,sigma_theta,sigma_du,sigma_z_noise,"), "{}", lines[0]);
    assert!(lines[1].starts_with("difference,0.0001,"), "{}", lines[1]);
    assert!(lines[4].starts_with("kalman,0.001,"), "{}", lines[4]);
    let delays = std::fs::read_to_string(out.join("predict_delays.csv")).unwrap();
    assert_eq!(delays.lines().count(), 1 + 2 * 2 * 2 * 2, "{delays}");
    // A scenario the linear loop cannot stand for: exit 2, the setting named, nothing written.
    for (i, (text, name)) in
        [("[run]\ntheta_ref = 0.1\n", "theta_ref"), ("[run]\ndelay_steps = 300\n", "delay_steps")].iter().enumerate()
    {
        let dir = temp_dir(&format!("predict-refused-{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        let scenario = dir.join("s.toml");
        std::fs::write(&scenario, text).unwrap();
        let out = dir.join("out");
        let o = cosim(&["predict", "--scenario", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(name), "{text}: {err}");
        assert!(!out.exists(), "{text}: wrote {}", out.display());
    }
}
