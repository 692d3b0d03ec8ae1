//! The network between the controller and the plant, in virtual time: each command the
//! controller computes at sample k (time t_k) reaches the plant after a delay τ_k, or is lost.
//! The plant flies the command it has until the next one arrives, also inside a sample period:
//! a command that arrives τ after t_k acts from t_k + τ on (as TrueTime simulates a network),
//! not from the next sample.
//!
//! - τ_k = `delay` + a jitter drawn per command: uniform on [0, `jitter`) or exponential with
//!   mean `jitter`;
//! - losses follow a two-state (Gilbert) chain: in the bad state every command is lost, in the
//!   good state none; `loss` is the long-run fraction lost and `burst` the mean length of a
//!   run of losses (1: independent losses, a Bernoulli channel);
//! - two draws of one ChaCha8 stream seeded with `seed` per command, whatever the settings, so
//!   the same seed gives the same bits everywhere (in process, through the FMUs);
//! - a command that arrives after a newer one was applied is dropped (and counted): the plant
//!   applies the newest command it has.
//!
//! Pure: no I/O.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::interval::Interval;

/// How a command's jitter is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum JitterKind {
    /// Uniform on [0, jitter).
    #[default]
    Uniform,
    /// Exponential with mean `jitter` (a queue's waiting time).
    Exponential,
}

// The one list of the laws' names: the scenario and system files, `--jitter-kind`, its help.
fmu_export::choices!(JitterKind, what: "jitter law", type_name: "JitterKind", {
    Uniform => "uniform", "uniform on [0, jitter)";
    Exponential => "exponential", "exponential with mean jitter (a queue's waiting time)";
});

/// The network's settings. The default is the ideal network: no delay, no loss.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Network {
    /// Delay of every command \[s\], any fraction of a sample.
    pub delay: f64,
    /// Jitter on top of `delay` \[s\]: the width of the uniform law or the exponential's mean.
    pub jitter: f64,
    pub jitter_kind: JitterKind,
    /// Long-run fraction of the commands lost, in [0, 1).
    pub loss: f64,
    /// Mean length of a burst of losses, in commands (>= 1; 1 = independent losses).
    pub burst: f64,
    /// Seed of the network's random stream (jitter and losses).
    pub seed: u64,
}

impl Default for Network {
    fn default() -> Self {
        Self { delay: 0.0, jitter: 0.0, jitter_kind: JitterKind::Uniform, loss: 0.0, burst: 1.0, seed: 0 }
    }
}

/// The delay a compensating controller is told, in its whole samples: `delay_steps` and the
/// network's delay rounded to samples (its predictor has no finer resolution).
pub fn known_delay_steps(delay_steps: usize, delay: f64, dt: f64) -> usize {
    delay_steps + (delay / dt).round() as usize
}

/// Largest delay or jitter accepted \[s\]: an hour, far beyond any link and any run.
pub const MAX_DELAY: f64 = 3600.0;
/// The longest mean burst of losses, in commands.
pub const MAX_BURST: f64 = 1e6;

/// The range of a delay and of a jitter \[s\].
pub const DELAY: Interval = Interval::closed(0.0, MAX_DELAY, "s");
/// The range of the long-run fraction lost.
pub const LOSS: Interval = Interval { low: 0.0, high: 1.0, open_low: false, open_high: true, unit: "" };
/// The range of a mean burst length, in commands.
pub const BURST: Interval = Interval::closed(1.0, MAX_BURST, "commands");

impl Network {
    /// No delay, no jitter, no loss: the loop of `delay_steps` alone.
    pub fn is_ideal(&self) -> bool {
        self.delay == 0.0 && self.jitter == 0.0 && self.loss == 0.0
    }

    /// The first invalid setting, named, with why.
    pub fn invalid(&self) -> Option<(&'static str, f64, String)> {
        let settings = [
            ("delay", self.delay, DELAY),
            ("jitter", self.jitter, DELAY),
            ("loss", self.loss, LOSS),
            ("burst", self.burst, BURST),
        ];
        settings
            .into_iter()
            .find(|(_, v, range)| !(v.is_finite() && range.contains(*v)))
            .map(|(name, v, range)| (name, v, format!("must be {}", range.describe())))
    }
}

/// Where a command lands: the sample period it arrives in (counted from the sample it was
/// sent at) and the fraction of that period that has passed, in [0, 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrival {
    pub periods: usize,
    pub fraction: f64,
}

/// A fraction this close to a whole period is that period: a delay of exactly k samples, in
/// seconds, flies as `delay_steps = k` does, bit for bit.
const WHOLE: f64 = 1e-9;

