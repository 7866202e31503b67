//! flowgrasp-python: the `python` operator, a node whose core is a Python class or function
//! (NumPy, dv-processing) run by an interpreter embedded in the process. Events reach Python
//! as dv-processing's structured array; other payloads as plain Python objects.

mod core;
mod events;
mod interpreter;
mod spec;

pub use spec::spec;

/// Registers the `python` operator.
pub fn register(registry: &mut flowgrasp_engine::Registry) {
    registry.register(spec::spec());
}
