//! The simulated UR controller: the world on one thread, advanced one 500 Hz tick at a
//! time, with the controller's modes, the safety latch, the running program and the
//! registers. Connections talk to it only through `ToWorld` messages.

use super::hand::ServedHand;
use super::motion::{Plan, plan};
use super::program::{ScriptRun, Step, Wait};
use super::registers::Registers;
use super::rtde_control::{Action, RtdeControl};
use super::snapshot::Snapshot;
use super::version::ControllerVersion;
use crate::arm::TICK_US;
use crate::plugin::results::RunLog;
use crate::world::World;
use flowgrasp_engine::payload::{ArmCommand, Command as WorldCommand, Record};
use flowgrasp_ur_protocol::dashboard::{Command, not_understood};
use flowgrasp_ur_protocol::modes::{RobotMode, RuntimeState, SafetyMode, robot_status_bits};
use flowgrasp_ur_protocol::pose;
use flowgrasp_ur_protocol::rtde::Value;
use flowgrasp_ur_protocol::urscript::{self, Motion};
use std::sync::Arc;
use std::sync::mpsc::{Sender, SyncSender, TrySendError};

/// Deceleration of the stops the controller makes itself (dashboard `stop`, a dropped
/// client, a protective stop), m/s^2: from 0.25 m/s to rest in about 0.1 s.
pub const STOP_DECELERATION: f64 = 3.0;

/// Protocol errors kept for the report (the count goes on past it).
const ERRORS_KEPT: usize = 100;

/// What the connection threads ask of the controller.
pub enum ToWorld {
    /// An RTDE client wrote input variables (one data package).
    Inputs {
        conn: u64,
        values: Vec<(String, Value)>,
    },
    /// URScript arrived on a script port; an error text goes back on `reply`.
    Script {
        source: String,
        service: String,
        reply: Sender<Option<String>>,
    },
    Dashboard {
        command: Command,
        reply: Sender<String>,
    },
    /// An RTDE client started its output stream.
    Subscribe(SyncSender<Arc<Snapshot>>),
    /// A connection closed; `held_inputs` if it had set up input recipes.
    Disconnected {
        conn: u64,
        held_inputs: bool,
        service: String,
    },
    /// A malformed request was answered with an error (for the report).
    ProtocolError(String),
    /// A BH8 command line for the hand; the whole reply (echo to prompt) goes back on
    /// `reply` once the hand has done it.
    Hand {
        line: String,
        reply: Sender<Vec<u8>>,
    },
}

enum Program {
    None,
    Script(ScriptRun),
    RtdeControl(RtdeControl),
}

impl Program {
    fn name(&self) -> Option<&str> {
        match self {
            Program::None => None,
            Program::Script(run) => Some(&run.name),
            Program::RtdeControl(_) => Some("rtde_control"),
        }
    }
}

/// What the served session did, for the report.
#[derive(Debug, Default)]
pub struct ServeStats {
    pub commands: u64,
    pub refused: u64,
    pub programs: u64,
    pub protocol_errors: u64,
    pub errors: Vec<String>,
    pub dropped_samples: u64,
    pub late_ticks: u64,
}

pub struct Controller {
    pub world: World,
    pub log: RunLog,
    robot_mode: RobotMode,
    safety: SafetyMode,
    stop_reason: Option<String>,
    program: Program,
    paused: bool,
    /// The last script program, for `play` after it ended or was stopped.
    last_script: Option<ScriptRun>,
    registers: Registers,
    tick: u64,
    subscribers: Vec<SyncSender<Arc<Snapshot>>>,
    pub stats: ServeStats,
    pub shutdown: bool,
    version: ControllerVersion,
    /// The camera's events of the last tick (none unless the world renders).
    pub camera_events: Vec<flowgrasp_engine::Event>,
    /// The Barrett hand's supervisory interface.
    pub hand: ServedHand,
}

fn log(message: &str) {
    eprintln!("serve: {message}");
}

impl Controller {
    pub fn new(world: World, version: ControllerVersion) -> Controller {
        let mut log = RunLog::default();
        log.start();
        Controller {
            world,
            log,
            robot_mode: RobotMode::Running,
            safety: SafetyMode::Normal,
            stop_reason: None,
            program: Program::None,
            paused: false,
            last_script: None,
            registers: Registers::default(),
            tick: 0,
            subscribers: Vec::new(),
            stats: ServeStats::default(),
            shutdown: false,
            version,
            camera_events: Vec::new(),
            hand: ServedHand::default(),
        }
    }

