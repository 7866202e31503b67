//! The closed loop through the real engine: `sim.cell` -> a controller -> back to `sim.cell` over a feedback edge, run on
//! 1 and 2 workers. The controller lifts the arm once it sees the first robot state; the
//! lifted trajectory must be the same whatever the worker count (lock-step, DESIGN.md).

use flowgrasp_engine::payload::{ArmCommand, Command};
use flowgrasp_engine::runtime::{RunOptions, run};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, Operator, Output, Payload, PortKind, Registry};
use std::sync::{Arc, Mutex};

/// Robot states seen by the capture sink: (t, TCP z).
static CAPTURED: Mutex<Vec<(u64, f64)>> = Mutex::new(Vec::new());

struct Lift {
    sent: bool,
}

impl Operator for Lift {
    fn on_data(
        &mut self,
        _input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        if let (false, Payload::RobotState(states)) = (self.sent, &data) {
            let t = states.first().map_or(time, |s| s.t);
            let up = ArmCommand::TcpVelocity {
                twist: [0.0, 0.0, 0.05, 0.0, 0.0, 0.0],
                acceleration: 1.0,
                duration_s: 1.0,
            };
            out.emit(
                0,
                time,
                Payload::Commands(vec![Command::Arm { t, command: up }]),
            );
            self.sent = true;
        }
        Ok(())
    }
}

struct Capture;

impl Operator for Capture {
    fn on_data(
        &mut self,
        _input: usize,
        _time: u64,
        data: Payload,
        _out: &mut Output,
    ) -> Result<(), OpError> {
        if let Payload::RobotState(states) = data {
            let mut captured = CAPTURED
                .lock()
                .map_err(|_| OpError::new("capture lock poisoned"))?;
            captured.extend(states.iter().map(|s| (s.t, s.tcp_pose.translation.z)));
        }
        Ok(())
    }
}

fn registry() -> Registry {
    let mut registry = Registry::new();
    flowgrasp_sim::register(&mut registry);
    let lift = |_: &mut BuildContext| -> Result<Box<dyn Operator>, OpError> {
        Ok(Box::new(Lift { sent: false }))
    };
    let capture =
        |_: &mut BuildContext| -> Result<Box<dyn Operator>, OpError> { Ok(Box::new(Capture)) };
    registry.register(
        OperatorSpec::operator("test.lift", "lifts the arm once", lift)
            .input(PortSpec::new("state", PortKind::RobotState, "robot state"))
            .output(PortSpec::new("commands", PortKind::Commands, "one speedl"))
            .exchange(Exchange::Single)
            .ordered(),
    );
    registry.register(
        OperatorSpec::operator("test.capture", "records TCP heights", capture)
            .input(PortSpec::new("state", PortKind::RobotState, "robot state"))
            .exchange(Exchange::Single)
            .ordered(),
    );
    registry
}

const GRAPH: &str = "version: 1
name: loop
nodes:
  - id: cell
    op: sim.cell
    inputs: { commands: { from: ctl.commands, feedback: true } }
    params: { scene: single, duration_s: 0.3, stop_when_done: false, binning: 4 }
  - id: ctl
    op: test.lift
    inputs: { state: cell.robot_state }
  - id: probe
    op: test.capture
    inputs: { state: cell.robot_state }
";

fn run_on(workers: usize) -> Vec<(u64, f64)> {
    let registry = registry();
    let graph = flowgrasp_engine::graph::load_str(
        GRAPH,
        "loop.yaml",
        std::path::Path::new("."),
        &registry,
        &[],
    )
    .unwrap_or_else(|d| panic!("graph: {d:?}"));
    CAPTURED.lock().expect("lock").clear();
    let summary = run(&graph, Arc::new(registry), &RunOptions::workers(workers)).expect("run");
    assert!(summary.ok(), "{:?}", summary.errors);
    let mut captured = CAPTURED.lock().expect("lock").clone();
    captured.sort_by_key(|(t, _)| *t);
    captured
}

#[test]
fn closed_loop_is_lock_step_and_worker_count_independent() {
    let one = run_on(1);
    // 0.3 s of 500 Hz states.
    assert_eq!(one.len(), 150);
    assert!(one.windows(2).all(|w| w[1].0 == w[0].0 + 2000));
    let (z0, z_end) = (one[0].1, one[one.len() - 1].1);
    // The command caused by the first slice acts from the second slice on (10 ms later):
    // nothing moves before, then the TCP rises.
    assert!(
        one.iter()
            .take_while(|(t, _)| *t <= 10_000)
            .all(|(_, z)| (z - z0).abs() < 1e-12)
    );
    assert!(z_end > z0 + 0.008, "rose only {} m", z_end - z0);
    let two = run_on(2);
    assert_eq!(one, two, "1 and 2 workers differ");
}
