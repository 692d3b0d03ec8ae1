//! The vehicle this bridge flies: the one place that names it. Every other file reaches it as
//! [`Flown`], through the [`Vehicle`](crate::vehicle::Vehicle) trait.

/// The vehicle this bridge flies.
pub type Flown = crate::delphin2::Delphin2;
