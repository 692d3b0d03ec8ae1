use super::*;
use crate::security::refusals::Refusal;

/// Everything the recorder took in.
#[derive(Default)]
pub struct Record {
    /// (node, sample, arrival stamp \[ns\]) in arrival order.
    pub samples: Vec<(String, Payload, u64)>,
    pub reports: BTreeMap<String, NodeReport>,
    pub errors: Vec<String>,
    /// A secured system: the router's newest count of what its rules refused.
    pub refused: Option<Vec<Refusal>>,
}

/// A record's samples by node, each node's in the order they came.
pub(super) type SamplesByNode<'a> = std::collections::HashMap<&'a str, Vec<&'a (String, Payload, u64)>>;

impl Record {
    /// The samples by node: one pass over the record, however many nodes.
    pub(super) fn by_node(&self) -> SamplesByNode<'_> {
        let mut out = SamplesByNode::new();
        for sample in &self.samples {
            out.entry(sample.0.as_str()).or_default().push(sample);
        }
        out
    }
}

/// The samples of `node` in `by_node`, in the order they came (none if it sent none).
pub(super) fn samples_of<'a>(by_node: &'a SamplesByNode, node: &str) -> &'a [&'a (String, Payload, u64)] {
    by_node.get(node).map_or(&[], Vec::as_slice)
}

enum Event {
    Sample(String, Payload, u64),
    Report(String, NodeReport),
    Refused(Vec<Refusal>),
    Bad(String),
}

/// A Zenoh session subscribed to every node's samples and end-of-run report.
pub struct Recorder {
    session: zenoh::Session,
    events: std::sync::mpsc::Receiver<Event>,
    /// Whether the system is secured: then the record says what the router refused.
    secured: bool,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
}

impl Recorder {
    pub fn open(system: &System, config: Option<&Path>) -> Result<Self, BridgeError> {
        let session = net::open(net::endpoints_of(system, &[RECORDER.to_string()], config)?)?;
        let (tx, events) = std::sync::mpsc::channel();
        let node_of = |key: &str| key.rsplit('/').nth(1).unwrap_or_default().to_string();
        let samples = {
            let tx = tx.clone();
            session
                .declare_subscriber(format!("{}/*/out", system.prefix))
                .callback(move |s| {
                    let node = node_of(s.key_expr().as_str());
                    let _ = tx.send(match net::decode(&s.payload().to_bytes()) {
                        Ok(p) => Event::Sample(node, p, net::now_ns()),
                        Err(e) => Event::Bad(format!("{}: {e}", s.key_expr())),
                    });
                })
                .wait()
                .map_err(as_failed)?
        };
        let reports = {
            let tx = tx.clone();
            session
                .declare_subscriber(format!("{}/*/report", system.prefix))
                .callback(move |s| {
                    let node = node_of(s.key_expr().as_str());
                    if let Ok(r) = serde_json::from_slice::<NodeReport>(&s.payload().to_bytes()) {
                        let _ = tx.send(Event::Report(node, r));
                    }
                })
                .wait()
                .map_err(as_failed)?
        };
        let mut subscribers = vec![samples, reports];
        if system.security.is_some() {
            let refused = session
                .declare_subscriber(crate::security::refused_key(system))
                .callback(move |s| {
                    if let Ok(r) = serde_json::from_slice::<Vec<Refusal>>(&s.payload().to_bytes()) {
                        let _ = tx.send(Event::Refused(r));
                    }
                })
                .wait()
                .map_err(as_failed)?;
            subscribers.push(refused);
        }
        Ok(Self { session, events, secured: system.security.is_some(), _subscribers: subscribers })
    }

    /// Its session, for a handshake on another thread.
    pub fn session(&self) -> zenoh::Session {
        self.session.clone()
    }

    pub fn handshake(&self, system: &System) -> Result<(), BridgeError> {
        net::handshake(&self.session, system, RECORDER, Duration::from_secs_f64(system.input_timeout))
    }

    /// Takes in events until every node has reported and `linger` passed, or nothing arrived
    /// for `idle`.
    pub fn collect(self, system: &System, idle: Duration) -> Record {
        let mut record = Record { refused: self.secured.then(Vec::new), ..Record::default() };
        let mut seen: std::collections::HashSet<(String, u64)> = std::collections::HashSet::new();
        let mut all_reported: Option<Instant> = None;
        let linger = Duration::from_millis(300);
        loop {
            let wait = match all_reported {
                Some(at) => linger.saturating_sub(at.elapsed()),
                None => idle,
            };
            match self.events.recv_timeout(wait) {
                Ok(Event::Sample(node, p, at)) => {
                    // A sample published again (the plant's sample 0 until it is answered) is
                    // recorded once, at its first arrival.
                    if seen.insert((node.clone(), p.seq)) {
                        record.samples.push((node, p, at));
                    }
                }
                Ok(Event::Report(node, r)) => {
                    record.reports.insert(node, r);
                }
                Ok(Event::Refused(r)) => {
                    for new in r.iter().filter(|n| {
                        !record
                            .refused
                            .iter()
                            .flatten()
                            .any(|o| o.message == n.message && o.from == n.from && o.key == n.key)
                    }) {
                        eprintln!("[recorder] the router refused {}: {} on {}", new.from, new.message, new.key);
                    }
                    record.refused = Some(r);
                }
                Ok(Event::Bad(e)) => record.errors.push(e),
                Err(_) if all_reported.is_some() => break,
                Err(_) => {
                    let missing: Vec<&String> =
                        system.nodes.keys().filter(|n| !record.reports.contains_key(*n)).collect();
                    eprintln!(
                        "[recorder] nothing arrived for {:.1} s: stopping (no end-of-run report from {missing:?})",
                        idle.as_secs_f64()
                    );
                    break;
                }
            }
            if all_reported.is_none() && system.nodes.keys().all(|n| record.reports.contains_key(n)) {
                all_reported = Some(Instant::now());
            }
        }
        let _ = self.session.close().wait();
        record
    }
}

/// A run of missing sequence numbers in a node's record.
#[derive(Debug, Clone, Serialize)]
pub struct Gap {
    pub node: String,
    pub first: u64,
    pub last: u64,
}

/// The missing samples of every node, as ranges.
pub(super) fn gaps(system: &System, by_node: &SamplesByNode) -> Vec<Gap> {
    let n = system.samples() as u64;
    let mut out = Vec::new();
    for node in system.nodes.keys() {
        let of_node = samples_of(by_node, node);
        let seen: std::collections::BTreeSet<u64> = of_node.iter().map(|(_, p, _)| p.seq).collect();
        let mut k = 0;
        while k <= n {
            if seen.contains(&k) {
                k += 1;
                continue;
            }
            let first = k;
            while k <= n && !seen.contains(&k) {
                k += 1;
            }
            out.push(Gap { node: node.clone(), first, last: k - 1 });
        }
    }
    out
}
