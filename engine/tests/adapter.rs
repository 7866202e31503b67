//! The generic adapters: errors of cores become node failures with clear messages, what was
//! produced before a failure still reaches the sinks, and held times let a core emit late.

use flowgrasp_engine::graph;
use flowgrasp_engine::operator::{Operator, Output, Source, SourceOutput, SourceStatus};
use flowgrasp_engine::payload::Record;
use flowgrasp_engine::runtime::{self, RunOptions};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, PortSpec};
use flowgrasp_engine::{Event, OpError, Payload, PortKind, Registry};
use std::cell::RefCell;
use std::rc::Rc;
use std::sync::{Arc, Mutex};

/// Emits `n` one-event batches at times 10, 20, ..., then fails if asked to.
struct Counter {
    next: u64,
    n: u64,
    fail_at_end: bool,
}

impl Source for Counter {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        if self.next >= self.n {
            return if self.fail_at_end {
                Err(OpError::new("disk on fire"))
            } else {
                Ok(SourceStatus::Done)
            };
        }
        self.next += 1;
        let t = self.next * 10;
        out.emit(0, t, Payload::Events(vec![Event::new(t, 1, 1, true)]));
        out.advance_to(t + 1);
        Ok(SourceStatus::Continue)
    }
}

/// What the collecting sink saw: (time, items).
static SEEN: Mutex<Vec<(u64, usize)>> = Mutex::new(Vec::new());

struct Collect;
impl Operator for Collect {
    fn on_data(
        &mut self,
        _: usize,
        time: u64,
        data: Payload,
        _: &mut Output,
    ) -> Result<(), OpError> {
        SEEN.lock().unwrap().push((time, data.len()));
        Ok(())
    }
}

/// Emits at `time - 1` (not allowed).
struct EarlyBird;
impl Operator for EarlyBird {
    fn on_data(
        &mut self,
        _: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        out.emit(0, time - 1, data);
        Ok(())
    }
}

struct Panicky;
impl Operator for Panicky {
    fn on_data(&mut self, _: usize, _: u64, _: Payload, _: &mut Output) -> Result<(), OpError> {
        panic!("index out of bounds in my plugin")
    }
}

/// Sums events and emits the total once all input is done, at the time it holds (1000).
struct Total {
    sum: Rc<RefCell<usize>>,
    done: bool,
}
impl Operator for Total {
    fn on_data(&mut self, _: usize, _: u64, data: Payload, _: &mut Output) -> Result<(), OpError> {
        *self.sum.borrow_mut() += data.len();
        Ok(())
    }
    fn on_frontier(&mut self, frontier: Option<u64>, out: &mut Output) -> Result<(), OpError> {
        if frontier.is_none() && !self.done {
            self.done = true;
            out.emit(
                0,
                1000,
                Payload::Records(vec![Record(serde_json::json!(*self.sum.borrow()))]),
            );
        }
        Ok(())
    }
    fn hold(&self) -> Option<u64> {
        (!self.done).then_some(1000)
    }
}

/// Holds its first input time until all input is done, then emits the count there: the
/// kind of whole-stream operator that must not deadlock against a source's lead bound.
struct Hoard {
    first: Option<u64>,
    count: usize,
    done: bool,
}
impl Operator for Hoard {
    fn on_data(
        &mut self,
        _: usize,
        time: u64,
        data: Payload,
        _: &mut Output,
    ) -> Result<(), OpError> {
        self.first.get_or_insert(time);
        self.count += data.len();
        Ok(())
    }
    fn on_frontier(&mut self, frontier: Option<u64>, out: &mut Output) -> Result<(), OpError> {
        if let (None, Some(first), false) = (frontier, self.first, self.done) {
            self.done = true;
            out.emit(
                0,
                first,
                Payload::Records(vec![Record(serde_json::json!(self.count))]),
            );
        }
        Ok(())
    }
    fn hold(&self) -> Option<u64> {
        if self.done { None } else { self.first }
    }
}

