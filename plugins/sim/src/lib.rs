//! flowgrasp-sim: the simulated work cell (UR10 arm, eye-in-hand DAVIS346, Barrett hand,
//! objects on a table) as the source `sim.cell` and the sink `sim.robot`.

pub mod arm;
pub mod events;
pub mod hand;
pub mod kinematics;
pub mod metrics;
pub mod render;
pub mod rng;
pub mod scene;
pub mod trajectory;
pub mod world;

use flowgrasp_engine::Registry;

/// Registers the simulated cell's source and sink.
pub fn register(registry: &mut Registry) {
    let _ = registry;
}
