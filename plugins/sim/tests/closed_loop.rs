//! The closed loop through the real engine: `sim.cell` -> a controller -> back to `sim.cell` over a feedback edge, run on
//! 1 and 2 workers. The controller lifts the arm once it sees the first robot state; the
//! lifted trajectory must be the same whatever the worker count (lock-step, DESIGN.md).

use flowgrasp_engine::payload::{ArmCommand, Command};
use flowgrasp_engine::runtime::{RunOptions, run};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, Operator, Output, Payload, PortKind, Registry};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// Robot states seen by each capture sink (by node id): (t, TCP z).
static CAPTURED: Mutex<BTreeMap<String, Vec<(u64, f64)>>> = Mutex::new(BTreeMap::new());
/// One run at a time: the tests share `CAPTURED`.
static SERIAL: Mutex<()> = Mutex::new(());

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

struct Capture {
    node: String,
}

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
            captured
                .entry(self.node.clone())
                .or_default()
                .extend(states.iter().map(|s| (s.t, s.tcp_pose.translation.z)));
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
    let capture = |ctx: &mut BuildContext| -> Result<Box<dyn Operator>, OpError> {
        Ok(Box::new(Capture {
            node: ctx.node.clone(),
        }))
    };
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

/// Added to `GRAPH`: a second cell that gets no command, and its probe.
const STILL_CELL: &str = "  - id: still
    op: sim.cell
    params: { scene: single, duration_s: 0.3, stop_when_done: false, binning: 4 }
  - id: still_probe
    op: test.capture
    inputs: { state: still.robot_state }
";

/// Runs `graph` on `workers`; the states each capture node saw, in time order.
fn run_graph(graph: &str, workers: usize) -> BTreeMap<String, Vec<(u64, f64)>> {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    CAPTURED.lock().expect("lock").clear();
    let registry = registry();
    let graph = flowgrasp_engine::graph::load_str(
        graph,
        "loop.yaml",
        std::path::Path::new("."),
        &registry,
        &[],
    )
    .unwrap_or_else(|d| panic!("graph: {d:?}"));
    let summary = run(&graph, Arc::new(registry), &RunOptions::workers(workers)).expect("run");
    assert!(summary.ok(), "{:?}", summary.errors);
    let mut captured = std::mem::take(&mut *CAPTURED.lock().expect("lock"));
    for states in captured.values_mut() {
        states.sort_by_key(|(t, _)| *t);
    }
    captured
}

fn run_on(workers: usize) -> Vec<(u64, f64)> {
    run_graph(GRAPH, workers)
        .remove("probe")
        .unwrap_or_default()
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

/// Each cell owns its world: the commands of one cell's controller move only that cell's
/// arm (the old shared link let two cells drain one queue).
#[test]
fn two_cells_in_one_graph_each_run_their_own_world() {
    let alone = run_on(1);
    let mut both = run_graph(&format!("{GRAPH}{STILL_CELL}"), 1);
    assert_eq!(both.remove("probe").unwrap_or_default(), alone);
    let still = both.remove("still_probe").unwrap_or_default();
    assert_eq!(still.len(), 150);
    let z0 = still[0].1;
    assert!(
        still.iter().all(|(_, z)| (z - z0).abs() < 1e-12),
        "the still cell moved"
    );
}
