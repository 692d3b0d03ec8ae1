//! Zenoh sessions, the sample payload of docs/model.md §5, the start handshake, and the network
//! conditions injected on receive.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::{Config, Session, Wait};

use crate::error::{as_failed, failed, invalid, BridgeError};
use crate::system::{Receive, System, RECORDER};

/// One sample of a node: all its outputs at one communication point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Payload {
    pub t: f64,
    pub seq: u64,
    pub stamp_ns: u64,
    pub values: BTreeMap<String, f64>,
}

pub fn now_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

/// Where a session's endpoints come from.
pub enum Endpoints<'a> {
    /// A Zenoh json5 config file (router or client mode, TLS, authentication).
    File(&'a Path),
    /// A client of the system's router, which must answer within `timeout` seconds at start.
    Router { endpoint: &'a str, timeout: f64 },
    /// A peer with these listen and connect endpoints.
    Peer { listen: &'a [String], connect: &'a [String] },
    /// The system's router, listening on these endpoints.
    Serve { listen: &'a [String] },
    /// A config made from the system's keystore (`security.rs`): a client of the router with
    /// its certificate, or the router with its rules. `endpoint` names it in errors.
    Secure { config: serde_json::Value, endpoint: String },
}

/// An endpoint on a loopback port free at this moment, for `scheme` (`tcp`, or `quic` on UDP):
/// `tcp/127.0.0.1:PORT`. The port is free when asked; the caller binds it next.
pub fn free_loopback_endpoint(scheme: &str) -> Result<String, BridgeError> {
    let address = "127.0.0.1:0";
    let bound = match scheme {
        "quic" | "udp" => std::net::UdpSocket::bind(address).and_then(|s| s.local_addr()),
        _ => std::net::TcpListener::bind(address).and_then(|l| l.local_addr()),
    };
    let port = bound.map_err(|e| failed!("cannot find a free loopback port: {e}"))?.port();
    Ok(format!("{scheme}/127.0.0.1:{port}"))
}

/// Whether an endpoint (`tcp/HOST:PORT`) names a loopback host.
pub fn is_loopback(endpoint: &str) -> bool {
    let host = endpoint.split_once('/').map_or(endpoint, |(_, rest)| rest);
    let host = host.rsplit_once(':').map_or(host, |(h, _)| h).trim_start_matches('[').trim_end_matches(']');
    host == "localhost" || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// Checks that a peer can be reached by the peers it connects to: a peer that connects to
/// another host but listens only on loopback gossips an address nobody there can reach.
pub fn check_peer(who: &str, listen: &[String], connect: &[String]) -> Result<(), BridgeError> {
    let remote: Vec<&String> = connect.iter().filter(|e| !is_loopback(e)).collect();
    if !remote.is_empty() && listen.iter().all(|e| is_loopback(e)) {
        return Err(invalid!(
            "{who} connects to {} on another host but listens only on loopback{}: the other peers would be told an \
             address they cannot reach; \
             set its `listen` to a routable address (e.g. [\"tcp/0.0.0.0:7448\"] or this host's address) or give the \
             system a `router`",
            remote.iter().map(|e| e.as_str()).collect::<Vec<_>>().join(", "),
            if listen.is_empty() { " (none set: a free loopback port)" } else { "" }
        ));
    }
    Ok(())
}

/// The endpoints of the session of a process that hosts `process` (nodes, or the recorder):
/// with a keystore, a client of the router with the process's certificate; else its json5
/// file if it names one (or `config` given on the command line), else the system's router,
/// else its own listen/connect as a peer (refused when a peer would span hosts on loopback).
pub fn endpoints_of<'a>(
    system: &'a System,
    process: &[String],
    config: Option<&'a Path>,
) -> Result<Endpoints<'a>, BridgeError> {
    if let Some(keystore) = crate::security::Keystore::of(system) {
        return secure_client(system, &keystore, process, config);
    }
    if let Some(c) = config {
        return Ok(Endpoints::File(c));
    }
    let who = process.first().ok_or_else(|| invalid!("a session for no node"))?.as_str();
    let (listen, connect) = if who == RECORDER {
        (&system.recorder.listen, &system.recorder.connect)
    } else {
        (&system.node(who)?.listen, &system.node(who)?.connect)
    };
    match &system.router {
        Some(r) => Ok(Endpoints::Router { endpoint: r, timeout: system.input_timeout }),
        None => {
            check_peer(who, listen, connect)?;
            Ok(Endpoints::Peer { listen, connect })
        }
    }
}

/// A secured process's session: a client of the router, with its own certificate checked
/// first.
fn secure_client<'a>(
    system: &System,
    keystore: &crate::security::Keystore,
    process: &[String],
    config: Option<&Path>,
) -> Result<Endpoints<'a>, BridgeError> {
    if let Some(c) = config {
        return Err(invalid!(
            "--config {}: with a keystore every process's Zenoh config is made from the keystore",
            c.display()
        ));
    }
    let Some(router) = &system.router else {
        return Err(invalid!(
            "with a keystore every process is a client of the system's router: give the system \
             `router = \"quic/HOST:7447\"` and start `zenoh-bridge router --system … --keystore …` there \
             (`zenoh-bridge run` starts one itself)"
        ));
    };
    crate::security::warn_tls(router);
    let id = crate::security::identity_of(system, process)?;
    keystore.check(system, &id)?;
    let config = keystore.client_config(router, system.input_timeout, &id);
    Ok(Endpoints::Secure { config, endpoint: router.clone() })
}

