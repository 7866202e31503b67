//! flowgrasp's own recordings (`.fgr`) as an event format, the `replay.native` source for
//! recordings of any kind, and the `record` sink.

use crate::format::{Format, Options, no_params};
use flowgrasp_engine::operator::{Operator, Output, Source, SourceOutput, SourceStatus};
use flowgrasp_engine::output::AtomicOutput;
use flowgrasp_engine::recording::{FlushPolicy, Header, MAGIC, RecordingReader, RecordingWriter};
use flowgrasp_engine::replay::{EventWriter, Pacer, ReplayOptions};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PathRole, PortSpec};
use flowgrasp_engine::{BuildContext, Event, OpError, Payload, PortKind, Resolution};
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};

pub fn format() -> Format {
    Format {
        name: "native",
        source: "replay.native",
        doc: "flowgrasp recording (.fgr) of any stream: replayed with its recorded timely times",
        extensions: &["fgr"],
        sniff: |head| head.starts_with(&MAGIC),
        open: |path, _: &Options| Ok(Box::new(RecordingReader::open(path)?)),
        create: Some(|path, resolution| Ok(Box::new(NativeEventWriter::create(path, resolution)?))),
        params: no_params,
    }
}

/// Writes an events recording (for `convert`).
struct NativeEventWriter(RecordingWriter<BufWriter<AtomicOutput>>);

impl NativeEventWriter {
    fn create(path: &Path, resolution: Option<Resolution>) -> Result<Self, OpError> {
        Ok(NativeEventWriter(RecordingWriter::create(
            AtomicOutput::create(path)?,
            &Header::new("events", resolution, 0),
        )?))
    }
}

impl EventWriter for NativeEventWriter {
    fn write(&mut self, events: &[Event]) -> Result<(), OpError> {
        self.0.write_events(events)
    }
    fn finish(&mut self) -> Result<(), OpError> {
        self.0.commit()
    }
}

/// The kind recorded in a file's header.
fn recorded_kind(path: &Path) -> Result<PortKind, String> {
    let reader = RecordingReader::open(path).map_err(|e| e.to_string())?;
    let kind = &reader.header().kind;
    PortKind::from_name(kind)
        .ok_or_else(|| format!("{}: unknown recorded kind '{kind}'", path.display()))
}

/// `replay.native`: replays a recording of any kind block by block, each block at its
/// recorded timely time, so the stream is the one that was recorded, batch for batch.
pub fn replay_spec() -> OperatorSpec {
    OperatorSpec::source(
        "replay.native",
        "replay a flowgrasp recording (.fgr) of any stream kind, batch for batch",
        |ctx| {
            let path = PathBuf::from(ctx.params::<PathParam>()?.path);
            let speed = ReplayOptions::from_params(&ctx.params)?.speed;
            Ok(Box::new(BlockReplay {
                reader: RecordingReader::open(&path)?,
                pacer: Pacer::new(speed),
                next: None,
            }) as Box<dyn Source>)
        },
    )
    .output(PortSpec::new(
        "out",
        PortKind::Any,
        "the recorded stream (its kind is in the file header)",
    ))
    .param(ParamSpec::path(
        "path",
        PathRole::InputFile,
        "recording file (.fgr)",
    ))
    .param(ReplayOptions::speed_param())
    .output_kinds(|params| {
        let path = params
            .get("path")
            .and_then(|p| p.as_str())
            .ok_or("parameter 'path' is missing")?;
        Ok(vec![recorded_kind(Path::new(path))?])
    })
}

#[derive(serde::Deserialize)]
struct PathParam {
    path: String,
}

/// Replays a recording one block (one recorded record) per poll.
struct BlockReplay {
    reader: RecordingReader<BufReader<File>>,
    pacer: Pacer,
    /// A block read but not yet due (pacing).
    next: Option<(u64, Payload)>,
}

impl Source for BlockReplay {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        if self.next.is_none() {
            let mut events = Vec::new();
            self.next = self
                .reader
                .next_block(&mut events)?
                .map(|(time, payload)| (time, payload.unwrap_or(Payload::Events(events))));
        }
        let Some((time, _)) = &self.next else {
            return Ok(SourceStatus::Done);
        };
        if let Some(due) = self.pacer.wait_until(*time) {
            return Ok(SourceStatus::WaitUntil(due));
        }
        if let Some((time, payload)) = self.next.take() {
            if time < out.frontier() {
                return Err(OpError::new(format!(
                    "block {}: recorded time {time} µs goes back from {} µs",
                    self.reader.blocks() - 1,
                    out.frontier()
                )));
            }
            out.emit(0, time, payload);
            out.advance_to(time);
        }
        Ok(SourceStatus::Continue)
    }
}

