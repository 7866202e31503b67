#![no_main]
// Fuzzes the Event Stream reader (generic, DVS, ATIS) in fail and skip modes, with and
// without the y flip. Input starting with the ES magic is a whole file; other input is an
// event byte stream behind a valid 2.0 header whose type is chosen by the first byte.
use flowgrasp_engine::replay::EventReader;
use flowgrasp_formats::aedat4::OnError;
use flowgrasp_formats::es::{EsReader, MAGIC};
use libfuzzer_sys::fuzz_target;

fn file(data: &[u8]) -> Vec<u8> {
    if data.starts_with(MAGIC) {
        return data.to_vec();
    }
    let Some((first, rest)) = data.split_first() else {
        return Vec::new();
    };
    let kind = first % 3;
    let mut bytes = MAGIC.to_vec();
    bytes.extend_from_slice(&[2, 0, 0, kind]);
    if kind != 0 {
        bytes.extend_from_slice(&[64, 0, 48, 0]);
    }
    bytes.extend_from_slice(rest);
    bytes
}

fuzz_target!(|data: &[u8]| {
    let bytes = file(data);
    for (on_error, flip_y) in [(OnError::Fail, true), (OnError::Skip, false)] {
        let Ok(mut reader) = EsReader::new(
            std::io::Cursor::new(&bytes[..]),
            "fuzz.es",
            flip_y,
            on_error,
        ) else {
            return;
        };
        let resolution = reader.resolution();
        let mut out = Vec::new();
        let mut last_t = 0;
        loop {
            out.clear();
            let more = reader.read(&mut out, 1000);
            for (i, e) in out.iter().enumerate() {
                assert!(e.t >= last_t, "ES times never go back");
                last_t = e.t;
                if let Some(r) = resolution {
                    assert!(r.contains(e.x, e.y));
                }
                let _ = reader.locate(i as u64);
            }
            if !matches!(more, Ok(true)) {
                break;
            }
        }
    }
});
