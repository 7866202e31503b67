//! The engine-facing plugin: the device `sim.cell`, which owns the simulated world, takes
//! the controller's commands over a feedback edge and emits what the cell senses.

pub mod cell;
mod latency;
mod params;
pub(crate) mod results;
mod trace;

pub use cell::{CellDevice, cell_spec};
pub use params::CellParams;
