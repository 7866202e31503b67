//! flowgrasp-usbcam: USB event cameras through the `neuromorphic-drivers` crate (Prophesee
//! EVK4 and EVK3 HD, iniVation DAVIS346 and DVXplorer, CenturyArks SilkyEvCam VGA), over
//! libusb with no vendor SDK: the source `camera.usb` and the listing behind `flowgrasp
//! devices`. The cargo feature `usb` (on by default) brings the drivers in; without it
//! `camera.usb` still checks, and fails at run time saying the build lacks it.

pub mod biases;
#[cfg(feature = "usb")]
pub mod decode;
mod listing;
mod source;

pub use listing::{CameraInfo, USB_FS, list_cameras, no_usb_bus};
pub use source::usb_spec;

use flowgrasp_engine::Registry;

pub fn register(registry: &mut Registry) {
    registry.register(source::usb_spec());
}
