#![no_main]
// Fuzzes the RPG text / CSV reader: line splitting, the line length limit, field parsing.
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let input = std::io::Cursor::new(data.to_vec());
    common::drain(Box::new(flowgrasp_formats::text::TextReader::new(
        input, "fuzz.txt",
    )));
});
