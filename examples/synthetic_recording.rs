//! Writes a synthetic event recording (`.fgr`) of N events, streamed, for load tests:
//! `cargo run --release --example synthetic_recording -- OUT.fgr 100000000`.
//! Events are pseudo-random over a DAVIS346 sensor at 10 M events/s of event time.

use flowgrasp::engine::output::AtomicOutput;
use flowgrasp::engine::recording::{Header, RecordingWriter};
use flowgrasp::engine::{Event, Resolution};

fn main() {
    let mut args = std::env::args().skip(1);
    let (Some(out), Some(count)) = (args.next(), args.next().and_then(|n| n.parse::<u64>().ok()))
    else {
        eprintln!("usage: synthetic_recording OUT.fgr EVENTS");
        std::process::exit(2);
    };
    let header = Header::new("events", Some(Resolution::DAVIS346), 0);
    let result = AtomicOutput::create(std::path::Path::new(&out))
        .and_then(|output| RecordingWriter::create(output, &header))
        .and_then(|mut writer| {
            let mut state = 0x9e37_79b9_7f4a_7c15u64;
            let mut batch = Vec::with_capacity(65_536);
            let mut written = 0u64;
            while written < count {
                batch.clear();
                for _ in 0..(count - written).min(65_536) {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    // 10 events per µs of event time.
                    batch.push(Event::new(
                        written / 10,
                        (state % 346) as u16,
                        ((state >> 20) % 260) as u16,
                        state >> 50 & 1 == 1,
                    ));
                    written += 1;
                }
                writer.write_events(&batch)?;
            }
            writer.commit()
        });
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