/// Opens a session. With no config file, multicast scouting is off: nothing leaves the machine
/// unless an endpoint says so.
pub fn open(endpoints: Endpoints) -> Result<Session, BridgeError> {
    let set = |c: &mut Config, key: &str, value: String| {
        c.insert_json5(key, &value).map_err(|e| failed!("zenoh config {key}: {e}"))
    };
    let config = match endpoints {
        Endpoints::File(path) => {
            Config::from_file(path).map_err(|e| invalid!("zenoh config {}: {e}", path.display()))?
        }
        Endpoints::Router { endpoint, timeout } => {
            let mut c = Config::default();
            set(&mut c, "mode", "\"client\"".into())?;
            set(&mut c, "scouting/multicast/enabled", "false".into())?;
            set(&mut c, "connect/endpoints", serde_json::to_string(&[endpoint]).expect("strings serialise"))?;
            // At start, keep trying for `timeout` (the router may come up a little later), then
            // fail; once connected, a client reconnects by itself after a router restart.
            set(&mut c, "connect/timeout_ms", format!("{}", (timeout * 1000.0).round() as i64))?;
            set(&mut c, "connect/exit_on_failure", "true".into())?;
            return zenoh::open(c)
                .wait()
                .map_err(|e| failed!("cannot reach the router {endpoint} within {timeout:.0} s: {e}"));
        }
        Endpoints::Serve { listen } => {
            let mut c = Config::default();
            set(&mut c, "mode", "\"router\"".into())?;
            set(&mut c, "scouting/multicast/enabled", "false".into())?;
            set(&mut c, "listen/endpoints", serde_json::to_string(listen).expect("strings serialise"))?;
            return zenoh::open(c).wait().map_err(|e| failed!("cannot start the router: {e}"));
        }
        Endpoints::Secure { config, endpoint } => {
            let c = Config::from_json5(&config.to_string()).map_err(|e| failed!("zenoh config for {endpoint}: {e}"))?;
            return zenoh::open(c).wait().map_err(|e| {
                failed!(
                    "cannot open a session with {endpoint}: {e}; check that the router is up and that it and \
                     this process have certificates of the same keystore"
                )
            });
        }
        Endpoints::Peer { listen, connect } => {
            let mut c = Config::default();
            set(&mut c, "mode", "\"peer\"".into())?;
            set(&mut c, "scouting/multicast/enabled", "false".into())?;
            // Peers do not route for each other: every peer listens (on a free loopback port if
            // none is given) so that gossip can connect the peers of a system directly.
            let listen: Vec<String> = if listen.is_empty() { vec!["tcp/127.0.0.1:0".into()] } else { listen.to_vec() };
            set(&mut c, "listen/endpoints", serde_json::to_string(&listen).expect("strings serialise"))?;
            set(&mut c, "connect/endpoints", serde_json::to_string(connect).expect("strings serialise"))?;
            c
        }
    };
    zenoh::open(config).wait().map_err(|e| failed!("cannot open a Zenoh session: {e}"))
}

