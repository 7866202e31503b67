//! The Universal Robots controller's wire protocols, with no engine and no simulator: both
//! the served cell (`flowgrasp sim serve`) and a robot client node speak through this crate.
//!
//! - [`rtde`]: Real-Time Data Exchange (port 30004): package framing, the variable table,
//!   recipes and data packages, protocol versions 1 and 2.
//! - [`dashboard`]: the dashboard server's text commands (port 29999) and their replies.
//! - [`urscript`]: the motion subset of URScript (ports 30001-30003) and recognition of the
//!   control script that SDU's `ur_rtde` uploads.
//! - [`pose`]: UR poses `[x, y, z, rx, ry, rz]` (rotation vector) to and from isometries.
//!
//! Sources: UR's RTDE guide and URScript manual as summarised in the project's protocol
//! notes, Universal_Robots_Client_Library's exhaustive output recipe, SDU ur_rtde 1.6.

pub mod dashboard;
pub mod modes;
pub mod pose;
pub mod rtde;
pub mod urscript;