/// The channel of one run: draws each command's fate in the order the commands are sent.
#[derive(Debug, Clone)]
pub struct Channel {
    network: Network,
    dt: f64,
    /// Whole samples of delay on top of the network (`delay_steps`).
    delay_steps: usize,
    rng: ChaCha8Rng,
    /// In a burst of losses (the Gilbert chain's bad state).
    bad: bool,
}

impl Channel {
    pub fn new(network: &Network, dt: f64, delay_steps: usize) -> Self {
        Self { network: *network, dt, delay_steps, rng: ChaCha8Rng::seed_from_u64(network.seed), bad: false }
    }

    /// A uniform draw in [0, 1) with 53 random bits.
    fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// The network delay of the next command \[s\], or None if it is lost: the draw that
    /// virtual time (`send`) and the real-time nodes (which wait it out on the wall clock)
    /// share, so the same seed gives both the same losses and delays.
    pub fn draw(&mut self) -> Option<f64> {
        if self.network.is_ideal() {
            return Some(0.0);
        }
        let (u_loss, u_jitter) = (self.uniform(), self.uniform());
        let n = &self.network;
        // The Gilbert chain: leave a burst with probability 1/burst; enter one with the
        // probability that makes the stationary loss `loss`.
        let leave = 1.0 / n.burst;
        let enter = if n.loss > 0.0 { (n.loss * leave / (1.0 - n.loss)).min(1.0) } else { 0.0 };
        self.bad = if self.bad { u_loss >= leave } else { u_loss < enter };
        if self.bad {
            return None;
        }
        let jitter = match n.jitter_kind {
            JitterKind::Uniform => n.jitter * u_jitter,
            // -mean·ln(1 − u), through libm: the same bits on every platform.
            JitterKind::Exponential => -n.jitter * libm::log1p(-u_jitter),
        };
        Some(n.delay + jitter)
    }

    /// The fate of the next command: where it arrives, or None if it is lost.
    pub fn send(&mut self) -> Option<Arrival> {
        if self.network.is_ideal() {
            // Nothing to draw: every command arrives `delay_steps` later, at the sample.
            return Some(Arrival { periods: self.delay_steps, fraction: 0.0 });
        }
        let tau = self.draw()?;
        let lag = self.delay_steps as f64 + tau / self.dt;
        let mut periods = lag.floor();
        let mut fraction = lag - periods;
        if fraction < WHOLE {
            fraction = 0.0;
        } else if fraction > 1.0 - WHOLE {
            periods += 1.0;
            fraction = 0.0;
        }
        Some(Arrival { periods: periods as usize, fraction })
    }
}

/// Commands in flight over a [`Channel`], of any type `C` (a thrust pair in `cosim`, a sample
/// of wired values on a Zenoh node): sent once a sample, handed out in the period they arrive
/// in, in order of arrival, the stale ones (older than one handed out) dropped and counted.
#[derive(Debug, Clone)]
pub struct Link<C> {
    channel: Channel,
    /// (period, fraction, sent, command), in order of arrival.
    in_flight: std::collections::VecDeque<(usize, f64, usize, C)>,
    newest: Option<usize>,
    pub counts: NetworkCounts,
}

impl<C> Link<C> {
    pub fn new(network: &Network, dt: f64, delay_steps: usize) -> Self {
        Self {
            channel: Channel::new(network, dt, delay_steps),
            // Room for the commands a few periods of delay keep in flight.
            in_flight: std::collections::VecDeque::with_capacity(8 + delay_steps),
            newest: None,
            counts: NetworkCounts::default(),
        }
    }

    /// Sends the command of sample `k` (samples are sent in order, once each).
    pub fn send(&mut self, k: usize, command: C) {
        self.counts.sent += 1;
        match self.channel.send() {
            None => self.counts.lost += 1,
            Some(a) => {
                let key = (k + a.periods, a.fraction, k);
                let at = self.in_flight.partition_point(|e| (e.0, e.1, e.2) <= key);
                self.in_flight.insert(at, (key.0, key.1, key.2, command));
            }
        }
    }

    /// The next command that takes effect in period `k`: (fraction of the period, the sample
    /// it was sent at, the command); None when no more arrive in it.
    pub fn next_in(&mut self, k: usize) -> Option<(f64, usize, C)> {
        while self.in_flight.front().is_some_and(|e| e.0 == k) {
            let (_, fraction, sent, command) = self.in_flight.pop_front().expect("checked");
            if self.newest.is_some_and(|newest| sent < newest) {
                self.counts.stale += 1;
                continue;
            }
            self.newest = Some(sent);
            return Some((fraction, sent, command));
        }
        None
    }

    /// The fraction of period `k` at which the next command that takes effect in it arrives
    /// (the one [`Link::next_in`] hands out next); stale ones before it are dropped.
    pub fn peek_in(&mut self, k: usize) -> Option<f64> {
        while let Some(&(period, fraction, sent, _)) = self.in_flight.front() {
            if period != k {
                return None;
            }
            if self.newest.is_some_and(|newest| sent < newest) {
                self.in_flight.pop_front();
                self.counts.stale += 1;
                continue;
            }
            return Some(fraction);
        }
        None
    }

