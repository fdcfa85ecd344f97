//! When: one time type for sim and wall time, exact on the wire.
use std::fmt;

use serde::{Deserialize, Serialize};

/// A point in time in nanoseconds: sim time from 0 (with `use_sim_time`) or wall time since
/// the Unix epoch. REP-103 seconds on the wire (`builtin_interfaces/Time`), which holds
/// nanoseconds exactly, so a stamp survives every transport bit for bit and cores compare
/// stamps as integers, never as floats.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Stamp(i64);

impl Stamp {
    /// Time zero.
    pub const ZERO: Stamp = Stamp(0);
    /// The latest representable stamp.
    pub const MAX: Stamp = Stamp(i64::MAX);

    /// From nanoseconds.
    pub const fn from_nanos(nanos: i64) -> Stamp {
        Stamp(nanos)
    }

    /// From seconds, rounded to the nearest nanosecond and saturated; NaN is zero.
    pub fn from_secs_f64(secs: f64) -> Stamp {
        if secs.is_nan() {
            return Stamp::ZERO;
        }
        // `as` saturates at the i64 range.
        Stamp((secs * 1e9).round() as i64)
    }

    /// Nanoseconds.
    pub const fn nanos(self) -> i64 {
        self.0
    }

    /// Seconds.
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 * 1e-9
    }

    /// `self + secs`, saturated.
    pub fn plus_secs(self, secs: f64) -> Stamp {
        Stamp(self.0.saturating_add(Stamp::from_secs_f64(secs).0))
    }

    /// Seconds from `earlier` to `self` (negative when `earlier` is later).
    pub fn secs_since(self, earlier: Stamp) -> f64 {
        (self.0.saturating_sub(earlier.0)) as f64 * 1e-9
    }
}

impl fmt::Display for Stamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:.3} s", self.as_secs_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_round_to_nanoseconds() {
        assert_eq!(Stamp::from_secs_f64(204.0).nanos(), 204_000_000_000);
        assert_eq!(Stamp::from_secs_f64(1e-10).nanos(), 0);
        assert_eq!(Stamp::from_secs_f64(f64::NAN), Stamp::ZERO);
        assert_eq!(Stamp::from_secs_f64(1e30), Stamp::MAX);
        assert_eq!(Stamp::from_nanos(5).plus_secs(1.0).nanos(), 1_000_000_005);
        assert!(
            (Stamp::from_secs_f64(3.0).secs_since(Stamp::from_secs_f64(1.0)) - 2.0).abs() < 1e-12
        );
    }
}
