//! Events from a bag topic: `event_camera_msgs/EventPacket` (encodings `evt3` and `mono`) and
//! `dvs_msgs/EventArray`, as an [`EventReader`] over any [`MessageSource`].
//!
//! `evt3` packets of a topic are one continuous EVT 3.0 stream (the decoder state carries over
//! from message to message; event times are the sensor times it encodes, in µs; `time_base`
//! is not used, as in event_camera_codecs). `mono` packets hold 64-bit little-endian words:
//! bits 31..0 the time in ns after `time_base` (ns), 47..32 x, 62..48 y, 63 polarity
//! (event_camera_codecs `mono`); their µs time is `(time_base + dt) / 1000`, rounded down.
//! `dvs_msgs/Event` times are ROS times, in µs.

use crate::bag::{EVENT_TYPES, MessageSource, choose_topic, topic_list};
use crate::evt3::Evt3Decoder;
use crate::format::Options;
use crate::ros_msgs::{self, Wire};
use crate::word_stream::{OnError, WordDecoder};
use flowgrasp_engine::replay::EventReader;
use flowgrasp_engine::{Event, OpError, Resolution};

/// The undecoded payload of the current message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Payload {
    Evt3,
    Mono { time_base: u64 },
}

pub struct BagEventReader {
    source: Box<dyn MessageSource>,
    topic: String,
    wire: Wire,
    on_error: OnError,
    resolution: Option<Resolution>,
    evt3: Option<Evt3Decoder>,
    payload: Vec<u8>,
    payload_pos: usize,
    kind: Payload,
    /// Message number of the payload being decoded.
    message: u64,
    /// Messages of the topic read so far.
    messages: u64,
    events: u64,
    /// (first event index, message number) per message that produced events, for `locate`.
    marks: Vec<(u64, u64)>,
    skipped: u64,
    done: bool,
    /// Whether the topic is of `dvs_msgs/EventArray` (else `event_camera_msgs/EventPacket`).
    dvs: bool,
    /// Events decoded while opening (to learn the geometry), delivered first.
    pending: Vec<Event>,
}

impl BagEventReader {
    /// Reads the `topic` option's topic, or the first event topic.
    pub fn new(mut source: Box<dyn MessageSource>, options: &Options) -> Result<Self, OpError> {
        let wanted = options.get("topic").and_then(|t| t.as_str());
        let index = choose_topic(source.as_ref(), wanted, EVENT_TYPES, "events").map_err(|e| {
            // Topics missing because the file is damaged: say where.
            match source.damage() {
                Some(damage) => {
                    OpError::new(format!("{}; the topics stop at {damage}", e.message()))
                }
                None => e,
            }
        })?;
        source.select(&[index]);
        let topic = source.topics()[index].name.clone();
        let dvs = source.topics()[index].msg_type == "dvs_msgs/EventArray";
        let mut reader = BagEventReader {
            wire: source.wire(),
            source,
            topic,
            on_error: OnError::from_options(options)?,
            resolution: None,
            evt3: None,
            payload: Vec::new(),
            payload_pos: 0,
            kind: Payload::Evt3,
            message: 0,
            messages: 0,
            events: 0,
            marks: Vec::new(),
            skipped: 0,
            done: false,
            pending: Vec::new(),
            dvs,
        };
        // Load the first message now, so that the geometry is known before the first read.
        let mut pending = Vec::new();
        reader.done = !reader.next_message(&mut pending)?;
        reader.pending = pending;
        Ok(reader)
    }

    /// Messages skipped so far with `on_error: skip`.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// An error in message `number`: fails, or with `on_error: skip` counts it and goes on.
    fn corrupt(&mut self, number: u64, what: String) -> Result<(), OpError> {
        let message = format!(
            "{}: message {number} on {}: {what}",
            self.source.name(),
            self.topic
        );
        match self.on_error {
            OnError::Fail => Err(OpError::new(message)),
            OnError::Skip => {
                self.skipped += 1;
                tracing::warn!(
                    skipped = self.skipped,
                    "skipping corrupt message: {message}"
                );
                self.payload.clear();
                self.payload_pos = 0;
                Ok(())
            }
        }
    }

