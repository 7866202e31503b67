//! Batching of the replay source: every batch size, runs of equal timestamps across batch
//! and read boundaries, and readers that return fewer events than asked.

use super::*;

/// A reader of a stream in memory that returns at most `step` events per read (or `max`,
/// whichever is smaller), as a file reader does at its chunk boundaries.
struct Chunked {
    events: Vec<Event>,
    next: usize,
    step: usize,
}

impl EventReader for Chunked {
    fn read(&mut self, out: &mut Vec<Event>, max: usize) -> Result<bool, OpError> {
        let end = (self.next + max.min(self.step)).min(self.events.len());
        out.extend_from_slice(&self.events[self.next..end]);
        self.next = end;
        Ok(self.next < self.events.len())
    }

    fn locate(&self, index: u64) -> String {
        format!("memory: event {index}")
    }
}

/// Polls `source` to the end; returns each batch's (time, events) and fails on a poll that
/// neither emits, ends, nor waits for pacing more than a few times in a row (the hang).
fn drain(mut source: ReplaySource) -> Vec<(u64, Vec<Event>)> {
    let mut batches = Vec::new();
    let mut idle = 0;
    loop {
        let mut out = SourceOutput::new(0);
        let status = source.poll(&mut out).expect("replay");
        let records = out.take();
        idle = if records.is_empty() { idle + 1 } else { 0 };
        assert!(idle < 3, "the source polls without emitting or ending");
        for (_port, t, payload) in records {
            match payload {
                Payload::Events(events) => batches.push((t, events)),
                other => panic!("unexpected payload {other:?}"),
            }
        }
        if matches!(status, SourceStatus::Done) {
            return batches;
        }
    }
}

/// `n` events whose timestamps come in pairs (t = i / 2), so every batch boundary of an even
/// size falls inside a run, and runs of 3 at every 7th timestamp for the odd ones.
fn paired_stream(n: usize) -> Vec<Event> {
    let mut t = 0;
    (0..n)
        .map(|i| {
            if i % 2 == 0 && i % 7 != 0 {
                t += 1;
            }
            Event::new(t, (i % 640) as u16, 0, i % 3 == 0)
        })
        .collect()
}

fn options(batch_events: usize) -> ReplayOptions {
    ReplayOptions {
        batch_events,
        ..ReplayOptions::default()
    }
}

/// Checks the batches of `events` replayed with `batch`: all events in order, each batch of
/// at least `batch` events (but the last), ending at the end of a run of equal timestamps,
/// starting with its own time, and no longer than needed to finish that run.
fn check_batches(events: &[Event], batch: usize, batches: &[(u64, Vec<Event>)]) {
    let all: Vec<Event> = batches.iter().flat_map(|(_, b)| b.clone()).collect();
    assert_eq!(all.len(), events.len(), "batch {batch}: event count");
    assert!(all == events, "batch {batch}: events differ");
    let mut start = 0;
    for (i, (t, b)) in batches.iter().enumerate() {
        assert_eq!(*t, b[0].t, "batch {batch}: batch {i}'s time");
        let end = start + b.len();
        let last = i + 1 == batches.len();
        if !last {
            assert!(b.len() >= batch, "batch {batch}: batch {i} has {}", b.len());
            assert!(
                events[end].t > events[end - 1].t,
                "batch {batch}: run split"
            );
        }
        let run_end = events[start + batch.min(b.len()) - 1].t;
        assert!(
            b[batch.min(b.len())..].iter().all(|e| e.t == run_end),
            "batch {batch}: batch {i} runs past its run of equal timestamps"
        );
        start = end;
    }
}

#[test]
fn every_batch_size_ends_with_every_event_when_runs_cross_the_boundary() {
    let events = paired_stream(6000);
    for batch in 1..=3000 {
        let reader = Chunked {
            events: events.clone(),
            next: 0,
            step: usize::MAX,
        };
        let batches = drain(ReplaySource::new(Box::new(reader), options(batch)));
        check_batches(&events, batch, &batches);
    }
}

#[test]
fn reads_of_exactly_one_batch_plus_one_event_do_not_hang() {
    // The reader hands out what is asked (batch + 1 at most): with a run across the boundary
    // the first read ends inside the run, as the EVT3 fixture at 16 384 does.
    let events = paired_stream(4000);
    for batch in [1, 2, 3, 4, 63, 64, 100, 511, 1000, 1999, 2000] {
        for step in [1, 2, 3, batch, batch + 1, batch + 2] {
            let reader = Chunked {
                events: events.clone(),
                next: 0,
                step,
            };
            let batches = drain(ReplaySource::new(Box::new(reader), options(batch)));
            check_batches(&events, batch, &batches);
        }
    }
}

#[test]
fn one_run_of_equal_timestamps_is_one_batch() {
    let events: Vec<Event> = (0..10_000)
        .map(|i| Event::new(7, i as u16, 0, true))
        .collect();
    let reader = Chunked {
        events: events.clone(),
        next: 0,
        step: 4096,
    };
    let batches = drain(ReplaySource::new(Box::new(reader), options(16)));
    assert_eq!(batches.len(), 1);
    assert_eq!(batches[0].0, 7);
    assert_eq!(batches[0].1.len(), 10_000);
}

#[test]
fn a_zero_batch_size_is_taken_as_one() {
    let events = paired_stream(50);
    let reader = Chunked {
        events: events.clone(),
        next: 0,
        step: 7,
    };
    let batches = drain(ReplaySource::new(Box::new(reader), options(0)));
    check_batches(&events, 1, &batches);
}
