//! The command-line vocabulary that `cosim` and `zenoh-bridge` share: the flags of the network,
//! the scenario and the noise, each with one name, one parser and one meaning in both programs.
//!
//! - A flag's parser checks its range, so clap refuses a bad value with the flag's name before
//!   any work starts (exit status 2).
//! - Every list flag takes `a,b,c`; a number list also takes `start:stop:step` (inclusive), and
//!   the two mix (`0,1e-4:5e-4:1e-4`). A list of whole numbers may leave out the step (`3:40`).
//! - A choice (a feedback mode, a QP solver, a jitter law) takes the names of its
//!   [`Choice`] table, and its help lists them from there.
//! - An old spelling still parses for one release, as a hidden flag that prints a one-line note
//!   ([`deprecated`]).

use std::marker::PhantomData;

use clap::builder::{PossibleValue, StringValueParser, TypedValueParser};
use clap::Args;
use fmu_export::Choice;

use crate::interval::{self, Interval};
use crate::network::{self, JitterKind, Network};
use crate::scenario::Scenario;
use crate::Error;

/// The most values a list flag may expand to.
pub const MAX_LIST: usize = 10_000;

/// A list a flag gave, in the order given. Its own type, so that clap reads it as one value
/// (a `Vec` field would be a flag that repeats).
#[derive(Debug, Clone, PartialEq)]
pub struct List<T>(pub Vec<T>);

impl<T> std::ops::Deref for List<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.0
    }
}

impl<T> From<List<T>> for Vec<T> {
    fn from(l: List<T>) -> Self {
        l.0
    }
}

/// `value` read by `f`; a refusal becomes clap's error, which names the flag and the value.
fn read<T: Clone + Send + Sync + 'static>(
    cmd: &clap::Command,
    arg: Option<&clap::Arg>,
    value: &std::ffi::OsStr,
    f: impl Fn(&str) -> Result<T, String> + Clone + Send + Sync + 'static,
) -> Result<T, clap::Error> {
    StringValueParser::new().try_map(move |s: String| f(&s)).parse_ref(cmd, arg, value)
}

/// One number in an [`Interval`].
#[derive(Clone, Copy)]
pub struct Number(pub &'static Interval);

impl TypedValueParser for Number {
    type Value = f64;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<f64, clap::Error> {
        let within = self.0;
        read(cmd, arg, value, move |s| f64::one(s.trim(), Some(within)))
    }
}

/// One name of a [`Choice`] table; the help lists the names with their descriptions.
pub struct Named<C>(PhantomData<C>);

impl<C> Clone for Named<C> {
    fn clone(&self) -> Self {
        Named(PhantomData)
    }
}

/// The parser of one name of `C`.
pub fn named<C: Choice + Send + Sync>() -> Named<C> {
    Named(PhantomData)
}

/// The help's entries for `C`: each name with its description (for [`choice_item!`] too).
#[doc(hidden)]
pub fn possible<C: Choice>() -> Vec<PossibleValue> {
    C::ALL.iter().map(|c| PossibleValue::new(c.name()).help(c.describe())).collect()
}

impl<C: Choice + Send + Sync> TypedValueParser for Named<C> {
    type Value = C;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<C, clap::Error> {
        read(cmd, arg, value, |s| C::parse_name(s.trim()).map_err(|e| e.to_string()))
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(possible::<C>().into_iter()))
    }
}

/// What a list may hold: how one value reads, and what `start:stop:step` means for it.
pub trait Item: Copy + Send + Sync + 'static {
    /// One value, checked against the list's range where it has one.
    fn one(text: &str, within: Option<&Interval>) -> Result<Self, String>;
    /// The values of `start:stop:step`, inclusive; `step` is None when left out.
    fn range(start: &str, stop: &str, step: Option<&str>, within: Option<&Interval>) -> Result<Vec<Self>, String>;
    /// The names a list of this item may hold, for the help (none for numbers).
    fn possible_values() -> Vec<PossibleValue> {
        Vec::new()
    }
}

fn check(v: f64, within: Option<&Interval>) -> Result<f64, String> {
    match within {
        Some(i) => i.check(v),
        None if v.is_finite() => Ok(v),
        None => Err(format!("{v} is not finite")),
    }
}

impl Item for f64 {
    fn one(text: &str, within: Option<&Interval>) -> Result<Self, String> {
        let v = text.parse::<f64>().map_err(|_| format!("`{text}` is not a number"))?;
        check(v, within)
    }

