//! What the router's rules refused, from whom, on which key.
//!
//! Zenoh's access control tells what it denies only in its trace log. So a router process
//! installs [`watch`]: a tracing subscriber that listens to that one module and to nothing
//! else, and counts each denial by (identity, message, key). Two details of Zenoh 1.10 shape
//! it. A denial of a declared key reads "Using cached result: ZID is unauthorized to …", without
//! the certificate's name, so names are learnt from the other lines, which carry it. And when a
//! client declares a key, the router works out all nine permissions of it at once and logs them
//! all, in a fixed order, the ones no message will ever ask for included; those lines are not
//! refusals. Zenoh logs nothing of a message it refuses on an undeclared key from a session
//! whose certificate names no identity; with a keystore's CA, whose key is not kept, there is
//! no such certificate.

use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::sync::{Mutex, OnceLock};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use tracing::field::{Field, Visit};
use tracing::level_filters::LevelFilter;
use tracing::subscriber::Interest;
use tracing::{span, Event, Metadata, Subscriber};
use zenoh::Wait;

use crate::error::{as_failed, BridgeError};

/// The module whose log tells what access control allows and denies.
const ACL: &str = "zenoh::net::routing::interceptor::access_control";
/// The permissions the router works out, in this order, when a client declares a key.
const CACHED: [&str; 9] = [
    "Query",
    "Reply",
    "Put",
    "Delete",
    "Declare/Undeclare Subscriber",
    "Declare/Undeclare Queryable",
    "Declare/Undeclare Liveliness Token",
    "Liveliness Query",
    "Declare Liveliness Subscriber",
];

/// One kind of refusal and how often it happened.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refusal {
    /// The identity (its certificate's name), or the Zenoh id of a session without one.
    pub from: String,
    /// What was refused and which way: `Put (ingress)` is a publication into the router.
    pub message: String,
    pub key: String,
    pub count: u64,
}

#[derive(Default)]
struct Book {
    /// The identities this router knows (its system's).
    identities: Vec<String>,
    /// Zenoh id → identity.
    names: HashMap<String, String>,
    counts: BTreeMap<(String, String, String), u64>,
    /// Changes since the book was opened: the publisher sends it again when this moves.
    version: u64,
}

static BOOK: OnceLock<Mutex<Book>> = OnceLock::new();

fn book() -> std::sync::MutexGuard<'static, Book> {
    BOOK.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner())
}

thread_local! {
    /// The key whose nine permissions this thread is working out, and how many it has logged.
    static CACHING: RefCell<Option<(String, usize)>> = const { RefCell::new(None) };
}

/// Whether a line of `message` on `key` is the next of the nine permissions this thread is
/// working out. A line out of that order ends the window: it is a message's own.
fn working_out(message: &str, key: &str) -> bool {
    CACHING.with(|c| {
        let mut c = c.borrow_mut();
        let next = match c.as_ref() {
            Some((k, next)) if k == key => *next,
            _ => {
                *c = None;
                return false;
            }
        };
        let expected = CACHED[next];
        let in_order = message.strip_prefix(expected).is_some_and(|flow| flow.starts_with(" ("));
        *c = match (in_order, next + 1 < CACHED.len()) {
            (true, true) => Some((key.to_string(), next + 1)),
            _ => None,
        };
        in_order
    })
}

/// Reads one line of the access-control log.
fn note(line: &str) {
    for flow in ["ACL (ingress): caching permissions for `", "ACL (egress): caching permissions for `"] {
        if let Some(rest) = line.strip_prefix(flow) {
            let key = rest.split('`').next().unwrap_or_default().to_string();
            CACHING.with(|c| *c.borrow_mut() = Some((key, 0)));
            return;
        }
    }
    if let Some((zid, _)) = line.split_once(" did not match any configured ACL subject") {
        let mut b = book();
        b.names.entry(zid.to_string()).or_insert_with(|| format!("{zid} (no certificate of this system)"));
        return;
    }
    let (head, refused, tail) = match (line.split_once(" is unauthorized to "), line.split_once(" is authorized to ")) {
        (Some((h, t)), _) => (h, true, t),
        (None, Some((h, t))) => (h, false, t),
        _ => return,
    };
    let Some((message, key)) = tail.rsplit_once(" on ") else { return };
    let (zid, subject) = match head.strip_prefix("Using cached result: ") {
        // A message on a declared key, allowed: the line of almost every sample.
        Some(_) if !refused => return,
        Some(zid) => (zid, None),
        None => match head.split_once(" on ") {
            Some((zid, subject)) => (zid, Some(subject)),
            None => (head, None),
        },
    };
    let working_out = subject.is_some() && working_out(message, key);
    let mut b = book();
    if let Some(subject) = subject {
        // The subject reads like `Interface(lo)+CertCommonName(plant)+Transport(Quic)+…`.
        if let Some(name) = b.identities.iter().find(|i| subject.contains(&format!("CertCommonName({i})"))) {
            let name = name.clone();
            b.names.insert(zid.to_string(), name);
        }
    }
    if refused && !working_out {
        let from = b.names.get(zid).cloned().unwrap_or_else(|| zid.to_string());
        let entry = (from, message.to_string(), key.to_string());
        let count = b.counts.entry(entry.clone()).or_insert(0);
        *count += 1;
        if *count == 1 {
            eprintln!("[router] refused: {} may not {} on {}", entry.0, entry.1, entry.2);
        }
        b.version += 1;
    }
}