    fn set_resolution(&mut self, width: u32, height: u32) {
        if self.resolution.is_none()
            && width > 0
            && height > 0
            && width <= u16::MAX as u32
            && height <= u16::MAX as u32
        {
            self.resolution = Some(Resolution {
                width: width as u16,
                height: height as u16,
            });
        }
    }

    /// Loads the next message: its payload into `self.payload`, or (dvs) its events into `out`.
    fn next_message(&mut self, out: &mut Vec<Event>) -> Result<bool, OpError> {
        let message = self.source.next().map_err(|e| {
            OpError::new(format!(
                "{}; read before it: {}; topics: {}",
                e.message(),
                self.read_so_far(),
                topic_list(self.source.as_ref())
            ))
        })?;
        let Some(message) = message else {
            return Ok(false);
        };
        self.messages += 1;
        let number = message.number;
        let data = self.source.data();
        self.message = number;
        if self.dvs {
            let before = out.len();
            match ros_msgs::dvs_event_array(data, self.wire, out) {
                Ok(r) => {
                    self.set_resolution(r.width as u32, r.height as u32);
                    if let Some(e) = self
                        .resolution
                        .and_then(|r| out[before..].iter().find(|e| !r.contains(e.x, e.y)))
                    {
                        let what = format!(
                            "event at x={}, y={} outside the declared geometry",
                            e.x, e.y
                        );
                        out.truncate(before);
                        return self.corrupt(number, what).map(|_| true);
                    }
                    self.mark(before, out.len(), number);
                }
                Err(what) => {
                    out.truncate(before);
                    self.corrupt(number, what)?;
                }
            }
            return Ok(true);
        }
        let packet = match ros_msgs::event_packet(data, self.wire) {
            Ok(p) => p,
            Err(what) => return self.corrupt(number, what).map(|_| true),
        };
        let kind = match packet.encoding {
            "evt3" => Payload::Evt3,
            "mono" => Payload::Mono {
                time_base: packet.time_base,
            },
            other => {
                let what = format!("encoding '{other}' is not supported (evt3, mono)");
                return self.corrupt(number, what).map(|_| true);
            }
        };
        let (width, height) = (packet.width, packet.height);
        self.payload.clear();
        self.payload.extend_from_slice(packet.events);
        self.payload_pos = 0;
        self.kind = kind;
        self.set_resolution(width, height);
        if kind == Payload::Evt3 && self.evt3.is_none() {
            self.evt3 = Some(Evt3Decoder::new(self.resolution));
        }
        let word = if kind == Payload::Evt3 { 2 } else { 8 };
        if !self.payload.len().is_multiple_of(word) {
            let what = format!(
                "{} bytes of {} events are not whole {word}-byte words",
                self.payload.len(),
                packet_name(kind)
            );
            return self.corrupt(number, what).map(|_| true);
        }
        Ok(true)
    }

    /// How much of the topic was read, for damage reports.
    fn read_so_far(&self) -> String {
        format!(
            "{} messages, {} events on {}",
            self.messages, self.events, self.topic
        )
    }

    /// Warns of what the stream left out: damage past the messages, messages of no topic.
    fn warn_at_end(&self) {
        if self.skipped > 0 {
            tracing::warn!(
                file = self.source.name(),
                skipped = self.skipped,
                "skipped corrupt messages"
            );
        }
        if let Some(damage) = self.source.damage() {
            tracing::warn!(
                "{damage}; every message before it was read: {}",
                self.read_so_far()
            );
        }
        let orphans = self.source.messages_without_topic();
        if orphans > 0 {
            tracing::warn!(
                "{}: {orphans} messages name no topic of the bag and were left out",
                self.source.name()
            );
        }
    }

    fn mark(&mut self, before: usize, after: usize, number: u64) {
        if after > before {
            self.marks.push((self.events, number));
            self.events += (after - before) as u64;
        }
    }