fn registry() -> Registry {
    let mut r = Registry::new();
    r.register(
        OperatorSpec::source("test.counter", "", |ctx| {
            let n = ctx.params.get("n").and_then(|v| v.as_u64()).unwrap_or(5);
            let fail = ctx
                .params
                .get("fail")
                .and_then(|v| v.as_bool())
                .unwrap_or(false);
            Ok(Box::new(Counter {
                next: 0,
                n,
                fail_at_end: fail,
            }) as Box<dyn Source>)
        })
        .output(PortSpec::new("events", PortKind::Events, ""))
        .param(flowgrasp_engine::ParamSpec::int("n", 5, ""))
        .param(flowgrasp_engine::ParamSpec::bool("fail", false, "")),
    );
    r.register(
        OperatorSpec::operator("test.collect", "", |_| {
            Ok(Box::new(Collect) as Box<dyn Operator>)
        })
        .input(PortSpec::new("in", PortKind::Any, ""))
        .exchange(Exchange::Single)
        .ordered(),
    );
    r.register(
        OperatorSpec::operator("test.early", "", |_| {
            Ok(Box::new(EarlyBird) as Box<dyn Operator>)
        })
        .input(PortSpec::new("in", PortKind::Events, ""))
        .output(PortSpec::new("out", PortKind::Events, "")),
    );
    r.register(
        OperatorSpec::operator("test.panic", "", |_| {
            Ok(Box::new(Panicky) as Box<dyn Operator>)
        })
        .input(PortSpec::new("in", PortKind::Events, ""))
        .output(PortSpec::new("out", PortKind::Events, "")),
    );
    r.register(
        OperatorSpec::operator("test.hoard", "", |_| {
            Ok(Box::new(Hoard {
                first: None,
                count: 0,
                done: false,
            }) as Box<dyn Operator>)
        })
        .input(PortSpec::new("in", PortKind::Events, ""))
        .output(PortSpec::new("out", PortKind::Records, ""))
        .exchange(Exchange::Single)
        .ordered(),
    );
    r.register(
        OperatorSpec::operator("test.total", "", |_| {
            Ok(Box::new(Total {
                sum: Rc::new(RefCell::new(0)),
                done: false,
            }) as Box<dyn Operator>)
        })
        .input(PortSpec::new("in", PortKind::Events, ""))
        .output(PortSpec::new("out", PortKind::Records, ""))
        .exchange(Exchange::Single),
    );
    r
}

fn run(middle: &str, extra: &str, workers: usize) -> (runtime::RunSummary, Vec<(u64, usize)>) {
    let yaml = format!(
        "version: 1\nname: t\nnodes:\n  - id: src\n    op: test.counter\n    params: {{ {extra} }}\n  - id: mid\n    op: {middle}\n    inputs: {{ in: src.events }}\n  - id: sink\n    op: test.collect\n    inputs: {{ in: mid.out }}\n"
    );
    let registry = registry();
    let g = graph::load_str(&yaml, "t.yaml", std::path::Path::new(""), &registry, &[]).unwrap();
    SEEN.lock().unwrap().clear();
    let summary = runtime::run(&g, Arc::new(registry), &RunOptions::workers(workers)).unwrap();
    let seen = std::mem::take(&mut *SEEN.lock().unwrap());
    (summary, seen)
}

// The tests share SEEN, so they run in one test function, one after the other.
#[test]
fn adapter_behaviour() {
    // A core emitting earlier than its input time fails its node with a clear message.
    let (summary, seen) = run("test.early", "", 1);
    assert_eq!(
        summary.errors,
        vec!["node 'mid': emitted at time 9, earlier than the time 10 it may emit at".to_owned()]
    );
    assert!(seen.is_empty());

    // A panic in a core is caught and reported, not a crash.
    let (summary, _) = run("test.panic", "", 2);
    assert_eq!(
        summary.errors,
        vec!["node 'mid': internal error (panic): index out of bounds in my plugin".to_owned()]
    );

    // A held time lets a core emit after its input ended, at that time.
    let (summary, seen) = run("test.total", "n: 7", 2);
    assert!(summary.ok(), "{:?}", summary.errors);
    assert_eq!(seen, vec![(1000, 1)]);

    // An operator holding its first input time to the end does not deadlock the source's
    // bounded lead (200 batches, far more than the bound of 8 per worker).
    for workers in [1, 2] {
        let (summary, seen) = run("test.hoard", "n: 200", workers);
        assert!(summary.ok(), "{:?}", summary.errors);
        assert_eq!(seen, vec![(10, 1)], "-w {workers}");
        assert_eq!(summary.events, 200);
    }

    // A failing source: everything emitted before the failure reaches the sink.
    let yaml = "version: 1\nname: t\nnodes:\n  - id: src\n    op: test.counter\n    params: { n: 4, fail: true }\n  - id: sink\n    op: test.collect\n    inputs: { in: src.events }\n";
    let reg = registry();
    let g = graph::load_str(yaml, "t.yaml", std::path::Path::new(""), &reg, &[]).unwrap();
    for workers in [1, 3] {
        SEEN.lock().unwrap().clear();
        let summary =
            runtime::run(&g, Arc::new(registry()), &RunOptions::workers(workers)).unwrap();
        assert_eq!(summary.errors, vec!["node 'src': disk on fire".to_owned()]);
        assert_eq!(
            *SEEN.lock().unwrap(),
            vec![(10, 1), (20, 1), (30, 1), (40, 1)],
            "-w {workers}"
        );
        assert_eq!(summary.events, 4);
    }
}
