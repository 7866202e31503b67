//! flowgrasp-sim: the simulated work cell (UR10 arm, eye-in-hand DAVIS346, Barrett hand,
//! objects on a table) as the device `sim.cell`.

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

/// Registers the simulated cell.
pub fn register(registry: &mut Registry) {
    registry.register(plugin::cell_spec());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registers_the_cell_device_alone() {
        let mut registry = Registry::new();
        register(&mut registry);
        let cell = registry.get("sim.cell").expect("sim.cell registered");
        assert!(cell.is_device());
        assert_eq!(cell.output_index("events"), Some(plugin::cell::EVENTS));
        assert_eq!(cell.output_index("metrics"), Some(plugin::cell::METRICS));
        assert_eq!(cell.input_index("commands"), Some(plugin::cell::COMMANDS));
        assert!(registry.get("sim.robot").is_none());
        assert_eq!(registry.iter().count(), 1);
    }
}