    pub fn handle(&mut self, message: ToWorld) {
        match message {
            ToWorld::Inputs { conn, values } => self.inputs(conn, &values),
            ToWorld::Script {
                source,
                service,
                reply,
            } => {
                let _ = reply.send(self.script(&source, &service).err());
            }
            ToWorld::Dashboard { command, reply } => {
                let _ = reply.send(self.dashboard(&command));
            }
            ToWorld::Subscribe(sender) => self.subscribers.push(sender),
            ToWorld::Disconnected {
                conn,
                held_inputs,
                service,
            } => {
                if held_inputs && (self.world.arm.is_moving() || self.program.name().is_some()) {
                    log(&format!(
                        "{service} client {conn} with inputs disconnected: program stopped, arm stopped"
                    ));
                    self.end_program();
                    self.stop_arm();
                }
            }
            ToWorld::ProtocolError(e) => self.protocol_error(e),
            ToWorld::Hand { line, reply } => self.hand.request(&mut self.world, &line, reply),
        }
    }

    fn protocol_error(&mut self, e: String) {
        log(&e);
        self.stats.protocol_errors += 1;
        if self.stats.errors.len() < ERRORS_KEPT {
            self.stats.errors.push(e);
        }
    }

    fn runtime_state(&self) -> RuntimeState {
        match (&self.program, self.paused) {
            (Program::None, _) => RuntimeState::Stopped,
            (_, true) => RuntimeState::Paused,
            _ => RuntimeState::Playing,
        }
    }

    pub fn snapshot(&self) -> Snapshot {
        let arm = &self.world.arm;
        Snapshot {
            tick: self.tick,
            timestamp: self.world.now_us() as f64 * 1e-6,
            q: arm.q,
            qd: arm.qd,
            tcp_pose: pose::from_isometry(&arm.tcp()),
            tcp_speed: arm.tcp_speed(),
            robot_mode: self.robot_mode as i32,
            safety_mode: self.safety as i32,
            safety_status_bits: self.safety.status_bits(),
            robot_status_bits: robot_status_bits(self.robot_mode, self.program.name().is_some()),
            runtime_state: self.runtime_state() as u32,
            registers: self.registers.clone(),
        }
    }

    /// One controller tick: the program's next step, the world, the stream.
    pub fn tick(&mut self) -> Arc<Snapshot> {
        self.step_program();
        let mut out = self.world.step(TICK_US);
        self.camera_events = std::mem::take(&mut out.events);
        self.hand.tick(&mut self.world);
        self.log.observe(&mut out.records);
        for r in &out.records {
            if let Some(m) = r.0["message"]
                .as_str()
                .and_then(|m| m.strip_prefix("protective stop: "))
            {
                self.latch(m.to_owned());
            }
        }
        if let Program::RtdeControl(control) = &mut self.program {
            control.tick(&mut self.registers, self.world.arm.is_moving());
        }
        self.tick += 1;
        let snapshot = Arc::new(self.snapshot());
        self.subscribers
            .retain(|s| match s.try_send(snapshot.clone()) {
                Ok(()) => true,
                // A slow client loses samples; the controller never waits for it.
                Err(TrySendError::Full(_)) => {
                    self.stats.dropped_samples += 1;
                    true
                }
                Err(TrySendError::Disconnected(_)) => false,
            });
        snapshot
    }

    fn step_program(&mut self) {
        if self.paused {
            return;
        }
        let now = self.world.now_us();
        let moving = self.world.arm.is_moving();
        let Program::Script(run) = &mut self.program else {
            return;
        };
        match run.step(now, moving) {
            Step::Wait => {}
            Step::Finished => {
                log(&format!("program {} finished", run.name));
                self.program = Program::None;
            }
            Step::Start { line, motion } => {
                let name = run.name.clone();
                match self.start_motion(&motion) {
                    Ok(wait) => {
                        if let Program::Script(run) = &mut self.program {
                            run.started(wait);
                        }
                    }
                    Err(e) => log(&format!("program {name} line {line}: {e}")),
                }
            }
        }
    }

