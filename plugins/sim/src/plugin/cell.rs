//! `sim.cell`: the device of the simulated work cell. Its `commands` input comes back from
//! the controller over a feedback edge; each poll at time t applies every command stamped
//! before t (the engine polls again only once the input frontier has passed t, and the
//! edge's delay of 1 µs makes a command stamped s arrive at s + 1), simulates one slice
//! [t, t + slice), emits the slice's outputs at t and advances to t + slice (lock-step).
//! When it finishes it publishes the run's grasps, summary and timing (`results`).

use super::latency::Latency;
use super::params::{CellParams, cell_params, cell_problems};
use super::results::RunLog;
use crate::world::World;
use flowgrasp_engine::param_rules::refusal;
use flowgrasp_engine::payload::{Command, Record};
use flowgrasp_engine::spec::{OperatorSpec, PortSpec};
use flowgrasp_engine::{
    BuildContext, Device, OpError, Payload, PortKind, Results, SourceOutput, SourceStatus,
};
use std::time::Instant;

pub const EVENTS: usize = 0;
pub const LABELS: usize = 1;
pub const POSES: usize = 2;
pub const CAMERA: usize = 3;
pub const ROBOT_STATE: usize = 4;
pub const OBJECTS: usize = 5;
pub const METRICS: usize = 6;

/// The input port of the arm and gripper commands.
pub const COMMANDS: usize = 0;

pub struct CellDevice {
    world: World,
    /// Commands delivered since the last slice, in arrival order.
    commands: Vec<Command>,
    /// Slice-to-command wall time (the cell sees both ends).
    latency: Latency,
    slice_us: u64,
    end_us: u64,
    stop_when_done: bool,
    labels: bool,
    started: bool,
    log: RunLog,
    results: Results,
}

impl CellDevice {
    pub fn new(world: World, params: &CellParams, results: Results) -> Self {
        CellDevice {
            world,
            commands: Vec::new(),
            latency: Latency::default(),
            slice_us: params.slice_us,
            end_us: (params.duration_s * 1e6) as u64,
            stop_when_done: params.stop_when_done,
            labels: params.labels,
            started: false,
            log: RunLog::default(),
            results,
        }
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// The queued commands in stamp order (stable: equal stamps keep arrival order).
    fn take_commands(&mut self) -> Vec<Command> {
        let mut commands = std::mem::take(&mut self.commands);
        commands.sort_by_key(Command::t);
        commands
    }
}

impl Device for CellDevice {
    fn on_data(&mut self, input: usize, _time: u64, data: Payload) -> Result<(), OpError> {
        match (input, data) {
            (COMMANDS, Payload::Commands(commands)) => {
                let now = Instant::now();
                for command in commands {
                    self.latency.command(command.t(), now);
                    self.commands.push(command);
                }
                Ok(())
            }
            (_, other) => Err(OpError::new(format!(
                "sim.cell: input 'commands' got a '{}' payload",
                other.kind()
            ))),
        }
    }

