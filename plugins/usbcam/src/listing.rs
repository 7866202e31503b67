//! What is plugged in: every USB event camera the drivers know, with serial, model and
//! sensor geometry (`flowgrasp devices`).

use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CameraInfo {
    /// The driver's name of the model (`prophesee_evk4`, `inivation_davis346`, ...), as
    /// `camera.usb`'s `model` takes it.
    pub model: String,
    /// The product's name.
    pub name: String,
    pub serial: String,
    pub width: u16,
    pub height: u16,
    /// USB speed.
    pub connection: String,
}

/// Where libusb's Linux backend finds the USB devices. A machine without it (a VM with no
/// USB controller) has no cameras, but libusb refuses to start there: that is no error.
pub const USB_FS: &str = "/dev/bus/usb";

/// Why no camera can be attached here, if the machine has no USB bus at all.
pub fn no_usb_bus() -> Option<String> {
    (cfg!(target_os = "linux") && !std::path::Path::new(USB_FS).exists())
        .then(|| format!("this machine has no USB bus ({USB_FS} is missing)"))
}

/// The attached cameras (none: an empty list), or why the USB bus cannot be read.
#[cfg(feature = "usb")]
pub fn list_cameras() -> Result<Vec<CameraInfo>, String> {
    Ok(listed()?.into_iter().map(|(_, info)| info).collect())
}

/// The attached cameras as the driver lists them (to open one) and as `CameraInfo`.
#[cfg(feature = "usb")]
pub(crate) fn listed()
-> Result<Vec<(neuromorphic_drivers::devices::ListedDevice, CameraInfo)>, String> {
    use neuromorphic_drivers::Type;
    use neuromorphic_drivers::device::Device as _;
    let geometry = |t: Type| -> (u16, u16) {
        use neuromorphic_drivers as nd;
        match t {
            Type::PropheseeEvk4 => (
                nd::prophesee_evk4::Device::PROPERTIES.width,
                nd::prophesee_evk4::Device::PROPERTIES.height,
            ),
            Type::PropheseeEvk3Hd => (
                nd::prophesee_evk3_hd::Device::PROPERTIES.width,
                nd::prophesee_evk3_hd::Device::PROPERTIES.height,
            ),
            Type::InivationDavis346 => (
                nd::inivation_davis346::Device::PROPERTIES.width,
                nd::inivation_davis346::Device::PROPERTIES.height,
            ),
            Type::InivationDvxplorer => (
                nd::inivation_dvxplorer::Device::PROPERTIES.width,
                nd::inivation_dvxplorer::Device::PROPERTIES.height,
            ),
            Type::CenturyarksVga => (
                nd::centuryarks_vga::Device::PROPERTIES.width,
                nd::centuryarks_vga::Device::PROPERTIES.height,
            ),
            Type::LucidTriton => (
                nd::lucid_triton::Device::PROPERTIES.width,
                nd::lucid_triton::Device::PROPERTIES.height,
            ),
        }
    };
    if no_usb_bus().is_some() {
        return Ok(Vec::new());
    }
    let listed = neuromorphic_drivers::list_devices()
        .map_err(|e| format!("cannot list the USB devices: {e}"))?;
    Ok(listed
        .into_iter()
        .map(|d| {
            let (width, height) = geometry(d.device_type);
            let info = CameraInfo {
                model: d.device_type.to_string(),
                name: d.device_type.name().to_owned(),
                serial: match &d.serial {
                    Ok(s) => s.clone(),
                    Err(e) => format!("(unreadable: {e})"),
                },
                width,
                height,
                connection: d.connection.to_string(),
            };
            (d, info)
        })
        .collect())
}

#[cfg(not(feature = "usb"))]
pub fn list_cameras() -> Result<Vec<CameraInfo>, String> {
    Err(crate::source::NO_USB.into())
}