struct Line(String);

impl Visit for Line {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.0 = value.to_string();
        }
    }
}

/// A tracing subscriber that hears the access-control module only.
struct Watch;

impl Subscriber for Watch {
    fn register_callsite(&self, metadata: &'static Metadata<'static>) -> Interest {
        match metadata.target().starts_with(ACL) {
            true => Interest::always(),
            false => Interest::never(),
        }
    }
    fn enabled(&self, metadata: &Metadata<'_>) -> bool {
        metadata.target().starts_with(ACL)
    }
    fn max_level_hint(&self) -> Option<LevelFilter> {
        Some(LevelFilter::TRACE)
    }
    fn new_span(&self, _: &span::Attributes<'_>) -> span::Id {
        span::Id::from_u64(1)
    }
    fn record(&self, _: &span::Id, _: &span::Record<'_>) {}
    fn record_follows_from(&self, _: &span::Id, _: &span::Id) {}
    fn event(&self, event: &Event<'_>) {
        let mut line = Line(String::new());
        event.record(&mut line);
        note(&line.0);
    }
    fn enter(&self, _: &span::Id) {}
    fn exit(&self, _: &span::Id) {}
}

/// Starts counting this process's router's refusals, afresh; `identities` are the names its
/// certificates may carry. The first call installs the subscriber for the whole process.
pub fn watch(identities: Vec<String>) {
    static INSTALLED: OnceLock<bool> = OnceLock::new();
    INSTALLED.get_or_init(|| tracing::subscriber::set_global_default(Watch).is_ok());
    let mut b = book();
    *b = Book { identities, version: b.version + 1, ..Book::default() };
}

/// Every refusal counted since [`watch`], in order of (identity, message, key).
pub fn refusals() -> Vec<Refusal> {
    book()
        .counts
        .iter()
        .map(|((from, message, key), &count)| Refusal {
            from: from.clone(),
            message: message.clone(),
            key: key.clone(),
            count,
        })
        .collect()
}

/// Publishes [`refusals`] on `key` from the router's own session whenever they change (at most
/// every 200 ms), until the handle is dropped.
pub struct Announcer {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Announcer {
    pub fn start(session: &zenoh::Session, key: String) -> Result<Self, BridgeError> {
        let publisher = session.declare_publisher(key).wait().map_err(as_failed)?;
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let halt = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut sent = None;
            loop {
                let last = halt.load(std::sync::atomic::Ordering::Relaxed);
                let version = book().version;
                if sent != Some(version) {
                    let bytes = serde_json::to_vec(&refusals()).expect("serialises");
                    if publisher.put(bytes).wait().is_ok() {
                        sent = Some(version);
                    }
                }
                if last {
                    return;
                }
                std::thread::sleep(Duration::from_millis(200));
            }
        });
        Ok(Self { stop, thread: Some(thread) })
    }
}

impl Drop for Announcer {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lines as Zenoh 1.10 writes them (access_control.rs), in the order it writes them.
    #[test]
    fn denials_are_counted_by_name_and_the_permissions_of_a_declaration_are_not() {
        watch(vec!["plant".into(), "recorder".into()]);
        let k = "auv/delphin2/controller/out";
        let subject = "a1b2 on Interface(lo)+CertCommonName(recorder)+Transport(Quic)+a1b2";
        note(&format!("ACL (ingress): caching permissions for `{k}` ..."));
        for (i, message) in CACHED.iter().enumerate() {
            let verdict = if i == 4 { "is authorized to" } else { "is unauthorized to" };
            note(&format!("{subject} {verdict} {message} (ingress) on {k}"));
        }
        assert!(refusals().is_empty(), "working out a declaration's permissions refuses nothing");
        // A session that matches no subject logs none of the nine: the window stays open, and
        // the next message's own line, out of the nine's order, still counts.
        note(&format!("ACL (ingress): caching permissions for `{k}` ..."));
        note(&format!("{subject} is unauthorized to Put (ingress) on {k}"));
        assert_eq!(refusals().len(), 1);
        for _ in 0..3 {
            note(&format!("Using cached result: a1b2 is unauthorized to Put (ingress) on {k}"));
        }
        note(&format!("Using cached result: a1b2 is authorized to Put (ingress) on {k}"));
        note(&format!("{subject} is unauthorized to Put (ingress) on auv/delphin2/plant/out"));
        note("ffee did not match any configured ACL subject. Default permission `Deny` will be applied");
        note(&format!("Using cached result: ffee is unauthorized to Declare Subscriber (ingress) on {k}"));
        let r = refusals();
        assert_eq!(
            r.iter().map(|r| (r.from.as_str(), r.message.as_str(), r.key.as_str(), r.count)).collect::<Vec<_>>(),
            [
                ("ffee (no certificate of this system)", "Declare Subscriber (ingress)", k, 1),
                ("recorder", "Put (ingress)", k, 4),
                ("recorder", "Put (ingress)", "auv/delphin2/plant/out", 1),
            ]
        );
        watch(Vec::new());
        assert!(refusals().is_empty(), "a new watch starts afresh");
    }
}
