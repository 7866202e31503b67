//! The simulated Barrett hand behind the BH8 supervisory protocol (docs/robots.md, "The
//! hand"): each command line becomes gripper commands for the world's hand, run one after
//! the other; the reply (and the prompt) goes back once the hand is at rest, as the real
//! hand prints its prompt only when a command is complete. A finger that meets an object
//! during a move stops there and the reply says so (`ERR 64`).
//!
//! The simulated hand moves fingers 1-3 together: they are addressed as `G` (or all
//! motors); one finger alone is not served.

use crate::world::World;
use flowgrasp_bh8_protocol::units::{FINGER_CLOSED, FINGERS, SPREAD, SPREAD_MAX};
use flowgrasp_bh8_protocol::{Command, HandError, Motors, Verb, codes, format_reply};
use flowgrasp_engine::payload::{Command as WorldCommand, GripperCommand};
use std::collections::VecDeque;
use std::sync::mpsc::Sender;

/// Motor properties served besides the position `P`: default position and step.
const PROPERTIES: &str = "P DP DS";
/// `DS` at power-up, counts (the served hand's choice).
const DEFAULT_STEP: i32 = 1000;

/// A command line whose gripper commands are running.
struct Job {
    line: String,
    steps: VecDeque<GripperCommand>,
    /// The reply once the steps are done (a stall found when the move was planned).
    outcome: Result<(), HandError>,
    reply: Sender<Vec<u8>>,
}

/// What the hand did over the session, for the report.
#[derive(Debug, Default)]
pub struct HandStats {
    pub commands: u64,
    pub errors: u64,
    pub stalls: u64,
}

pub struct ServedHand {
    /// `DP` and `DS` of motors 1-4, counts.
    default_position: [i32; 4],
    default_step: [i32; 4],
    job: Option<Job>,
    pub stats: HandStats,
}

impl Default for ServedHand {
    fn default() -> Self {
        ServedHand {
            default_position: [0; 4],
            default_step: [DEFAULT_STEP; 4],
            job: None,
            stats: HandStats::default(),
        }
    }
}

fn error(code: u32, text: impl Into<String>) -> HandError {
    HandError {
        code,
        text: text.into(),
    }
}

/// What a command line asks for.
enum Plan {
    /// Answered at once (reads, settings).
    Answer(String),
    /// Gripper commands to run in order, then the outcome.
    Motion {
        steps: Vec<GripperCommand>,
        outcome: Result<(), HandError>,
    },
}

impl ServedHand {
    /// A command line from a client; the reply goes to `reply` now or once the hand rests.
    pub fn request(&mut self, world: &mut World, line: &str, reply: Sender<Vec<u8>>) {
        let line = line.trim();
        if line.is_empty() {
            // A bare CR: just the prompt (clients send one to find it).
            let _ = reply.send(format_reply(line, Ok("")));
            return;
        }
        self.stats.commands += 1;
        let plan = if self.job.is_some() {
            Err(error(codes::REFUSED, "busy: another command is running"))
        } else {
            Command::parse(line)
                .map_err(|e| error(codes::SYNTAX, e))
                .and_then(|c| self.plan(world, &c))
        };
        match plan {
            Ok(Plan::Answer(output)) => {
                let _ = reply.send(format_reply(line, Ok(&output)));
            }
            Ok(Plan::Motion { steps, outcome }) => {
                self.job = Some(Job {
                    line: line.to_owned(),
                    steps: steps.into(),
                    outcome,
                    reply,
                });
                self.advance(world);
            }
            Err(e) => self.answer(line, Err(e), &reply),
        }
    }

    /// After each world tick: the next step of a running command, or its reply.
    pub fn tick(&mut self, world: &mut World) {
        if self.job.is_some() && world.hand.is_idle() {
            self.advance(world);
        }
    }

    fn answer(&mut self, line: &str, result: Result<(), HandError>, reply: &Sender<Vec<u8>>) {
        if let Err(e) = &result {
            self.stats.errors += 1;
            if e.code == codes::STALLED {
                self.stats.stalls += 1;
            }
            eprintln!("serve: hand: {line}: {e}");
        }
        let _ = reply.send(format_reply(line, result.as_ref().map(|_| "")));
    }

    /// Starts the job's next step, or replies when none is left.
    fn advance(&mut self, world: &mut World) {
        let Some(job) = self.job.as_mut() else {
            return;
        };
        if let Some(step) = job.steps.pop_front() {
            let command = WorldCommand::Gripper {
                t: world.now_us(),
                command: step,
            };
            let Some(refusal) = world.apply(&command) else {
                return;
            };
            let reason = refusal.0["reason"].as_str().unwrap_or("refused").to_owned();
            job.outcome = Err(error(codes::REFUSED, reason));
        }
        if let Some(job) = self.job.take() {
            self.answer(&job.line, job.outcome, &job.reply);
        }
    }

