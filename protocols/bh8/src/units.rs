//! Encoder units of the BH8-262 (the RS-232 hand): finger positions 0 (open) ..
//! `FINGER_CLOSED` counts, spread 0 .. `SPREAD_MAX` counts for 0 .. pi rad. A BH8-280
//! counts differently (about 195 000 closed, 35 950 spread): the node takes both as params.

/// Counts of a finger closed (140 degrees at the base joint).
pub const FINGER_CLOSED: i32 = 17_500;
/// Counts of the spread at pi rad.
pub const SPREAD_MAX: i32 = 3_150;

/// A linear scale between a physical range and counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    /// Counts at the full range.
    pub counts: i32,
    /// The physical value at the full range (1 for a closure fraction, pi for the spread).
    pub full: f64,
}

impl Scale {
    pub const fn new(counts: i32, full: f64) -> Scale {
        Scale { counts, full }
    }

    /// Counts of `value`, rounded to the nearest count.
    pub fn to_counts(self, value: f64) -> i32 {
        (value / self.full * self.counts as f64).round() as i32
    }

    pub fn from_counts(self, counts: i32) -> f64 {
        counts as f64 / self.counts as f64 * self.full
    }
}

/// The BH8-262's fingers as a closure fraction (0 open .. 1 closed).
pub const FINGERS: Scale = Scale::new(FINGER_CLOSED, 1.0);
/// The BH8-262's spread in radians.
pub const SPREAD: Scale = Scale::new(SPREAD_MAX, std::f64::consts::PI);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_round_trip_within_a_count() {
        assert_eq!(FINGERS.to_counts(0.5), 8750);
        assert_eq!(FINGERS.to_counts(1.0), 17_500);
        assert_eq!(SPREAD.to_counts(std::f64::consts::FRAC_PI_2), 1575);
        assert!((FINGERS.from_counts(8750) - 0.5).abs() < 1e-12);
        assert!((SPREAD.from_counts(3150) - std::f64::consts::PI).abs() < 1e-12);
    }
}