    fn range(start: &str, stop: &str, step: Option<&str>, within: Option<&Interval>) -> Result<Vec<Self>, String> {
        let whole = format!("{start}:{stop}:{}", step.unwrap_or(""));
        let step = step.ok_or_else(|| format!("`{start}:{stop}`: a range of numbers is start:stop:step"))?;
        let (start, stop) = (f64::one(start, within)?, f64::one(stop, within)?);
        let step = f64::one(step, None)?;
        if !(step > 0.0 && stop >= start) {
            return Err(format!("`{whole}`: need start <= stop and step > 0"));
        }
        let n = ((stop - start) / step + 1e-9).floor();
        if n >= MAX_LIST as f64 {
            return Err(format!("`{whole}` has more than {MAX_LIST} values"));
        }
        // Round to 12 significant digits so 3·1e-4 is the double nearest 0.0003, as typed.
        let value = |i: usize| format!("{:.12e}", start + i as f64 * step).parse().expect("formatted float parses");
        Ok((0..=n as usize).map(value).collect())
    }
}

impl Item for usize {
    fn one(text: &str, within: Option<&Interval>) -> Result<Self, String> {
        let v = text.parse::<usize>().map_err(|_| format!("`{text}` is not a whole number"))?;
        check(v as f64, within).map(|_| v)
    }

    fn range(start: &str, stop: &str, step: Option<&str>, within: Option<&Interval>) -> Result<Vec<Self>, String> {
        let (lo, hi) = (usize::one(start, within)?, usize::one(stop, within)?);
        let step = step.map_or(Ok(1), |s| usize::one(s, None))?;
        if lo > hi || step == 0 {
            return Err(format!("`{start}:{stop}`: need start <= stop and step >= 1"));
        }
        if (hi - lo) / step >= MAX_LIST {
            return Err(format!("`{start}:{stop}` has more than {MAX_LIST} values"));
        }
        Ok((lo..=hi).step_by(step).collect())
    }
}

/// [`Item`] for a [`Choice`] type: its names, and no ranges.
#[macro_export]
macro_rules! choice_item {
    ($t:ty) => {
        impl $crate::cli::Item for $t {
            fn one(text: &str, _: Option<&$crate::interval::Interval>) -> Result<Self, String> {
                <$t as ::fmu_export::Choice>::parse_name(text).map_err(|e| e.to_string())
            }
            fn range(
                a: &str,
                b: &str,
                _: Option<&str>,
                _: Option<&$crate::interval::Interval>,
            ) -> Result<Vec<Self>, String> {
                Err(format!("`{a}:{b}`: names have no range"))
            }
            fn possible_values() -> Vec<::clap::builder::PossibleValue> {
                $crate::cli::possible::<$t>()
            }
        }
    };
}

choice_item!(delphin2_mpc::Feedback);
choice_item!(delphin2_mpc::QpSolver);
choice_item!(JitterKind);

/// The one list parser: comma-separated items, each a value or (numbers) a range.
pub struct ListOf<T> {
    within: Option<&'static Interval>,
    item: PhantomData<T>,
}

impl<T> Clone for ListOf<T> {
    fn clone(&self) -> Self {
        Self { within: self.within, item: PhantomData }
    }
}

/// A list whose every value lies in `within`.
pub fn list_in<T: Item>(within: &'static Interval) -> ListOf<T> {
    ListOf { within: Some(within), item: PhantomData }
}

/// A list of names (or numbers with no range of their own).
pub fn list<T: Item>() -> ListOf<T> {
    ListOf { within: None, item: PhantomData }
}

impl<T: Item> ListOf<T> {
    /// The values of `text`, or why it does not read.
    pub fn parse(&self, text: &str) -> Result<Vec<T>, String> {
        let mut values = Vec::new();
        for part in text.split(',').map(str::trim) {
            if part.is_empty() {
                return Err(format!("`{text}` has an empty item"));
            }
            let pieces: Vec<&str> = part.split(':').map(str::trim).collect();
            match pieces[..] {
                [one] => values.push(T::one(one, self.within)?),
                [start, stop] => values.extend(T::range(start, stop, None, self.within)?),
                [start, stop, step] => values.extend(T::range(start, stop, Some(step), self.within)?),
                _ => return Err(format!("`{part}` is neither a value nor start:stop:step")),
            }
            if values.len() > MAX_LIST {
                return Err(format!("`{text}` has more than {MAX_LIST} values"));
            }
        }
        Ok(values)
    }
}

