//! `sink.jsonl`: writes any stream as JSON lines, one line per record, with its time.
//!
//! Each line is `{"t": TIME, "kind": KIND, "data": ...}`. A records payload gives one line per
//! record; every other payload (an event batch, a depth map) is one line.

use flowgrasp_engine::operator::{Operator, Output};
use flowgrasp_engine::output::{Commit, Destination, StdStream};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PathRole, PortSpec};
use flowgrasp_engine::{OpError, Payload, PortKind};
use std::io::{BufWriter, Write};

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "sink.jsonl",
        "write any stream as JSON lines, one per record, with its time",
        |ctx| {
            #[derive(serde::Deserialize)]
            struct Params {
                path: String,
            }
            let path = ctx.params::<Params>()?.path;
            let out = Destination::open(&path, StdStream::Out, &ctx.outputs)?;
            Ok(Box::new(JsonLines {
                out: BufWriter::with_capacity(1 << 20, out),
                name: path,
            }) as Box<dyn Operator>)
        },
    )
    .input(PortSpec::new("in", PortKind::Any, "the stream to write"))
    .param(ParamSpec::path(
        "path",
        PathRole::OutputFile,
        "output file, or - for standard output",
    ))
    .exchange(Exchange::Single)
    .ordered()
}

struct JsonLines {
    out: BufWriter<Destination>,
    name: String,
}

impl JsonLines {
    fn line(&mut self, time: u64, kind: PortKind, data: &serde_json::Value) -> Result<(), OpError> {
        let line = serde_json::json!({ "t": time, "kind": kind.name(), "data": data });
        serde_json::to_writer(&mut self.out, &line)
            .map_err(std::io::Error::from)
            .and_then(|_| self.out.write_all(b"\n"))
            .map_err(|e| OpError::new(format!("{}: write: {e}", self.name)))
    }
}

impl Operator for JsonLines {
    fn on_data(
        &mut self,
        _: usize,
        time: u64,
        data: Payload,
        _: &mut Output,
    ) -> Result<(), OpError> {
        match data {
            Payload::Records(records) => {
                for record in &records {
                    self.line(time, PortKind::Records, &record.0)?;
                }
                Ok(())
            }
            other => {
                let json = other.to_json();
                self.line(time, other.kind(), &json["data"])
            }
        }
    }

    fn on_frontier(&mut self, frontier: Option<u64>, _: &mut Output) -> Result<(), OpError> {
        if frontier.is_none() {
            self.out.commit()?;
        }
        Ok(())
    }
}
