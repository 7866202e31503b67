//! The register protocol of the control script that SDU's ur_rtde uploads (read from
//! ur_rtde 1.6's `rtde_control_interface.cpp` and `rtde.h`): the client writes a command
//! code into `input_int_register_0` and its arguments into the registers; the script
//! reports in `output_int_register_0`: 1 ready, 0 executing, 2 done with a blocking
//! command (the client then writes 0, and the script is ready again). Continuous commands
//! (speedl, speedj, servoj, watchdog kicks) leave it ready.

use super::registers::Registers;
use flowgrasp_ur_protocol::urscript::{Motion, Target};

pub const READY: i32 = 1;
pub const EXECUTING: i32 = 0;
pub const DONE: i32 = 2;

/// Command codes (ur_rtde `RTDE::RobotCommand::Type`).
mod code {
    pub const NO_CMD: i32 = 0;
    pub const MOVEJ: i32 = 1;
    pub const MOVEJ_IK: i32 = 2;
    pub const MOVEL: i32 = 3;
    pub const MOVEL_FK: i32 = 4;
    pub const SPEEDJ: i32 = 9;
    pub const SPEEDL: i32 = 10;
    pub const SERVOJ: i32 = 11;
    pub const SPEED_STOP: i32 = 15;
    pub const SERVO_STOP: i32 = 16;
    pub const STOPL: i32 = 33;
    pub const STOPJ: i32 = 34;
    pub const WATCHDOG: i32 = 99;
    pub const STOP_SCRIPT: i32 = 255;
}

/// What a command written by the client asks of the controller.
#[derive(Debug, PartialEq)]
pub enum Action {
    None,
    /// A motion; the client waits for DONE after a `blocking` one (at rest, or at once
    /// when it asked for an asynchronous move).
    Motion {
        motion: Motion,
        blocking: bool,
    },
    EndProgram,
    /// A code this controller does not serve (acknowledged as done without effect).
    Unsupported(i32),
}

#[derive(Clone, Debug, Default)]
pub struct RtdeControl {
    /// A blocking motion under way: DONE is reported when the arm stops.
    awaiting_rest: bool,
}

fn six(d: &[f64; 48], from: usize) -> [f64; 6] {
    std::array::from_fn(|i| d[from + i])
}

impl RtdeControl {
    /// The program starts: ready for commands.
    pub fn start(registers: &mut Registers) -> RtdeControl {
        registers.output_int[0] = READY;
        RtdeControl::default()
    }

    /// The client wrote `input_int_register_0` (and the registers of its recipe).
    pub fn command(&mut self, registers: &mut Registers) -> Action {
        let cmd = registers.input_int[0];
        let state = registers.output_int[0];
        if cmd == code::NO_CMD {
            if state == DONE {
                registers.output_int[0] = READY;
            }
            return Action::None;
        }
        if state != READY {
            // The client sends a command only when ready; a repeat of the last package
            // while it executes is the same command.
            return Action::None;
        }
        let d = &registers.input_double;
        // An asynchronous move is done for the client at once; the arm goes on.
        let asynchronous = registers.input_int[1] == 1;
        let blocking = |motion: Motion| Action::Motion {
            motion,
            blocking: true,
        };
        let continuous = |motion: Motion| Action::Motion {
            motion,
            blocking: false,
        };
        let action = match cmd {
            code::MOVEJ | code::MOVEJ_IK | code::MOVEL | code::MOVEL_FK => {
                let (v, a) = (d[6], d[7]);
                let target = match cmd {
                    code::MOVEJ | code::MOVEL_FK => Target::Joints(six(d, 0)),
                    _ => Target::Pose(six(d, 0)),
                };
                blocking(if matches!(cmd, code::MOVEJ | code::MOVEJ_IK) {
                    Motion::MoveJ {
                        target,
                        a,
                        v,
                        t: 0.0,
                        r: 0.0,
                    }
                } else {
                    Motion::MoveL {
                        target,
                        a,
                        v,
                        t: 0.0,
                        r: 0.0,
                    }
                })
            }
            code::SPEEDL => continuous(Motion::SpeedL {
                xd: six(d, 0),
                a: d[6],
                t: d[7],
            }),
            code::SPEEDJ => continuous(Motion::SpeedJ {
                qd: six(d, 0),
                a: d[6],
                t: d[7],
            }),
            code::SERVOJ => continuous(Motion::ServoJ {
                q: six(d, 0),
                v: d[6],
                a: d[7],
                t: d[8],
                lookahead_time: d[9],
                gain: d[10],
            }),
            code::STOPL | code::SPEED_STOP => blocking(Motion::StopL { a: d[0] }),
            code::STOPJ | code::SERVO_STOP => blocking(Motion::StopJ { a: d[0] }),
            code::WATCHDOG => Action::None,
            code::STOP_SCRIPT => Action::EndProgram,
            other => Action::Unsupported(other),
        };
        registers.output_int[0] = match &action {
            Action::Motion { blocking: true, .. } if !asynchronous => {
                self.awaiting_rest = true;
                EXECUTING
            }
            Action::Motion { blocking: true, .. } | Action::Unsupported(_) => DONE,
            _ => READY,
        };
        action
    }

