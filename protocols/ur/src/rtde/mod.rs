//! RTDE: every package is `u16` size (big-endian, header included), `u8` type, payload.
//! Protocol version 2 adds output frequencies and recipe ids; version 1 has neither.

mod frame;
mod messages;
mod recipe;
mod variables;
mod wire;

pub use frame::{FrameDecoder, FrameError, HEADER_SIZE, Package, PackageType, encode_package};
pub use messages::{ClientRequest, ControllerReply, MessageLevel, RequestError};
pub use recipe::{Recipe, RecipeError};
pub use variables::{Direction, input_type, output_type};
pub use wire::{Value, WireError, WireType};

/// The type answered in a setup reply for a name the controller does not have.
pub const NOT_FOUND: &str = "NOT_FOUND";
/// The type answered for an input another client already holds.
pub const IN_USE: &str = "IN_USE";