/// Publishes samples on a node's output key: JSON, reliable, blocking rather than dropping.
pub struct Out {
    publisher: zenoh::pubsub::Publisher<'static>,
}

impl Out {
    pub fn new(session: &Session, key: String) -> Result<Self, BridgeError> {
        let publisher = session
            .declare_publisher(key)
            .encoding(Encoding::APPLICATION_JSON)
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| failed!("cannot declare publisher: {e}"))?;
        Ok(Self { publisher })
    }

    pub fn put(&self, p: &Payload) -> Result<(), BridgeError> {
        let bytes = serde_json::to_vec(p).expect("payload serialises");
        self.publisher.put(bytes).wait().map_err(|e| failed!("publish failed: {e}"))
    }
}

pub fn decode(bytes: &[u8]) -> Result<Payload, BridgeError> {
    serde_json::from_slice(bytes).map_err(|e| failed!("bad payload: {e}"))
}

/// The start handshake: announce `me` on its ready key until every participant `me` waits for
/// has been heard, then keep announcing for 300 ms so the last ones to start hear us too. A
/// node waits for the nodes it is wired with (the ones it reads and the ones that read it) and
/// the recorder, and hears only their keys; the recorder waits for everyone. So a fleet's start
/// costs each node a few messages, not one from every other node.
pub fn handshake(session: &Session, system: &System, me: &str, timeout: Duration) -> Result<(), BridgeError> {
    handshake_or_halt(session, system, me, timeout, &AtomicBool::new(false))
}

/// [`handshake`], given up as soon as `halt` is set (a process of the run failed).
pub fn handshake_or_halt(
    session: &Session,
    system: &System,
    me: &str,
    timeout: Duration,
    halt: &AtomicBool,
) -> Result<(), BridgeError> {
    // The recorder's own thread waits here: a runtime of one worker carries its timers.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .thread_name("handshake")
        .enable_time()
        .build()
        .map_err(|e| failed!("cannot start the handshake's runtime: {e}"))?;
    runtime.block_on(handshake_async(session, system, me, timeout, halt))
}

/// [`handshake_or_halt`] as a task: a process's nodes shake hands together on its pool.
pub async fn handshake_async(
    session: &Session,
    system: &System,
    me: &str,
    timeout: Duration,
    halt: &AtomicBool,
) -> Result<(), BridgeError> {
    let expected = system.waits_for(me);
    let keys = match me == RECORDER {
        true => vec![format!("{}/*/ready", system.prefix)],
        false => expected.iter().filter(|p| *p != me).map(|p| system.ready_key(p)).collect(),
    };
    let (tx, mut heard_rx) = tokio::sync::mpsc::unbounded_channel::<String>();
    let mut subscribers = Vec::new();
    for key in keys {
        let tx = tx.clone();
        let sub = session
            .declare_subscriber(key)
            .callback(move |s| {
                if let Some(name) = s.key_expr().as_str().rsplit('/').nth(1) {
                    let _ = tx.send(name.to_string());
                }
            })
            .await
            .map_err(as_failed)?;
        subscribers.push(sub);
    }
    let publisher = session.declare_publisher(system.ready_key(me)).await.map_err(as_failed)?;
    let mut heard = std::collections::BTreeSet::new();
    heard.insert(me.to_string());
    let start = Instant::now();
    let mut all_since: Option<Instant> = None;
    loop {
        publisher.put(me.as_bytes().to_vec()).await.map_err(as_failed)?;
        let until = tokio::time::Instant::now() + Duration::from_millis(50);
        while let Ok(Some(name)) = tokio::time::timeout_at(until, heard_rx.recv()).await {
            heard.insert(name);
        }
        if halt.load(Ordering::Relaxed) && !expected.iter().all(|p| heard.contains(p)) {
            return Err(failed!("{me}: the start was given up: a process of the run failed"));
        }
        if expected.iter().all(|p| heard.contains(p)) {
            let since = *all_since.get_or_insert_with(Instant::now);
            if since.elapsed() >= Duration::from_millis(300) {
                return Ok(());
            }
        }
        if start.elapsed() > timeout {
            let missing: Vec<&String> = expected.iter().filter(|p| !heard.contains(*p)).collect();
            return Err(failed!(
                "{me}: no contact with {missing:?} after {:.0} s; check the endpoints and credentials",
                timeout.as_secs_f64()
            ));
        }
    }
}

