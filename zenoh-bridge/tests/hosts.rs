//! The closed loop across hosts: four network namespaces (router, plant, controller,
//! recorder) joined by veth pairs on a bridge in a fifth, addresses 10.200.0.1–4 assigned
//! inside them, and the real binaries started in them with `ip netns exec`. Traffic stays
//! between the namespaces this test makes; they are removed on every exit path (the guard's
//! Drop runs on panics too). Needs root and iproute2, as CI has: if the namespaces cannot be
//! made the test fails and says why.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

static SERIAL: Mutex<()> = Mutex::new(());

const HOSTS: [(&str, &str); 4] =
    [("router", "10.200.0.1"), ("plant", "10.200.0.2"), ("controller", "10.200.0.3"), ("recorder", "10.200.0.4")];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn bridge() -> &'static str {
    env!("CARGO_BIN_EXE_zenoh-bridge")
}

fn ip(args: &[&str]) -> Result<(), String> {
    let o = Command::new("ip").args(args).output().map_err(|e| format!("cannot run `ip` (iproute2): {e}"))?;
    if o.status.success() {
        Ok(())
    } else {
        Err(format!("`ip {}` failed: {}", args.join(" "), String::from_utf8_lossy(&o.stderr).trim()))
    }
}

/// The namespaces of one test and the processes started in them.
struct Hosts {
    tag: String,
    children: Vec<(String, Child)>,
}

impl Hosts {
    fn ns(&self, host: &str) -> String {
        format!("zbt{}-{host}", self.tag)
    }

    fn new(tag: &str) -> Hosts {
        let hosts = Hosts { tag: format!("{}{tag}", std::process::id() % 100_000), children: Vec::new() };
        if let Err(e) = hosts.build() {
            panic!("cannot build the test hosts in network namespaces (this test needs root and iproute2): {e}");
        }
        hosts
    }

    fn build(&self) -> Result<(), String> {
        let switch = self.ns("switch");
        ip(&["netns", "add", &switch])?;
        ip(&["-n", &switch, "link", "add", "br0", "type", "bridge"])?;
        ip(&["-n", &switch, "link", "set", "br0", "up"])?;
        for (host, address) in HOSTS {
            let ns = self.ns(host);
            ip(&["netns", "add", &ns])?;
            let port = format!("v-{host}");
            ip(&["-n", &switch, "link", "add", &port, "type", "veth", "peer", "name", "eth0", "netns", &ns])?;
            ip(&["-n", &switch, "link", "set", &port, "master", "br0"])?;
            ip(&["-n", &switch, "link", "set", &port, "up"])?;
            ip(&["-n", &ns, "addr", "add", &format!("{address}/24"), "dev", "eth0"])?;
            ip(&["-n", &ns, "link", "set", "eth0", "up"])?;
            ip(&["-n", &ns, "link", "set", "lo", "up"])?;
        }
        Ok(())
    }

    /// Starts `zenoh-bridge args…` on `host`, its stderr into `log`.
    fn start(&mut self, host: &str, args: &[&str], log: &Path) -> &mut Child {
        let log = std::fs::File::create(log).unwrap();
        let child = Command::new("ip")
            .args(["netns", "exec", &self.ns(host), bridge()])
            .args(args)
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap();
        self.children.push((host.to_string(), child));
        &mut self.children.last_mut().unwrap().1
    }

