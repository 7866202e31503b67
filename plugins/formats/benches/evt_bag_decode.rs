//! Decoding speed of EVT 2.0, EVT 3.0 and ROS bags to event batches (64 Ki events), one core.
//!
//! Inputs: 4 M synthetic VGA events (1-3 µs apart, a third of them in runs along a row, as an
//! edge gives) encoded by flowgrasp's EVT 3.0 writer and by a minimal EVT 2.0 encoder here,
//! decoded from memory; the real sample stream (the `events` of all messages of the shared ROS
//! bag, 343 474 events); the shared ROS 1 and ROS 2 (.db3) bags read from their files; and
//! the MCAP fixture with zstd chunks (its first 120 messages, 37 571 events).

use criterion::measurement::Measurement;
use criterion::{Criterion, Throughput};
use flowgrasp_engine::Event;
use flowgrasp_engine::replay::EventReader;
use flowgrasp_formats::evt3_writer::Evt3Encoder;
use flowgrasp_formats::format::{self, Options};
use std::io::Cursor;
use std::path::{Path, PathBuf};

const EVENTS: usize = 4_000_000;
const BATCH: usize = 1 << 16;

fn events() -> Vec<Event> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut t = 1_000u64;
    let mut out = Vec::with_capacity(EVENTS);
    while out.len() < EVENTS {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        t += 1 + state % 3;
        let (x, y, p) = (
            ((state >> 8) % 620) as u16,
            ((state >> 24) % 480) as u16,
            state & 1 == 1,
        );
        if state.is_multiple_of(3) {
            for i in 0..(state >> 40) % 12 + 1 {
                out.push(Event::new(t, x + i as u16, y, p));
            }
        } else {
            out.push(Event::new(t, x, y, p));
        }
    }
    out.truncate(EVENTS);
    out
}

fn evt3_file(events: &[Event]) -> Vec<u8> {
    let mut bytes = b"% evt 3.0\n% format EVT3;height=480;width=640\n% end\n".to_vec();
    Evt3Encoder::new().encode(events, &mut bytes).unwrap();
    bytes
}

/// EVT 2.0: a TIME_HIGH word whenever t >> 6 changes, then one CD word per event.
fn evt2_file(events: &[Event]) -> Vec<u8> {
    let mut bytes = b"% evt 2.0\n% format EVT2;height=480;width=640\n% end\n".to_vec();
    let mut high = u64::MAX;
    for e in events {
        if e.t >> 6 != high {
            high = e.t >> 6;
            bytes.extend((0x8000_0000u32 | (high as u32 & 0x0FFF_FFFF)).to_le_bytes());
        }
        let word = ((e.polarity as u32) << 28)
            | (((e.t & 63) as u32) << 22)
            | ((e.x as u32) << 11)
            | e.y as u32;
        bytes.extend(word.to_le_bytes());
    }
    bytes
}

fn drain(mut reader: Box<dyn EventReader>, out: &mut Vec<Event>) -> usize {
    let mut total = 0;
    loop {
        out.clear();
        let more = reader.read(out, BATCH).unwrap();
        total += out.len();
        if !more {
            return total;
        }
    }
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn bench<M: Measurement>(c: &mut Criterion<M>) {
    let events = events();
    let mut out = Vec::with_capacity(BATCH + 16);
    let none = Options::new();

    let mut group = c.benchmark_group("decode");
    group.sample_size(20);
    group.throughput(Throughput::Elements(EVENTS as u64));
    let evt3 = evt3_file(&events);
    group.bench_function("evt3_synthetic_4M", |b| {
        b.iter(|| {
            let reader =
                flowgrasp_formats::evt3::open_reader(Cursor::new(evt3.clone()), "b.raw", &none)
                    .unwrap();
            assert_eq!(drain(reader, &mut out), EVENTS);
        })
    });
    let evt2 = evt2_file(&events);
    group.bench_function("evt2_synthetic_4M", |b| {
        b.iter(|| {
            let reader =
                flowgrasp_formats::evt2::open_reader(Cursor::new(evt2.clone()), "b.raw", &none)
                    .unwrap();
            assert_eq!(drain(reader, &mut out), EVENTS);
        })
    });

    // The real EVT 3.0 stream of the sample bag, as one RAW file in memory.
    let real = {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sample.raw");
        flowgrasp_formats::tools::convert(
            &data("evt3_640x480_ros1.bag"),
            "auto",
            &Default::default(),
            &path,
        )
        .unwrap();
        std::fs::read(&path).unwrap()
    };
    group.throughput(Throughput::Elements(343_474));
    group.bench_function("evt3_sample_stream", |b| {
        b.iter(|| {
            let reader =
                flowgrasp_formats::evt3::open_reader(Cursor::new(real.clone()), "b.raw", &none)
                    .unwrap();
            assert_eq!(drain(reader, &mut out), 343_474);
        })
    });
    for (name, file) in [
        ("rosbag1_sample", "evt3_640x480_ros1.bag"),
        ("rosbag2_db3_sample", "evt3_640x480_ros2/test_events_1.db3"),
    ] {
        let path = data(file);
        group.bench_function(name, |b| {
            b.iter(|| {
                assert_eq!(
                    drain(format::open(&path, "auto", &none).unwrap(), &mut out),
                    343_474
                )
            })
        });
    }
    let path = data("evt3_ros2_subset_zstd.mcap");
    group.throughput(Throughput::Elements(37_571));
    group.bench_function("rosbag2_mcap_zstd_subset", |b| {
        b.iter(|| {
            assert_eq!(
                drain(format::open(&path, "auto", &none).unwrap(), &mut out),
                37_571
            )
        })
    });
    group.finish();
}

#[path = "support/thread_cpu.rs"]
mod thread_cpu;

/// CPU time of the benchmark thread (the machine is shared); wall-clock time with
/// `FLOWGRASP_BENCH_WALL=1`.
fn main() {
    thread_cpu::run(bench, bench);
}
