//! `ur.rtde`: a Universal Robots arm as a device node. Its state comes over RTDE and goes
//! out as `robot_state` (the payload `sim.cell` emits); the controller's commands come back
//! over a feedback edge, are checked against the node's limits and go to the arm as
//! URScript lines.
//!
//! Time: the node's time is the controller's clock (RTDE `timestamp`) less that of the
//! first sample, in µs, so a run starts at 0 as one on `sim.cell` does and a state's time
//! is when the controller measured it, not when it crossed the network. The wall clock
//! only watches the stream: no sample for `stall_ms` is a fault.
//!
//! Lock-step: each poll sends the newest command that came back for the states already
//! out (one line per batch of states, so at most the robot's rate), then emits every
//! sample that has arrived and waits for the commands they cause. With nothing arrived it
//! looks again 0.5 ms later.
//!
//! Faults (a protective or other safety stop, a robot mode other than running, a command
//! refused by the limits or by the controller, a stalled stream, a lost connection) stop
//! the arm, emit a `fault` record, and fail the run with a one-line reason (exit 1).

use crate::limits::Limits;
use crate::params::RtdeParams;
use crate::rtde_link::RtdeLink;
use crate::sample::Sample;
use crate::script;
use crate::script_link::ScriptLink;
use flowgrasp_engine::payload::{ArmCommand, ArmStatus, Command, Record, RobotState};
use flowgrasp_engine::{Device, OpError, Payload, SourceOutput, SourceStatus};
use flowgrasp_ur_protocol::modes::{robot_mode_name, safety_mode_name};
use nalgebra::Vector3;
use std::time::{Duration, Instant};

pub const ROBOT_STATE: usize = 0;
pub const METRICS: usize = 1;
pub const COMMANDS: usize = 0;

/// How soon to look again when no sample has arrived (a quarter of the 500 Hz period).
const LOOK_AGAIN: Duration = Duration::from_micros(500);

#[derive(Debug, Default)]
struct Counts {
    samples: u64,
    /// Samples whose controller time did not advance (dropped).
    repeated: u64,
    commands_sent: u64,
    /// Commands checked and superseded by a newer one before they were sent.
    superseded: u64,
    gripper_ignored: u64,
}

pub struct RtdeDevice {
    rtde: RtdeLink,
    script: ScriptLink,
    limits: Limits,
    stall: Duration,
    end_us: u64,
    stop_deceleration: f64,
    frequency: f64,
    /// Controller time of the first sample, µs: the node's time 0.
    origin: Option<u64>,
    last_controller_us: Option<u64>,
    last_sample_at: Instant,
    /// The newest TCP position, for the workspace check of a speedl's hold.
    tcp: Vector3<f64>,
    queued: Vec<Command>,
    counts: Counts,
    /// A motion was sent and no stop since: the arm must be stopped when the node ends.
    moving: bool,
    finished: bool,
    announced: bool,
}

fn name(c: &ArmCommand) -> &'static str {
    match c {
        ArmCommand::TcpVelocity { .. } => "speedl",
        ArmCommand::MoveL { .. } => "movel",
        ArmCommand::MoveJ { .. } => "movej",
        ArmCommand::JointVelocity { .. } => "speedj",
        ArmCommand::Stop { .. } => "stopl",
    }
}

impl RtdeDevice {
    pub fn connect(p: &RtdeParams) -> Result<RtdeDevice, String> {
        let rtde = RtdeLink::connect(&p.host, p.rtde_port, p.frequency, p.connect_timeout())?;
        let script = ScriptLink::connect(&p.host, p.script_port, p.connect_timeout())?;
        let limits = p.limits();
        Ok(RtdeDevice {
            rtde,
            script,
            stop_deceleration: limits.stop_deceleration(p.stop_deceleration),
            limits,
            stall: p.stall(),
            end_us: (p.duration_s * 1e6) as u64,
            frequency: p.frequency,
            origin: None,
            last_controller_us: None,
            last_sample_at: Instant::now(),
            tcp: Vector3::zeros(),
            queued: Vec::new(),
            counts: Counts::default(),
            moving: false,
            finished: false,
            announced: false,
        })
    }

    fn summary(&self, t: u64) -> Record {
        let c = &self.counts;
        Record(serde_json::json!({
            "type": "ur.summary", "t": t, "samples": c.samples,
            "repeated_samples": c.repeated, "commands_sent": c.commands_sent,
            "commands_superseded": c.superseded, "gripper_commands_ignored": c.gripper_ignored,
        }))
    }

    /// Best effort: the connection may be what failed.
    fn stop_arm(&mut self) -> Result<(), String> {
        self.moving = false;
        self.script.send(&script::stop(self.stop_deceleration))?;
        self.counts.commands_sent += 1;
        Ok(())
    }

    fn fault(&mut self, reason: String, out: &mut SourceOutput) -> OpError {
        let stopped = match self.stop_arm() {
            Ok(()) => "arm stopped".to_owned(),
            Err(e) => format!("the stop could not be sent ({e})"),
        };
        self.finished = true;
        let t = out.frontier();
        out.emit(
            METRICS,
            t,
            Payload::Records(vec![
                Record(serde_json::json!({"type": "fault", "t": t, "reason": reason})),
                self.summary(t),
            ]),
        );
        OpError::new(format!("{reason}; {stopped}"))
    }

