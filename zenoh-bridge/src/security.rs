//! Secure systems: mutual TLS between every process and the router, and access rules that the
//! router derives from the wiring.
//!
//! `zenoh-bridge keys` makes a keystore (`keys.rs`): a CA, and a key and a certificate for each
//! process of a system. A certificate's common name is its process's identity: a node's name,
//! `stem*` for the numbered nodes one process hosts together (`plant*` for a fleet's plants),
//! `recorder` and `router`. The router admits only QUIC or TLS sessions with a certificate its
//! CA signed. Its rules let each identity publish only its own keys and subscribe only to the keys
//! its inputs name; it denies everything else, and counts what it denies (`refusals.rs`).

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::error::{as_failed, invalid, BridgeError};
use crate::system::{System, Wire, RECORDER};

mod keys;
pub mod refusals;
pub use keys::{make_keystore, KeyOptions};

/// The router's identity.
pub const ROUTER: &str = "router";
/// The links a secured system may use: QUIC (TLS 1.3 over UDP), and TLS over TCP.
pub const LINKS: [&str; 2] = ["quic", "tls"];

/// Whether an endpoint is on a link that carries certificates (`quic/…` or `tls/…`).
pub fn is_secure_endpoint(endpoint: &str) -> bool {
    endpoint.split_once('/').is_some_and(|(scheme, _)| LINKS.contains(&scheme))
}

/// A note for `tls/` endpoints: Zenoh 1.10's TLS link reads and writes one TLS stream from two
/// tasks at once (its issue 2557). We saw it lose samples in lock-step runs and crash a router
/// with a corrupt allocation; QUIC keeps its two directions apart and did not.
pub fn warn_tls(endpoint: &str) {
    if endpoint.starts_with("tls/") {
        eprintln!(
            "warning: {endpoint}: Zenoh 1.10's TLS link can lose samples and crash under load (Zenoh issue 2557); \
             quic/ carries the same certificates without that fault"
        );
    }
}
/// The CA's certificate, in the keystore.
pub const CA: &str = "ca.pem";

/// The key the router publishes what it refused on, under the system's prefix.
pub fn refused_key(system: &System) -> String {
    format!("{}/{ROUTER}/refused", system.prefix)
}

/// A process's identity: the common name of its certificate, and the nodes it hosts.
#[derive(Debug, Clone, PartialEq)]
pub struct Identity {
    pub name: String,
    pub nodes: Vec<String>,
}

impl Identity {
    /// The stem of its two files: its name, or `group.plant` for `plant*` (a node's name
    /// cannot hold a `.`, so no node's files can clash with a group's).
    pub fn file_stem(&self) -> String {
        match self.name.strip_suffix('*') {
            Some(stem) => format!("group.{stem}"),
            None => self.name.clone(),
        }
    }

    fn router() -> Identity {
        Identity { name: ROUTER.into(), nodes: Vec::new() }
    }
}

/// Every identity of a system but the router's: each node alone, each group of numbered nodes
/// that `run` hosts in one process (one TLS session, so one certificate), and the recorder.
pub fn identities(system: &System) -> Vec<Identity> {
    let mut out: Vec<Identity> =
        system.nodes.keys().map(|n| Identity { name: n.clone(), nodes: vec![n.clone()] }).collect();
    // With a keystore every process is a client of the router, so the nodes' own endpoints
    // never split a group (`run` clears them): group as `run` will.
    let mut clients = system.clone();
    for n in clients.nodes.values_mut() {
        n.listen.clear();
        n.connect.clear();
    }
    for (_, nodes) in crate::fleet::processes(&clients) {
        if let (true, Some(stem)) = (nodes.len() > 1, crate::fleet::numbered(&nodes[0])) {
            out.push(Identity { name: format!("{stem}*"), nodes });
        }
    }
    out.push(Identity { name: RECORDER.into(), nodes: Vec::new() });
    out
}