    /// Starts a motion or refuses it; a refusal raises a protective stop (or, while one is
    /// latched or the arm is not running, ends the program).
    fn start_motion(&mut self, motion: &Motion) -> Result<Wait, String> {
        let now = self.world.now_us();
        let arm = plan(&self.world.arm, motion, now);
        let Ok(Plan::Idle { wait, message }) = arm else {
            self.stats.commands += 1;
            let blocked = match (&self.stop_reason, self.robot_mode) {
                (Some(reason), _) => Some(format!(
                    "protective stop until 'unlock protective stop' ({reason})"
                )),
                (None, RobotMode::Running) => None,
                (None, mode) => Some(format!(
                    "robot mode {}: power on and release the brakes first",
                    mode.name()
                )),
            };
            if let Some(reason) = blocked {
                self.refused(now, &reason);
                self.end_program();
                return Err(reason);
            }
            let refusal = match arm {
                Err(reason) => Some(reason),
                Ok(Plan::Arm { command, wait }) => {
                    match self.world.apply(&WorldCommand::Arm { t: now, command }) {
                        None => return Ok(wait),
                        Some(record) => {
                            Some(record.0["reason"].as_str().unwrap_or("refused").to_owned())
                        }
                    }
                }
                Ok(Plan::Idle { .. }) => None,
            };
            let reason = refusal.unwrap_or_default();
            self.refused(now, &reason);
            self.raise_protective_stop(format!("command refused: {reason}"));
            return Err(reason);
        };
        if let Some(m) = message {
            log(&format!("textmsg: {m}"));
        }
        Ok(wait)
    }

    fn refused(&mut self, now: u64, reason: &str) {
        self.stats.refused += 1;
        let mut records = vec![Record::new(serde_json::json!({
            "type": "refused", "t": now, "reason": reason,
        }))];
        self.log.observe(&mut records);
    }

    /// A protective stop the controller raises itself (counted like the arm's own).
    fn raise_protective_stop(&mut self, reason: String) {
        let mut records = vec![Record::new(serde_json::json!({
            "type": "notice", "t": self.world.now_us(),
            "message": format!("protective stop: {reason}"),
        }))];
        self.log.observe(&mut records);
        self.latch(reason);
    }

    /// Latches a protective stop: the arm stops, the program ends, motion commands are
    /// refused until `unlock protective stop`.
    fn latch(&mut self, reason: String) {
        log(&format!("protective stop: {reason}"));
        self.safety = SafetyMode::ProtectiveStop;
        self.stop_reason = Some(reason);
        self.stop_arm();
        self.end_program();
    }

    fn stop_arm(&mut self) {
        if self.world.arm.is_moving() {
            let stop = WorldCommand::Arm {
                t: self.world.now_us(),
                command: ArmCommand::Stop {
                    deceleration: STOP_DECELERATION,
                },
            };
            let _ = self.world.apply(&stop);
        }
    }

    fn end_program(&mut self) {
        if let Program::Script(run) = &self.program {
            self.last_script = Some(run.restarted());
        }
        self.program = Program::None;
        self.paused = false;
        self.registers.output_int[0] = 0;
    }

    fn inputs(&mut self, conn: u64, values: &[(String, Value)]) {
        let mut command_written = false;
        for (name, value) in values {
            if !self.registers.write(name, value) {
                continue;
            }
            command_written |= name == "input_int_register_0";
        }
        if !command_written {
            return;
        }
        let Program::RtdeControl(control) = &mut self.program else {
            return;
        };
        match control.command(&mut self.registers) {
            Action::None => {}
            Action::Motion { motion, .. } => {
                if let Err(e) = self.start_motion(&motion) {
                    log(&format!("rtde_control (client {conn}): {e}"));
                }
            }
            Action::EndProgram => {
                log("rtde_control: stop script");
                self.end_program();
                self.stop_arm();
            }
            Action::Unsupported(code) => {
                log(&format!(
                    "rtde_control: command {code} is not served; acknowledged without effect"
                ));
            }
        }
    }