    /// Each tick: a blocking motion that came to rest is done.
    pub fn tick(&mut self, registers: &mut Registers, arm_moving: bool) {
        if self.awaiting_rest && !arm_moving {
            self.awaiting_rest = false;
            registers.output_int[0] = DONE;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_blocking_move_reports_done_at_rest_and_ready_after_the_clear() {
        let mut r = Registers::default();
        let mut c = RtdeControl::start(&mut r);
        assert_eq!(r.output_int[0], READY);
        r.input_int[0] = 3;
        r.input_double[..8].copy_from_slice(&[0.5, 0.1, 0.3, 3.14, 0.0, 0.0, 0.25, 1.2]);
        let action = c.command(&mut r);
        assert_eq!(
            action,
            Action::Motion {
                motion: Motion::MoveL {
                    target: Target::Pose([0.5, 0.1, 0.3, 3.14, 0.0, 0.0]),
                    a: 1.2,
                    v: 0.25,
                    t: 0.0,
                    r: 0.0
                },
                blocking: true
            }
        );
        assert_eq!(r.output_int[0], EXECUTING);
        c.tick(&mut r, true);
        assert_eq!(r.output_int[0], EXECUTING);
        c.tick(&mut r, false);
        assert_eq!(r.output_int[0], DONE);
        r.input_int[0] = 0;
        assert_eq!(c.command(&mut r), Action::None);
        assert_eq!(r.output_int[0], READY);
    }

    #[test]
    fn an_asynchronous_move_is_done_at_once() {
        let mut r = Registers::default();
        let mut c = RtdeControl::start(&mut r);
        r.input_int[..2].copy_from_slice(&[3, 1]);
        r.input_double[6..8].copy_from_slice(&[0.25, 1.2]);
        assert!(matches!(
            c.command(&mut r),
            Action::Motion { blocking: true, .. }
        ));
        assert_eq!(r.output_int[0], DONE);
        c.tick(&mut r, true);
        assert_eq!(r.output_int[0], DONE);
    }

    #[test]
    fn speedl_stays_ready_and_unknown_codes_are_acknowledged() {
        let mut r = Registers::default();
        let mut c = RtdeControl::start(&mut r);
        r.input_int[0] = 10;
        r.input_double[..8].copy_from_slice(&[0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.5, 1.0]);
        assert_eq!(
            c.command(&mut r),
            Action::Motion {
                motion: Motion::SpeedL {
                    xd: [0.0, 0.1, 0.0, 0.0, 0.0, 0.0],
                    a: 0.5,
                    t: 1.0
                },
                blocking: false
            }
        );
        assert_eq!(r.output_int[0], READY);
        r.input_int[0] = 38;
        assert_eq!(c.command(&mut r), Action::Unsupported(38));
        assert_eq!(r.output_int[0], DONE);
        r.input_int[0] = 255;
        assert_eq!(c.command(&mut r), Action::None, "not ready until the clear");
        r.input_int[0] = 0;
        c.command(&mut r);
        r.input_int[0] = 255;
        assert_eq!(c.command(&mut r), Action::EndProgram);
    }
}