/// The identity of a process that hosts `names` (the recorder's: `[RECORDER]`).
pub fn identity_of(system: &System, names: &[String]) -> Result<Identity, BridgeError> {
    let mut wanted = names.to_vec();
    wanted.sort();
    let all = identities(system);
    let found = all.iter().find(|i| {
        let mut nodes = if i.name == RECORDER { vec![RECORDER.to_string()] } else { i.nodes.clone() };
        nodes.sort();
        nodes == wanted
    });
    found.cloned().ok_or_else(|| {
        let groups: Vec<&str> = all.iter().filter(|i| i.nodes.len() > 1).map(|i| i.name.as_str()).collect();
        invalid!(
            "no certificate covers the nodes {} together: with a keystore a process hosts one node{}",
            names.join(", "),
            match groups.is_empty() {
                true => String::new(),
                false => format!(" or one whole group (--node {})", groups.join(", --node ")),
            }
        )
    })
}

/// The keys an identity may publish on: each of its nodes' samples, start handshake and report.
fn publishes(system: &System, id: &Identity) -> Vec<String> {
    if id.name == RECORDER {
        return vec![system.ready_key(RECORDER)];
    }
    id.nodes.iter().flat_map(|n| [system.output_key(n), system.ready_key(n), system.report_key(n)]).collect()
}

/// The keys an identity may subscribe to and receive: the samples of the nodes its inputs name
/// and the start handshake; the recorder everything under the prefix.
fn reads(system: &System, id: &Identity) -> Vec<String> {
    if id.name == RECORDER {
        return vec![format!("{}/**", system.prefix)];
    }
    let mut keys = std::collections::BTreeSet::new();
    for node in &id.nodes {
        for wire in system.nodes.get(node).into_iter().flat_map(|c| c.inputs.values()) {
            if let Wire::From(source) = wire {
                keys.insert(system.output_key(&source.node));
            }
        }
    }
    keys.insert(format!("{}/*/ready", system.prefix));
    keys.into_iter().collect()
}

/// The router's `access_control`: one subject per identity (its certificate's common name, on
/// QUIC and TLS links only) and four rules each. Everything else is denied.
pub fn access_rules(system: &System) -> Value {
    let everything = format!("{}/**", system.prefix);
    let (mut rules, mut subjects, mut policies) = (Vec::new(), Vec::new(), Vec::new());
    for id in identities(system) {
        let name = &id.name;
        let (publish, read) = (publishes(system, &id), reads(system, &id));
        let mut ids = Vec::new();
        let mut rule = |what: &str, message: &str, flow: &str, keys: &[String]| {
            let rule_id = format!("{name}:{what}");
            rules.push(json!({
                "id": rule_id, "messages": [message], "flows": [flow], "permission": "allow", "key_exprs": keys,
            }));
            ids.push(rule_id);
        };
        rule("publish", "put", "ingress", &publish);
        rule("subscribe", "declare_subscriber", "ingress", &read);
        rule("receive", "put", "egress", &read);
        // Who subscribes where reaches every client: a publisher learns that its samples have
        // readers. The rules above decide what the readers get.
        rule("learn-readers", "declare_subscriber", "egress", std::slice::from_ref(&everything));
        subjects.push(json!({ "id": name, "cert_common_names": [name], "link_protocols": LINKS }));
        policies.push(json!({ "id": name, "rules": ids, "subjects": [name] }));
    }
    json!({
        "enabled": true, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies,
    })
}

/// One line per identity: what it may publish and read (for `keys` and the docs).
pub fn describe_rules(system: &System) -> Vec<String> {
    identities(system)
        .iter()
        .map(|id| {
            format!("{}: publishes {}; reads {}", id.name, publishes(system, id).join(" "), reads(system, id).join(" "))
        })
        .collect()
}

/// A keystore's folder and the files of each identity in it.
#[derive(Debug, Clone)]
pub struct Keystore {
    dir: PathBuf,
}

impl Keystore {
    /// The system's keystore, if it is secured (`[security]` or `--keystore`).
    pub fn of(system: &System) -> Option<Keystore> {
        system.keystore().map(|dir| Keystore { dir })
    }

