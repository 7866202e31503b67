//! flowgrasp-sim: the simulated work cell (UR10 arm, eye-in-hand DAVIS346, Barrett hand,
//! objects on a table) as the source `sim.cell` and the sink `sim.robot`.

pub mod arm;
pub mod cli;
pub mod events;
pub mod hand;
pub mod image_out;
pub mod kinematics;
pub mod metrics;
pub mod plugin;
pub mod render;
pub mod rng;
pub mod scene;
pub mod serve;
pub mod table;
pub mod trajectory;
pub mod world;

use flowgrasp_engine::Registry;

/// Registers the simulated cell's source and sink.
pub fn register(registry: &mut Registry) {
    registry
        .register(plugin::cell_spec())
        .register(plugin::robot_spec());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registers_the_cell_source_and_the_robot_sink() {
        let mut registry = Registry::new();
        register(&mut registry);
        let cell = registry.get("sim.cell").expect("sim.cell registered");
        assert!(cell.is_source());
        assert_eq!(cell.output_index("events"), Some(plugin::cell::EVENTS));
        assert_eq!(cell.output_index("metrics"), Some(plugin::cell::METRICS));
        let robot = registry.get("sim.robot").expect("sim.robot registered");
        assert!(robot.is_sink());
        assert_eq!(robot.exchange, flowgrasp_engine::Exchange::Single);
        assert_eq!(robot.delivery, flowgrasp_engine::Delivery::Ordered);
    }
}
