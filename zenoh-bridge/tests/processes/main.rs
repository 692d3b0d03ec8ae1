//! Real processes on loopback: `zenoh-bridge run` and `node` against `cosim run`, faults,
//! injected loss, authentication. Each test has its own ports; they run one at a time so
//! the real-time ones have the machine to themselves.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;
use std::time::{Duration, Instant};

static SERIAL: Mutex<()> = Mutex::new(());

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn bridge() -> Command {
    Command::new(env!("CARGO_BIN_EXE_zenoh-bridge"))
}

/// `zenoh-bridge run` of `sys` in real time at `speed` for `duration` simulated seconds, on ports
/// offset by `port_offset`, into `out`.
fn realtime_run(sys: &Path, speed: &str, duration: &str, port_offset: &str, out: &Path) -> Command {
    let mut c = bridge();
    c.args(["run", "--system", sys.to_str().unwrap(), "--mode", "realtime", "--speed", speed, "--duration", duration])
        .args(["--port-offset", port_offset, "--out", out.to_str().unwrap()]);
    c
}

fn cosim() -> Command {
    Command::new(Path::new(env!("CARGO_BIN_EXE_zenoh-bridge")).with_file_name("cosim"))
}

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("zb-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The example system with `edit` applied to its text, written under target/ (never into the
/// source tree) with its FMU paths made relative to the new place.
fn system(name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    assert!(
        root().join("target/fmu/Delphin2DepthPitch.fmu").exists(),
        "run `cargo xtask fmus` first (cargo xtask test does)"
    );
    let text = std::fs::read_to_string(root().join("examples/closed_loop.toml"))
        .unwrap()
        .replace("\"../target/fmu/", "\"../fmu/");
    let dir = root().join("target/test-systems");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{}-{name}.toml", std::process::id()));
    std::fs::write(&path, edit(text)).unwrap();
    path
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn lockstep_equals_cosim_bit_for_bit_with_and_without_delay() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (delay, offset) in [(0, 10), (3, 11)] {
        let sys = system(&format!("lockstep-{delay}"), |t| {
            t.replace("delay_steps = 0 }", &format!("delay_steps = {delay} }}"))
        });
        let (z, c) = (temp(&format!("z{delay}")), temp(&format!("c{delay}")));
        ok(bridge()
            .args([
                "run",
                "--system",
                sys.to_str().unwrap(),
                "--port-offset",
                &offset.to_string(),
                "--out",
                z.to_str().unwrap(),
            ])
            .output()
            .unwrap());
        ok(cosim()
            .args([
                "run",
                "--feedback",
                "polynomial",
                "--sigma",
                "1e-3",
                "--seed",
                "0",
                "--delay-steps",
                &delay.to_string(),
                "--out",
                c.to_str().unwrap(),
            ])
            .output()
            .unwrap());
        let (a, b) =
            (std::fs::read(z.join("trajectory.csv")).unwrap(), std::fs::read(c.join("trajectory.csv")).unwrap());
        if delay == 0 {
            // The example system is the golden polynomial case (tests/golden/cases.txt).
            let golden = std::fs::read(root().join("tests/golden/polynomial_sigma_1e-3_seed_0.csv")).unwrap();
            assert!(a == golden, "the lock-step trajectory differs from tests/golden/polynomial_sigma_1e-3_seed_0.csv");
        }
        assert!(a == b, "delay {delay}: the Zenoh lock-step trajectory differs from cosim run");
        let (sa, sb) = (json(&z.join("summary.json")), json(&c.join("summary.json")));
        assert_eq!(sa, sb);
        let lat = json(&z.join("latency.json"));
        assert_eq!(lat["lost"], 0);
        assert_eq!(lat["samples"], 1200);
        // Every sample of both nodes is in the record with its sequence number.
        let samples = std::fs::read_to_string(z.join("samples.csv")).unwrap();
        assert_eq!(samples.lines().filter(|l| l.starts_with("plant,")).count(), 1201);
        assert_eq!(samples.lines().filter(|l| l.starts_with("controller,")).count(), 1201);
        std::fs::remove_file(sys).unwrap();
    }
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_node_hosts_either_fmi_version_and_the_lock_step_run_stays_golden() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    assert!(root().join("target/fmu/fmi3/MpcDepthPitch.fmu").exists(), "run `cargo xtask fmus` first");
    let golden = std::fs::read(root().join("tests/golden/polynomial_sigma_1e-3_seed_0.csv")).unwrap();
    // Both nodes FMI 3.0, then a mixed pair: each node loads whatever version its FMU is.
    let mut converged = Vec::new();
    for (name, plant, controller, offset) in [("fmi3", "fmi3/", "fmi3/", 19), ("mixed", "fmi3/", "", 20)] {
        let sys = system(name, |t| {
            t.replace("\"../fmu/Delphin2DepthPitch.fmu\"", &format!("\"../fmu/{plant}Delphin2DepthPitch.fmu\""))
                .replace("\"../fmu/MpcDepthPitch.fmu\"", &format!("\"../fmu/{controller}MpcDepthPitch.fmu\""))
        });
        assert!(std::fs::read_to_string(&sys).unwrap().contains("fmi3/"), "{name}: the system names the FMI 3.0 FMUs");
        let out = temp(name);
        ok(bridge()
            .args(["run", "--system", sys.to_str().unwrap(), "--port-offset", &offset.to_string()])
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap());
        let trajectory = std::fs::read(out.join("trajectory.csv")).unwrap();
        assert!(trajectory == golden, "{name}: the lock-step trajectory differs from the golden file");
        // qp_converged travels as 1 or 0 from a Boolean (FMI 3.0) as from an Integer (FMI 2.0).
        let record = std::fs::read_to_string(out.join("controller.csv")).unwrap();
        let mut lines = record.lines();
        let column = lines.next().unwrap().split(',').position(|h| h == "qp_converged").expect("a qp_converged column");
        let flags: Vec<String> = lines.map(|l| l.split(',').nth(column).unwrap().to_string()).collect();
        assert_eq!(flags.len(), 1201, "{name}");
        assert!(flags.iter().all(|f| f == "1" || f == "0"), "{name}: {flags:?}");
        converged.push(flags);
        std::fs::remove_file(sys).unwrap();
    }
    assert_eq!(converged[0], converged[1], "qp_converged from the FMI 3.0 and the FMI 2.0 controller");
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_virtual_time_network_on_the_lock_step_nodes_is_cosim_bit_for_bit() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let network =
        r#"network = { delay = 0.03, jitter = 0.2, jitter_kind = "exponential", loss = 0.2, burst = 3.0, seed = 4 }"#;
    let sys = system("network", |t| {
        t.replace("receive = { delay_steps = 0 }", &format!("receive = {{ delay_steps = 0, {network} }}"))
            .replace("duration = 120.0", "duration = 30.0")
    });
    let (z, c) = (temp("net-z"), temp("net-c"));
    ok(bridge()
        .args(["run", "--system", sys.to_str().unwrap(), "--port-offset", "21", "--out", z.to_str().unwrap()])
        .output()
        .unwrap());
    ok(cosim()
        .args(["run", "--feedback", "polynomial", "--sigma", "1e-3", "--seed", "0", "--duration", "30"])
        .args(["--delay", "0.03", "--jitter", "0.2", "--jitter-kind", "exponential", "--loss", "0.2"])
        .args(["--burst", "3", "--network-seed", "4", "--out", c.to_str().unwrap()])
        .output()
        .unwrap());
    let (a, b) = (std::fs::read(z.join("trajectory.csv")).unwrap(), std::fs::read(c.join("trajectory.csv")).unwrap());
    assert!(a == b, "the lock-step trajectory with a network differs from cosim run's");
    assert_eq!(json(&z.join("summary.json")), json(&c.join("summary.json")));
    // The plant node says what the network did, and it is what cosim counted.
    let counts = json(&c.join("network.json"));
    let report = std::fs::read_to_string(z.join("plant.report.json")).unwrap_or_default();
    let said = format!(
        "{} sent, {} lost, {} stale, {} in flight",
        counts["sent"], counts["lost"], counts["stale"], counts["in_flight"]
    );
    assert!(
        report.contains(&said)
            || std::fs::read_dir(&z)
                .unwrap()
                .any(|f| { std::fs::read_to_string(f.unwrap().path()).is_ok_and(|t| t.contains(&said)) }),
        "no report says `{said}`"
    );
    std::fs::remove_file(sys).unwrap();
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn realtime_at_speed_10_loses_nothing_and_reports_latency() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("realtime", |t| t);
    let out = temp("rt");
    let start = Instant::now();
    ok(realtime_run(&sys, "10", "30", "12", &out).output().unwrap());
    // Paced by the wall clock: 30 s at speed 10 take at least 3 s.
    assert!(start.elapsed() >= Duration::from_secs(3));
    let lat = json(&out.join("latency.json"));
    assert_eq!(lat["lost"], 0, "{lat}");
    assert_eq!(lat["samples"], 300);
    // Orders, not wall-clock bounds a loaded machine can miss (the figures are benchmarks).
    let figures: Vec<f64> = ["p50", "p90", "p99", "max"].iter().map(|k| lat[*k].as_f64().unwrap()).collect();
    assert!(figures[0] > 0.0 && figures.windows(2).all(|w| w[0] <= w[1]), "{lat}");
    let s = json(&out.join("summary.json"));
    assert!(s["z_final"].as_f64().unwrap() > 0.8, "{s}");
    std::fs::remove_file(sys).unwrap();
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn injected_loss_is_counted_exactly() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("loss", |t| t.replace("receive = { delay_steps = 0 }", "receive = { loss = 0.05 }"));
    let out = temp("loss");
    ok(realtime_run(&sys, "10", "40", "13", &out).output().unwrap());
    let lat = json(&out.join("latency.json"));
    let (lost, dropped) = (lat["lost"].as_u64().unwrap(), lat["dropped"].as_u64().unwrap());
    assert!(dropped > 5, "5% of 400 commands should drop some: {lat}");
    assert_eq!(lost, dropped, "{lat}");
    // The recorder saw every command the controller sent (the loss is at the plant).
    let samples = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    assert_eq!(samples.lines().filter(|l| l.starts_with("controller,")).count(), 401);
    std::fs::remove_file(sys).unwrap();
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_killed_controller_makes_the_plant_hold_then_go_safe_and_a_restarted_one_takes_over() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("kill", |t| t);
    let out = temp("kill");
    let mut run = realtime_run(&sys, "5", "50", "14", &out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pids = out.join("pids.json");
    let t0 = Instant::now();
    while !pids.exists() && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_secs(2)); // 10 s of simulated time
    let ids: Vec<(String, u32)> = serde_json::from_str(&std::fs::read_to_string(&pids).unwrap()).unwrap();
    let controller = ids.iter().find(|(n, _)| n == "controller").unwrap().1;
    ok(Command::new("kill").args(["-9", &controller.to_string()]).output().unwrap());
    std::thread::sleep(Duration::from_secs(2)); // 10 s without commands
    let mut again = bridge()
        .args(["node", "--system", out.join("system.toml").to_str().unwrap(), "--node", "controller", "--join"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status = run.wait().unwrap();
    let _ = again.wait();
    let mut err = String::new();
    std::io::Read::read_to_string(run.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{err}");
    let log = std::fs::read_to_string(out.join("plant.log")).unwrap();
    assert!(log.contains("applying the safe inputs T_vf = 0, T_vr = 0"), "{log}");
    assert!(log.contains("commands are back"), "{log}");
    let lat = json(&out.join("latency.json"));
    assert!(lat["lost"].as_u64().unwrap() >= 30, "{lat}");
    // The restarted controller answered the end of the run.
    let samples = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    assert!(samples.lines().any(|l| l.starts_with("controller,500,")), "no controller sample at the end");
    std::fs::remove_file(sys).unwrap();
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn wrong_credentials_are_refused() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp("auth");
    std::fs::write(dir.join("credentials.txt"), "auv:secret\n").unwrap();
    let port = 7447 + 15;
    std::fs::write(
        dir.join("router.json5"),
        format!(
            r#"{{ mode: "router", listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},
            scouting: {{ multicast: {{ enabled: false }} }},
            transport: {{ auth: {{ usrpwd: {{ user: "router", password: "routerpw", dictionary_file: "{}" }} }} }} }}"#,
            dir.join("credentials.txt").display()
        ),
    )
    .unwrap();
    for pw in ["secret", "wrong"] {
        std::fs::write(
            dir.join(format!("{pw}.json5")),
            format!(
                r#"{{ mode: "client", connect: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},
                scouting: {{ multicast: {{ enabled: false }} }},
                transport: {{ auth: {{ usrpwd: {{ user: "auv", password: "{pw}" }} }} }} }}"#
            ),
        )
        .unwrap();
    }
    let mut router = bridge()
        .args(["router", "--config", dir.join("router.json5").to_str().unwrap(), "--duration", "20"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    let sys = system("auth", |t| t.replace("input_timeout = 20.0", "input_timeout = 2.0"));
    let attempt = |pw: &str| {
        bridge()
            .args([
                "node",
                "--system",
                sys.to_str().unwrap(),
                "--node",
                "controller",
                "--config",
                dir.join(format!("{pw}.json5")).to_str().unwrap(),
            ])
            .output()
            .unwrap()
    };
    let good = String::from_utf8_lossy(&attempt("secret").stderr).to_string();
    let bad = String::from_utf8_lossy(&attempt("wrong").stderr).to_string();
    router.kill().unwrap();
    let _ = router.wait();
    std::fs::remove_file(sys).unwrap();
    // The right password gets a session (and then waits in vain for the other nodes); the
    // wrong one does not get in at all.
    assert!(good.contains("no contact with") && !good.contains("cannot open"), "{good}");
    assert!(bad.contains("cannot open a Zenoh session"), "{bad}");
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_bad_system_file_is_a_clear_error() {
    let sys = system("bad", |t| t.replace("step = 0.1", "step = -0.1"));
    let o = bridge().args(["run", "--system", sys.to_str().unwrap()]).output().unwrap();
    std::fs::remove_file(&sys).unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("`step` = -0.1"));
    let sys = system("bad-wire", |t| t.replace("\"controller.T_vf\"", "\"autopilot.T_vf\""));
    let o = bridge().args(["run", "--system", sys.to_str().unwrap()]).output().unwrap();
    std::fs::remove_file(&sys).unwrap();
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no node `autopilot`"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // A parameter the models cannot take is refused before any node starts, naming it.
    let sys =
        system("bad-solver", |t| t.replace("sigma_theta_model = 1e-3 }", "sigma_theta_model = 1e-3, qp_solver = 7 }"));
    let out = temp("bad-solver");
    let o = bridge().args(["run", "--system", sys.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    std::fs::remove_file(&sys).unwrap();
    let said = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{said}");
    assert!(said.contains("nodes.controller.parameters") && said.contains("qp_solver"), "{said}");
    assert!(!out.join("pids.json").exists(), "a node was started");
    // A node name that is not in the system is bad input too.
    let sys = system("typo", |t| t);
    let o = bridge().args(["node", "--system", sys.to_str().unwrap(), "--node", "typo"]).output().unwrap();
    std::fs::remove_file(&sys).unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no node `typo`"));
}

#[test]
fn merge_exits_by_the_kind_of_its_error() {
    // Not a study's shard: bad input (2). A shard that cannot be read: a failure (1).
    let bad = temp("merge-bad");
    std::fs::write(bad.join("shard.json"), "not json").unwrap();
    let out = temp("merge-out");
    let o = bridge().args(["merge", bad.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    let said = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{said}");
    assert!(said.contains("not a shard description"), "{said}");
    let gone = bad.join("no-such-shard");
    let o = bridge().args(["merge", gone.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    let said = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{said}");
    assert!(said.contains("shard.json"), "{said}");
    let _ = std::fs::remove_dir_all(bad);
    let _ = std::fs::remove_dir_all(out);
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_choice_is_taken_by_name_or_index_and_the_run_records() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("solver-index", |t| {
        t.replace("sigma_theta_model = 1e-3 }", "sigma_theta_model = 1e-3, qp_solver = 1 }")
    });
    let out = temp("solver-index");
    ok(bridge()
        .args(["run", "--system", sys.to_str().unwrap(), "--duration", "10", "--port-offset", "22"])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap());
    std::fs::remove_file(&sys).unwrap();
    assert_eq!(json(&out.join("summary.json"))["qp_solver"], "active-set");
}

mod studies;

/// A lock-step run whose controller is killed during start stops the plant and fails with the
/// controller named, long before the plant's input timeout (60 s here) would have ended it.
#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_run_whose_node_dies_at_start_stops_the_others_and_fails() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("killed", |t| t.replace("input_timeout = 20.0", "input_timeout = 60.0"));
    let out = temp("killed");
    let mut run = bridge()
        .args(["run", "--system", sys.to_str().unwrap(), "--port-offset", "37", "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // As soon as the run has started its nodes: kill the controller.
    let pids = out.join("pids.json");
    let started = Instant::now();
    let pids: Vec<(String, u32)> = loop {
        if let Ok(Ok(p)) = std::fs::read_to_string(&pids).map(|t| serde_json::from_str(&t)) {
            break p;
        }
        assert!(started.elapsed() < Duration::from_secs(30), "the run started no node");
        std::thread::sleep(Duration::from_millis(10));
    };
    let pid = |node: &str| pids.iter().find(|(n, _)| n == node).unwrap().1;
    assert!(Command::new("kill").args(["-9", &pid("controller").to_string()]).status().unwrap().success());
    // A hang guard below the input timeout: without the stop the plant would wait 60 s.
    let limit = Instant::now() + Duration::from_secs(45);
    let status = loop {
        if let Some(s) = run.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > limit {
            let _ = run.kill();
            panic!("the run did not stop within 45 s of a node's death");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(run.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("node controller failed") && err.contains("stopped the other 1 process"), "{err}");
    // The plant's process is gone too (killed and reaped by the run).
    assert!(!Path::new(&format!("/proc/{}", pid("plant"))).exists(), "the plant's process is still there");
    std::fs::remove_file(sys).unwrap();
}
