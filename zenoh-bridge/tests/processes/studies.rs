//! The latency studies (lock-step and real time, sharded and merged, resumed), fleets and foreign
//! FMUs as processes, against `cosim` and against the virtual-time prediction.

use super::*;

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn the_study_shows_latency_degrading_control_and_compensation_recovering_it() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("study", |t| t);
    let out = temp("study");
    ok(bridge()
        .args([
            "study",
            "--system",
            sys.to_str().unwrap(),
            "--delay",
            "0,1.5",
            "--sigma",
            "0",
            "--seeds",
            "1",
            "--port-offset",
            "16",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap());
    std::fs::remove_file(sys).unwrap();
    let mut r = csv_rows(&out.join("study.csv"));
    r.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let sigma_z = |latency: f64, comp: bool| r.iter().find(|x| x.0 == latency && x.1 == comp).unwrap().2;
    // 1.5 s of command latency (15 samples) wrecks the uncompensated loop; predicting over
    // the commands in flight brings it most of the way back.
    assert!(sigma_z(1.5, false) > 100.0 * sigma_z(0.0, false), "{r:?}");
    assert!(sigma_z(1.5, true) < 0.1 * sigma_z(1.5, false), "{r:?}");
    // Without latency the study's run is the in-process run of the same scenario.
    let c = temp("study-cosim");
    ok(cosim()
        .args(["run", "--feedback", "polynomial", "--sigma", "0", "--seed", "0", "--out", c.to_str().unwrap()])
        .output()
        .unwrap());
    let in_process = json(&c.join("summary.json"))["sigma_z"].as_f64().unwrap();
    assert_eq!(sigma_z(0.0, false), in_process, "{r:?}");
    assert!(out.join("study.png").exists());
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_lock_step_study_with_fractional_delay_jitter_and_bursts_is_cosim_bit_for_bit() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("net-study", |t| t);
    let out = temp("net-study");
    ok(bridge()
        .args(["study", "--system", sys.to_str().unwrap(), "--duration", "20", "--delay", "0.05"])
        .args(["--jitter", "0.1", "--jitter-kind", "exponential", "--loss", "0.1", "--burst", "2"])
        .args(["--sigma", "1e-3", "--seeds", "1", "--port-offset", "19", "--out", out.to_str().unwrap()])
        .output()
        .unwrap());
    std::fs::remove_file(sys).unwrap();
    let r = csv_rows(&out.join("study.csv"));
    assert_eq!(r.len(), 2, "{r:?}");
    // The study's network draws come from the run's seed: cosim run with the same network.
    let c = temp("net-study-cosim");
    ok(cosim()
        .args(["run", "--feedback", "polynomial", "--sigma", "1e-3", "--seed", "0", "--duration", "20"])
        .args(["--delay", "0.05", "--jitter", "0.1", "--jitter-kind", "exponential", "--loss", "0.1", "--burst", "2"])
        .args(["--network-seed", "0", "--out", c.to_str().unwrap()])
        .output()
        .unwrap());
    let in_process = json(&c.join("summary.json"))["sigma_z"].as_f64().unwrap();
    let uncompensated = r.iter().find(|x| !x.1).unwrap().2;
    assert_eq!(uncompensated, in_process, "{r:?}");
    // No real-time comparison in virtual time: the runs are the prediction.
    assert!(!out.join("validation.csv").exists());
}

/// `zenoh-bridge run` of `examples/fleet.toml` with `count` vehicles for `duration` seconds,
/// into a folder of its own: the folder and the run's output.
fn run_fleet(count: usize, tag: &str, duration: &str) -> (PathBuf, std::process::Output) {
    let sys = root().join(format!("target/test-systems/{}-{tag}.toml", std::process::id()));
    let text = std::fs::read_to_string(root().join("examples/fleet.toml"))
        .unwrap()
        .replace("\"../target/fmu/", "\"../fmu/")
        .replace("count = 8", &format!("count = {count}"));
    std::fs::write(&sys, text).unwrap();
    let out = temp(tag);
    let o = ok(bridge()
        .args(["run", "--system", sys.to_str().unwrap(), "--duration", duration, "--out", out.to_str().unwrap()])
        .output()
        .unwrap());
    std::fs::remove_file(&sys).unwrap();
    (out, o)
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_fleet_without_endpoints_meets_and_each_vehicle_is_its_own_cosim_run_bit_for_bit() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (out, o) = run_fleet(3, "fleet", "30");
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("the system file names no endpoints") && said.contains("6 nodes in 2 processes"), "{said}");
    // Six nodes, two processes (the plants in one, the controllers in the other).
    let pids: Vec<(String, u32)> =
        serde_json::from_str(&std::fs::read_to_string(out.join("pids.json")).unwrap()).unwrap();
    assert_eq!(pids.len(), 6);
    assert_eq!(pids.iter().map(|p| p.1).collect::<std::collections::BTreeSet<_>>().len(), 2);
    // Vehicle i: seed i, σ_n spread from 0 to 1e-3; each equals cosim run of the same.
    for (i, sigma) in [(0, "0"), (1, "0.0005"), (2, "0.001")] {
        let c = temp(&format!("fleet-cosim-{i}"));
        ok(cosim()
            .args(["run", "--feedback", "kalman", "--sigma", sigma, "--seed", &i.to_string(), "--duration", "30"])
            .args(["--out", c.to_str().unwrap()])
            .output()
            .unwrap());
        let vehicle = out.join(format!("vehicles/vehicle{i}"));
        for f in ["trajectory.csv", "summary.json"] {
            assert!(
                std::fs::read(c.join(f)).unwrap() == std::fs::read(vehicle.join(f)).unwrap(),
                "vehicle{i}/{f} differs from cosim run"
            );
        }
    }
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 4, "{summary}");
    assert!(summary.starts_with("vehicle,sigma_noise,seed,sigma_z"), "{summary}");
    let lat = json(&out.join("latency.json"));
    assert_eq!(lat["vehicles"].as_object().unwrap().len(), 3, "{lat}");
    assert_eq!(lat["samples"], 900);
}

