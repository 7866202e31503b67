//! A device in a loop: its input comes back over a feedback edge, the delay decides at which
//! of the device's steps a record is delivered, the result does not depend on the worker
//! count, and an operator on the loop that holds an early time fails the run instead of
//! hanging it.

use flowgrasp_engine::graph;
use flowgrasp_engine::operator::{Device, Operator, Output, SourceOutput, SourceStatus};
use flowgrasp_engine::payload::Record;
use flowgrasp_engine::runtime::{self, RunOptions};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, PortSpec};
use flowgrasp_engine::{OpError, ParamSpec, Payload, PortKind, Registry};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Per run tag: at each step T of the device, the times of the inputs delivered before it.
static STEPS: Mutex<BTreeMap<String, Vec<(u64, Vec<u64>)>>> = Mutex::new(BTreeMap::new());

/// Steps of 10 µs up to 100 µs; at each it emits its time and logs what it was given.
struct Stepper {
    tag: String,
    got: Vec<u64>,
    now: u64,
}

impl Device for Stepper {
    fn on_data(&mut self, _: usize, time: u64, _: Payload) -> Result<(), OpError> {
        self.got.push(time);
        Ok(())
    }

    fn poll(&mut self, _: Option<u64>, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        let got = std::mem::take(&mut self.got);
        STEPS
            .lock()
            .unwrap()
            .entry(self.tag.clone())
            .or_default()
            .push((self.now, got));
        if self.now >= 100 {
            return Ok(SourceStatus::Done);
        }
        out.emit(0, self.now, Payload::Records(vec![Record(self.now.into())]));
        self.now += 10;
        out.advance_to(self.now);
        Ok(SourceStatus::WaitForInputs)
    }
}

/// Answers every record at its time (a controller).
struct Echo;
impl Operator for Echo {
    fn on_data(
        &mut self,
        _: usize,
        time: u64,
        d: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        out.emit(0, time, d);
        Ok(())
    }
}

/// Holds its first input time until its input ends (a whole-stream accumulator).
struct Hoard {
    first: Option<u64>,
}
impl Operator for Hoard {
    fn on_data(&mut self, _: usize, time: u64, _: Payload, _: &mut Output) -> Result<(), OpError> {
        self.first.get_or_insert(time);
        Ok(())
    }
    fn hold(&self) -> Option<u64> {
        self.first
    }
}

fn registry() -> Registry {
    let mut r = Registry::new();
    r.register(
        OperatorSpec::device("test.stepper", "", |ctx| {
            let tag = ctx.params["tag"].as_str().unwrap_or_default().to_owned();
            Ok(Box::new(Stepper {
                tag,
                got: Vec::new(),
                now: 0,
            }) as Box<dyn Device>)
        })
        .input(PortSpec::new("in", PortKind::Records, "").optional())
        .output(PortSpec::new("out", PortKind::Records, ""))
        .param(ParamSpec::string("tag", "", "")),
    );
    r.register(
        OperatorSpec::operator("test.echo", "", |_| Ok(Box::new(Echo) as Box<dyn Operator>))
            .input(PortSpec::new("in", PortKind::Records, ""))
            .output(PortSpec::new("out", PortKind::Records, "")),
    );
    r.register(
        OperatorSpec::operator("test.hoard", "", |_| {
            Ok(Box::new(Hoard { first: None }) as Box<dyn Operator>)
        })
        .input(PortSpec::new("in", PortKind::Records, ""))
        .output(PortSpec::new("out", PortKind::Records, ""))
        .exchange(Exchange::Single),
    );
    r
}

/// Runs stepper -> `middle` -> back to the stepper with the feedback options `edge`.
fn run(
    tag: &str,
    middle: &str,
    edge: &str,
    workers: usize,
) -> (runtime::RunSummary, Vec<(u64, Vec<u64>)>) {
    let yaml = format!(
        "version: 1\nname: t\nnodes:\n  - id: dev\n    op: test.stepper\n    inputs: {{ in: {{ from: mid.out, {edge} }} }}\n    params: {{ tag: {tag} }}\n  - id: mid\n    op: {middle}\n    inputs: {{ in: dev.out }}\n"
    );
    let registry = registry();
    let g = graph::load_str(&yaml, "t.yaml", std::path::Path::new(""), &registry, &[])
        .unwrap_or_else(|d| panic!("{d}"));
    let summary = runtime::run(&g, Arc::new(registry), &RunOptions::workers(workers)).unwrap();
    let steps = STEPS.lock().unwrap().remove(tag).unwrap_or_default();
    (summary, steps)
}

/// At each step T, the answers delivered before it, as (T, input times).
fn expected(delivered: impl Fn(u64) -> Vec<u64>) -> Vec<(u64, Vec<u64>)> {
    (0..=10).map(|k| (k * 10, delivered(k * 10))).collect()
}

#[test]
fn a_feedback_edge_delivers_each_answer_at_the_first_step_after_its_delay() {
    for workers in [1, 2] {
        // Delay 1 µs: the answer to step T arrives at T + 1, in time for step T + 10.
        let (summary, steps) = run(
            &format!("d1w{workers}"),
            "test.echo",
            "feedback: true",
            workers,
        );
        assert!(summary.ok(), "{:?}", summary.errors);
        assert_eq!(
            steps,
            expected(|t| if t == 0 { vec![] } else { vec![t - 10 + 1] }),
            "-w {workers}"
        );
        // Delay 15 µs: the answer to step T arrives at T + 15, for step T + 20.
        let (summary, steps) = run(
            &format!("d15w{workers}"),
            "test.echo",
            "feedback: true, delay_us: 15",
            workers,
        );
        assert!(summary.ok(), "{:?}", summary.errors);
        assert_eq!(
            steps,
            expected(|t| if t < 20 { vec![] } else { vec![t - 20 + 15] }),
            "-w {workers}"
        );
    }
}

#[test]
fn an_operator_holding_an_early_time_on_the_loop_fails_the_run_naming_it() {
    let started = Instant::now();
    let (summary, steps) = run("hoard", "test.hoard", "feedback: true", 1);
    assert_eq!(
        summary.errors,
        vec![
            "node 'dev': device stalled at 10 µs: node 'mid' holds time 0 µs and its inputs stand at 1 µs; an operator on the loop must not hold a time it releases only at the end of its input"
                .to_owned()
        ]
    );
    // The device took its first step, then waited for the answer that never came.
    assert_eq!(steps, vec![(0, vec![])]);
    let waited = started.elapsed();
    assert!(waited < Duration::from_secs(20), "took {waited:?}");
}