    /// Kills (SIGKILL) the newest process on `host`.
    fn kill(&mut self, host: &str) {
        if let Some((_, c)) = self.children.iter_mut().rev().find(|(h, _)| h == host) {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    fn link(&self, host: &str, up: bool) {
        ip(&["-n", &self.ns(host), "link", "set", "eth0", if up { "up" } else { "down" }]).unwrap();
    }

    /// Waits for the newest process on `host` to exit, at most `limit`; a hang is a failure.
    fn wait(&mut self, host: &str, limit: Duration) -> std::process::ExitStatus {
        let start = Instant::now();
        let (_, c) = self.children.iter_mut().rev().find(|(h, _)| h == host).unwrap();
        loop {
            if let Some(status) = c.try_wait().unwrap() {
                return status;
            }
            if start.elapsed() > limit {
                let _ = c.kill();
                panic!("{host} did not finish within {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for (_, c) in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
        for host in HOSTS.iter().map(|h| h.0).chain(["switch"]) {
            let _ = ip(&["netns", "del", &self.ns(host)]);
        }
    }
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("zb-hosts-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

fn system() -> String {
    example("system.toml")
}

fn example(name: &str) -> String {
    assert!(
        root().join("target/fmu/Delphin2DepthPitch.fmu").exists(),
        "run `cargo xtask fmus` first (cargo xtask test does)"
    );
    root().join("examples/hosts").join(name).to_str().unwrap().to_string()
}

/// Lock-step across the four hosts: a router, then the recorder, the plant and the controller,
/// each with `extra` flags; the trajectory must equal the golden run. Returns latency.json.
fn lockstep_across_hosts(tag: &str, sys: &str, router: &[&str], extra: &[&str]) -> serde_json::Value {
    let out = temp(tag);
    let mut hosts = Hosts::new(tag);
    hosts.start("router", router, &out.join("router.log"));
    let o = out.join("run");
    let with = |args: &[&str]| -> Vec<String> { args.iter().chain(extra).map(|a| a.to_string()).collect() };
    let (recorder, plant, controller) = (
        with(&["record", "--system", sys, "--out", o.to_str().unwrap()]),
        with(&["node", "--system", sys, "--node", "plant"]),
        with(&["node", "--system", sys, "--node", "controller"]),
    );
    for (host, args) in [("recorder", recorder), ("plant", plant), ("controller", controller)] {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        hosts.start(host, &args, &out.join(format!("{host}.log")));
    }
    for host in ["plant", "controller", "recorder"] {
        let status = hosts.wait(host, Duration::from_secs(90));
        assert!(
            status.success(),
            "{host} exited {status}: {}",
            std::fs::read_to_string(out.join(format!("{host}.log"))).unwrap_or_default()
        );
    }
    let golden = std::fs::read(root().join("tests/golden/polynomial_sigma_1e-3_seed_0.csv")).unwrap();
    assert!(
        std::fs::read(o.join("trajectory.csv")).unwrap() == golden,
        "the trajectory across hosts differs from the golden file"
    );
    let lat = json(&o.join("latency.json"));
    assert_eq!(lat["samples"], 1200);
    assert_eq!(lat["lost"], 0);
    assert_eq!(lat["gaps"].as_array().unwrap().len(), 0, "{lat}");
    let figures: Vec<f64> = ["p50", "p90", "p99", "max"].iter().map(|k| lat[*k].as_f64().unwrap()).collect();
    assert!(figures[0] > 0.0 && figures.windows(2).all(|w| w[0] <= w[1]), "{lat}");
    eprintln!("lock-step across namespaces ({tag}): p50 {:.3} ms, p99 {:.3} ms", figures[0] * 1e3, figures[2] * 1e3);
    lat
}

#[test]
#[ignore = "needs root, iproute2 and the packaged FMUs (network namespaces): run `cargo xtask test`"]
fn lockstep_across_four_hosts_equals_the_golden_run() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let router = ["router", "--listen", "tcp/0.0.0.0:7447", "--duration", "120"];
    let lat = lockstep_across_hosts("l", &system(), &router, &[]);
    assert!(lat.get("refused").is_none(), "a plain system has no rules: {lat}");
}

/// The same across hosts with mutual TLS (over QUIC) and the router's rules: still the golden run byte for
/// byte, and nothing refused.
#[test]
#[ignore = "needs root, iproute2 and the packaged FMUs (network namespaces): run `cargo xtask test`"]
fn a_secure_lockstep_across_four_hosts_equals_the_golden_run() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = example("secure.toml");
    let keystore = temp("keystore").join("keys");
    let keystore = keystore.to_str().unwrap();
    let o = Command::new(bridge()).args(["keys", "--system", &sys, "--out", keystore]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // No --listen: the router takes the link and port of the system's `router`, on every address.
    let router = ["router", "--system", &sys, "--keystore", keystore, "--duration", "120"];
    let lat = lockstep_across_hosts("s", &sys, &router, &["--keystore", keystore]);
    assert_eq!(lat["refused"], serde_json::json!([]), "{lat}");
}

#[test]
#[ignore = "needs root, iproute2 and the packaged FMUs (network namespaces): run `cargo xtask test`"]
fn real_time_across_hosts_survives_a_dead_link_a_killed_controller_and_a_router_restart() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system();
    let out = temp("faults");
    let o = out.join("run");
    let flags = ["--system", sys.as_str(), "--mode", "realtime", "--speed", "2", "--duration", "36"];
    let mut hosts = Hosts::new("f");
    let router = ["router", "--listen", "tcp/0.0.0.0:7447", "--duration", "60"];
    hosts.start("router", &router, &out.join("router.log"));
    let mut record = vec!["record"];
    record.extend(flags);
    record.extend(["--out", o.to_str().unwrap()]);
    hosts.start("recorder", &record, &out.join("recorder.log"));
    let node = |name: &'static str, join: bool| {
        let mut a = vec!["node"];
        a.extend(flags);
        a.extend(["--node", name]);
        if join {
            a.push("--join");
        }
        a
    };
    hosts.start("plant", &node("plant", false), &out.join("plant.log"));
    hosts.start("controller", &node("controller", false), &out.join("controller.log"));
    // Until the plant's clock runs (handshake, first answer), then the faults, each bounded.
    let started = Instant::now();
    while !std::fs::read_to_string(out.join("recorder.log")).unwrap_or_default().contains("recording") {
        assert!(started.elapsed() < Duration::from_secs(30), "the handshake across hosts did not complete");
        std::thread::sleep(Duration::from_millis(100));
    }
    let at = |s: f64| std::thread::sleep(Duration::from_secs_f64(s));
    at(3.0);
    hosts.link("controller", false); // the controller's link down for 1 s
    at(1.0);
    hosts.link("controller", true);
    at(2.0);
    hosts.kill("controller"); // dead for 1 s, then a new one takes over
    at(1.0);
    hosts.start("controller", &node("controller", true), &out.join("controller-2.log"));
    at(3.0);
    hosts.kill("router"); // the router away for 1 s
    at(1.0);
    hosts.start("router", &router, &out.join("router-2.log"));
    for host in ["plant", "controller", "recorder"] {
        let status = hosts.wait(host, Duration::from_secs(60));
        assert!(
            status.success(),
            "{host} exited {status}: {}",
            std::fs::read_to_string(out.join(format!("{host}.log"))).unwrap_or_default()
        );
    }
    let plant_log = std::fs::read_to_string(out.join("plant.log")).unwrap();
    assert!(plant_log.contains("applying the safe inputs"), "{plant_log}");
    assert!(plant_log.contains("commands are back"), "{plant_log}");
    let lat = json(&o.join("latency.json"));
    assert_eq!(lat["samples"], 360);
    let lost = lat["lost"].as_u64().unwrap();
    assert!(lost > 0, "outages lose commands: {lat}");
    // Every plant sample the recorder got is in samples.csv once; what it missed is a gap.
    let samples = std::fs::read_to_string(o.join("samples.csv")).unwrap();
    let plant_rows = samples.lines().filter(|l| l.starts_with("plant,")).count() as u64;
    assert_eq!(plant_rows + lat["missing_samples"]["plant"].as_u64().unwrap(), 361, "{lat}");
    let controller_missing = lat["missing_samples"]["controller"].as_u64().unwrap();
    assert!(controller_missing > 0, "the killed controller's dead time is a gap: {lat}");
    let trajectory = std::fs::read_to_string(o.join("trajectory.csv")).unwrap();
    assert_eq!(trajectory.lines().count() as u64, plant_rows + 1, "one row per recorded plant sample");
    eprintln!(
        "faults across namespaces: lost {lost}, late {}, missing plant {} controller {controller_missing}, gaps {}, \
         p50 {:.2} ms, p99 {:.2} ms",
        lat["late"],
        lat["missing_samples"]["plant"],
        lat["gaps"],
        lat["p50"].as_f64().unwrap() * 1e3,
        lat["p99"].as_f64().unwrap() * 1e3
    );
}