/// Injected network conditions on receive, in real time: the network of `receive.network`
/// (the law of virtual time: delay + jitter from [0, jitter) or exponential, Gilbert losses,
/// its own seed; seconds of simulated time, waited out as seconds / speed of wall time), then
/// the wall-clock `delay ± jitter` and `loss` (seeded, so a run's drops are reproducible).
pub struct Conditions {
    receive: Receive,
    /// Wall seconds per simulated second of the network's delays (1 / speed).
    wall_per_sim: f64,
    /// A channel per source, each drawing the sequence lock-step's link for that source draws.
    networks: BTreeMap<String, cosim::network::Channel>,
    /// The last sequence number each source sent through: a copy sent again (the plant's
    /// sample 0 until it is answered) is not a new sample and draws nothing.
    newest: BTreeMap<String, u64>,
    rng: ChaCha8Rng,
    held: Vec<(Instant, String, Payload)>,
    pub dropped: Vec<u64>,
}

impl Conditions {
    pub fn new(receive: &Receive, seed: u64, speed: f64) -> Self {
        Self {
            receive: receive.clone(),
            wall_per_sim: 1.0 / speed,
            networks: BTreeMap::new(),
            newest: BTreeMap::new(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            held: Vec::new(),
            dropped: Vec::new(),
        }
    }

    fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn arrive(&mut self, source: String, p: Payload, now: Instant) {
        if self.newest.get(&source) == Some(&p.seq) {
            return; // a copy of the sample just through
        }
        self.newest.insert(source.clone(), p.seq);
        let network = &self.receive.network;
        // The step only matters for `Channel::send`; `draw` gives seconds.
        let channel =
            self.networks.entry(source.clone()).or_insert_with(|| cosim::network::Channel::new(network, 1.0, 0));
        let Some(network_delay) = channel.draw() else {
            self.dropped.push(p.seq);
            return;
        };
        if self.receive.loss > 0.0 && self.uniform() < self.receive.loss {
            self.dropped.push(p.seq);
            return;
        }
        let jitter = if self.receive.jitter > 0.0 { (2.0 * self.uniform() - 1.0) * self.receive.jitter } else { 0.0 };
        let delay = network_delay * self.wall_per_sim + (self.receive.delay + jitter).max(0.0);
        self.held.push((now + Duration::from_secs_f64(delay), source, p));
    }

    /// Samples whose release time has come, in arrival order.
    pub fn release(&mut self, now: Instant) -> Vec<(String, Payload)> {
        let mut out = Vec::new();
        self.held.retain(|(at, source, p)| {
            if *at <= now {
                out.push((source.clone(), p.clone()));
                false
            } else {
                true
            }
        });
        out
    }

    /// When the next held sample is due.
    pub fn next_release(&self) -> Option<Instant> {
        self.held.iter().map(|(at, _, _)| *at).min()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_endpoints_are_recognised() {
        for e in ["tcp/127.0.0.1:7447", "tcp/localhost:1", "tcp/[::1]:7447", "udp/127.3.4.5:9"] {
            assert!(is_loopback(e), "{e}");
        }
        for e in ["tcp/10.200.0.1:7447", "tcp/0.0.0.0:7447", "tcp/vehicle.local:7447"] {
            assert!(!is_loopback(e), "{e}");
        }
    }

    #[test]
    fn a_peer_spanning_hosts_must_listen_on_a_routable_address() {
        let remote = vec!["tcp/10.200.0.2:7447".to_string()];
        let e = check_peer("controller", &[], &remote).unwrap_err().to_string();
        assert!(e.contains("listens only on loopback") && e.contains("router"), "{e}");
        assert!(check_peer("controller", &["tcp/127.0.0.1:7448".into()], &remote).is_err());
        assert!(check_peer("controller", &["tcp/0.0.0.0:7448".into()], &remote).is_ok());
        assert!(check_peer("controller", &[], &["tcp/127.0.0.1:7447".into()]).is_ok());
    }
}
