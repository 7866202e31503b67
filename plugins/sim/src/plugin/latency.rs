//! The control latency of the closed loop, measured in `sim.cell`, which sees both ends: for
//! each slice [start, end) it hands to the engine, the wall time from the end of the poll
//! that emitted it (its last event is out) to the delivery back to the cell (over the
//! feedback edge) of the last command stamped within [start, end). Slices that produce no command give no sample. Rendering the
//! slice is not included (it happens before the poll returns); the dataflow's whole
//! perception-to-command path, exchanges between workers included, is.
//!
//! Beside the wall time, the CPU time of the thread over the same interval, when the thread
//! that emitted the slice also received its last command (one worker): on a shared machine
//! the wall time also counts the waits for a core, which this leaves out.

use std::thread::ThreadId;
use std::time::Instant;

/// A point of the measurement: wall clock, and the CPU time of the thread there.
#[derive(Clone, Copy, Debug)]
struct Mark {
    at: Instant,
    thread: ThreadId,
    cpu_us: f64,
}

impl Mark {
    fn now(at: Instant) -> Self {
        Mark {
            at,
            thread: std::thread::current().id(),
            cpu_us: thread_cpu_us(),
        }
    }
}

/// CPU time of the calling thread, microseconds (NaN if the clock cannot be read).
fn thread_cpu_us() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes only the timespec it is given.
    let ok = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } == 0;
    if ok {
        ts.tv_sec as f64 * 1e6 + ts.tv_nsec as f64 * 1e-3
    } else {
        f64::NAN
    }
}

/// The slice in flight and the latency samples of the slices before it.
#[derive(Debug, Default)]
pub struct Latency {
    /// The slice emitted last: its time span, its emission, and the latest arrival of a
    /// command stamped within it.
    current: Option<(u64, u64, Mark, Option<Mark>)>,
    /// Microseconds, one per slice that produced a command.
    samples: Vec<f64>,
    /// The thread's CPU microseconds over the same intervals, where one thread did both ends.
    cpu_samples: Vec<f64>,
}

/// Percentiles of the samples, microseconds (nearest rank).
#[derive(Clone, Debug, PartialEq)]
pub struct LatencyStats {
    pub samples: usize,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
    /// p50 and p99 of the thread CPU time, when every sample had one (one worker).
    pub cpu_p50_us: Option<f64>,
    pub cpu_p99_us: Option<f64>,
    pub histogram: Histogram,
}

/// The samples in bins of equal width on a log scale (the latencies span decades: a
/// slice handled at once and one that waited for a core): `counts[k]` holds those in
/// [`edges_us[k]`, `edges_us[k + 1]`), ten bins per decade from the power of ten at or
/// below the smallest sample to the first edge above the largest.
#[derive(Clone, Debug, PartialEq)]
pub struct Histogram {
    pub edges_us: Vec<f64>,
    pub counts: Vec<u64>,
}

const BINS_PER_DECADE: f64 = 10.0;

impl Histogram {
    /// Of sorted, non-empty samples; samples below 1 µs count in the first bin.
    fn of(sorted: &[f64]) -> Self {
        let position = |v: f64| v.max(1.0).log10() * BINS_PER_DECADE;
        let first = (position(sorted[0]) / BINS_PER_DECADE).floor() * BINS_PER_DECADE;
        let last = sorted[sorted.len() - 1];
        let bins = (position(last) - first).floor() as usize + 1;
        let edge = |k: usize| {
            let e = 10f64.powf((first + k as f64) / BINS_PER_DECADE);
            // Round edges to 3 significant digits: readable in the report.
            let scale = 10f64.powf(e.log10().floor() - 2.0);
            (e / scale).round() * scale
        };
        let edges_us: Vec<f64> = (0..=bins).map(edge).collect();
        let mut counts = vec![0; bins];
        for s in sorted {
            let k = edges_us[1..].partition_point(|e| e <= s).min(bins - 1);
            counts[k] += 1;
        }
        Histogram { edges_us, counts }
    }
}

