//! `camera.usb`: events from a USB event camera, with its sensor timestamps. It opens the
//! first attached camera that fits `model` and `serial`, with the driver's default
//! configuration (biases, no ROI), and emits each USB buffer's events as one batch. No such
//! camera: the run fails with one line naming what it looked for.

use flowgrasp_engine::spec::{OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, PortKind, Source, SourceOutput, SourceStatus};
use serde::Deserialize;

/// What a build without the drivers says.
#[cfg_attr(feature = "usb", allow(dead_code))]
pub const NO_USB: &str =
    "this flowgrasp was built without USB camera support (cargo feature 'usb' of flowgrasp-usbcam)";

/// The models `model` takes: the driver's device types with a USB protocol.
pub const MODELS: &[&str] = &[
    "any",
    "prophesee_evk4",
    "prophesee_evk3_hd",
    "inivation_davis346",
    "inivation_dvxplorer",
    "centuryarks_vga",
];

#[derive(Clone, Debug, Deserialize)]
#[cfg_attr(not(feature = "usb"), allow(dead_code))]
pub struct UsbParams {
    pub model: String,
    pub serial: String,
    pub biases: String,
    pub duration_s: f64,
}

#[cfg_attr(not(feature = "usb"), allow(dead_code))]
impl UsbParams {
    /// What the node looks for, for its error when nothing fits.
    fn wanted(&self) -> String {
        let serial = if self.serial.is_empty() {
            "any"
        } else {
            &self.serial
        };
        format!("model {}, serial {serial}", self.model)
    }
}

#[cfg(feature = "usb")]
mod live {
    use super::UsbParams;
    use crate::decode::PacketDecoder;
    use flowgrasp_engine::{Event, OpError, Payload, SourceOutput, SourceStatus};
    use neuromorphic_drivers::{Device, Flag, UsbEventLoop, UsbOverflow};
    use std::sync::Arc;
    use std::time::Duration;

    /// How long one poll waits for a USB buffer.
    const WAIT: Duration = Duration::from_millis(100);

    struct Open {
        device: Device,
        decoder: PacketDecoder,
        flag: Flag<neuromorphic_drivers::Error, UsbOverflow>,
        _event_loop: Arc<UsbEventLoop>,
        first_t: Option<u64>,
    }

    pub struct UsbSource {
        params: UsbParams,
        open: Option<Open>,
    }

    impl UsbSource {
        pub fn new(params: UsbParams) -> UsbSource {
            UsbSource { params, open: None }
        }

        fn open(&self) -> Result<Open, String> {
            let p = &self.params;
            let cameras = crate::listing::listed()?;
            let fits = |model: &str, serial: &str| {
                (p.model == "any" || p.model == model)
                    && (p.serial.is_empty() || p.serial == serial)
            };
            let chosen = cameras
                .iter()
                .find(|(_, c)| fits(&c.model, &c.serial))
                .map(|(d, _)| d);
            let Some(listed) = chosen else {
                let attached: Vec<String> = cameras
                    .iter()
                    .map(|(_, c)| format!("{} {}", c.model, c.serial))
                    .collect();
                let attached = match (attached.is_empty(), crate::no_usb_bus()) {
                    (true, Some(why)) => format!("none: {why}"),
                    (true, None) => "none".to_owned(),
                    (false, _) => attached.join(", "),
                };
                return Err(format!(
                    "no USB event camera found: looked for {} (attached: {attached})",
                    p.wanted()
                ));
            };
            let (flag, event_loop) = neuromorphic_drivers::flag_and_event_loop()
                .map_err(|e| format!("cannot start the USB event loop: {e}"))?;
            let device = listed
                .open(None, None, event_loop.clone(), flag.clone())
                .map_err(|e| format!("cannot open the {} camera: {e}", listed.device_type))?;
            let biases = crate::biases::parse(&p.biases)?;
            if !biases.is_empty() {
                let configuration = crate::biases::apply(&device.default_configuration(), &biases)?;
                device
                    .update_configuration(configuration)
                    .map_err(|e| format!("cannot set the biases: {e}"))?;
            }
            Ok(Open {
                decoder: PacketDecoder::new(device.create_adapter()),
                device,
                flag,
                _event_loop: event_loop,
                first_t: None,
            })
        }
    }

    impl UsbSource {
        pub fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
            if self.open.is_none() {
                self.open = Some(self.open().map_err(OpError::new)?);
            }
            let Some(open) = self.open.as_mut() else {
                return Ok(SourceStatus::Done);
            };
            let mut events: Vec<Event> = Vec::new();
            if let Some(buffer) = open.device.next_with_timeout(&WAIT) {
                open.decoder.push(buffer.slice, &mut events);
            }
            open.flag
                .load_error()
                .map_err(|e| OpError::new(format!("the camera failed: {e}")))?;
            let (Some(first), Some(last)) = (events.first(), events.last()) else {
                return Ok(SourceStatus::Continue);
            };
            let (first_t, last_t) = (first.t, last.t);
            let start = *open.first_t.get_or_insert(first_t);
            out.emit(0, first_t.max(out.frontier()), Payload::Events(events));
            out.advance_to(last_t);
            let limit = self.params.duration_s;
            if limit > 0.0 && (last_t - start) as f64 >= limit * 1e6 {
                return Ok(SourceStatus::Done);
            }
            Ok(SourceStatus::Continue)
        }
    }
}

struct UsbCamera {
    #[cfg(feature = "usb")]
    live: live::UsbSource,
}

impl Source for UsbCamera {
    #[cfg(feature = "usb")]
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        self.live.poll(out)
    }

    #[cfg(not(feature = "usb"))]
    fn poll(&mut self, _: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        Err(OpError::new(NO_USB))
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Source>, OpError> {
    let params: UsbParams = ctx.params()?;
    #[cfg(not(feature = "usb"))]
    let _ = params;
    Ok(Box::new(UsbCamera {
        #[cfg(feature = "usb")]
        live: live::UsbSource::new(params),
    }))
}

pub fn usb_spec() -> OperatorSpec {
    OperatorSpec::source(
        "camera.usb",
        "a USB event camera (Prophesee EVK4/EVK3 HD, iniVation DAVIS346/DVXplorer, CenturyArks VGA) through neuromorphic-drivers: its events with sensor timestamps",
        build,
    )
    .output(PortSpec::new("events", PortKind::Events, "the camera's polarity events, one batch per USB buffer"))
    .param(ParamSpec::choice("model", MODELS, "any", "the camera model to open (any: the first camera found)"))
    .param(ParamSpec::string("serial", "", "the camera's serial (empty: any); `flowgrasp devices` lists them"))
    .param(ParamSpec::string("biases", "", "name=value pairs, comma-separated, set on the camera's default biases by the driver's names (per camera: docs/robots.md)"))
    .validate(|p: &UsbParams, _: &std::path::Path| match crate::biases::parse(&p.biases) {
        Ok(_) => vec![],
        Err(e) => vec![flowgrasp_engine::spec::ParamProblem::new("biases", e)],
    })
    .param(ParamSpec::float("duration_s", 0.0, "sensor time to stream, seconds (0: until the run is stopped)").min(0.0))
}