/// A lock-step fleet of 256 vehicles (512 nodes in two processes) starts and finishes: each
/// node waits at start only for the nodes it is wired with and the recorder, and a lock-step
/// wait sends the node's last sample again while it is silent. Vehicle 0 is `cosim run` of its
/// own parameters bit for bit; no sample is missing.
#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_lockstep_fleet_of_256_vehicles_starts_and_finishes() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (out, o) = run_fleet(256, "fleet256", "5");
    assert!(String::from_utf8_lossy(&o.stderr).contains("512 nodes in 2 processes"));
    let lat = json(&out.join("latency.json"));
    assert_eq!(lat["samples"], 256 * 50, "{lat}");
    assert_eq!(lat["gaps"].as_array().unwrap().len(), 0);
    assert_eq!(lat["reports_missing"].as_array().unwrap().len(), 0);
    assert_eq!(lat["vehicles"].as_object().unwrap().len(), 256);
    let c = temp("fleet256-cosim");
    ok(cosim()
        .args(["run", "--feedback", "kalman", "--sigma", "0", "--seed", "0", "--duration", "5"])
        .args(["--out", c.to_str().unwrap()])
        .output()
        .unwrap());
    for f in ["trajectory.csv", "summary.json"] {
        assert!(
            std::fs::read(c.join(f)).unwrap() == std::fs::read(out.join("vehicles/vehicle0").join(f)).unwrap(),
            "vehicle0/{f} differs from cosim run"
        );
    }
}

/// A process that hosts 64 nodes runs them as tasks on one pool of a thread a core: its
/// threads at their most, counted by the process from /proc/self/task while its nodes ran, are
/// the pool's, Zenoh's runtime's and the main thread, however many nodes.
#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_process_of_64_nodes_has_a_thread_a_core_besides_zenoh() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (out, _) = run_fleet(64, "fleet64", "3");
    let cores = std::thread::available_parallelism().unwrap().get() as u64;
    for node in ["plant0", "controller0"] {
        let report = json(&out.join(format!("{node}.report.json")));
        let used = &report["process"];
        assert_eq!(used["cores"], cores, "{used}");
        assert_eq!(used["pool_threads"], cores, "{node}: {used}");
        let zenoh = used["zenoh_threads"].as_u64().unwrap();
        assert!(zenoh > 0, "{node}: no Zenoh runtime thread seen: {used}");
        let threads = used["threads"].as_u64().unwrap();
        assert!(threads <= cores + zenoh + 1, "{node}: {threads} threads for 64 nodes: {used}");
        assert!(used["peak_rss"].as_u64().unwrap() > 0, "{used}");
    }
    let lat = json(&out.join("latency.json"));
    assert_eq!(lat["samples"], 64 * 30, "{lat}");
    assert_eq!(lat["gaps"].as_array().unwrap().len(), 0);
}

