//! The engine-facing plugins: the source `sim.cell` and the sink `sim.robot`, which meet in
//! the worker's shared state (`link`).

pub mod cell;
mod latency;
mod link;
mod params;
pub(crate) mod results;
mod robot;

pub use cell::{CellSource, cell_spec};
pub use link::{LINK_KEY, SimLink};
pub use params::CellParams;
pub use robot::{RobotSink, robot_spec};
