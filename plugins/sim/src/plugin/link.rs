//! The link between `sim.robot` (which receives commands) and `sim.cell` (which owns the
//! world and applies them at the start of its next slice). Both nodes are on worker 0: the
//! source because sources are built there, the sink because it declares `Exchange::Single`.
//! The link is created by whichever node is built first, so the build order does not matter.

use super::latency::Latency;
use flowgrasp_engine::payload::Command;
use std::cell::RefCell;
use std::time::Instant;

/// Key of the link in the worker's `SharedState`.
pub const LINK_KEY: &str = "flowgrasp-sim/link";

#[derive(Default)]
pub struct SimLink {
    commands: RefCell<Vec<Command>>,
    /// Slice-to-command wall time (measured here, where both nodes meet).
    pub latency: RefCell<Latency>,
}

fn stamp(command: &Command) -> u64 {
    match command {
        Command::Arm { t, .. } | Command::Gripper { t, .. } => *t,
    }
}

impl SimLink {
    /// Queues commands that arrived at `sim.robot` now.
    pub fn push(&self, commands: impl IntoIterator<Item = Command>) {
        let now = Instant::now();
        let mut latency = self.latency.borrow_mut();
        let mut queue = self.commands.borrow_mut();
        for command in commands {
            latency.command(stamp(&command), now);
            queue.push(command);
        }
    }

    /// Takes the queued commands in stamp order (stable: equal stamps keep arrival order).
    pub fn drain(&self) -> Vec<Command> {
        let mut commands = std::mem::take(&mut *self.commands.borrow_mut());
        commands.sort_by_key(stamp);
        commands
    }
}