impl<T: Item> TypedValueParser for ListOf<T> {
    type Value = List<T>;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<List<T>, clap::Error> {
        let parser = self.clone();
        read(cmd, arg, value, move |s| parser.parse(s).map(List))
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        let names = T::possible_values();
        (!names.is_empty()).then(|| Box::new(names.into_iter()) as Box<dyn Iterator<Item = PossibleValue>>)
    }
}

/// Prints the one-line note of an old spelling that still works.
pub fn deprecated(old: &str, new: &str) {
    eprintln!("note: `{old}` is deprecated and goes in the next release: use `{new}`");
}

/// Which runs a grid makes: without delay compensation, with it, or both.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compensation {
    Off,
    On,
    Both,
}

fmu_export::choices!(Compensation, what: "compensation", type_name: "Compensation", {
    Off => "off", "without delay compensation";
    On => "on", "with delay compensation (the controller told the delay)";
    Both => "both", "each case with and without delay compensation";
});

impl Compensation {
    /// The runs' compensation flags, without first.
    pub fn runs(self) -> Vec<bool> {
        match self {
            Compensation::Off => vec![false],
            Compensation::On => vec![true],
            Compensation::Both => vec![false, true],
        }
    }

    /// The value of the deprecated `--compensate [BOOL]` (`--compensate` alone is true), with
    /// its note printed: true is both, false is `otherwise`.
    pub fn from_deprecated(compensate: bool, otherwise: Option<Compensation>) -> Option<Compensation> {
        let (value, new) = match compensate {
            true => (Some(Compensation::Both), "--compensation both"),
            false => (otherwise, "--compensation off"),
        };
        deprecated("--compensate", new);
        value
    }
}

/// The network between the controller and the plant for one run.
#[derive(Args, Clone, Debug, Default)]
pub struct NetworkArgs {
    /// Delay of every command in seconds, any fraction of a sample (on top of --delay-steps).
    #[arg(long, allow_hyphen_values = true, value_name = "S", value_parser = Number(&network::DELAY))]
    pub delay: Option<f64>,
    /// Jitter on top of the delay in seconds: a uniform law's width or an exponential's mean.
    #[arg(long, allow_hyphen_values = true, value_name = "S", value_parser = Number(&network::DELAY))]
    pub jitter: Option<f64>,
    #[command(flatten)]
    pub law: NetworkLaw,
    /// Long-run fraction of the commands lost, in [0, 1).
    #[arg(long, allow_hyphen_values = true, value_name = "P", value_parser = Number(&network::LOSS))]
    pub loss: Option<f64>,
    /// Mean length of a burst of losses, in commands (1: independent losses).
    #[arg(long, allow_hyphen_values = true, value_name = "N", value_parser = Number(&network::BURST))]
    pub burst: Option<f64>,
}

impl NetworkArgs {
    /// `n` with the flags that were given.
    pub fn apply(&self, n: &mut Network) {
        n.delay = self.delay.unwrap_or(n.delay);
        n.jitter = self.jitter.unwrap_or(n.jitter);
        n.loss = self.loss.unwrap_or(n.loss);
        n.burst = self.burst.unwrap_or(n.burst);
        self.law.apply(n);
    }
}

/// The network settings that are not an axis of a grid: the jitter's law and the seed.
#[derive(Args, Clone, Debug, Default)]
pub struct NetworkLaw {
    /// How the jitter is drawn.
    #[arg(long, value_name = "LAW", value_parser = named::<JitterKind>())]
    pub jitter_kind: Option<JitterKind>,
    /// Seed of the network's jitter and losses (default: the scenario's; a study uses each run's
    /// seed).
    #[arg(long, value_name = "N")]
    pub network_seed: Option<u64>,
}

impl NetworkLaw {
    pub fn apply(&self, n: &mut Network) {
        n.jitter_kind = self.jitter_kind.unwrap_or(n.jitter_kind);
        n.seed = self.network_seed.unwrap_or(n.seed);
    }
}