    /// Decodes from the current payload into `out` up to `limit` events.
    fn decode_payload(&mut self, out: &mut Vec<Event>, limit: usize) -> Result<(), OpError> {
        let before = out.len();
        let bytes = &self.payload[self.payload_pos..];
        let result = match self.kind {
            Payload::Evt3 => {
                let decoder = self.evt3.get_or_insert_with(|| Evt3Decoder::new(None));
                decoder
                    .decode(bytes, out, limit)
                    .map_err(|f| (f.at, f.what))
            }
            Payload::Mono { time_base } => {
                decode_mono(bytes, time_base, self.resolution, out, limit)
            }
        };
        let number = self.message;
        self.mark(before, out.len(), number);
        match result {
            Ok(used) => {
                self.payload_pos += used;
                Ok(())
            }
            Err((at, what)) => {
                let offset = self.payload_pos + at;
                self.payload_pos = self.payload.len();
                self.corrupt(number, format!("byte {offset} of its events: {what}"))
            }
        }
    }
}

fn packet_name(kind: Payload) -> &'static str {
    match kind {
        Payload::Evt3 => "evt3",
        Payload::Mono { .. } => "mono",
    }
}

/// Decodes `mono` words; returns the bytes used. A word outside the geometry is an error.
fn decode_mono(
    bytes: &[u8],
    time_base: u64,
    resolution: Option<Resolution>,
    out: &mut Vec<Event>,
    limit: usize,
) -> Result<usize, (usize, String)> {
    let (width, height) = resolution.map_or((u16::MAX, u16::MAX), |r| (r.width, r.height));
    let mut used = 0;
    for word in bytes.chunks_exact(8) {
        if out.len() >= limit {
            break;
        }
        let mut w = [0u8; 8];
        w.copy_from_slice(word);
        let p = u64::from_le_bytes(w);
        let x = (p >> 32) as u16;
        let y = ((p >> 48) & 0x7FFF) as u16;
        if x >= width || y >= height {
            return Err((
                used,
                format!("event at x={x}, y={y} outside the declared {width}x{height} geometry"),
            ));
        }
        let t = time_base.saturating_add(p & 0xFFFF_FFFF) / 1000;
        out.push(Event {
            t,
            x,
            y,
            polarity: p >> 63 != 0,
        });
        used += 8;
    }
    Ok(used)
}

impl EventReader for BagEventReader {
    fn skipped(&self) -> u64 {
        Self::skipped(self)
    }

    fn read(&mut self, out: &mut Vec<Event>, max: usize) -> Result<bool, OpError> {
        if !self.pending.is_empty() {
            out.append(&mut self.pending);
        }
        let target = out.len() + max;
        while out.len() < target {
            if self.payload_pos < self.payload.len() {
                self.decode_payload(out, target)?;
                continue;
            }
            if self.done {
                return Ok(false);
            }
            if !self.next_message(out)? {
                self.done = true;
                self.warn_at_end();
                return Ok(false);
            }
        }
        Ok(true)
    }

    fn locate(&self, index: u64) -> String {
        match self.marks.partition_point(|(at, _)| *at <= index) {
            0 => format!("{}: event {index}", self.source.name()),
            i => format!(
                "{}: message {} on {}",
                self.source.name(),
                self.marks[i - 1].1,
                self.topic
            ),
        }
    }

    fn resolution(&self) -> Option<Resolution> {
        self.resolution
    }

    fn info_fields(&self) -> Vec<(&'static str, u64)> {
        vec![(
            "messages_without_topic",
            self.source.messages_without_topic(),
        )]
    }
}

/// The parameters of the bag formats' replay sources.
pub fn params() -> Vec<flowgrasp_engine::ParamSpec> {
    vec![
        flowgrasp_engine::ParamSpec::string(
            "topic",
            "",
            "topic to read; empty = the first topic of events",
        ),
        OnError::param(),
    ]
}
