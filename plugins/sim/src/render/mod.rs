//! The eye-in-hand camera and the renderer of log intensity seen from it.

mod block;
mod camera;
mod log;
mod outline;
mod raster;
mod rows;
mod trace;

pub use camera::{MountingErrors, NOMINAL_HAND_EYE, SimCamera, hand_eye_pose};
pub use raster::{Frame, Renderer, SURFACE_DROP_BOX, SURFACE_FLOOR};
pub use rows::THREADS_ENV;
