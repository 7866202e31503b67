//! flowgrasp-operators: the algorithms, each a pure core plus its operator registration.
//! The operators know no file format and no robot: they see payloads only.

use flowgrasp_engine::Registry;

/// Registers every operator of this crate.
pub fn register(registry: &mut Registry) {
    let _ = registry;
}
