//! `flowgrasp info` and `flowgrasp convert`: whole-file operations over any format.

use crate::format::{self, Options};
use flowgrasp_engine::recording::{RecordingEnd, RecordingReader};
use flowgrasp_engine::replay::{Anomalies, EventChecks, EventReader};
use flowgrasp_engine::{Event, OpError};
use serde_json::{Value, json};
use std::path::Path;

const CHUNK: usize = 1 << 16;

/// Statistics of a stream of events, accumulated chunk by chunk.
#[derive(Default)]
struct Span {
    events: u64,
    on: u64,
    first: Option<u64>,
    last: Option<u64>,
    max_x: u16,
    max_y: u16,
    checks: EventChecks,
    /// The anomalies of the events themselves (those the reader dropped are its own).
    anomalies: Anomalies,
}

impl Span {
    /// Adds the next events of `reader`.
    fn add(&mut self, events: &[Event], reader: &dyn EventReader) {
        self.checks
            .check(events, reader.resolution(), &mut self.anomalies);
        for e in events {
            self.on += e.polarity as u64;
            self.max_x = self.max_x.max(e.x);
            self.max_y = self.max_y.max(e.y);
        }
        if let (Some(first), Some(last)) = (events.first(), events.last()) {
            self.first.get_or_insert(first.t);
            self.last = Some(last.t);
        }
        self.events += events.len() as u64;
    }
}

/// A JSON description of an event file: `format`, `width`, `height` (null when the file has
/// no geometry), `events`, `t_first_us`, `t_last_us`, `anomalies` (counts by kind), and more
/// (docs/event-files.md). Streams the whole file.
pub fn info(path: &Path, format_name: &str, options: &Options) -> Result<Value, OpError> {
    let format = if format_name == "auto" {
        format::detect(path)?
    } else {
        format::by_name(format_name)
            .ok_or_else(|| OpError::new(format!("unknown event file format '{format_name}'")))?
    };
    if format.name == "native" {
        return recording_info(path);
    }
    let mut reader = (format.open)(path, options)?;
    let mut span = Span::default();
    let mut chunk = Vec::with_capacity(CHUNK);
    loop {
        chunk.clear();
        let more = reader.read(&mut chunk, CHUNK);
        span.add(&chunk, reader.as_ref());
        if !more? {
            break;
        }
    }
    let mut info = describe(format.name, reader.as_ref(), &span);
    if let Value::Object(map) = &mut info {
        map.extend(
            reader
                .info_fields()
                .into_iter()
                .map(|(k, v)| (k.into(), json!(v))),
        );
    }
    // AEDAT4 files also hold frames, IMU samples and triggers: list every stream.
    if format.name == "aedat4"
        && let (Value::Object(map), Ok(Value::Object(streams))) =
            (&mut info, crate::aedat4::aedat4_streams(path, options))
    {
        map.extend(streams);
    }
    Ok(info)
}

fn describe(format: &str, reader: &dyn EventReader, span: &Span) -> Value {
    let resolution = reader.resolution();
    json!({
        "format": format,
        "width": resolution.map(|r| r.width),
        "height": resolution.map(|r| r.height),
        "events": span.events,
        "on_events": span.on,
        "t_first_us": span.first,
        "t_last_us": span.last,
        "duration_us": span.first.zip(span.last).map(|(a, b)| b - a),
        "x_max": (span.events > 0).then_some(span.max_x),
        "y_max": (span.events > 0).then_some(span.max_y),
        "skipped": reader.skipped(),
        "anomalies": reader
            .anomalies()
            .merged(&span.anomalies)
            .iter()
            .map(|(name, count)| (name.to_owned(), json!(count)))
            .collect::<serde_json::Map<_, _>>(),
    })
}

/// Info of a native recording of any kind: the header, and records, blocks and time span.
fn recording_info(path: &Path) -> Result<Value, OpError> {
    let mut reader = RecordingReader::open(path)?;
    let header = reader.header().clone();
    let mut span = Span::default();
    let mut records = 0u64;
    let (mut first_time, mut last_time) = (None, None);
    let mut events = Vec::with_capacity(CHUNK);
    while let Some((time, payload)) = reader.next_block(&mut events)? {
        span.add(&events, &reader);
        events.clear();
        records += payload.map_or(0, |p| p.len() as u64);
        first_time.get_or_insert(time);
        last_time = Some(time);
    }
    let mut info = describe("native", &reader, &span);
    if let Value::Object(map) = &mut info {
        map.insert("kind".into(), json!(header.kind));
        map.insert("flowgrasp_version".into(), json!(header.flowgrasp_version));
        map.insert("graph_hash".into(), json!(header.graph_hash));
        map.insert("blocks".into(), json!(reader.blocks()));
        if header.kind != "events" {
            map.insert("records".into(), json!(records));
            map.insert("t_first_us".into(), json!(first_time));
            map.insert("t_last_us".into(), json!(last_time));
        }
        if let Some(RecordingEnd::Truncated { offset, .. }) = reader.end() {
            map.insert("truncated_at".into(), json!(offset));
        }
    }
    Ok(info)
}

/// What `convert` did.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Converted {
    pub events: u64,
}

/// Copies the events of `input` into `output` (format by the output's extension), which is
/// replaced only at a successful end. On an error, `output` is left as it was and the events
/// before the error are in `OUTPUT.partial` (see `output::partial_path`), so nothing already
/// read is lost.
pub fn convert(
    input: &Path,
    input_format: &str,
    options: &Options,
    output: &Path,
) -> Result<Converted, (Converted, OpError)> {
    let fail = |e| (Converted::default(), e);
    let out_format = format::for_extension(output).ok_or_else(|| {
        fail(OpError::new(format!(
            "{}: cannot tell the output format from the file extension",
            output.display()
        )))
    })?;
    let create = out_format.create.ok_or_else(|| {
        fail(OpError::new(format!(
            "flowgrasp cannot write the {} format",
            out_format.name
        )))
    })?;
    let mut reader = format::open(input, input_format, options).map_err(fail)?;
    let mut writer = create(output, reader.resolution()).map_err(fail)?;
    let mut done = Converted::default();
    let mut chunk = Vec::with_capacity(CHUNK);
    loop {
        chunk.clear();
        let more = reader.read(&mut chunk, CHUNK);
        if let Err(e) = writer.write(&chunk) {
            return Err((done, e));
        }
        done.events += chunk.len() as u64;
        match more {
            Ok(true) => {}
            Ok(false) => break,
            // Dropping the writer unfinished keeps what it wrote in `OUTPUT.partial` and
            // `output` as it was.
            Err(e) => return Err((done, e)),
        }
    }
    writer.finish().map_err(|e| (done.clone(), e))?;
    Ok(done)
}
