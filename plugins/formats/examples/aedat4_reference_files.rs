//! Writes AEDAT4 files (LZ4, Zstd, uncompressed) for a cross-check with the reference
//! readers (dv-processing, faery), and prints the sha256 over the events' `t,x,y,p` lines
//! that those readers must reproduce:
//!
//!   cargo run --release -p flowgrasp-formats --example aedat4_reference_files -- OUT_DIR

use flowgrasp_engine::Event;
use flowgrasp_engine::replay::EventWriter;
use flowgrasp_formats::aedat4::{Aedat4Writer, Compression};
use sha2::{Digest, Sha256};
use std::path::PathBuf;
use std::process::ExitCode;

/// 20 000 events 1.5 µs apart sweeping the DAVIS346 sensor, a third of them ON.
fn sample_events() -> Vec<Event> {
    (0..20_000u64)
        .map(|i| {
            let (x, y) = ((i % 346) as u16, (i * 7 % 260) as u16);
            Event::new(1_000_000_000 + i * 3 / 2, x, y, i % 3 == 0)
        })
        .collect()
}

fn main() -> ExitCode {
    let Some(dir) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: aedat4_reference_files OUT_DIR");
        return ExitCode::from(2);
    };
    let events = sample_events();
    for (name, compression) in [
        ("lz4", Compression::Lz4),
        ("zstd", Compression::Zstd),
        ("none", Compression::None),
    ] {
        let path = dir.join(format!("flowgrasp_{name}.aedat4"));
        let written = Aedat4Writer::create(&path, None, compression).and_then(|mut writer| {
            writer.write(&events)?;
            writer.finish()
        });
        if let Err(e) = written {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
        println!("wrote {}", path.display());
    }
    let mut digest = Sha256::new();
    for e in &events {
        digest.update(format!("{},{},{},{}\n", e.t, e.x, e.y, e.polarity as u8));
    }
    println!("sha256 {:x}", digest.finalize());
    ExitCode::SUCCESS
}
