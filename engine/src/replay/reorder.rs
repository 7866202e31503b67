//! The time-order check of replay: refuse timestamps that go back, or re-sort them within a
//! bounded window.

use super::reader::EventReader;
use crate::OpError;
use crate::event::Event;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Checks that events come in time order, or re-sorts them within `reorder_us`.
pub struct Monotonic {
    reorder_us: u64,
    /// Index of the next event read (decode order), for error locations.
    index: u64,
    /// Latest timestamp seen (read order).
    latest: Option<u64>,
    /// Latest timestamp released (output order).
    released: Option<u64>,
    /// Events held back for re-sorting: (t, arrival index) keeps equal times in read order.
    held: BinaryHeap<Reverse<(u64, u64, u16, u16, bool)>>,
}

impl Monotonic {
    pub fn new(reorder_us: u64) -> Self {
        Monotonic {
            reorder_us,
            index: 0,
            latest: None,
            released: None,
            held: BinaryHeap::new(),
        }
    }

    /// Checks `events` (the next ones in read order) and appends those ready to `out`.
    /// On a backwards timestamp, the events before it are in `out` and the error names the
    /// event's location.
    pub fn push(
        &mut self,
        events: &[Event],
        out: &mut Vec<Event>,
        reader: &dyn EventReader,
    ) -> Result<(), OpError> {
        if self.reorder_us == 0 {
            let mut latest = self.latest.unwrap_or(0);
            for (i, e) in events.iter().enumerate() {
                if e.t < latest {
                    out.extend_from_slice(&events[..i]);
                    let at = self.index + i as u64;
                    self.index = at;
                    return Err(OpError::new(format!(
                        "{}: timestamp {} µs goes back from {} µs (set reorder_us to allow reordering)",
                        reader.locate(at),
                        e.t,
                        latest
                    )));
                }
                latest = e.t;
            }
            if !events.is_empty() {
                self.latest = Some(latest);
            }
            self.index += events.len() as u64;
            out.extend_from_slice(events);
            return Ok(());
        }
        for e in events {
            let latest = self.latest.map_or(e.t, |l| l.max(e.t));
            if self.released.is_some_and(|released| e.t < released) {
                return Err(OpError::new(format!(
                    "{}: timestamp {} µs goes back by {} µs, more than reorder_us = {}",
                    reader.locate(self.index),
                    e.t,
                    latest - e.t,
                    self.reorder_us
                )));
            }
            self.held
                .push(Reverse((e.t, self.index, e.x, e.y, e.polarity)));
            self.index += 1;
            self.latest = Some(latest);
            while let Some(Reverse((t, ..))) = self.held.peek() {
                if t + self.reorder_us > latest {
                    break;
                }
                self.release(out);
            }
        }
        Ok(())
    }

    /// Releases every held event (end of input).
    pub fn flush(&mut self, out: &mut Vec<Event>) {
        while !self.held.is_empty() {
            self.release(out);
        }
    }

    fn release(&mut self, out: &mut Vec<Event>) {
        if let Some(Reverse((t, _, x, y, polarity))) = self.held.pop() {
            self.released = Some(t);
            out.push(Event { t, x, y, polarity });
        }
    }
}
