#![no_main]
// Fuzzes the ROS 1 bag reader with the event decoding of its topics.
use flowgrasp_formats::bag_events::BagEventReader;
use flowgrasp_formats::rosbag1::Bag1;
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let Some((flags, rest)) = data.split_first() else {
        return;
    };
    let input = std::io::Cursor::new(rest.to_vec());
    let Ok(bag) = Bag1::from_reader(input, "fuzz.bag", rest.len() as u64) else {
        return;
    };
    if let Ok(reader) = BagEventReader::new(Box::new(bag), &common::options(*flags)) {
        common::drain(Box::new(reader));
    }
});
