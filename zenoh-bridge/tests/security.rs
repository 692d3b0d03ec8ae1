//! Secure systems on loopback: the keystore, a secure run against the golden file, the refusals
//! of a node with the wrong files, and intruders against a real router. The intruders are Zenoh
//! sessions of this test process, configured here by hand, not by the bridge's code.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::json;
use zenoh::Wait;

static SERIAL: Mutex<()> = Mutex::new(());

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn bridge() -> Command {
    Command::new(env!("CARGO_BIN_EXE_zenoh-bridge"))
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", text(&o));
    o
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("zb-sec-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json_file(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// A system file under target/test-systems: `examples/NAME` with `edit` applied and its FMU
/// paths made absolute.
fn system(example: &str, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let fmu = root().join("target/fmu");
    let text = std::fs::read_to_string(root().join("examples").join(example))
        .unwrap()
        .replace("\"../../target/fmu/", &format!("\"{}/", fmu.display()))
        .replace("\"../target/fmu/", &format!("\"{}/", fmu.display()));
    let dir = root().join("target/test-systems");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{}-secure-{name}.toml", std::process::id()));
    std::fs::write(&path, edit(text)).unwrap();
    path
}

fn keys(sys: &Path, out: &Path) -> Output {
    bridge().args(["keys", "--system", sys.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap()
}

fn mode(path: &Path) -> u32 {
    std::fs::metadata(path).unwrap().permissions().mode() & 0o777
}

/// A port free for both UDP (QUIC) and TCP on loopback.
fn free_port() -> u16 {
    loop {
        let udp = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let port = udp.local_addr().unwrap().port();
        if std::net::TcpListener::bind(("127.0.0.1", port)).is_ok() {
            return port;
        }
    }
}

fn golden() -> Vec<u8> {
    std::fs::read(root().join("tests/golden/polynomial_sigma_1e-3_seed_0.csv")).unwrap()
}

/// The keystore of a 4-vehicle fleet: one certificate per node, one per group of nodes that
/// share a process, the recorder's and the router's; private keys owner-only.
#[test]
fn a_keystore_has_a_certificate_per_process_and_owner_only_keys() {
    let sys = system("fleet.toml", "fleet4", |t| t.replace("count = 8", "count = 4"));
    let out = temp("fleet-keys").join("keystore");
    let o = ok(keys(&sys, &out));
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    let mut expected = vec!["ca.pem".to_string()];
    let stems = (0..4)
        .flat_map(|i| [format!("controller{i}"), format!("plant{i}")])
        .chain(["group.controller", "group.plant", "recorder", "router"].map(String::from));
    for stem in stems {
        expected.extend([format!("{stem}.key"), format!("{stem}.pem")]);
    }
    expected.sort();
    assert_eq!(names, expected);
    for name in &names {
        let want = if name.ends_with(".key") { 0o600 } else { 0o644 };
        assert_eq!(mode(&out.join(name)), want, "{name}");
    }
    assert_eq!(mode(&out), 0o700);
    assert!(stdout.contains(
        "plant*: publishes auv/fleet/plant0/out auv/fleet/plant0/ready auv/fleet/plant0/report auv/fleet/plant1/out"
    ));
    assert!(stdout.contains("plant2: publishes auv/fleet/plant2/out auv/fleet/plant2/ready auv/fleet/plant2/report; reads auv/fleet/*/ready auv/fleet/controller2/out"), "{stdout}");
    assert!(stdout.contains("recorder: publishes auv/fleet/recorder/ready; reads auv/fleet/**"), "{stdout}");
    // A second keystore in the same place would lock out the hosts that have the first.
    let again = keys(&sys, &out);
    assert_eq!(again.status.code(), Some(2), "{}", text(&again));
    assert!(String::from_utf8_lossy(&again.stderr).contains("already holds a keystore"));
    // A folder with other files in it is no keystore's: refused, and left as it was.
    let busy = temp("busy-keys");
    std::fs::write(busy.join("notes.txt"), "mine").unwrap();
    std::fs::set_permissions(&busy, std::fs::Permissions::from_mode(0o755)).unwrap();
    let o = keys(&sys, &busy);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not empty"), "{}", text(&o));
    assert_eq!(mode(&busy), 0o755);
    assert_eq!(std::fs::read_dir(&busy).unwrap().count(), 1);
}

/// A lock-step run secured by its system file's `[security]` table, on loopback (`run` serves
/// its own router, QUIC, with the rules)
/// equals the golden run byte for byte, refuses nothing, and writes each process's Zenoh
/// config with the paths of its files and no key.
#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_secure_run_equals_the_golden_run_and_refuses_nothing() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // The system file names its keystore, relative to itself.
    let name = format!("{}-run-keystore", std::process::id());
    let sys = system("closed_loop.toml", "run", |t| format!("{t}\n[security]\nkeystore = \"{name}\"\n"));
    let dir = temp("run");
    let _ = std::fs::remove_dir_all(sys.with_file_name(&name));
    ok(keys(&sys, &sys.with_file_name(&name)));
    let out = dir.join("run");
    let o =
        ok(bridge().args(["run", "--system", sys.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap());
    assert!(String::from_utf8_lossy(&o.stderr).contains("with the rules derived from the wiring"), "{}", text(&o));
    assert!(
        std::fs::read(out.join("trajectory.csv")).unwrap() == golden(),
        "the secure run differs from the golden file"
    );
    let lat = json_file(&out.join("latency.json"));
    assert_eq!(lat["refused"], json!([]), "{lat}");
    assert_eq!(lat["samples"], 1200);
    let configs = out.join("zenoh");
    for name in ["plant", "controller", "recorder", "router"] {
        let config = std::fs::read_to_string(configs.join(format!("{name}.json5"))).unwrap();
        assert!(!config.contains("PRIVATE KEY") && !config.contains("BEGIN"), "{name}: a key in the config");
        let c: serde_json::Value = serde_json::from_str(&config).unwrap();
        assert_eq!(c["transport"]["link"]["tls"]["enable_mtls"], true, "{name}");
    }
    let router = json_file(&configs.join("router.json5"));
    assert_eq!(router["access_control"]["default_permission"], "deny");
    assert_eq!(router["listen"]["endpoints"].as_array().unwrap().len(), 1);
    assert!(router["listen"]["endpoints"][0].as_str().unwrap().starts_with("quic/127.0.0.1:"));
}

/// A node with the wrong files exits 2 before it connects, and says which file and why.
#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_node_without_its_own_certificate_exits_2_and_says_which() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let port = free_port();
    let sys = system("closed_loop.toml", "refusals", |t| {
        t.replace("listen = [\"tcp/127.0.0.1:7447\"]\n", "")
            .replace("connect = [\"tcp/127.0.0.1:7447\"]\n", "")
            .replace(
                "compensate_delay = false",
                &format!("compensate_delay = false\nrouter = \"quic/127.0.0.1:{port}\""),
            )
    });
    let dir = temp("refusals");
    let (good, other) = (dir.join("good"), dir.join("other"));
    ok(keys(&sys, &good));
    ok(keys(&sys, &other));
    let fleet = system("fleet.toml", "refusals-fleet", |t| t.replace("count = 8", "count = 2"));
    ok(keys(&fleet, &dir.join("fleet")));
    // A copy of the good keystore with the plant's two files replaced (or removed).
    let case = |name: &str, pem: Option<PathBuf>, key: Option<PathBuf>| {
        let k = dir.join(name);
        std::fs::create_dir_all(&k).unwrap();
        for e in std::fs::read_dir(&good).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), k.join(e.file_name())).unwrap();
        }
        for (file, from) in [("plant.pem", pem), ("plant.key", key)] {
            std::fs::remove_file(k.join(file)).unwrap();
            if let Some(from) = from {
                std::fs::copy(from, k.join(file)).unwrap();
            }
        }
        k
    };
    let cases = [
        (case("missing", None, Some(good.join("plant.key"))), "the keystore has no certificate for plant"),
        (
            case("other-ca", Some(other.join("plant.pem")), Some(other.join("plant.key"))),
            "was not signed by this keystore's CA",
        ),
        (
            case("swapped", Some(good.join("controller.pem")), Some(good.join("controller.key"))),
            "is the certificate of `controller`, not of `plant`",
        ),
        (
            case("foreign", Some(dir.join("fleet/plant0.pem")), Some(dir.join("fleet/plant0.key"))),
            "names `plant0`, which is no process of this system",
        ),
        (case("wrong-key", Some(good.join("plant.pem")), Some(good.join("controller.key"))), "is not the key of"),
    ];
    for (keystore, why) in cases {
        let o = bridge()
            .args([
                "node",
                "--system",
                sys.to_str().unwrap(),
                "--keystore",
                keystore.to_str().unwrap(),
                "--node",
                "plant",
            ])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{}: {}", keystore.display(), text(&o));
        assert!(String::from_utf8_lossy(&o.stderr).contains(why), "{why}: {}", text(&o));
    }
    let open = case("open", Some(good.join("plant.pem")), Some(good.join("plant.key")));
    std::fs::set_permissions(open.join("plant.key"), std::fs::Permissions::from_mode(0o644)).unwrap();
    let o = bridge()
        .args(["node", "--system", sys.to_str().unwrap(), "--keystore", open.to_str().unwrap(), "--node", "plant"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("can be read by others (mode 644)"), "{}", text(&o));
}

/// A client session configured by hand: TLS with `ca` and, if given, a certificate and key; or
/// plain TCP. Gives up after 3 s.
fn intruder(endpoint: &str, ca: Option<&Path>, identity: Option<(&Path, &Path)>) -> zenoh::Result<zenoh::Session> {
    let mut config = json!({
        "mode": "client",
        "connect": { "endpoints": [endpoint], "timeout_ms": 3000, "exit_on_failure": true },
        "scouting": { "multicast": { "enabled": false } },
    });
    if let Some(ca) = ca {
        let mut tls = json!({ "root_ca_certificate": ca, "enable_mtls": identity.is_some() });
        if let Some((pem, key)) = identity {
            tls["connect_certificate"] = json!(pem);
            tls["connect_private_key"] = json!(key);
        }
        config["transport"] = json!({ "link": { "tls": tls } });
    }
    zenoh::open(zenoh::Config::from_json5(&config.to_string()).unwrap()).wait()
}

struct Router(Child);

impl Drop for Router {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Intruders against a real secured router (QUIC, and TLS on the same port number) during a
/// lock-step run: no certificate, another CA's certificate, plain TCP to the TLS endpoint or
/// plain UDP to the QUIC one cannot open a session; the recorder's certificate can, and
/// its forged commands (10 for each plant sample, with the sample's own sequence number) are
/// refused and counted while the trajectory still equals the golden run byte for byte; a
/// subscriber gets nothing from a key it has no rule for.
#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn an_intruder_gets_nothing_and_is_counted() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let port = free_port();
    let endpoint = format!("quic/127.0.0.1:{port}");
    let sys = system("closed_loop.toml", "intruder", |t| {
        t.replace("listen = [\"tcp/127.0.0.1:7447\"]\n", "")
            .replace("connect = [\"tcp/127.0.0.1:7447\"]\n", "")
            .replace("compensate_delay = false", &format!("compensate_delay = false\nrouter = \"{endpoint}\""))
    });
    let dir = temp("intruder");
    let (k, other) = (dir.join("keystore"), dir.join("other"));
    ok(keys(&sys, &k));
    ok(keys(&sys, &other));
    let router_log = dir.join("router.log");
    let _router = Router(
        bridge()
            .args(["router", "--system", sys.to_str().unwrap(), "--keystore", k.to_str().unwrap()])
            .args(["--listen", &endpoint, "--listen", &format!("tls/127.0.0.1:{port}"), "--duration", "120"])
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&router_log).unwrap())
            .spawn()
            .unwrap(),
    );
    let ca = k.join("ca.pem");
    let mine = |name: &str| (k.join(format!("{name}.pem")), k.join(format!("{name}.key")));
    // Wait for the router: a session with a valid certificate opens once it is up.
    let mut forger = None;
    for _ in 0..50 {
        let (pem, key) = mine("recorder");
        if let Ok(s) = intruder(&endpoint, Some(&ca), Some((&pem, &key))) {
            forger = Some(s);
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let forger = forger.expect("the router did not come up");

    assert!(intruder(&endpoint, Some(&ca), None).is_err(), "a session without a certificate was admitted");
    let (pem, key) = (other.join("recorder.pem"), other.join("recorder.key"));
    assert!(intruder(&endpoint, Some(&ca), Some((&pem, &key))).is_err(), "another CA's certificate was admitted");
    let (oca, pem, key) = (other.join("ca.pem"), other.join("recorder.pem"), other.join("recorder.key"));
    assert!(intruder(&endpoint, Some(&oca), Some((&pem, &key))).is_err(), "another keystore as a whole was admitted");
    for plain in ["tcp", "udp"] {
        let plain = format!("{plain}/127.0.0.1:{port}");
        assert!(intruder(&plain, None, None).is_err(), "a session on {plain} was admitted");
    }
    let tls = format!("tls/127.0.0.1:{port}");
    assert!(intruder(&tls, Some(&ca), None).is_err(), "a TLS session without a certificate was admitted");

    // The recorder's certificate: it may read everything, and publish nothing but its ready key.
    let publisher = forger.declare_publisher("auv/delphin2/controller/out").wait().unwrap();
    let (heard, sent) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let (h, n) = (heard.clone(), sent.clone());
    let _forge = forger
        .declare_subscriber("auv/delphin2/plant/out")
        .callback(move |s| {
            let v: serde_json::Value = serde_json::from_slice(&s.payload().to_bytes()).unwrap();
            h.fetch_add(1, Ordering::Relaxed);
            for _ in 0..10 {
                let forged = json!({ "t": v["t"], "seq": v["seq"], "stamp_ns": v["stamp_ns"],
                                     "values": { "T_vf": 5.0, "T_vr": -5.0 } });
                if publisher.put(forged.to_string()).wait().is_ok() {
                    n.fetch_add(1, Ordering::Relaxed);
                }
            }
        })
        .wait()
        .unwrap();
    // The controller's certificate: it reads the plant's samples, and has no rule for the
    // plant's report or for the whole prefix. Each subscriber has a session of its own (a
    // session hands what it receives to all its matching subscribers).
    let (pem, private) = mine("controller");
    let counter = |key: &str| {
        let session = intruder(&endpoint, Some(&ca), Some((&pem, &private))).unwrap();
        let c = Arc::new(AtomicU64::new(0));
        let c2 = c.clone();
        let sub = session
            .declare_subscriber(key.to_string())
            .callback(move |_| {
                c2.fetch_add(1, Ordering::Relaxed);
            })
            .wait()
            .unwrap();
        (c, sub, session)
    };
    let (reports, _r, _rs) = counter("auv/delphin2/plant/report");
    let (everything, _e, _es) = counter("auv/delphin2/**");
    let (samples, _s, _ss) = counter("auv/delphin2/plant/out");
    std::thread::sleep(Duration::from_millis(300));

    let out = dir.join("run");
    let o = ok(bridge()
        .args(["run", "--system", sys.to_str().unwrap(), "--keystore", k.to_str().unwrap()])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap());
    std::thread::sleep(Duration::from_millis(500));
    let (heard, sent) = (heard.load(Ordering::Relaxed), sent.load(Ordering::Relaxed));
    assert!(heard >= 1200, "the forger heard {heard} plant samples");
    assert_eq!(sent, 10 * heard, "10 forged commands for each plant sample");
    assert!(std::fs::read(out.join("trajectory.csv")).unwrap() == golden(), "a forged command reached the plant");
    assert_eq!(reports.load(Ordering::Relaxed), 0, "a report reached a subscriber without a rule for it");
    assert_eq!(everything.load(Ordering::Relaxed), 0, "a wildcard beyond the rules got samples");
    assert!(samples.load(Ordering::Relaxed) >= 1200, "the controller's certificate may read the plant's samples");

    let lat = json_file(&out.join("latency.json"));
    let refused = lat["refused"].as_array().unwrap_or_else(|| panic!("{lat}"));
    let count = |from: &str, message: &str, key: &str| {
        refused
            .iter()
            .find(|r| r["from"] == from && r["message"] == message && r["key"] == key)
            .and_then(|r| r["count"].as_u64())
            .unwrap_or(0)
    };
    let forged = count("recorder", "Put (ingress)", "auv/delphin2/controller/out");
    assert!(forged >= 1 && forged <= sent, "forged commands refused: {forged} of {sent}: {lat}");
    assert!(count("controller", "Declare Subscriber (ingress)", "auv/delphin2/plant/report") >= 1, "{lat}");
    assert!(count("controller", "Declare Subscriber (ingress)", "auv/delphin2/**") >= 1, "{lat}");
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("the router refused recorder: Put (ingress) on auv/delphin2/controller/out"),
        "{}",
        text(&o)
    );
    let log = std::fs::read_to_string(&router_log).unwrap();
    assert!(log.contains("refused: recorder may not Put (ingress) on auv/delphin2/controller/out"), "{log}");
    eprintln!("forged {sent} commands, the router counted {forged} refusals before the run ended");
}

/// A 4-vehicle lock-step fleet with and without security: the plants and the controllers each
/// in one process, on one certificate per process (`plant*`, `controller*`); every vehicle's
/// trajectory is the same byte for byte, and nothing is refused.
#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_secure_fleet_equals_the_plain_one() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("fleet.toml", "fleet-run", |t| {
        t.replace("count = 8", "count = 4").replace("duration = 120.0", "duration = 30.0")
    });
    let dir = temp("fleet-run");
    ok(keys(&sys, &dir.join("keystore")));
    let run = |out: &Path, secure: bool| {
        let mut c = bridge();
        c.args(["run", "--system", sys.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        if secure {
            c.args(["--keystore", dir.join("keystore").to_str().unwrap()]);
        }
        ok(c.output().unwrap())
    };
    let (plain, secure) = (dir.join("plain"), dir.join("secure"));
    run(&plain, false);
    let o = run(&secure, true);
    assert!(String::from_utf8_lossy(&o.stderr).contains("8 nodes in 2 processes"), "{}", text(&o));
    for i in 0..4 {
        let t = |d: &Path| std::fs::read(d.join(format!("vehicles/vehicle{i}/trajectory.csv"))).unwrap();
        assert!(t(&plain) == t(&secure), "vehicle{i} differs with security on");
    }
    assert_eq!(json_file(&secure.join("latency.json"))["refused"], json!([]));
    let configs: Vec<String> = std::fs::read_dir(secure.join("zenoh"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for c in ["group.plant.json5", "group.controller.json5", "recorder.json5", "router.json5"] {
        assert!(configs.iter().any(|n| n == c), "{c} in {configs:?}");
    }
}

/// Misuse of a keystore is refused before anything connects or is written, exit 2 and why.
#[test]
fn misuse_of_a_keystore_exits_2_and_says_why() {
    let dir = temp("misuse");
    let k = dir.join("keystore");
    let examples = root().join("examples");
    let (plain, secure, hosts) =
        (examples.join("closed_loop.toml"), examples.join("hosts/secure.toml"), examples.join("hosts/system.toml"));
    ok(keys(&plain, &k));
    let (k, plain, secure, hosts) =
        (k.to_str().unwrap(), plain.to_str().unwrap(), secure.to_str().unwrap(), hosts.to_str().unwrap());
    let fleet = examples.join("fleet.toml");
    let x = dir.join("x");
    let cases: [(&[&str], &str); 7] = [
        (
            &["node", "--system", plain, "--keystore", k, "--node", "plant"],
            "give the system `router = \"quic/HOST:7447\"`",
        ),
        (&["router", "--keystore", k], "--system"),
        (
            &["router", "--system", plain, "--keystore", k, "--listen", "tcp/127.0.0.1:1"],
            "listens on quic/ or tls/ endpoints only",
        ),
        (
            &["record", "--system", hosts, "--keystore", k, "--out", x.to_str().unwrap()],
            "write it as \"quic/HOST:PORT\"",
        ),
        (
            &["node", "--system", secure, "--keystore", k, "--node", "plant", "--config", "z.json5"],
            "made from the keystore",
        ),
        (
            &[
                "bench",
                "--system",
                fleet.to_str().unwrap(),
                "--keystore",
                k,
                "--fleet",
                "1",
                "--out",
                x.to_str().unwrap(),
            ],
            "--fleet with a keystore",
        ),
        (&["keys", "--system", plain, "--out", x.to_str().unwrap(), "--days", "0"], "never be valid"),
    ];
    for (args, why) in cases {
        let o = bridge().args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(String::from_utf8_lossy(&o.stderr).contains(why), "{args:?}: {why}: {}", text(&o));
        assert!(!x.exists(), "{args:?} wrote {}", x.display());
    }
}

/// A study with a keystore (each run its own secured router) writes the same study.csv as one
/// without.
#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn a_secure_study_equals_the_plain_one() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let sys = system("closed_loop.toml", "study", |t| t);
    let dir = temp("study");
    ok(keys(&sys, &dir.join("keystore")));
    let study = |out: &Path, secure: bool| {
        let mut c = bridge();
        c.args(["study", "--system", sys.to_str().unwrap(), "--sigma", "0,1e-3", "--delay", "0,0.1"]).args([
            "--duration",
            "20",
            "--compensation",
            "off",
            "--out",
            out.to_str().unwrap(),
        ]);
        if secure {
            c.args(["--keystore", dir.join("keystore").to_str().unwrap()]);
        }
        ok(c.output().unwrap());
        std::fs::read(out.join("study.csv")).unwrap()
    };
    let (plain, secure) = (study(&dir.join("plain"), false), study(&dir.join("secure"), true));
    assert_eq!(String::from_utf8_lossy(&plain).lines().count(), 5, "a header and four runs");
    assert!(plain == secure, "the secure study differs");
}