impl Latency {
    /// The cell emitted the slice [start, end) now; the one before it is complete (the cell
    /// polls again only once its commands input has passed every time before `start`).
    pub fn emitted(&mut self, start: u64, end: u64, at: Instant) {
        self.close();
        self.current = Some((start, end, Mark::now(at), None));
    }

    /// The cell received a command stamped `stamp` at `at`.
    pub fn command(&mut self, stamp: u64, at: Instant) {
        if let Some((start, end, _, last)) = &mut self.current
            && (*start..*end).contains(&stamp)
        {
            if last.is_none_or(|l| at >= l.at) {
                *last = Some(Mark::now(at));
            }
        }
    }

    fn close(&mut self) {
        if let Some((_, _, emitted, Some(last))) = self.current.take() {
            self.samples
                .push(last.at.saturating_duration_since(emitted.at).as_secs_f64() * 1e6);
            let cpu = last.cpu_us - emitted.cpu_us;
            if last.thread == emitted.thread && cpu.is_finite() {
                self.cpu_samples.push(cpu.max(0.0));
            }
        }
    }

    /// The statistics of the slices so far; closes the slice in flight (at the end of a run).
    pub fn stats(&mut self) -> Option<LatencyStats> {
        self.close();
        let sorted = sorted(&self.samples);
        let cpu = sorted_if(&self.cpu_samples, self.cpu_samples.len() == sorted.len());
        (!sorted.is_empty()).then(|| LatencyStats {
            samples: sorted.len(),
            p50_us: rank(&sorted, 0.50),
            p99_us: rank(&sorted, 0.99),
            max_us: sorted[sorted.len() - 1],
            cpu_p50_us: cpu.as_ref().map(|c| rank(c, 0.50)),
            cpu_p99_us: cpu.as_ref().map(|c| rank(c, 0.99)),
            histogram: Histogram::of(&sorted),
        })
    }
}

fn sorted(samples: &[f64]) -> Vec<f64> {
    let mut sorted = samples.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted
}

fn sorted_if(samples: &[f64], complete: bool) -> Option<Vec<f64>> {
    (complete && !samples.is_empty()).then(|| sorted(samples))
}

/// Nearest-rank percentile `p` of a sorted, non-empty list.
fn rank(sorted: &[f64], p: f64) -> f64 {
    let k = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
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
        // One thread did both ends: its CPU time is known, and far below the (made-up) 3 ms
        // of wall time, as the test thread spent it almost all idle between the marks.
        let cpu = s.cpu_p99_us.expect("cpu samples");
        assert!((0.0..1000.0).contains(&cpu), "{s:?}");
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

    #[test]
    fn histogram_bins_are_ten_per_decade_and_hold_every_sample() {
        let h = Histogram::of(&[420.0, 449.0, 950.0, 2300.0, 282_014.0]);
        // From 100 us (the decade of 420) to the edge above 282 ms: 35 bins.
        assert_eq!(h.counts.len(), 35);
        assert_eq!(h.edges_us.len(), 36);
        assert_eq!(&h.edges_us[..4], &[100.0, 126.0, 158.0, 200.0]);
        assert_eq!(h.edges_us[10], 1000.0);
        assert_eq!(h.counts.iter().sum::<u64>(), 5);
        // 420 and 449 in [398, 501), 950 in [794, 1000), 2300 in [2000, 2510).
        assert_eq!(
            (h.counts[6], h.counts[9], h.counts[13], h.counts[34]),
            (2, 1, 1, 1)
        );
        assert_eq!((h.edges_us[6], h.edges_us[13]), (398.0, 2000.0));
        let one = Histogram::of(&[0.0]);
        assert_eq!((one.edges_us, one.counts), (vec![1.0, 1.26], vec![1]));
    }
}
