//! The motor prefix of a command: none = all four motors, `G` = fingers 1-3, `S` = the
//! spread (motor 4), digits 1-4 name motors one by one (`12` = fingers 1 and 2).

use std::fmt;

/// A set of the hand's four motors: bit 0 = finger 1 .. bit 2 = finger 3, bit 3 = spread.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Motors(u8);

impl Motors {
    pub const ALL: Motors = Motors(0b1111);
    pub const FINGERS: Motors = Motors(0b0111);
    pub const SPREAD: Motors = Motors(0b1000);

    /// Motor `n` (1..=4).
    pub fn one(n: u8) -> Option<Motors> {
        (1..=4).contains(&n).then(|| Motors(1 << (n - 1)))
    }

    pub fn contains(self, n: u8) -> bool {
        Motors::one(n).is_some_and(|m| self.0 & m.0 != 0)
    }

    /// The motors in order, 1..=4.
    pub fn iter(self) -> impl Iterator<Item = u8> {
        (1..=4).filter(move |&n| self.contains(n))
    }

    pub fn count(self) -> usize {
        self.0.count_ones() as usize
    }

    pub fn fingers(self) -> Motors {
        Motors(self.0 & Motors::FINGERS.0)
    }

    pub fn has_spread(self) -> bool {
        self.0 & Motors::SPREAD.0 != 0
    }

    pub fn union(self, other: Motors) -> Motors {
        Motors(self.0 | other.0)
    }

    /// Splits a prefix off the front of a command line: the prefix and the rest. An empty
    /// prefix is all motors.
    pub fn split_prefix(line: &str) -> (Motors, &str) {
        let end = line
            .find(|c: char| !matches!(c, '1'..='4' | 'G' | 'S' | 'g' | 's'))
            .unwrap_or(line.len());
        let mut motors = Motors(0);
        for c in line[..end].chars() {
            let m = match c {
                'G' | 'g' => Motors::FINGERS,
                'S' | 's' => Motors::SPREAD,
                // The digit range is all that `end` lets through besides G and S.
                d => Motors(1 << (d as u8 - b'1')),
            };
            motors = motors.union(m);
        }
        if end == 0 {
            motors = Motors::ALL;
        }
        (motors, &line[end..])
    }
}

/// The shortest prefix: none for all, `G`, `S`, `GS`... or the digits.
impl fmt::Display for Motors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if *self == Motors::ALL {
            return Ok(());
        }
        if self.fingers() == Motors::FINGERS {
            f.write_str("G")?;
        } else {
            for n in self.fingers().iter() {
                write!(f, "{n}")?;
            }
        }
        if self.has_spread() {
            f.write_str("S")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_name_motor_sets_and_print_back_short() {
        let (m, rest) = Motors::split_prefix("GM 5000");
        assert_eq!((m, rest), (Motors::FINGERS, "M 5000"));
        assert_eq!(Motors::split_prefix("SC"), (Motors::SPREAD, "C"));
        assert_eq!(Motors::split_prefix("HI"), (Motors::ALL, "HI"));
        let (m, rest) = Motors::split_prefix("13FGET P");
        assert_eq!(rest, "FGET P");
        assert_eq!(m.iter().collect::<Vec<_>>(), vec![1, 3]);
        assert_eq!(m.to_string(), "13");
        assert_eq!(Motors::split_prefix("123").0.to_string(), "G");
        assert_eq!(Motors::split_prefix("1234").0.to_string(), "");
        assert_eq!(Motors::split_prefix("2S").0.to_string(), "2S");
        assert_eq!(Motors::one(5), None);
        assert_eq!(Motors::ALL.count(), 4);
    }
}
