//! Real time: a tick every dt/speed of wall time. A node without feedthrough (the plant) keeps
//! the clock and applies the newest command that has arrived, with a fail-safe when commands
//! stop; a node with feedthrough (the controller) is driven by its inputs and answers each at
//! once. Both pass their inputs through the injected conditions (delay, jitter, loss).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use fmu_host::{FmuInstance, Value};

use crate::net::{self, Conditions, Payload};

use super::{clock, Node, NodeReport};
use crate::error::{failed, BridgeError};
use crate::system::NodeConfig;

/// The answer bookkeeping of the clocked node: when each own sample was published, which were
/// answered, and the sequence number of the newest sample applied from each source.
struct Answers {
    stamps: Vec<u64>,
    answered: Vec<bool>,
    newest: BTreeMap<String, u64>,
}

impl Answers {
    fn new(n: u64) -> Self {
        Self {
            stamps: Vec::with_capacity(n as usize + 1),
            answered: vec![false; n as usize + 1],
            newest: BTreeMap::new(),
        }
    }

    /// Books a sample from `source` released at tick `k`: if it answers one of this node's
    /// samples (same sequence number), its latency from that publication and whether it came
    /// in time for the step after it. Returns the sample if it is the newest of its source
    /// (to apply), None if a newer one came first (stale).
    fn take(&mut self, report: &mut NodeReport, source: String, p: Payload, k: u64) -> Option<Payload> {
        let seq = p.seq as usize;
        if let (Some(&stamp), Some(done)) = (self.stamps.get(seq), self.answered.get_mut(seq)) {
            if !*done {
                *done = true;
                report.answered.push((p.seq, net::now_ns().saturating_sub(stamp) as f64 * 1e-9));
                if k > p.seq + 1 {
                    report.late += 1;
                }
            }
        }
        if self.newest.get(&source).is_none_or(|&old| p.seq > old) {
            self.newest.insert(source, p.seq);
            Some(p)
        } else {
            None
        }
    }
}

/// The plant's fail-safe: the safe inputs applied once no command has arrived for
/// `hold_timeout` of wall time, until commands return.
struct FailSafe {
    last_answer: Instant,
    holding: bool,
}

impl FailSafe {
    /// At the tick of time `t`, after a step in which a command arrived (`any`) or not.
    fn update(
        &mut self,
        node: &mut Node,
        fmu: &mut FmuInstance,
        config: &NodeConfig,
        t: f64,
        any: bool,
    ) -> Result<(), BridgeError> {
        if any {
            self.last_answer = Instant::now();
            if self.holding {
                self.holding = false;
                node.log(t, "commands are back: applying them again".into());
            }
        } else if !self.holding
            && self.last_answer.elapsed().as_secs_f64() >= config.hold_timeout
            && !config.safe_inputs.is_empty()
        {
            self.holding = true;
            for (input, v) in &config.safe_inputs {
                fmu.set(input, Value::Real(*v))?;
            }
            let what: Vec<String> = config.safe_inputs.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            node.log(
                t,
                format!(
                    "no command for {:.2} s of wall time (hold_timeout {} s): applying the safe inputs {}",
                    self.last_answer.elapsed().as_secs_f64(),
                    config.hold_timeout,
                    what.join(", ")
                ),
            );
        }
        Ok(())
    }
}

