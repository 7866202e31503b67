//! Tumbling windows over event time inside an operator core: events are binned by their own
//! timestamps into `[k L, (k+1) L)`, and a window is handed out once the frontier reaches
//! its end (no event of it can arrive any more). The window's end is its output time, which
//! the core holds (`Operator::hold`) until then.

use flowgrasp_engine::Event;
use std::collections::BTreeMap;

pub struct TumblingWindows {
    length: u64,
    open: BTreeMap<u64, Vec<Event>>,
}

impl TumblingWindows {
    pub fn new(length_us: u64) -> Self {
        TumblingWindows {
            length: length_us.max(1),
            open: BTreeMap::new(),
        }
    }

    /// Adds a batch that arrived at `time`. An event stamped before its batch (bad input) is
    /// binned at the batch's time, so no window ends before a time already seen.
    pub fn push(&mut self, time: u64, events: &[Event]) {
        for e in events {
            let t = e.t.max(time);
            let end = (t / self.length)
                .saturating_add(1)
                .saturating_mul(self.length);
            self.open.entry(end).or_default().push(*e);
        }
    }

    /// The windows whose end is at or before `frontier` (all of them for `None`), oldest
    /// first, as (end, events).
    pub fn close(&mut self, frontier: Option<u64>) -> Vec<(u64, Vec<Event>)> {
        let ready: Vec<u64> = match frontier {
            Some(f) => self.open.range(..=f).map(|(&end, _)| end).collect(),
            None => self.open.keys().copied().collect(),
        };
        ready
            .into_iter()
            .filter_map(|end| self.open.remove(&end).map(|v| (end, v)))
            .collect()
    }

    /// The end of the oldest open window.
    pub fn earliest_end(&self) -> Option<u64> {
        self.open.keys().next().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_close_at_their_end() {
        let mut w = TumblingWindows::new(100);
        w.push(0, &[Event::new(5, 0, 0, true), Event::new(150, 1, 1, true)]);
        assert_eq!(w.earliest_end(), Some(100));
        assert!(w.close(Some(99)).is_empty());
        let closed = w.close(Some(100));
        assert_eq!(closed.len(), 1);
        assert_eq!(closed[0].0, 100);
        // A late event stamped before its batch goes to the batch's window.
        w.push(260, &[Event::new(10, 2, 2, true)]);
        let rest = w.close(None);
        assert_eq!(rest.iter().map(|r| r.0).collect::<Vec<_>>(), vec![200, 300]);
    }
}
