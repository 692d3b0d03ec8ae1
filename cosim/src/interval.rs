//! The ranges that settings must lie in. A command-line flag, a scenario file and a system file
//! check a value against the same [`Interval`], so each range is written once.

/// A range of numbers, with its unit for messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub low: f64,
    pub high: f64,
    /// Whether `low` itself is outside the range.
    pub open_low: bool,
    /// Whether `high` itself is outside the range.
    pub open_high: bool,
    /// The unit, as a message shows it after the range (may be empty).
    pub unit: &'static str,
}

impl Interval {
    /// Whether `v` lies in the range. NaN never does.
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.open_low { v > self.low } else { v >= self.low };
        let below = if self.open_high { v < self.high } else { v <= self.high };
        above && below
    }

    /// The range in words: "in [0, 3600] s", "> 0", "in [0, 1)".
    pub fn describe(&self) -> String {
        let unit = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
        if self.high == f64::INFINITY {
            let op = if self.open_low { ">" } else { ">=" };
            return format!("finite and {op} {}{unit}", self.low);
        }
        let open = if self.open_low { '(' } else { '[' };
        let close = if self.open_high { ')' } else { ']' };
        format!("in {open}{}, {}{close}{unit}", self.low, self.high)
    }

    /// `v`, or why it is outside the range.
    pub fn check(&self, v: f64) -> Result<f64, String> {
        if v.is_finite() && self.contains(v) {
            Ok(v)
        } else {
            Err(format!("{v} must be {}", self.describe()))
        }
    }

    /// A closed range.
    pub const fn closed(low: f64, high: f64, unit: &'static str) -> Self {
        Self { low, high, open_low: false, open_high: false, unit }
    }

    /// Every finite value above `low` (`low` itself included or not).
    pub const fn above(low: f64, open_low: bool, unit: &'static str) -> Self {
        Self { low, high: f64::INFINITY, open_low, open_high: true, unit }
    }
}

/// A noise level σ_n \[m and rad\].
pub const SIGMA: Interval = Interval::above(0.0, false, "");
/// A run's simulated time \[s\].
pub const DURATION: Interval = Interval::above(0.0, true, "s");
/// Any positive quantity (a bound, a resolution, a rate).
pub const POSITIVE: Interval = Interval::above(0.0, true, "");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_are_in_or_out_as_declared_and_nan_never_is() {
        let loss = Interval { low: 0.0, high: 1.0, open_low: false, open_high: true, unit: "" };
        assert!(loss.contains(0.0) && loss.contains(0.5) && !loss.contains(1.0) && !loss.contains(f64::NAN));
        assert_eq!(loss.describe(), "in [0, 1)");
        assert!(DURATION.check(0.0).is_err() && DURATION.check(f64::INFINITY).is_err());
        assert_eq!(DURATION.check(0.5), Ok(0.5));
        assert_eq!(DURATION.describe(), "finite and > 0 s");
        assert_eq!(SIGMA.check(-1.0).unwrap_err(), "-1 must be finite and >= 0");
        assert_eq!(Interval::closed(0.0, 3600.0, "s").describe(), "in [0, 3600] s");
    }
}