    fn plan(&mut self, world: &World, c: &Command) -> Result<Plan, HandError> {
        let hand = &world.hand;
        let fingers = c.motors.fingers();
        let moves_fingers = fingers == Motors::FINGERS;
        let spread = c.motors.has_spread();
        let all_fingers_or_none = |what: &str| {
            if fingers == Motors::FINGERS || fingers.count() == 0 {
                Ok(())
            } else {
                Err(error(
                    codes::NOT_SERVED,
                    format!(
                        "{what} of finger(s) {fingers} alone: the simulated fingers move together (use G)"
                    ),
                ))
            }
        };
        let finger_counts = FINGERS.to_counts(hand.closure);
        let spread_counts = SPREAD.to_counts(hand.spread);
        let motion = |steps: Vec<GripperCommand>| Plan::Motion {
            steps,
            outcome: Ok(()),
        };
        Ok(match &c.verb {
            Verb::Hi | Verb::Open => {
                all_fingers_or_none("opening")?;
                // The spread turns only with open fingers: fingers first.
                let mut steps = Vec::new();
                if moves_fingers {
                    steps.push(GripperCommand::Open);
                }
                if spread {
                    steps.push(GripperCommand::Spread(0.0));
                }
                motion(steps)
            }
            Verb::Close => {
                all_fingers_or_none("closing")?;
                let mut steps = Vec::new();
                if spread {
                    steps.push(GripperCommand::Spread(SPREAD.full));
                }
                if moves_fingers {
                    steps.push(GripperCommand::Close);
                }
                motion(steps)
            }
            Verb::Move(target) => {
                all_fingers_or_none("a move")?;
                let finger_target = target.unwrap_or(self.default_position[0]);
                let spread_target = target.unwrap_or(self.default_position[3]);
                self.moves(world, c.motors, finger_target, spread_target)?
            }
            Verb::StepClose(step) | Verb::StepOpen(step) => {
                all_fingers_or_none("a step")?;
                let sign = if matches!(c.verb, Verb::StepClose(_)) {
                    1
                } else {
                    -1
                };
                // A step stops at the end of the range, as the motors do.
                let finger = finger_counts + sign * step.unwrap_or(self.default_step[0]);
                let spread = spread_counts + sign * step.unwrap_or(self.default_step[3]);
                self.moves(
                    world,
                    c.motors,
                    finger.clamp(0, FINGER_CLOSED),
                    spread.clamp(0, SPREAD_MAX),
                )?
            }
            // Every command runs to completion before its prompt: the motors are at rest.
            Verb::Terminate => Plan::Answer(String::new()),
            Verb::Get(props) => {
                let mut values = Vec::new();
                for prop in props {
                    for m in c.motors.iter() {
                        let i = usize::from(m - 1);
                        values.push(match prop.as_str() {
                            "P" if m == 4 => spread_counts,
                            "P" => finger_counts,
                            "DP" => self.default_position[i],
                            "DS" => self.default_step[i],
                            other => return Err(unknown_property(other)),
                        });
                    }
                }
                let text: Vec<String> = values.iter().map(|v| v.to_string()).collect();
                Plan::Answer(text.join(" "))
            }
            Verb::Set(pairs) => {
                all_fingers_or_none("a setting")?;
                for (prop, value) in pairs {
                    for m in c.motors.iter() {
                        let i = usize::from(m - 1);
                        let limit = if m == 4 { SPREAD_MAX } else { FINGER_CLOSED };
                        let slot = match prop.as_str() {
                            "DP" => &mut self.default_position[i],
                            "DS" => &mut self.default_step[i],
                            "P" => {
                                return Err(error(
                                    codes::NOT_SERVED,
                                    "P is read-only here: move with M",
                                ));
                            }
                            other => return Err(unknown_property(other)),
                        };
                        if !(0..=limit).contains(value) {
                            return Err(out_of_range(prop, m, *value, limit));
                        }
                        *slot = *value;
                    }
                }
                Plan::Answer(String::new())
            }
            Verb::Reset => {
                *self = ServedHand {
                    stats: std::mem::take(&mut self.stats),
                    ..ServedHand::default()
                };
                Plan::Answer("flowgrasp simulated BarrettHand BH8-262 (supervisory subset)".into())
            }
        })
    }

    /// Moves of the fingers and the spread to positions in counts; a finger that meets an
    /// object on the way stops there.
    fn moves(
        &self,
        world: &World,
        motors: Motors,
        finger: i32,
        spread: i32,
    ) -> Result<Plan, HandError> {
        let mut steps = Vec::new();
        let mut outcome = Ok(());
        if motors.has_spread() {
            if !(0..=SPREAD_MAX).contains(&spread) {
                return Err(out_of_range("M", 4, spread, SPREAD_MAX));
            }
            steps.push(GripperCommand::Spread(SPREAD.from_counts(spread)));
        }
        if motors.fingers() == Motors::FINGERS {
            if !(0..=FINGER_CLOSED).contains(&finger) {
                return Err(out_of_range("M", 1, finger, FINGER_CLOSED));
            }
            let mut closure = FINGERS.from_counts(finger);
            if let Some(contact) = world.finger_contact()
                && closure > contact.closure
            {
                closure = contact.closure;
                outcome = Err(error(
                    codes::STALLED,
                    format!(
                        "finger {} stalled on object {} at {} counts (commanded {finger})",
                        contact.finger,
                        contact.object,
                        FINGERS.to_counts(closure)
                    ),
                ));
            }
            let max = world.hand.max_aperture;
            steps.push(GripperCommand::Preshape(max * (1.0 - closure)));
        }
        Ok(Plan::Motion { steps, outcome })
    }
}

fn unknown_property(name: &str) -> HandError {
    error(
        codes::SYNTAX,
        format!("unknown property '{name}' (served: {PROPERTIES})"),
    )
}

fn out_of_range(what: &str, motor: u8, value: i32, limit: i32) -> HandError {
    error(
        codes::OUT_OF_RANGE,
        format!("{what} {value} for motor {motor} outside 0..{limit}"),
    )
}
