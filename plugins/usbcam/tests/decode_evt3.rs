//! The packet path of `camera.usb` on recorded packets: an EVT 3.0 recording (a Prophesee
//! 640x480 sensor's words, in the formats crate's fixtures), cut into USB-sized packets and
//! decoded by the driver's adapter, gives the events flowgrasp's own EVT 3.0 reader gives
//! for the same file, one for one.

use flowgrasp_engine::Event;
use flowgrasp_usbcam::decode::PacketDecoder;
use std::path::PathBuf;

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../formats/tests/data/faery_evt3_640x480.raw")
}

fn flowgrasp_decode() -> Vec<Event> {
    let mut reader = flowgrasp_formats::open(&fixture()).expect("open the fixture");
    let mut events = Vec::new();
    while reader.read(&mut events, 1 << 16).expect("decode") {}
    events
}

fn packets_decode(packet: usize) -> Vec<Event> {
    let whole = std::fs::read(fixture()).expect("read the fixture");
    let (header, _) =
        flowgrasp_formats::prophesee_header::read(&mut &whole[..], "fixture").expect("header");
    let mut decoder = PacketDecoder::evt3(640, 480);
    let mut events = Vec::new();
    for chunk in whole[header.len..].chunks(packet) {
        decoder.push(chunk, &mut events);
    }
    events
}

#[test]
fn usb_packets_decode_to_the_events_of_the_file_reader() {
    let expected = flowgrasp_decode();
    assert_eq!(expected.len(), 112_639);
    // EVK4 buffers are 128 KiB; smaller packets carry the decoder state across more ends.
    for packet in [131_072, 4096, 2] {
        let got = packets_decode(packet);
        assert_eq!(got.len(), expected.len(), "{packet}-byte packets");
        let first_difference = got.iter().zip(&expected).position(|(a, b)| a != b);
        assert_eq!(first_difference, None, "{packet}-byte packets");
    }
}
