//! `sink.log`: human-readable progress lines, one per record, for watching a run:
//! `[  12.345 s] object 2: phase servo`, or `[  20.010 s] sequence_done objects=3 placed=3`.
//!
//! A record's time is its `t` field (µs) when it has one, else the time of its batch; an
//! `object` field becomes the `object N:` prefix, `type` (and a phase change's `phase`) the
//! head of the line, every other field `key=value`. Other payloads give one line with their
//! kind and item count.

use flowgrasp_engine::operator::{Operator, Output};
use flowgrasp_engine::output::{Commit, Destination, StdStream};
use flowgrasp_engine::spec::{
    Exchange, OperatorSpec, ParamDefault, ParamSpec, ParamType, PathRole, PortSpec,
};
use flowgrasp_engine::{OpError, Payload, PortKind};
use serde_json::Value;
use std::io::{LineWriter, Write};

/// Comma-separated type names to a list (empty: none).
fn names(list: &str) -> Vec<String> {
    list.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect()
}

fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) if !s.is_empty() && !s.contains(char::is_whitespace) => s.clone(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.to_string(),
            (None, Some(f)) => format!("{f:.3}")
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_owned(),
            _ => n.to_string(),
        },
        Value::Array(items) => format!(
            "[{}]",
            items.iter().map(value_text).collect::<Vec<_>>().join(", ")
        ),
        other => other.to_string(),
    }
}

/// The line of one record at batch time `time` (µs), without the newline.
pub fn line(time: u64, record: &Value) -> String {
    let t = record["t"].as_u64().unwrap_or(time);
    let mut text = format!("[{:>9.3} s] ", t as f64 * 1e-6);
    if let Some(object) = record.get("object").filter(|o| !o.is_null()) {
        text.push_str(&format!("object {}: ", value_text(object)));
    }
    let kind = record["type"].as_str().unwrap_or("record");
    text.push_str(kind);
    let Some(fields) = record.as_object() else {
        text.push(' ');
        text.push_str(&value_text(record));
        return text;
    };
    if kind == "phase"
        && let Some(phase) = fields.get("phase")
    {
        text.push(' ');
        text.push_str(&value_text(phase));
    }
    for (key, value) in fields {
        let shown =
            matches!(key.as_str(), "t" | "type" | "object") || (kind == "phase" && key == "phase");
        if !shown && !value.is_null() {
            text.push_str(&format!(" {key}={}", value_text(value)));
        }
    }
    text
}

struct LogSink {
    out: LineWriter<Destination>,
    name: String,
    only: Vec<String>,
    skip: Vec<String>,
}

impl LogSink {
    fn wanted(&self, record: &Value) -> bool {
        let kind = record["type"].as_str().unwrap_or("record");
        (self.only.is_empty() || self.only.iter().any(|t| t == kind))
            && !self.skip.iter().any(|t| t == kind)
    }

    /// The lines of one payload, each ending in a newline.
    fn text(&self, time: u64, data: &Payload) -> String {
        let Payload::Records(records) = data else {
            let (kind, n) = (data.kind().name(), data.len());
            return format!("[{:>9.3} s] {kind}: {n} items\n", time as f64 * 1e-6);
        };
        let wanted = records.iter().filter(|r| self.wanted(&r.0));
        wanted.map(|r| line(time, &r.0) + "\n").collect()
    }
}

/// Lines go out as they come (a `LineWriter`), so a run that stops early still shows them
/// (in `NAME.partial` for a file: it replaces `NAME` when the run succeeds).
impl Operator for LogSink {
    fn on_data(
        &mut self,
        _: usize,
        time: u64,
        data: Payload,
        _: &mut Output,
    ) -> Result<(), OpError> {
        let text = self.text(time, &data);
        self.out
            .write_all(text.as_bytes())
            .map_err(|e| OpError::new(format!("{}: write: {e}", self.name)))
    }

    fn on_frontier(&mut self, frontier: Option<u64>, _: &mut Output) -> Result<(), OpError> {
        match frontier {
            None => self.out.commit(),
            Some(_) => Ok(()),
        }
    }
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "sink.log",
        "print records as readable progress lines ([time s] object N: type key=value ...)",
        |ctx| {
            #[derive(serde::Deserialize)]
            struct Params {
                path: String,
                only: String,
                skip: String,
            }
            let p: Params = ctx.params()?;
            let out = Destination::open(&p.path, StdStream::Err, &ctx.outputs)?;
            Ok(Box::new(LogSink {
                out: LineWriter::new(out),
                name: p.path,
                only: names(&p.only),
                skip: names(&p.skip),
            }) as Box<dyn Operator>)
        },
    )
    .input(PortSpec::new(
        "in",
        PortKind::Any,
        "the stream to print (records: one line each)",
    ))
    .param(
        ParamSpec::new(
            "path",
            ParamType::Path,
            ParamDefault::Str("-"),
            "output file, or - for standard error",
        )
        .role(PathRole::OutputFile),
    )
    .param(ParamSpec::string(
        "only",
        "",
        "comma-separated record types to print (empty: all)",
    ))
    .param(ParamSpec::string(
        "skip",
        "",
        "comma-separated record types not to print",
    ))
    .exchange(Exchange::Single)
    .ordered()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::context_with_defaults;
    use flowgrasp_engine::payload::Record;
    use flowgrasp_engine::spec::Constructor;
    use serde_json::json;

    #[test]
    fn lines_put_time_object_and_type_first() {
        let phase = json!({"type": "phase", "t": 12_345_000, "phase": "servo", "object": 2});
        assert_eq!(line(0, &phase), "[   12.345 s] object 2: phase servo");
        let done = json!({"type": "sequence_done", "t": 20_010_000, "reason": "all objects placed", "objects": 3, "placed": 3, "object": null});
        assert_eq!(
            line(0, &done),
            "[   20.010 s] sequence_done reason=\"all objects placed\" objects=3 placed=3"
        );
        let target = json!({"type": "target", "object": 1, "xy": [0.70215, -0.1], "top": 0.1});
        assert_eq!(
            line(5_000, &target),
            "[    0.005 s] object 1: target xy=[0.702, -0.1] top=0.1"
        );
    }

    #[test]
    fn writes_the_wanted_records_to_a_file() {
        let path =
            std::env::temp_dir().join(format!("flowgrasp-sink-log-{}.txt", std::process::id()));
        let spec = spec();
        let mut ctx = context_with_defaults(
            &spec,
            json!({"path": path.to_str().expect("utf-8"), "skip": "servo, notice"}),
        );
        let Constructor::Operator(make) = &spec.constructor else {
            panic!("sink.log is an operator")
        };
        let mut sink = make(&mut ctx).unwrap_or_else(|e| panic!("{e}"));
        let records = vec![
            Record::new(json!({"type": "phase", "t": 1_000_000, "phase": "slosh"})),
            Record::new(json!({"type": "servo", "t": 1_200_000, "error_px": [1, 2]})),
            Record::new(json!({"type": "skip", "t": 1_500_000, "object": 1, "reason": "too wide"})),
        ];
        let mut out = Output::default();
        sink.on_data(0, 1_000_000, Payload::Records(records), &mut out)
            .expect("write");
        sink.on_frontier(None, &mut out).expect("finish");
        drop(sink);
        let text = std::fs::read_to_string(&path).expect("log written");
        let _ = std::fs::remove_file(&path);
        assert_eq!(
            text,
            "[    1.000 s] phase slosh\n[    1.500 s] object 1: skip reason=\"too wide\"\n"
        );
    }
}
