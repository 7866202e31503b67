//! Counts of what is visibly wrong in event data that still decodes. EVT 2.0, EVT 3.0 and
//! AEDAT4 carry no checksum, so damaged bytes often parse; readers cannot refuse them, but
//! they can count what they see. Every reader feeds the same counters: what its decoder drops
//! (`on_error: skip`) through [`Anomalies::note`], and the decoded events through
//! [`EventChecks`]; `flowgrasp info` reports them (docs/event-files.md).

use crate::event::{Event, Resolution};

/// One kind of anomaly.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anomaly {
    /// An event earlier than the event decoded just before it.
    TimeBackwards,
    /// An event at coordinates outside the geometry the file declares.
    OutsideGeometry,
    /// An event with a negative timestamp (formats with signed times).
    NegativeTime,
    /// A word of a type the format does not define.
    UnknownWordType,
    /// A packet of a stream the file's header does not list.
    UnknownStream,
    /// A packet or message that does not decode (compression, structure).
    CorruptPacket,
    /// The data ends inside a word or packet.
    Truncated,
}

impl Anomaly {
    pub const ALL: [Anomaly; 7] = [
        Anomaly::TimeBackwards,
        Anomaly::OutsideGeometry,
        Anomaly::NegativeTime,
        Anomaly::UnknownWordType,
        Anomaly::UnknownStream,
        Anomaly::CorruptPacket,
        Anomaly::Truncated,
    ];

    /// The key in `info`'s `anomalies` object.
    pub fn name(self) -> &'static str {
        match self {
            Anomaly::TimeBackwards => "time_backwards",
            Anomaly::OutsideGeometry => "outside_geometry",
            Anomaly::NegativeTime => "negative_times",
            Anomaly::UnknownWordType => "unknown_word_types",
            Anomaly::UnknownStream => "unknown_streams",
            Anomaly::CorruptPacket => "corrupt_packets",
            Anomaly::Truncated => "truncated",
        }
    }
}

/// How many of each [`Anomaly`] were seen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Anomalies {
    counts: [u64; Anomaly::ALL.len()],
}

impl Anomalies {
    pub fn note(&mut self, anomaly: Anomaly) {
        self.add(anomaly, 1);
    }

    pub fn add(&mut self, anomaly: Anomaly, count: u64) {
        self.counts[anomaly as usize] += count;
    }

    pub fn count(&self, anomaly: Anomaly) -> u64 {
        self.counts[anomaly as usize]
    }

    /// The sum of two sets of counts.
    pub fn merged(mut self, other: &Anomalies) -> Anomalies {
        for (mine, theirs) in self.counts.iter_mut().zip(other.counts) {
            *mine += theirs;
        }
        self
    }

    /// (name, count) of every kind, in [`Anomaly::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, u64)> + '_ {
        Anomaly::ALL.iter().map(|a| (a.name(), self.count(*a)))
    }
}

/// The checks of decoded events, fed chunk after chunk of one stream: time order and
/// geometry.
#[derive(Clone, Debug, Default)]
pub struct EventChecks {
    previous: Option<u64>,
}

impl EventChecks {
    /// Counts the anomalies of `events` (the next ones in decode order) into `into`.
    pub fn check(
        &mut self,
        events: &[Event],
        resolution: Option<Resolution>,
        into: &mut Anomalies,
    ) {
        let Some(last) = events.last() else {
            return;
        };
        let first = events[0].t;
        let mut backwards = self.previous.is_some_and(|p| first < p) as u64;
        backwards += events.windows(2).filter(|w| w[1].t < w[0].t).count() as u64;
        into.add(Anomaly::TimeBackwards, backwards);
        self.previous = Some(last.t);
        if let Some(r) = resolution {
            let outside = events.iter().filter(|e| !r.contains(e.x, e.y)).count();
            into.add(Anomaly::OutsideGeometry, outside as u64);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_back_across_chunks_and_coordinates_outside_are_counted() {
        let mut checks = EventChecks::default();
        let mut counts = Anomalies::default();
        let r = Some(Resolution {
            width: 10,
            height: 5,
        });
        let e = |t, x, y| Event::new(t, x, y, true);
        checks.check(
            &[e(5, 0, 0), e(5, 9, 4), e(3, 10, 0), e(4, 0, 5)],
            r,
            &mut counts,
        );
        checks.check(&[], r, &mut counts);
        checks.check(&[e(2, 1, 1), e(9, 1, 1)], r, &mut counts);
        checks.check(&[e(9, 1, 1), e(8, 1, 1)], None, &mut counts);
        assert_eq!(counts.count(Anomaly::TimeBackwards), 3);
        assert_eq!(counts.count(Anomaly::OutsideGeometry), 2);
        counts.note(Anomaly::Truncated);
        let both = counts.merged(&counts);
        assert_eq!(
            both.iter().collect::<Vec<_>>(),
            [
                ("time_backwards", 6),
                ("outside_geometry", 4),
                ("negative_times", 0),
                ("unknown_word_types", 0),
                ("unknown_streams", 0),
                ("corrupt_packets", 0),
                ("truncated", 2),
            ]
        );
    }
}