    /// A script snippet: ur_rtde's control script starts the register protocol; anything
    /// else must parse as the served subset, or it is refused and nothing changes.
    fn script(&mut self, source: &str, service: &str) -> Result<(), String> {
        if urscript::is_rtde_control_script(source) {
            log(&format!(
                "{service}: ur_rtde control script ({} bytes): register protocol running",
                source.len()
            ));
            let control = RtdeControl::start(&mut self.registers);
            self.replace_program(Program::RtdeControl(control));
            return Ok(());
        }
        match ScriptRun::compile(source) {
            Ok(run) => {
                log(&format!(
                    "{service}: program {} ({} bytes) running",
                    run.name,
                    source.len()
                ));
                self.replace_program(Program::Script(run));
                Ok(())
            }
            Err(e) => {
                let e = format!("{service}: script refused: {e}");
                self.protocol_error(e.clone());
                Err(e)
            }
        }
    }

    /// A new program replaces the running one (as a program sent to a script port does).
    fn replace_program(&mut self, program: Program) {
        self.end_program();
        self.stats.programs += 1;
        if let Program::RtdeControl(_) = program {
            // Ending the previous program cleared it: the new script is ready.
            self.registers.output_int[0] = super::rtde_control::READY;
        }
        self.program = program;
    }

    fn dashboard(&mut self, command: &Command) -> String {
        let program_name = self.program.name().unwrap_or("<unnamed>").to_owned();
        match command {
            Command::PolyscopeVersion => format!("URSoftware {}", self.version.polyscope()),
            Command::RobotMode => format!("Robotmode: {}", self.robot_mode.name()),
            Command::SafetyMode => format!("Safetymode: {}", self.safety.name()),
            Command::SafetyStatus => format!("Safetystatus: {}", self.safety.name()),
            Command::Running => format!("Program running: {}", self.program.name().is_some()),
            Command::ProgramState => format!("{} {program_name}", self.runtime_state().name()),
            Command::PowerOn => {
                if self.robot_mode == RobotMode::PowerOff {
                    self.robot_mode = RobotMode::Idle;
                }
                "Powering on".into()
            }
            Command::PowerOff => {
                self.end_program();
                self.stop_arm();
                self.robot_mode = RobotMode::PowerOff;
                "Powering off".into()
            }
            Command::BrakeRelease => {
                if self.robot_mode == RobotMode::Idle {
                    self.robot_mode = RobotMode::Running;
                }
                "Brake releasing".into()
            }
            Command::Play => {
                if self.paused {
                    self.paused = false;
                    return "Starting program".into();
                }
                match (&self.program, self.last_script.take()) {
                    (Program::None, Some(run)) if self.stop_reason.is_none() => {
                        self.replace_program(Program::Script(run));
                        "Starting program".into()
                    }
                    (_, last) => {
                        self.last_script = last;
                        "Failed to execute: play".into()
                    }
                }
            }
            Command::Pause => {
                if matches!(self.program, Program::None) {
                    return "Failed to execute: pause".into();
                }
                self.paused = true;
                if let Program::Script(run) = &mut self.program {
                    // `play` runs the interrupted statement again.
                    run.interrupt();
                }
                self.stop_arm();
                "Pausing program".into()
            }
            Command::Stop => {
                if matches!(self.program, Program::None) {
                    return "Failed to execute: stop".into();
                }
                self.end_program();
                self.stop_arm();
                "Stopped".into()
            }
            Command::UnlockProtectiveStop => {
                if let Some(reason) = self.stop_reason.take() {
                    log(&format!("protective stop unlocked ({reason})"));
                }
                self.safety = SafetyMode::Normal;
                "Protective stop releasing".into()
            }
            Command::CloseSafetyPopup => "closing safety popup".into(),
            Command::ClosePopup => "closing popup".into(),
            Command::Popup(_) => "showing popup".into(),
            Command::IsInRemoteControl => "true".into(),
            Command::Load(p) => format!("File not found: {p}"),
            Command::GetLoadedProgram => "No program loaded".into(),
            Command::IsProgramSaved => format!("true {program_name}"),
            Command::GetRobotModel => "UR10".into(),
            Command::GetSerialNumber => "20000000000".into(),
            Command::Quit => "Disconnected".into(),
            Command::Shutdown => {
                self.shutdown = true;
                "Shutting down".into()
            }
            Command::Unknown(line) => not_understood(line),
        }
    }
}
