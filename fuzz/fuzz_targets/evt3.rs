#![no_main]
// Fuzzes the EVT3 RAW reader: header parsing and word decoding, in fail and skip modes.
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let Some((flags, rest)) = data.split_first() else {
        return;
    };
    let input = std::io::Cursor::new(rest.to_vec());
    if let Ok(reader) =
        flowgrasp_formats::evt3::open_reader(input, "fuzz.raw", &common::options(*flags))
    {
        common::drain(reader);
    }
});