impl Node {
    /// Real time, for a node without feedthrough (the plant): a tick every dt/speed of wall
    /// time; an answer is applied where it arrives inside the step (the FMU integrated up to
    /// that instant), a stale one dropped; without answers for `hold_timeout` the safe inputs
    /// are applied until answers return.
    pub(super) async fn realtime_clocked(&mut self) -> Result<(), BridgeError> {
        let (n, dt, speed) = (self.system.samples() as u64, self.system.step, self.system.speed);
        let config = self.system.node(&self.name)?.clone();
        let mut conditions =
            Conditions::new(&config.receive, self.system.seed ^ cosim::shard::fnv(self.name.as_bytes()), speed);
        let mut fmu = self.start_fmu(0.0)?;
        let period = Duration::from_secs_f64(dt / speed);
        let mut answers = Answers::new(n);
        // The clock starts once sample 0 has been answered, so a slow start (sessions still
        // meeting after the handshake) never trips the fail-safe. Sample 0 is published again
        // every 100 ms until then, in case a copy was lost (the controller answers the first
        // it gets and steps over the rest; the recorder keeps the first).
        let first_answer = self.first_answer(&mut fmu, &mut answers).await?;
        // A fleet's clocks are spread over the period in slots 1 ms apart (`fleet::phase`):
        // ticking together, N plants' samples would queue behind each other in the sessions
        // at every tick. The phases count from one grid of the process, from the first tick
        // after this node's start, so the spread holds whenever each node started. Each
        // vehicle's loop is the same; only its phase differs.
        let phase = crate::fleet::phase(&self.system, &self.name);
        let start = clock::next_tick(Instant::now(), period) + period.mul_f64(phase);
        // Sample 0's answer goes through the injected network like every answer, counted from
        // the clock's start: it takes effect where it arrives in the first step.
        if let Some((source, p)) = first_answer {
            conditions.arrive(source, p, start);
        }
        let mut fail_safe = FailSafe { last_answer: Instant::now(), holding: false };
        // Simulated time the FMU has been integrated to. A command is applied where it arrives
        // inside a step (as the virtual-time network does): the FMU integrates up to the
        // arrival, then flies the new command for the rest of the step.
        let mut t_fmu = 0.0;
        let mut any = false;
        for k in 0..n {
            let t = k as f64 * dt;
            fail_safe.update(self, &mut fmu, &config, t, any)?;
            any = false;
            let tick = start + period * k as u32;
            let deadline = start + period * (k + 1) as u32;
            // Until the next tick, apply what arrives where it arrives.
            loop {
                let now = Instant::now();
                for (source, p) in conditions.release(now) {
                    if let Some(p) = answers.take(&mut self.report, source.clone(), p, k + 1) {
                        // Never past the step's end: that instant is published at the tick.
                        let at = (t + now.saturating_duration_since(tick).as_secs_f64() * speed).min(t + dt);
                        if at > t_fmu {
                            fmu.do_step(t_fmu, at - t_fmu)?;
                            t_fmu = at;
                        }
                        self.apply(&mut fmu, &source, &p)?;
                        any = true;
                    }
                }
                if now >= deadline {
                    break;
                }
                let until = conditions.next_release().map_or(deadline, |r| r.min(deadline));
                if let Some((source, p)) = self.receive_by(until).await? {
                    conditions.arrive(source, p, Instant::now());
                }
            }
            if deadline.elapsed() > period {
                self.report.missed_deadlines += 1;
            }
            if t + dt > t_fmu {
                fmu.do_step(t_fmu, t + dt - t_fmu)?;
            }
            t_fmu = t + dt;
            answers.stamps.push(self.publish(&mut fmu, k + 1, t + dt)?);
        }
        self.count_in_flight(&config, &mut conditions, &mut answers).await?;
        self.report.lost = answers.answered[..n as usize].iter().filter(|a| !**a).count() as u64;
        self.report.dropped = conditions.dropped.clone();
        Ok(())
    }

