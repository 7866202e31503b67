//! flowgrasp-barrett: the Barrett BH8 hand as the device `barrett.bh8`, speaking the
//! supervisory protocol (`flowgrasp-bh8-protocol`) over a serial device or TCP.

mod link;
mod node;

pub use link::Link;
pub use node::{Bh8Params, bh8_spec};

use flowgrasp_engine::Registry;

pub fn register(registry: &mut Registry) {
    registry.register(node::bh8_spec());
}
