//! The Barrett BH8 hand's supervisory protocol over RS-232, without I/O: commands, the
//! replies that end in the `=> ` prompt, the hand's error replies and the encoder units.
//! Both ends use it: the `barrett.bh8` node (client) and the served simulated hand.
//!
//! Sources (facts only, no code): Barrett's BH8-262 "Supervisory" wiki page (a command is one
//! line ending in CR; the hand executes it, prints any error, then the prompt `=> `);
//! Barrett's BHand API 4.4 `BHandSerialDriver.cpp` (9600 baud default; the hand echoes the
//! command; the reply is read up to the trailing `=> `, leading and trailing white space
//! dropped; `ERR n` is a hand error; the real-time path looks for `\n\rERR n` and
//! `\n\r=> `; `FGET` answers whitespace-separated integers; motor prefixes 1-4, G, S);
//! the BH8-280 supervisory wiki page (the command list HI C O M IC IO T FSET FGET RESET);
//! and the BH8-262 encoder ranges used by public gripper drivers (fingers 0..17500 counts
//! closed over 140 degrees, spread 0..3150 counts over pi).

mod command;
mod motors;
mod reply;
pub mod units;

pub use command::{Command, Verb};
pub use motors::Motors;
pub use reply::{
    HandError, MAX_REPLY, NEWLINE, PROMPT, PromptScanner, Reply, ReplyError, codes, format_reply,
    quote_bytes,
};

/// The hand's default baud rate (the BHand API's `defBaud`).
pub const DEFAULT_BAUD: u32 = 9600;
