//! Engine benchmarks: dataflow overhead of source -> filter.polarity -> filter.roi ->
//! sink.count on 20 M in-memory events with 1 and 2 workers; native recording write and
//! read; text parsing. Run: `cargo bench --bench engine`.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use flowgrasp::engine::graph;
use flowgrasp::engine::operator::{Source, SourceOutput, SourceStatus};
use flowgrasp::engine::recording::{Header, RecordingReader, RecordingWriter};
use flowgrasp::engine::replay::EventReader;
use flowgrasp::engine::runtime::{self, RunOptions};
use flowgrasp::engine::spec::{OperatorSpec, PortSpec};
use flowgrasp::engine::{Event, OpError, Payload, PortKind};
use std::sync::{Arc, Mutex};
use std::time::Duration;

const EVENTS: usize = 20_000_000;
const BATCH: usize = 16_384;

/// Deterministic pseudo-random events over a DAVIS346 sensor, 1 µs apart.
fn events(n: usize) -> Vec<Event> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    (0..n)
        .map(|i| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            Event::new(
                i as u64,
                (state % 346) as u16,
                ((state >> 16) % 260) as u16,
                state >> 40 & 1 == 1,
            )
        })
        .collect()
}

/// Batches handed to the next run's `bench.memory` source (set up outside the timing).
static NEXT_BATCHES: Mutex<Vec<Vec<Event>>> = Mutex::new(Vec::new());

struct MemorySource {
    batches: std::vec::IntoIter<Vec<Event>>,
}

impl Source for MemorySource {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        match self.batches.next() {
            Some(batch) => {
                let (first, last) = (batch[0].t, batch[batch.len() - 1].t);
                out.emit(0, first, Payload::Events(batch));
                out.advance_to(last + 1);
                Ok(SourceStatus::Continue)
            }
            None => Ok(SourceStatus::Done),
        }
    }
}

fn registry() -> flowgrasp::engine::Registry {
    let mut registry = flowgrasp::registry();
    registry.register(
        OperatorSpec::source("bench.memory", "pre-built batches", |_| {
            let batches = std::mem::take(&mut *NEXT_BATCHES.lock().map_err(|_| "lock")?);
            Ok(Box::new(MemorySource {
                batches: batches.into_iter(),
            }) as Box<dyn Source>)
        })
        .output(PortSpec::new("events", PortKind::Events, "events")),
    );
    registry
}

const PIPELINE: &str = "
version: 1
name: bench
nodes:
  - id: src
    op: bench.memory
  - id: on
    op: filter.polarity
    inputs: { events: src.events }
  - id: crop
    op: filter.roi
    inputs: { events: on.events }
    params: { x: 20, y: 20, width: 300, height: 220 }
  - id: count
    op: sink.count
    inputs: { in: crop.events }
";

fn pipeline(c: &mut Criterion) {
    let all = events(EVENTS);
    let registry = Arc::new(registry());
    let graph = graph::load_str(
        PIPELINE,
        "bench.yaml",
        std::path::Path::new(""),
        &registry,
        &[],
    )
    .expect("bench graph");
    let mut group = c.benchmark_group("pipeline_20M");
    group.throughput(Throughput::Elements(EVENTS as u64));
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(2));
    for workers in [1usize, 2] {
        group.bench_function(format!("workers_{workers}"), |b| {
            b.iter_batched(
                || {
                    *NEXT_BATCHES.lock().expect("lock") =
                        all.chunks(BATCH).map(<[Event]>::to_vec).collect()
                },
                |_| {
                    runtime::run(&graph, registry.clone(), &RunOptions::workers(workers))
                        .expect("run")
                },
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

fn native(c: &mut Criterion) {
    let n = 10_000_000;
    let all = events(n);
    let mut group = c.benchmark_group("native_10M");
    group.throughput(Throughput::Elements(n as u64));
    group.sample_size(10);
    let header = Header::new("events", None, 0);
    // The output buffer is reused so the figure is the encoding, not first-touch page faults.
    let mut sink: Vec<u8> = Vec::with_capacity(n * 9);
    group.bench_function("write", |b| {
        b.iter(|| {
            sink.clear();
            let mut writer = RecordingWriter::new(&mut sink, "bench", &header).expect("writer");
            for chunk in all.chunks(BATCH) {
                writer.write_events(chunk).expect("write");
            }
            writer.offset()
        })
    });
    let mut writer = RecordingWriter::new(Vec::new(), "bench", &header).expect("writer");
    for chunk in all.chunks(BATCH) {
        writer.write_events(chunk).expect("write");
    }
    let bytes = writer.into_inner();
    group.bench_function("read", |b| {
        let mut out = Vec::with_capacity(BATCH * 2);
        b.iter(|| {
            let mut reader = RecordingReader::new(bytes.as_slice(), "bench").expect("reader");
            let mut total = 0;
            loop {
                out.clear();
                let more = reader.read(&mut out, BATCH).expect("read");
                total += out.len();
                if !more {
                    break total;
                }
            }
        })
    });
    group.finish();
}

fn text(c: &mut Criterion) {
    let n = 2_000_000;
    let mut text = String::new();
    for e in events(n) {
        text.push_str(&format!(
            "{}.{:06}000 {} {} {}\n",
            e.t / 1_000_000,
            e.t % 1_000_000,
            e.x,
            e.y,
            e.polarity as u8
        ));
    }
    let mut group = c.benchmark_group("text_2M");
    group.throughput(Throughput::Elements(n as u64));
    group.sample_size(10);
    group.bench_function("parse", |b| {
        let mut out = Vec::with_capacity(BATCH * 2);
        b.iter(|| {
            let mut reader =
                flowgrasp::formats::text::TextReader::new(text.as_bytes(), "bench.txt");
            let mut total = 0;
            loop {
                out.clear();
                let more = reader.read(&mut out, BATCH).expect("read");
                total += out.len();
                if !more {
                    break total;
                }
            }
        })
    });
    group.finish();
}

criterion_group!(benches, pipeline, native, text);
criterion_main!(benches);
