//! From a camera's USB packets to flowgrasp events: the driver's adapter for the camera
//! (EVT 3.0 for the Prophesee and CenturyArks sensors, the iniVation formats for DAVIS346
//! and DVXplorer) decodes the bytes; polarity events become `Event`s with their sensor
//! timestamps (microseconds). Triggers, IMU samples and frames are not events: dropped.

use flowgrasp_engine::Event;
use neuromorphic_drivers::adapters::Adapter;
use neuromorphic_drivers::types::{Polarity, PolarityEvent};

pub struct PacketDecoder {
    adapter: Adapter,
}

fn event(e: PolarityEvent<u64, u16, u16>) -> Event {
    // The driver's events are packed: copy the fields out.
    let (t, x, y, polarity) = (e.t, e.x, e.y, e.polarity);
    Event::new(t, x, y, matches!(polarity, Polarity::On))
}

impl PacketDecoder {
    pub fn new(adapter: Adapter) -> PacketDecoder {
        PacketDecoder { adapter }
    }

    /// A decoder of an EVT 3.0 stream from a `width` x `height` sensor.
    pub fn evt3(width: u16, height: u16) -> PacketDecoder {
        PacketDecoder::new(
            neuromorphic_drivers::adapters::evt3::Adapter::from_dimensions(width, height).into(),
        )
    }

    /// Decodes one packet (the adapter keeps its state across packets) onto `out`.
    pub fn push(&mut self, packet: &[u8], out: &mut Vec<Event>) {
        let mut on_event = |e| out.push(event(e));
        match &mut self.adapter {
            Adapter::Evt3(a) => a.convert(packet, &mut on_event, |_| {}),
            Adapter::Davis346(a) => a.convert(packet, &mut on_event, |_| {}, |_| {}, |_| {}),
            Adapter::Dvxplorer(a) => a.convert(packet, &mut on_event, |_| {}, |_| {}),
        }
    }
}