/// (latency, compensated, sigma_z) of each study.csv row.
fn csv_rows(path: &Path) -> Vec<(f64, bool, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (l, c, z) = (col("latency"), col("compensated"), col("sigma_z"));
    lines
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            (f[l].parse().unwrap(), f[c] == "true", f[z].parse().unwrap())
        })
        .collect()
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn any_fmu_can_be_a_node_and_is_recorded_by_name() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // One node, not the Delphin2 loop: the plant FMU under another name, thrusts held constant.
    let sys = root().join(format!("target/test-systems/{}-single.toml", std::process::id()));
    std::fs::create_dir_all(sys.parent().unwrap()).unwrap();
    std::fs::write(
        &sys,
        "prefix = \"lab/single\"\nstep = 0.1\nduration = 10.0\n\
         [nodes.vehicle]\nfmu = \"../fmu/Delphin2DepthPitch.fmu\"\nlisten = [\"tcp/127.0.0.1:7464\"]\n\
         inputs = { T_vf = 3.0, T_vr = 2.0 }\n[recorder]\nconnect = [\"tcp/127.0.0.1:7464\"]\n",
    )
    .unwrap();
    let out = temp("single");
    ok(bridge().args(["run", "--system", sys.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap());
    std::fs::remove_file(sys).unwrap();
    let text = std::fs::read_to_string(out.join("vehicle.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "seq,t,stamp_ns,received_ns,q,theta,theta_meas,w,z,z_meas");
    assert_eq!(lines.count(), 101);
    assert!(!out.join("trajectory.csv").exists());
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_sharded_study_merges_into_the_single_one_and_a_finished_one_resumes_to_itself() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("shards", |t| t);
    let dir = temp("study-shards");
    let study = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "study",
            "--system",
            sys.to_str().unwrap(),
            "--delay",
            "0,0.5",
            "--sigma",
            "1e-3",
            "--seeds",
            "1",
            "--duration",
            "10",
            "--port-offset",
            "17",
        ];
        args.extend(extra);
        args.extend(["--out", out.to_str().unwrap()]);
        ok(bridge().args(&args).output().unwrap())
    };
    let single = dir.join("single");
    study(&single, &[]);
    let shards = [dir.join("s0"), dir.join("s1")];
    study(&shards[0], &["--shard", "0/2"]);
    study(&shards[1], &["--shard", "1/2"]);
    let merged = dir.join("merged");
    ok(bridge()
        .args(["merge", shards[0].to_str().unwrap(), shards[1].to_str().unwrap(), "--out", merged.to_str().unwrap()])
        .output()
        .unwrap());
    for f in ["study.csv", "study.png"] {
        assert!(std::fs::read(merged.join(f)).unwrap() == std::fs::read(single.join(f)).unwrap(), "{f} differs");
    }
    // A finished study resumed runs nothing and writes the same files.
    let before = std::fs::read(single.join("study.csv")).unwrap();
    let o = study(&single, &["--resume"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("0 runs done"), "{}", String::from_utf8_lossy(&o.stdout));
    assert_eq!(std::fs::read(single.join("study.csv")).unwrap(), before);
    // One shard alone is not the study.
    let o = bridge()
        .args(["merge", shards[0].to_str().unwrap(), "--out", dir.join("partial").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("cells are missing"));
    std::fs::remove_file(sys).unwrap();
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_real_time_study_lands_within_its_spread_of_the_virtual_time_prediction() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("rt-study", |t| t.replace("feedback = \"polynomial\"", "feedback = \"kalman\""));
    let out = temp("rt-study");
    ok(bridge()
        .args(["study", "--system", sys.to_str().unwrap(), "--mode", "realtime", "--speed", "10", "--duration", "20"])
        .args(["--delay", "0.05", "--jitter", "0.1", "--loss", "0.1", "--sigma", "1e-3", "--seeds", "3"])
        .args(["--port-offset", "18", "--out", out.to_str().unwrap()])
        .output()
        .unwrap());
    std::fs::remove_file(sys).unwrap();
    let table = |name: &str| {
        let text = std::fs::read_to_string(out.join(name)).unwrap();
        let mut lines = text.lines().map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>());
        let header = lines.next().unwrap();
        lines
            .map(|r| header.iter().cloned().zip(r).collect::<std::collections::BTreeMap<String, String>>())
            .collect::<Vec<_>>()
    };
    let runs = table("study.csv");
    assert_eq!(runs.len(), 6, "3 seeds × 2 compensation");
    // Every run lost commands to the network (10 % of 200) and has its virtual-time twin.
    assert!(runs.iter().all(|r| r["lost"].parse::<u64>().unwrap() > 0 && !r["virtual_sigma_z"].is_empty()), "{runs:?}");
    // Each setting's real-time mean lies within its run-to-run spread of the prediction.
    let settings = table("validation.csv");
    assert_eq!(settings.len(), 2, "{settings:?}");
    for s in &settings {
        assert_eq!(s["runs"], "3");
        assert!(s["within_z"] == "true" && s["within_du"] == "true", "{s:?}");
    }
    for f in ["study.png", "validation.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
}
