//! The `sim render` images are engine pictures (PNG, captions).

pub use flowgrasp_engine::picture::{Image, read_png};
