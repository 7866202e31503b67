//! AEDAT4 decoding speed: LZ4 (and Zstd, uncompressed) packets to event batches, one core.
//!
//! The input is 2 M synthetic DAVIS346 events (a moving edge plus noise, 1-3 µs apart) written
//! by flowgrasp's writer in 8192-event packets, decoded from memory. Measures the thread's
//! CPU time (see `support/thread_cpu.rs`), since the machine is shared.

use criterion::measurement::Measurement;
use criterion::{Criterion, Throughput};
use flowgrasp_engine::replay::{EventReader, EventWriter};
use flowgrasp_engine::{Event, Resolution};
use flowgrasp_formats::aedat4::{Aedat4Reader, Aedat4Writer, Compression, OnError};
use std::io::Cursor;

const EVENTS: usize = 2_000_000;

fn events() -> Vec<Event> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut t = 1_700_000_000_000_000u64;
    (0..EVENTS)
        .map(|i| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            t += 1 + state % 3;
            let (x, y) = if state % 4 == 0 {
                ((state >> 8) % 346, (state >> 24) % 260)
            } else {
                ((i as u64 / 2000) % 346, (state >> 8) % 260)
            };
            Event::new(t, x as u16, y as u16, state & 1 == 1)
        })
        .collect()
}

fn file(compression: Compression) -> Vec<u8> {
    let mut writer = Aedat4Writer::new(
        Cursor::new(Vec::new()),
        "bench.aedat4",
        Some(Resolution::DAVIS346),
        compression,
    )
    .unwrap();
    writer.write(&events()).unwrap();
    writer.finish().unwrap();
    writer.into_inner().into_inner()
}

fn decode(bytes: &[u8], out: &mut Vec<Event>) -> usize {
    let mut reader =
        Aedat4Reader::new(Cursor::new(bytes), "bench.aedat4", None, OnError::Fail).unwrap();
    let mut total = 0;
    loop {
        out.clear();
        let more = reader.read(out, 1 << 16).unwrap();
        total += out.len();
        if !more {
            return total;
        }
    }
}

fn bench<M: Measurement>(c: &mut Criterion<M>) {
    let mut group = c.benchmark_group("aedat4_decode");
    group.throughput(Throughput::Elements(EVENTS as u64));
    group.sample_size(20);
    for (name, compression) in [
        ("lz4", Compression::Lz4),
        ("zstd", Compression::Zstd),
        ("none", Compression::None),
    ] {
        let bytes = file(compression);
        let mut out = Vec::with_capacity(1 << 16);
        assert_eq!(decode(&bytes, &mut out), EVENTS);
        group.bench_function(name, |b| b.iter(|| decode(&bytes, &mut out)));
    }
    group.finish();
    // A file written by dv-processing 2.0.4 (linked 64 KiB LZ4 blocks, 1000-event packets,
    // IMU and trigger packets in between): the dictionary path of the decoder.
    let fixture = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/aedat4_lz4_346x260.aedat4"
    ))
    .unwrap();
    let mut group = c.benchmark_group("aedat4_decode_dv_fixture");
    group.throughput(Throughput::Elements(20_000));
    let mut out = Vec::with_capacity(1 << 16);
    assert_eq!(decode(&fixture, &mut out), 20_000);
    group.bench_function("lz4_linked", |b| b.iter(|| decode(&fixture, &mut out)));
    group.finish();
}

#[path = "support/thread_cpu.rs"]
mod thread_cpu;

/// CPU time of the benchmark thread (the machine is shared); wall-clock time with
/// `FLOWGRASP_BENCH_WALL=1`.
fn main() {
    thread_cpu::run(bench, bench);
}