    fn poll(
        &mut self,
        _inputs: Option<u64>,
        out: &mut SourceOutput,
    ) -> Result<SourceStatus, OpError> {
        let t = self.world.now_us();
        if !self.started {
            self.started = true;
            self.log.start();
            out.emit(CAMERA, t, Payload::Camera(self.world.geometry()));
        }
        let mut records: Vec<Record> = Vec::new();
        for command in self.take_commands() {
            records.extend(self.world.apply(&command));
        }
        let done = t >= self.end_us || (self.stop_when_done && self.world.all_placed());
        if done {
            self.log.observe(&mut records);
            records.push(self.world.summary());
            out.emit(METRICS, t, Payload::Records(records));
            let latency = self.latency.stats();
            self.log.publish(&self.results, &self.world, latency);
            return Ok(SourceStatus::Done);
        }
        let slice = self.world.step(self.slice_us);
        records.extend(slice.records);
        self.log.observe(&mut records);
        self.log.slice(&slice.events, &slice.states);
        let emit = |out: &mut SourceOutput, port, payload: Payload| {
            if !payload.is_empty() {
                out.emit(port, t, payload);
            }
        };
        emit(out, EVENTS, Payload::Events(slice.events));
        if self.labels {
            emit(out, LABELS, Payload::Labels(slice.labels));
        }
        emit(out, POSES, Payload::Poses(slice.poses));
        emit(out, ROBOT_STATE, Payload::RobotState(slice.states));
        emit(out, OBJECTS, Payload::Objects(slice.objects));
        emit(out, METRICS, Payload::Records(records));
        out.advance_to(t + self.slice_us);
        // The slice is out: its commands' latency is counted from here.
        self.latency.emitted(t, t + self.slice_us, Instant::now());
        Ok(SourceStatus::WaitForInputs)
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Device>, OpError> {
    let params: CellParams = ctx.params()?;
    let config = params
        .world_config(&ctx.base_dir)
        .map_err(|problems| refusal(&problems))?;
    let world = World::new(config)?;
    Ok(Box::new(CellDevice::new(
        world,
        &params,
        ctx.results.clone(),
    )))
}

pub fn cell_spec() -> OperatorSpec {
    OperatorSpec::device("sim.cell", "simulated work cell: UR10, eye-in-hand DAVIS346, Barrett hand, objects (a device: commands in over a feedback edge)", build)
        .input(PortSpec::new("commands", PortKind::Commands, "arm and gripper commands, fed back from the controller (feedback: true); applied at the start of the first slice after their stamp").optional())
        .output(PortSpec::new("events", PortKind::Events, "DAVIS346 events"))
        .output(PortSpec::new("labels", PortKind::Labels, "the same events with the id of the object that caused them (0: background, noise)"))
        .output(PortSpec::new("poses", PortKind::Poses, "camera-to-world poses at 500 Hz (nominal hand-eye unless true_poses)"))
        .output(PortSpec::new("camera", PortKind::Camera, "camera geometry with the nominal hand-eye transform, once at the start"))
        .output(PortSpec::new("robot_state", PortKind::RobotState, "joints, TCP pose and speed, gripper at 500 Hz"))
        .output(PortSpec::new("objects", PortKind::Objects, "ground-truth object poses, once per slice"))
        .output(PortSpec::new("metrics", PortKind::Records, "grasp metrics, refused commands, protective stops, final summary"))
        .params(cell_params())
        .validate(cell_problems)
}

#[cfg(test)]
mod tests {
    use super::*;
    use flowgrasp_engine::payload::{ArmCommand, Command};
    use flowgrasp_engine::spec::Constructor;

    fn build_cell(params: serde_json::Value) -> Box<dyn Device> {
        let mut ctx = BuildContext::for_test("cell", params);
        // Defaults as the engine fills them.
        for p in cell_params() {
            if let Some(v) = p.default.to_json() {
                ctx.params.entry(p.name).or_insert(v);
            }
        }
        let Constructor::Device(make_cell) = cell_spec().constructor else {
            panic!("sim.cell is a device")
        };
        make_cell(&mut ctx).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn commands_reach_the_world_at_the_next_slice() {
        let mut cell =
            build_cell(serde_json::json!({"scene": "single", "duration_s": 0.1, "binning": 4}));
        let mut out = SourceOutput::new(0);
        assert_eq!(
            cell.poll(Some(1), &mut out).expect("poll"),
            SourceStatus::WaitForInputs
        );
        let first = out.take();
        assert!(
            first
                .iter()
                .any(|(port, _, p)| *port == CAMERA && matches!(p, Payload::Camera(_)))
        );
        assert_eq!(out.frontier(), 10_000);
        let z0 = first
            .iter()
            .find_map(|(port, _, p)| match (port, p) {
                (&ROBOT_STATE, Payload::RobotState(s)) => Some(s[0].tcp_pose.translation.z),
                _ => None,
            })
            .expect("robot state");
        // Too fast a twist is refused and reported; a slow one moves the arm up.
        let commands = vec![
            Command::Arm {
                t: 5000,
                command: ArmCommand::TcpVelocity {
                    twist: [0.0, 0.0, 5.0, 0.0, 0.0, 0.0],
                    acceleration: 1.0,
                    duration_s: 1.0,
                },
            },
            Command::Arm {
                t: 6000,
                command: ArmCommand::TcpVelocity {
                    twist: [0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
                    acceleration: 5.0,
                    duration_s: 1.0,
                },
            },
        ];
        cell.on_data(COMMANDS, 5001, Payload::Commands(commands))
            .expect("commands");
        let mut z_last = z0;
        let mut refused = 0;
        let mut status = SourceStatus::WaitForInputs;
        while status == SourceStatus::WaitForInputs {
            status = cell.poll(None, &mut out).expect("poll");
            for (port, time, payload) in out.take() {
                assert!(time < 100_001);
                match (port, payload) {
                    (METRICS, Payload::Records(r)) => {
                        refused += r.iter().filter(|r| r.0["type"] == "refused").count()
                    }
                    (ROBOT_STATE, Payload::RobotState(s)) => {
                        z_last = s.last().map_or(z_last, |s| s.tcp_pose.translation.z)
                    }
                    _ => {}
                }
            }
        }
        assert_eq!(status, SourceStatus::Done);
        assert_eq!(refused, 1);
        assert!(z_last > z0 + 0.003, "arm did not rise: {z0} -> {z_last}");
    }

    #[test]
    fn bad_params_are_clear_errors() {
        let mut ctx = BuildContext::for_test("cell", serde_json::json!({}));
        for p in cell_params() {
            if let Some(v) = p.default.to_json() {
                ctx.params.entry(p.name).or_insert(v);
            }
        }
        ctx.params.insert("scene".into(), "three_box".into());
        let Constructor::Device(make_cell) = cell_spec().constructor else {
            panic!("device")
        };
        let err = make_cell(&mut ctx)
            .err()
            .expect("unknown scene")
            .to_string();
        // The engine names the node (once); the constructor names the parameter.
        assert_eq!(
            err,
            "parameter 'scene' unknown scene 'three_box' (presets: three_boxes, sizes, shapes, single, cluttered, fixture); did you mean 'three_boxes'?"
        );
        ctx.params.insert("scene".into(), "single".into());
        ctx.params.insert("slice_us".into(), 3000.into());
        let err = make_cell(&mut ctx).err().expect("bad slice").to_string();
        assert_eq!(
            err,
            "parameter 'slice_us' = 3000 must be a multiple of 2000 (the 500 Hz state period)"
        );
    }

    /// Same seed and params: the same payloads, byte for byte (as JSON); another seed differs.
    #[test]
    fn outputs_are_deterministic_for_a_seed() {
        let run = |seed: u64| -> Vec<u8> {
            let params = serde_json::json!({"scene": "shapes", "seed": seed, "duration_s": 0.03, "trajectory": "slosh", "lighting": "low", "binning": 2});
            let mut cell = build_cell(params);
            let mut out = SourceOutput::new(0);
            let mut bytes = Vec::new();
            while cell.poll(None, &mut out).expect("poll") != SourceStatus::Done {
                for (port, time, payload) in out.take() {
                    bytes.extend(format!("{port} {time} ").bytes());
                    bytes.extend(serde_json::to_vec(&payload.to_json()).expect("json"));
                }
            }
            bytes
        };
        let a = run(5);
        assert!(a.len() > 10_000, "{} bytes", a.len());
        assert_eq!(a, run(5));
        assert_ne!(a, run(6));
    }
}
