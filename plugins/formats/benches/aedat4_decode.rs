//! AEDAT4 decoding speed: LZ4 (and Zstd, uncompressed) packets to event batches, one core.
//!
//! The input is 2 M synthetic DAVIS346 events (a moving edge plus noise, 1-3 µs apart) written
//! by flowgrasp's writer in 8192-event packets, decoded from memory (a `Cursor`, whose
//! packets the reader decompresses in place; `lz4_file_buffer` goes through the buffer a file
//! is read with, one copy more). Measures the thread's CPU time (see
//! `support/thread_cpu.rs`), since the machine is shared.

use criterion::measurement::Measurement;
use criterion::{Criterion, Throughput};
use flowgrasp_engine::replay::{EventReader, EventWriter};
use flowgrasp_engine::{Event, Resolution};
use flowgrasp_formats::aedat4::{
    Aedat4Reader, Aedat4Writer, Compression, FILE_BUFFER, OnError, packet,
};
use std::io::{BufRead, BufReader, Cursor, Seek};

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

/// The LZ4 packets the writer makes of `events()` (8192 events each), compressed as it does.
fn lz4_packets() -> Vec<Vec<u8>> {
    let (mut plain, mut packets) = (Vec::new(), Vec::new());
    for chunk in events().chunks(8192) {
        packet::encode_events(chunk, &mut plain);
        let mut raw = Vec::new();
        packet::compress(Compression::Lz4, &plain, &mut raw).unwrap();
        packets.push(raw);
    }
    packets
}

fn decode(input: impl BufRead + Seek, out: &mut Vec<Event>) -> usize {
    let mut reader = Aedat4Reader::new(input, "bench.aedat4", None, OnError::Fail).unwrap();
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
        assert_eq!(decode(Cursor::new(&bytes), &mut out), EVENTS);
        group.bench_function(name, |b| b.iter(|| decode(Cursor::new(&bytes), &mut out)));
        if compression == Compression::Lz4 {
            let file_like = || BufReader::with_capacity(FILE_BUFFER, Cursor::new(&bytes));
            group.bench_function("lz4_file_buffer", |b| {
                b.iter(|| decode(file_like(), &mut out))
            });
        }
    }
    // The floor under `lz4`: decompressing the same packets alone, without reading the file,
    // parsing the flatbuffer, checking or converting the events.
    let packets = lz4_packets();
    let mut plain = Vec::new();
    group.bench_function("lz4_decompress_only", |b| {
        b.iter(|| {
            let mut total = 0;
            for p in &packets {
                total += packet::decompress(Compression::Lz4, p, &mut plain).unwrap();
            }
            total
        })
    });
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
    assert_eq!(decode(Cursor::new(&fixture), &mut out), 20_000);
    group.bench_function("lz4_linked", |b| {
        b.iter(|| decode(Cursor::new(&fixture), &mut out))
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