    pub fn at(dir: &Path) -> Keystore {
        Keystore { dir: dir.to_path_buf() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, file: &str) -> String {
        let p = self.dir.join(file);
        std::path::absolute(&p).unwrap_or(p).display().to_string()
    }

    pub fn certificate(&self, id: &Identity) -> PathBuf {
        self.dir.join(format!("{}.pem", id.file_stem()))
    }

    pub fn key(&self, id: &Identity) -> PathBuf {
        self.dir.join(format!("{}.key", id.file_stem()))
    }

    /// The Zenoh config of a node's (or the recorder's) process: a client of `router` (QUIC or
    /// TLS) that shows its certificate; at start it keeps trying for `timeout` seconds.
    pub fn client_config(&self, router: &str, timeout: f64, id: &Identity) -> Value {
        let stem = id.file_stem();
        json!({
            "mode": "client",
            "connect": {
                "endpoints": [router],
                "timeout_ms": (timeout * 1000.0).round() as i64,
                "exit_on_failure": true,
            },
            "scouting": { "multicast": { "enabled": false } },
            "transport": { "link": { "tls": {
                "root_ca_certificate": self.path(CA),
                "connect_certificate": self.path(&format!("{stem}.pem")),
                "connect_private_key": self.path(&format!("{stem}.key")),
                "enable_mtls": true,
            } } },
        })
    }

    /// The router's Zenoh config: QUIC or TLS listeners that ask each client for a certificate
    /// this CA signed, and the rules of `system` (none with `rules` false: for the benchmark only).
    pub fn router_config(&self, system: &System, listen: &[String], rules: bool) -> Result<Value, BridgeError> {
        if let Some(plain) = listen.iter().find(|e| !is_secure_endpoint(e)) {
            return Err(invalid!(
                "--listen {plain}: with a keystore the router listens on quic/ or tls/ endpoints only"
            ));
        }
        listen.iter().for_each(|e| warn_tls(e));
        self.check(system, &Identity::router())?;
        let access = if rules { access_rules(system) } else { json!({ "enabled": false }) };
        Ok(json!({
            "mode": "router",
            "listen": { "endpoints": listen },
            "scouting": { "multicast": { "enabled": false } },
            "transport": { "link": { "tls": {
                "root_ca_certificate": self.path(CA),
                "listen_certificate": self.path(&format!("{ROUTER}.pem")),
                "listen_private_key": self.path(&format!("{ROUTER}.key")),
                "enable_mtls": true,
            } } },
            "access_control": access,
        }))
    }

    /// Checks an identity's files before any session opens: both are there, the certificate
    /// is this identity's and valid today, this keystore's CA signed it, and the key is its own.
    pub fn check(&self, system: &System, id: &Identity) -> Result<(), BridgeError> {
        keys::check(self, system, id)
    }
}

/// A secured system's router: its session, the config it was opened with, and the thread that
/// publishes what its rules refused on [`refused_key`].
pub struct SecureRouter {
    // Declared first, so dropped first: its last count goes out before the session closes.
    _announcer: refusals::Announcer,
    pub session: zenoh::Session,
    pub config: Value,
}

impl SecureRouter {
    /// Serves `system` on the QUIC or TLS endpoints `listen`, with its rules unless `rules` is
    /// false.
    pub fn serve(system: &System, keystore: &Keystore, listen: &[String], rules: bool) -> Result<Self, BridgeError> {
        let config = keystore.router_config(system, listen, rules)?;
        refusals::watch(identities(system).into_iter().map(|i| i.name).collect());
        let endpoint = listen.join(", ");
        let session = crate::net::open(crate::net::Endpoints::Secure { config: config.clone(), endpoint })?;
        let announcer = refusals::Announcer::start(&session, refused_key(system))?;
        Ok(Self { session, config, _announcer: announcer })
    }
}

/// Writes a process's Zenoh config as JSON5 (plain JSON is JSON5): the paths of its files,
/// never a key.
pub fn write_config(path: &Path, config: &Value) -> Result<(), BridgeError> {
    let text = serde_json::to_string_pretty(config).map_err(as_failed)?;
    cosim::output::write_bytes(path, format!("{text}\n").as_bytes())?;
    Ok(())
}