    /// Publishes sample 0 and waits for its answer (none for a node without inputs),
    /// publishing it again every 100 ms in case a copy was lost (the controller answers the
    /// first it gets and steps over the rest; the recorder keeps the first).
    async fn first_answer(
        &mut self,
        fmu: &mut FmuInstance,
        answers: &mut Answers,
    ) -> Result<Option<(String, Payload)>, BridgeError> {
        answers.stamps.push(self.publish(fmu, 0, 0.0)?);
        if self.wiring.from.is_empty() {
            return Ok(None);
        }
        let timeout = Duration::from_secs_f64(self.system.input_timeout);
        let waited = Instant::now();
        loop {
            if waited.elapsed() > timeout {
                return Err(failed!("no answer to sample 0 within {:.0} s: is every node up?", timeout.as_secs_f64()));
            }
            match self.receive(Duration::from_millis(100)).await? {
                Some((source, p)) if p.seq == 0 => return Ok(Some((source, p))),
                Some(_) => {}
                None => answers.stamps[0] = self.publish(fmu, 0, 0.0)?,
            }
        }
    }

    /// After the last tick: the answers still in flight (delay, jitter and the wall clock's
    /// slack) are counted, not applied.
    async fn count_in_flight(
        &mut self,
        config: &NodeConfig,
        conditions: &mut Conditions,
        answers: &mut Answers,
    ) -> Result<(), BridgeError> {
        let (n, speed) = (self.system.samples() as u64, self.system.speed);
        let network = &config.receive.network;
        let in_flight = config.receive.delay + config.receive.jitter + (network.delay + 5.0 * network.jitter) / speed;
        let grace = Instant::now() + Duration::from_secs_f64(in_flight + 0.3);
        while Instant::now() < grace {
            let now = Instant::now();
            for (source, p) in conditions.release(now) {
                let _ = answers.take(&mut self.report, source, p, n + 1);
            }
            if let Some((source, p)) = self.receive(Duration::from_millis(10)).await? {
                conditions.arrive(source, p, Instant::now());
            }
        }
        Ok(())
    }

    /// Real time, for a node with feedthrough (the controller): driven by its inputs. Each
    /// sample that arrives is answered at once; samples that never came are stepped over with
    /// the inputs held. Starts at the first sample it sees, so it can join a running system.
    pub(super) async fn realtime_driven(&mut self) -> Result<(), BridgeError> {
        let (n, dt) = (self.system.samples() as u64, self.system.step);
        let config = self.system.node(&self.name)?.clone();
        let mut conditions = Conditions::new(
            &config.receive,
            self.system.seed ^ cosim::shard::fnv(self.name.as_bytes()),
            self.system.speed,
        );
        let timeout = Duration::from_secs_f64(self.system.input_timeout);
        let mut fmu: Option<FmuInstance> = None;
        let mut next: u64 = 0;
        let mut last_input = Instant::now();
        loop {
            let now = Instant::now();
            for (source, p) in conditions.release(now) {
                if p.seq < next && fmu.is_some() {
                    continue; // older than what was already answered
                }
                let f = match fmu.as_mut() {
                    Some(f) => f,
                    None => {
                        next = p.seq;
                        self.log(p.t, format!("starting at sample {}", p.seq));
                        fmu.insert(self.start_fmu(p.t)?)
                    }
                };
                while next < p.seq {
                    f.do_step(next as f64 * dt, dt)?;
                    next += 1;
                }
                self.apply(f, &source, &p)?;
                self.publish(f, p.seq, p.t)?;
                if p.seq >= n {
                    self.report.dropped = conditions.dropped.clone();
                    return Ok(());
                }
                f.do_step(p.t, dt)?;
                next = p.seq + 1;
            }
            // A held sample (injected delay) is released to the microsecond; otherwise the wait
            // only looks at the input timeout, and tokio's millisecond timer is enough.
            let got = match conditions.next_release() {
                Some(release) => self.receive_by(release).await?,
                None => self.receive(Duration::from_millis(100)).await?,
            };
            match got {
                Some((source, p)) => {
                    last_input = Instant::now();
                    conditions.arrive(source, p, last_input);
                }
                None if conditions.next_release().is_none() && last_input.elapsed() > timeout => {
                    self.report.dropped = conditions.dropped.clone();
                    return Err(failed!("no input for {:.0} s: giving up", timeout.as_secs_f64()));
                }
                None => {}
            }
        }
    }
}
