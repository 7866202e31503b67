#![no_main]
// Fuzzes the MCAP reader (records, chunks, lz4/zstd) with the event decoding of its topics.
use flowgrasp_formats::bag_events::BagEventReader;
use flowgrasp_formats::mcap::Mcap;
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let Some((flags, rest)) = data.split_first() else {
        return;
    };
    let input = std::io::Cursor::new(rest.to_vec());
    let Ok(bag) = Mcap::from_reader(input, "fuzz.mcap", rest.len() as u64) else {
        return;
    };
    if let Ok(reader) = BagEventReader::new(Box::new(bag), &common::options(*flags)) {
        common::drain(Box::new(reader));
    }
});
