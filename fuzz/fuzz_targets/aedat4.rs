#![no_main]
// Fuzzes the AEDAT4 reader: header, packet framing, LZ4/Zstd, EventPacket flatbuffers, in
// fail and skip modes. Input starting with the AEDAT4 magic is a whole file; other input is
// a packet stream behind a valid header whose compression is chosen by the first byte, so
// the fuzzer reaches the packet decoders without having to find the XML stream list.
use flowgrasp_engine::replay::EventReader;
use flowgrasp_formats::aedat4::header::{self, Compression, Stream};
use flowgrasp_formats::aedat4::{Aedat4Reader, OnError};
use libfuzzer_sys::fuzz_target;

fn file(data: &[u8]) -> Vec<u8> {
    if data.starts_with(header::MAGIC) {
        return data.to_vec();
    }
    let Some((first, rest)) = data.split_first() else {
        return Vec::new();
    };
    let compression = [Compression::None, Compression::Lz4, Compression::Zstd][*first as usize % 3];
    let streams = [
        Stream {
            id: 0,
            type_id: "EVTS".into(),
            name: "events".into(),
            size: Some((64, 48)),
        },
        Stream {
            id: 1,
            type_id: "IMUS".into(),
            name: "imu".into(),
            size: None,
        },
    ];
    let mut bytes = header::write(compression, -1, &streams);
    bytes.extend_from_slice(rest);
    bytes
}

fuzz_target!(|data: &[u8]| {
    let bytes = file(data);
    for on_error in [OnError::Fail, OnError::Skip] {
        let Ok(mut reader) = Aedat4Reader::new(
            std::io::Cursor::new(&bytes[..]),
            "fuzz.aedat4",
            None,
            on_error,
        ) else {
            return;
        };
        let resolution = reader.resolution();
        let mut out = Vec::new();
        let mut last = 0;
        loop {
            out.clear();
            let more = reader.read(&mut out, 4096);
            for e in &out {
                assert!(
                    resolution.is_none_or(|r| r.contains(e.x, e.y)),
                    "events stay inside the sensor"
                );
                let _ = reader.locate(last);
                last += 1;
            }
            if !matches!(more, Ok(true)) {
                break;
            }
        }
    }
});