/// `record`: writes any stream to a recording, one block per record, in time order.
pub fn record_spec() -> OperatorSpec {
    OperatorSpec::operator(
        "record",
        "record any stream to a flowgrasp recording (.fgr)",
        |ctx| Ok(Box::new(RecordSink::new(ctx)?) as Box<dyn Operator>),
    )
    .input(PortSpec::new("in", PortKind::Any, "the stream to record"))
    .param(ParamSpec::path(
        "path",
        PathRole::OutputFile,
        "output file (.fgr); replaced if it exists",
    ))
    .param(
        ParamSpec::int(
            "width",
            0,
            "sensor width to store in the header (0 = unknown)",
        )
        .range(0.0, 65535.0),
    )
    .param(
        ParamSpec::int(
            "height",
            0,
            "sensor height to store in the header (0 = unknown)",
        )
        .range(0.0, 65535.0),
    )
    .param(
        ParamSpec::int(
            "flush_interval_us",
            FlushPolicy::default().interval_us as i64,
            "write buffered blocks to the file at least every this many µs of event time",
        )
        .range(1.0, 1e12),
    )
    .param(
        ParamSpec::int(
            "flush_bytes",
            FlushPolicy::default().bytes as i64,
            "write buffered blocks to the file at least every this many bytes",
        )
        .range(1.0, 1073741824.0),
    )
    .exchange(Exchange::Single)
    .ordered()
}

struct RecordSink {
    path: PathBuf,
    resolution: Option<Resolution>,
    graph_hash: u64,
    /// The file, created with the node (so a bad path fails at once), until the writer
    /// takes it at the first record, when the kind for the header is known.
    output: Option<AtomicOutput>,
    writer: Option<RecordingWriter<BufWriter<AtomicOutput>>>,
    kind: Option<PortKind>,
    flush: FlushPolicy,
}

#[derive(serde::Deserialize)]
struct RecordParams {
    path: String,
    width: u16,
    height: u16,
    flush_interval_us: u64,
    flush_bytes: u64,
}

impl RecordSink {
    fn new(ctx: &BuildContext) -> Result<Self, OpError> {
        let p: RecordParams = ctx.params()?;
        let resolution = (p.width > 0 && p.height > 0).then_some(Resolution {
            width: p.width,
            height: p.height,
        });
        let path = PathBuf::from(p.path);
        Ok(RecordSink {
            output: Some(ctx.outputs.create(&path)?),
            path,
            resolution,
            graph_hash: ctx.graph_hash,
            writer: None,
            kind: None,
            flush: FlushPolicy {
                interval_us: p.flush_interval_us,
                bytes: p.flush_bytes,
            },
        })
    }

    /// Starts the recording with a header for `kind`.
    fn start(&mut self, kind: &str) -> Result<(), OpError> {
        let Some(output) = self.output.take() else {
            return Ok(());
        };
        let header = Header::new(kind, self.resolution, self.graph_hash);
        self.writer = Some(RecordingWriter::create(output, &header)?.with_flush(self.flush));
        Ok(())
    }
}

impl Operator for RecordSink {
    fn on_data(
        &mut self,
        _: usize,
        time: u64,
        data: Payload,
        _: &mut Output,
    ) -> Result<(), OpError> {
        let kind = data.kind();
        if self.kind.is_some_and(|k| k != kind) {
            return Err(OpError::new(format!(
                "{}: a recording holds one kind; got '{kind}' after '{}'",
                self.path.display(),
                self.kind.map_or("", |k| k.name())
            )));
        }
        if self.kind.is_none() {
            self.start(kind.name())?;
            self.kind = Some(kind);
        }
        match self.writer.as_mut() {
            Some(writer) => writer.write_payload(time, &data),
            None => Ok(()),
        }
    }

    fn on_frontier(&mut self, frontier: Option<u64>, _: &mut Output) -> Result<(), OpError> {
        if frontier.is_none() {
            // Without any record (nothing started yet), still leave a valid, empty recording.
            self.start("events")?;
            if let Some(writer) = self.writer.as_mut() {
                writer.commit()?;
            }
        }
        Ok(())
    }
}
