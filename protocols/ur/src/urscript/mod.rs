//! The motion subset of URScript: plain lines or `def name(): ... end` programs of calls to
//! `movej`, `movel`, `speedl`, `speedj`, `servoj`, `stopl`, `stopj`, `sleep`, `sync` and
//! `textmsg`, with positional or named arguments (`a`, `v`, `t`, `r`, ...), numbers, lists,
//! poses `p[...]`, `pi` and + - * /. The control script that SDU's ur_rtde uploads is
//! recognised, not parsed: the server serves its register protocol instead.

mod commands;
mod parser;

pub use commands::{Motion, Target, command};
pub use parser::{Call, Expr, Program, ScriptError, Statement, parse};

/// The program name of the control script ur_rtde 1.6 uploads to the script port.
pub const RTDE_CONTROL_PROGRAM: &str = "def rtde_control():";

/// Whether `source` is ur_rtde's control script.
pub fn is_rtde_control_script(source: &str) -> bool {
    source
        .lines()
        .any(|l| l.trim_start() == RTDE_CONTROL_PROGRAM)
}
