//! The control latency of the closed loop, measured in the sim link: for each slice
//! [start, end) that `sim.cell` hands to the engine, the wall time from the end of the poll
//! that emitted it (its last event is out) to the arrival at `sim.robot` of the last command
//! stamped within [start, end). Slices that produce no command give no sample. Rendering the
//! slice is not included (it happens before the poll returns); the dataflow's whole
//! perception-to-command path, exchanges between workers included, is.

use std::time::Instant;

/// The slice in flight and the latency samples of the slices before it.
#[derive(Debug, Default)]
pub struct Latency {
    /// The slice emitted last: its time span, when it was emitted, and the latest arrival of
    /// a command stamped within it.
    current: Option<(u64, u64, Instant, Option<Instant>)>,
    /// Microseconds, one per slice that produced a command.
    samples: Vec<f64>,
}

/// Percentiles of the samples, microseconds (nearest rank).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatencyStats {
    pub samples: usize,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

impl Latency {
    /// The cell emitted the slice [start, end) now; the one before it is complete (the cell
    /// polls again only once the sinks have consumed every time before `start`).
    pub fn emitted(&mut self, start: u64, end: u64, at: Instant) {
        self.close();
        self.current = Some((start, end, at, None));
    }

    /// `sim.robot` received a command stamped `stamp` at `at`.
    pub fn command(&mut self, stamp: u64, at: Instant) {
        if let Some((start, end, _, last)) = &mut self.current
            && (*start..*end).contains(&stamp)
        {
            *last = Some(last.map_or(at, |l| l.max(at)));
        }
    }

    fn close(&mut self) {
        if let Some((_, _, emitted, Some(last))) = self.current.take() {
            self.samples
                .push(last.saturating_duration_since(emitted).as_secs_f64() * 1e6);
        }
    }

    /// The statistics of the slices so far; closes the slice in flight (at the end of a run).
    pub fn stats(&mut self) -> Option<LatencyStats> {
        self.close();
        let mut sorted = self.samples.clone();
        sorted.sort_by(f64::total_cmp);
        let rank = |p: f64| {
            let k = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
            sorted[k - 1]
        };
        (!sorted.is_empty()).then(|| LatencyStats {
            samples: sorted.len(),
            p50_us: rank(0.50),
            p99_us: rank(0.99),
            max_us: sorted[sorted.len() - 1],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn one_sample_per_slice_with_commands_to_its_last_command() {
        let t0 = Instant::now();
        let ms = |n: u64| t0 + Duration::from_micros(n * 1000);
        let mut l = Latency::default();
        l.emitted(0, 10_000, t0);
        l.command(2_000, ms(1));
        l.command(8_000, ms(3));
        // Stamped outside the slice: not this slice's.
        l.command(10_000, ms(9));
        l.emitted(10_000, 20_000, ms(10));
        // No command in the second slice.
        l.emitted(20_000, 30_000, ms(20));
        l.command(20_000, ms(22));
        let s = l.stats().expect("two samples");
        assert_eq!(s.samples, 2);
        assert!((s.p50_us - 2000.0).abs() < 1.0, "{s:?}");
        assert!((s.max_us - 3000.0).abs() < 1.0, "{s:?}");
        assert_eq!(s.p99_us, s.max_us);
        assert!(Latency::default().stats().is_none());
    }

    #[test]
    fn nearest_rank_percentiles() {
        let t0 = Instant::now();
        let mut l = Latency::default();
        for i in 0..100u64 {
            let start = t0 + Duration::from_millis(i * 10);
            l.emitted(i * 10, i * 10 + 10, start);
            l.command(i * 10, start + Duration::from_micros(i + 1));
        }
        let s = l.stats().expect("samples");
        assert_eq!(s.samples, 100);
        assert!((s.p50_us - 50.0).abs() < 0.5, "{s:?}");
        assert!((s.p99_us - 99.0).abs() < 0.5, "{s:?}");
        assert!((s.max_us - 100.0).abs() < 0.5, "{s:?}");
    }
}
