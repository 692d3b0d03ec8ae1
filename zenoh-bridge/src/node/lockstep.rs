//! Lock-step: virtual time, each step waits for the samples it needs. Step k uses, from every
//! source, its sample k − delay_steps, so the run is the in-process loop, bit for bit.

use std::collections::BTreeMap;
use std::time::Duration;

use crate::net::Payload;

use super::Node;

impl Node {
    /// Virtual time: step k uses, from every source, its sample k − delay_steps.
    pub(super) fn lockstep(&mut self) -> Result<(), String> {
        let (n, dt) = (self.system.samples() as u64, self.system.step);
        let delay = self.system.node(&self.name)?.receive.delay_steps as u64;
        let timeout = Duration::from_secs_f64(self.system.input_timeout);
        let mut fmu = self.start_fmu(0.0)?;
        let mut pending: BTreeMap<(String, u64), Payload> = BTreeMap::new();
        let sources: Vec<String> = self.wiring.from.keys().cloned().collect();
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
            if k >= delay {
                let need = k - delay;
                for source in &sources {
                    let p = loop {
                        if let Some(p) = pending.remove(&(source.clone(), need)) {
                            break p;
                        }
                        if let Some(later) = pending.keys().find(|(s, seq)| s == source && *seq > need) {
                            return Err(format!(
                                "sample {need} of {source} never arrived (sample {} did): lost",
                                later.1
                            ));
                        }
                        match self.receive(timeout)? {
                            Some((s, p)) if p.seq >= need => {
                                if let Some(&stamp) = stamps.get(p.seq as usize) {
                                    if self.report.answered.last().is_none_or(|(seq, _)| *seq < p.seq) {
                                        self.report
                                            .answered
                                            .push((p.seq, self.arrived_ns.saturating_sub(stamp) as f64 * 1e-9));
                                    }
                                }
                                pending.insert((s, p.seq), p);
                            }
                            Some(_) => {}
                            None => {
                                return Err(format!(
                                    "no sample {need} from {source} within {:.0} s",
                                    timeout.as_secs_f64()
                                ))
                            }
                        }
                    };
                    self.apply(&mut fmu, source, &p)?;
                }
            }
            if self.feedthrough {
                self.publish(&mut fmu, k, t)?;
                if k == n {
                    break;
                }
            }
            fmu.do_step(t, dt)?;
        }
        Ok(())
    }
}