    /// The counts at the end of a run (what is still travelling included).
    pub fn finish(mut self) -> NetworkCounts {
        self.counts.in_flight = self.in_flight.len();
        self.counts
    }
}

/// What the network did in a run, for `network.json`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct NetworkCounts {
    pub sent: usize,
    pub lost: usize,
    /// Arrived after a newer command had been applied, and dropped.
    pub stale: usize,
    /// Still in flight when the run ended.
    pub in_flight: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel(n: Network) -> Channel {
        Channel::new(&n, 0.1, 0)
    }

    #[test]
    fn whole_sample_delays_land_on_the_sample_grid() {
        for (delay, periods) in [(0.0, 0), (0.1, 1), (0.3, 3), (0.7, 7)] {
            let mut c = channel(Network { delay, ..Default::default() });
            assert_eq!(c.send(), Some(Arrival { periods, fraction: 0.0 }), "{delay}");
        }
        let mut c = Channel::new(&Network { delay: 0.2, ..Default::default() }, 0.1, 3);
        assert_eq!(c.send(), Some(Arrival { periods: 5, fraction: 0.0 }), "delay_steps adds whole samples");
        let mut c = channel(Network { delay: 0.05, ..Default::default() });
        let a = c.send().unwrap();
        assert_eq!(a.periods, 0);
        assert!((a.fraction - 0.5).abs() < 1e-12);
    }

    #[test]
    fn the_same_seed_gives_the_same_fates_and_two_draws_a_command() {
        let n = Network { delay: 0.02, jitter: 0.3, loss: 0.3, burst: 3.0, seed: 9, ..Default::default() };
        let (mut a, mut b) = (channel(n), channel(n));
        let fates: Vec<_> = (0..1000).map(|_| a.send()).collect();
        assert_eq!(fates, (0..1000).map(|_| b.send()).collect::<Vec<_>>());
        // Changing the loss leaves the jitter of the commands that arrive in both runs alone.
        let mut lossless = channel(Network { loss: 0.0, ..n });
        for f in fates {
            let g = lossless.send().unwrap();
            if let Some(f) = f {
                assert_eq!(f, g);
            }
        }
    }

    #[test]
    fn losses_come_at_the_stated_rate_in_bursts_of_the_stated_length() {
        let mut c = channel(Network { loss: 0.2, burst: 4.0, seed: 1, ..Default::default() });
        let lost: Vec<bool> = (0..200_000).map(|_| c.send().is_none()).collect();
        let rate = lost.iter().filter(|l| **l).count() as f64 / lost.len() as f64;
        let bursts = lost.windows(2).filter(|w| w[1] && !w[0]).count() as f64;
        let mean_burst = lost.iter().filter(|l| **l).count() as f64 / bursts;
        assert!((rate - 0.2).abs() < 0.01, "{rate}");
        assert!((mean_burst - 4.0).abs() < 0.2, "{mean_burst}");
        let mut none = channel(Network { jitter: 0.1, ..Default::default() });
        assert!((0..10_000).all(|_| none.send().is_some()));
    }

    #[test]
    fn jitter_has_the_stated_law() {
        let mean = |kind| {
            let mut c = channel(Network { jitter: 0.04, jitter_kind: kind, seed: 5, ..Default::default() });
            let lags: Vec<f64> =
                (0..100_000).map(|_| c.send().map(|a| (a.periods as f64 + a.fraction) * 0.1).unwrap()).collect();
            (lags.iter().sum::<f64>() / lags.len() as f64, lags.iter().cloned().fold(0.0, f64::max))
        };
        let (uniform_mean, uniform_max) = mean(JitterKind::Uniform);
        assert!((uniform_mean - 0.02).abs() < 5e-4 && uniform_max < 0.04);
        let (exponential_mean, exponential_max) = mean(JitterKind::Exponential);
        assert!((exponential_mean - 0.04).abs() < 1e-3 && exponential_max > 0.3);
    }

    #[test]
    fn invalid_settings_are_named() {
        assert_eq!(Network { loss: 1.0, ..Default::default() }.invalid().unwrap().0, "loss");
        assert_eq!(Network { delay: -0.1, ..Default::default() }.invalid().unwrap().0, "delay");
        assert_eq!(Network { jitter: f64::NAN, ..Default::default() }.invalid().unwrap().0, "jitter");
        assert_eq!(Network { burst: 0.5, ..Default::default() }.invalid().unwrap().0, "burst");
        assert!(Network::default().invalid().is_none() && Network::default().is_ideal());
    }
}