/// The network as the axes of a grid: every combination of the lists runs. A list left out is
/// the base's one value.
#[derive(Args, Clone, Debug, Default)]
pub struct NetworkAxes {
    /// Network delays of the commands in seconds of simulated time, any fraction of a sample.
    #[arg(long, allow_hyphen_values = true, value_name = "LIST", value_parser = list_in::<f64>(&network::DELAY))]
    pub delay: Option<List<f64>>,
    /// Jitters on top of the delay in seconds of simulated time.
    #[arg(long, allow_hyphen_values = true, value_name = "LIST", value_parser = list_in::<f64>(&network::DELAY))]
    pub jitter: Option<List<f64>>,
    /// Long-run fractions of the commands lost, each in [0, 1).
    #[arg(long, allow_hyphen_values = true, value_name = "LIST", value_parser = list_in::<f64>(&network::LOSS))]
    pub loss: Option<List<f64>>,
    /// Mean lengths of a burst of losses, in commands (1: independent losses).
    #[arg(long, allow_hyphen_values = true, value_name = "LIST", value_parser = list_in::<f64>(&network::BURST))]
    pub burst: Option<List<f64>>,
    #[command(flatten)]
    pub law: NetworkLaw,
}

/// The values of each network axis.
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkGrid {
    pub delay: Vec<f64>,
    pub jitter: Vec<f64>,
    pub loss: Vec<f64>,
    pub burst: Vec<f64>,
}

impl NetworkAxes {
    /// Each axis's values, the base's where a list was left out; the law applied to `base`.
    pub fn grid(&self, base: &mut Network) -> NetworkGrid {
        self.law.apply(base);
        let or = |l: &Option<List<f64>>, v: f64| l.as_ref().map_or_else(|| vec![v], |l| l.0.clone());
        NetworkGrid {
            delay: or(&self.delay, base.delay),
            jitter: or(&self.jitter, base.jitter),
            loss: or(&self.loss, base.loss),
            burst: or(&self.burst, base.burst),
        }
    }
}

/// The scenario file alone (`cosim bench`).
#[derive(Args, Clone, Debug, Default)]
pub struct ScenarioFile {
    /// Scenario file (TOML) with run, plant and controller tables; flags override it.
    #[arg(long, value_name = "F.toml")]
    pub scenario: Option<std::path::PathBuf>,
}

impl ScenarioFile {
    /// The scenario file, or the default scenario.
    pub fn read(&self) -> Result<Scenario, Error> {
        Ok(match &self.scenario {
            Some(path) => Scenario::from_toml_file(path)?,
            None => Scenario::default(),
        })
    }
}

/// Where a command's scenario comes from and the overrides every such command takes.
#[derive(Args, Clone, Debug, Default)]
pub struct ScenarioArgs {
    #[command(flatten)]
    pub file: ScenarioFile,
    /// QP solver for the thrust limits.
    #[arg(long, value_name = "SOLVER", value_parser = named::<delphin2_mpc::QpSolver>())]
    pub qp_solver: Option<delphin2_mpc::QpSolver>,
    /// Simulated time of each run in seconds (default: the scenario's).
    #[arg(long, allow_hyphen_values = true, value_name = "S", value_parser = Number(&interval::DURATION))]
    pub duration: Option<f64>,
}

impl ScenarioArgs {
    /// The scenario with the flags applied (validated by whoever runs it).
    pub fn load(&self) -> Result<Scenario, Error> {
        let mut s = self.file.read()?;
        if let Some(q) = self.qp_solver {
            s.controller.qp_solver = q;
        }
        if let Some(d) = self.duration {
            s.run.duration = d;
        }
        Ok(s)
    }
}

/// The sensor noise of one run.
#[derive(Args, Clone, Debug, Default)]
pub struct NoiseArgs {
    /// Measurement noise σ_n on depth (m) and pitch (rad).
    #[arg(long, allow_hyphen_values = true, value_parser = Number(&interval::SIGMA))]
    pub sigma: Option<f64>,
    /// Seed of the sensor noise.
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
}

impl NoiseArgs {
    pub fn apply(&self, s: &mut Scenario) {
        if let Some(sigma) = self.sigma {
            s.set_sigma(sigma);
        }
        if let Some(seed) = self.seed {
            s.plant.seed = seed;
        }
    }
}

/// The parser of `--seeds N`: a count of at least one (seeds 0..N).
pub fn seeds() -> clap::builder::RangedU64ValueParser<u64> {
    clap::builder::RangedU64ValueParser::new().range(1..)
}

pub mod reference;

#[cfg(test)]
mod tests;
