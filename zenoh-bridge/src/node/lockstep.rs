//! Lock-step: virtual time, each step waits for the samples it needs. Every source sample goes
//! through its own [`Link`] in sequence order, the network model of the one `cosim` flies, so
//! the run is the in-process loop, bit for bit. With the ideal network (the default) step k
//! applies, from every source, its sample k − delay_steps at the start of the step. With a
//! virtual-time network (`receive.network`) a sample takes effect where the model makes it
//! arrive, and the step is split there.

use std::collections::BTreeMap;
use std::time::Duration;

use cosim::network::Link;

use crate::net::Payload;

use super::Node;
use crate::error::{failed, BridgeError};

impl Node {
    /// Virtual time: step k waits for the source samples that can arrive in it (sent at most
    /// k − ⌊delay_steps + delay/step⌋) and is split at each arrival inside it.
    pub(super) async fn lockstep(&mut self) -> Result<(), BridgeError> {
        let receive = self.system.node(&self.name)?.receive.clone();
        let (network, delay_steps) = (receive.network, receive.delay_steps);
        let (n, dt) = (self.system.samples() as u64, self.system.step);
        let timeout = Duration::from_secs_f64(self.system.input_timeout);
        let mut fmu = self.start_fmu(0.0)?;
        let sources: Vec<String> = self.wiring.from.keys().cloned().collect();
        let mut links: BTreeMap<String, Link<Payload>> =
            sources.iter().map(|s| (s.clone(), Link::new(&network, dt, delay_steps))).collect();
        // The next sample each source's link is to be sent, and the samples received early.
        let mut next: BTreeMap<String, u64> = sources.iter().map(|s| (s.clone(), 0)).collect();
        let mut early: BTreeMap<(String, u64), Payload> = BTreeMap::new();
        let earliest = (delay_steps as f64 + network.delay / dt).floor() as u64;
        // This node's publication stamps, to time the answers on its own clock.
        let mut stamps: Vec<u64> = Vec::with_capacity(n as usize + 1);
        for k in 0..=n {
            let t = k as f64 * dt;
            if !self.feedthrough {
                stamps.push(self.publish(&mut fmu, k, t)?);
                if k == n {
                    break;
                }
            }
            if k >= earliest {
                let upto = k - earliest;
                for source in &sources {
                    while next[source] <= upto {
                        let seq = next[source];
                        let p = loop {
                            if let Some(p) = early.remove(&(source.clone(), seq)) {
                                break p;
                            }
                            // Each source's samples come in order: a later one means this one is lost.
                            if let Some(later) = early.keys().find(|(s, later)| s == source && *later > seq) {
                                return Err(failed!(
                                    "sample {seq} of {source} never arrived (sample {} did): lost",
                                    later.1
                                ));
                            }
                            match self.receive_or_resend(timeout).await? {
                                Some((s, p)) if next.get(&s).is_some_and(|&first| p.seq >= first) => {
                                    self.note_answer(&stamps, &p);
                                    early.insert((s, p.seq), p);
                                }
                                Some(_) => {}
                                None => {
                                    return Err(failed!(
                                        "no sample {seq} from {source} within {:.0} s",
                                        timeout.as_secs_f64()
                                    ))
                                }
                            }
                        };
                        links.get_mut(source).expect("a link per source").send(seq as usize, p);
                        *next.get_mut(source).expect("a counter per source") += 1;
                    }
                }
            }
            // The step from t_k, split at each arrival inside it (one source at a time, in
            // order of arrival across them, in the sources' order at the same instant).
            let mut from = 0.0;
            loop {
                let arrival = sources
                    .iter()
                    .filter_map(|s| links.get_mut(s).and_then(|l| l.peek_in(k as usize)).map(|f| (f, s.clone())))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                let Some((_, source)) = arrival else { break };
                let (fraction, _, p) =
                    links.get_mut(&source).expect("a link per source").next_in(k as usize).expect("peeked");
                if fraction > from {
                    fmu.do_step(t + from * dt, (fraction - from) * dt)?;
                    from = fraction;
                }
                self.apply(&mut fmu, &source, &p)?;
            }
            if self.feedthrough {
                self.publish(&mut fmu, k, t)?;
                if k == n {
                    break;
                }
            }
            fmu.do_step(t + from * dt, (1.0 - from) * dt)?;
        }
        if !network.is_ideal() {
            for (source, link) in links {
                let c = link.finish();
                self.report.log.push(format!(
                    "network from {source}: {} sent, {} lost, {} stale, {} in flight",
                    c.sent, c.lost, c.stale, c.in_flight
                ));
            }
        }
        Ok(())
    }

    /// Times the answer `p` to one of this node's own samples (by its stamp), once a sample.
    fn note_answer(&mut self, stamps: &[u64], p: &Payload) {
        if let Some(&stamp) = stamps.get(p.seq as usize) {
            if self.report.answered.last().is_none_or(|(seq, _)| *seq < p.seq) {
                self.report.answered.push((p.seq, self.arrived_ns.saturating_sub(stamp) as f64 * 1e-9));
            }
        }
    }
}