    /// Checks every queued command and sends the newest arm command (a URScript line at
    /// top level replaces the running one, so older ones would be cut off at once).
    fn send_commands(&mut self) -> Result<(), String> {
        let mut queued = std::mem::take(&mut self.queued);
        queued.sort_by_key(Command::t);
        let mut newest: Option<ArmCommand> = None;
        for command in queued {
            match command {
                Command::Gripper { .. } => self.counts.gripper_ignored += 1,
                Command::Arm { t, command } => {
                    self.limits.check(&command, &self.tcp).map_err(|why| {
                        format!("refused {} stamped {t} µs: {why}", name(&command))
                    })?;
                    if newest.replace(command).is_some() {
                        self.counts.superseded += 1;
                    }
                }
            }
        }
        if let Some(command) = newest {
            self.script
                .send(&script::line(&command, self.stop_deceleration))?;
            self.counts.commands_sent += 1;
            self.moving = !matches!(command, ArmCommand::Stop { .. });
        }
        Ok(())
    }

    /// The fault a sample shows, if any.
    fn check(&self, s: &Sample) -> Result<(), String> {
        let at = format!("at controller time {:.3} s", s.timestamp);
        if !matches!(s.safety_mode, ArmStatus::NORMAL | ArmStatus::REDUCED) {
            return Err(format!(
                "safety stop {at}: safety_mode {} {}",
                s.safety_mode,
                safety_mode_name(s.safety_mode)
            ));
        }
        if s.robot_mode != ArmStatus::RUNNING {
            return Err(format!(
                "the arm is not running {at}: robot_mode {} {} (power it on and release the brakes)",
                s.robot_mode,
                robot_mode_name(s.robot_mode)
            ));
        }
        Ok(())
    }

    /// The samples as states in the node's time, dropping those whose controller time did
    /// not advance; `Err` at the first one that shows a fault (the states before it are kept).
    fn states(&mut self, samples: Vec<Sample>) -> (Vec<RobotState>, Result<(), String>) {
        let mut states = Vec::with_capacity(samples.len());
        for s in samples {
            let c = s.controller_us();
            if self.last_controller_us.is_some_and(|last| c <= last) {
                self.counts.repeated += 1;
                continue;
            }
            self.last_controller_us = Some(c);
            let origin = *self.origin.get_or_insert(c);
            self.counts.samples += 1;
            self.tcp = Vector3::new(s.tcp_pose[0], s.tcp_pose[1], s.tcp_pose[2]);
            if let Err(e) = self.check(&s) {
                return (states, Err(e));
            }
            states.push(s.robot_state(c - origin));
        }
        (states, Ok(()))
    }

    fn connected_record(&self, t: u64) -> Record {
        Record(serde_json::json!({
            "type": "ur.connected", "t": t, "rtde": self.rtde.address,
            "script": self.script.address, "controller": self.rtde.version.to_string(),
            "frequency": self.frequency,
        }))
    }
}

impl Device for RtdeDevice {
    fn on_data(&mut self, input: usize, _time: u64, data: Payload) -> Result<(), OpError> {
        match (input, data) {
            (COMMANDS, Payload::Commands(commands)) => {
                self.queued.extend(commands);
                Ok(())
            }
            (_, other) => Err(OpError::new(format!(
                "ur.rtde: input 'commands' got a '{}' payload",
                other.kind()
            ))),
        }
    }

    fn poll(
        &mut self,
        _inputs: Option<u64>,
        out: &mut SourceOutput,
    ) -> Result<SourceStatus, OpError> {
        if !self.announced {
            self.announced = true;
            let t = out.frontier();
            out.emit(METRICS, t, Payload::Records(vec![self.connected_record(t)]));
        }
        let refusals = self.script.refusals().map_err(|e| self.fault(e, out))?;
        if let Some(first) = refusals.first() {
            let reason = format!("command refused by the controller: {first}");
            return Err(self.fault(reason, out));
        }
        self.send_commands().map_err(|e| self.fault(e, out))?;
        let received = self.rtde.receive().map_err(|e| self.fault(e, out))?;
        if let Some(text) = received.errors.first() {
            let reason = format!("the controller says: {text}");
            return Err(self.fault(reason, out));
        }
        if received.samples.is_empty() {
            if self.last_sample_at.elapsed() >= self.stall {
                let reason = format!(
                    "RTDE stream from {} stalled: no data package for {} ms",
                    self.rtde.address,
                    self.stall.as_millis()
                );
                return Err(self.fault(reason, out));
            }
            return Ok(SourceStatus::WaitUntil(Instant::now() + LOOK_AGAIN));
        }
        self.last_sample_at = Instant::now();
        let (states, checked) = self.states(received.samples);
        let last = states.last().map(|s| s.t);
        if let Some(first) = states.first().map(|s| s.t) {
            out.emit(ROBOT_STATE, first, Payload::RobotState(states));
        }
        if let Err(reason) = checked {
            return Err(self.fault(reason, out));
        }
        let Some(last) = last else {
            return Ok(SourceStatus::WaitUntil(Instant::now() + LOOK_AGAIN));
        };
        if last >= self.end_us {
            self.stop_arm().map_err(|e| self.fault(e, out))?;
            self.finished = true;
            out.emit(METRICS, last, Payload::Records(vec![self.summary(last)]));
            return Ok(SourceStatus::Done);
        }
        out.advance_to(last + 1);
        Ok(SourceStatus::WaitForInputs)
    }
}

impl Drop for RtdeDevice {
    /// A run that fails elsewhere drops the node: the arm must not go on with the last
    /// command (a movel would run to its end).
    fn drop(&mut self) {
        if !self.finished && self.moving {
            let _ = self.stop_arm();
        }
    }
}
