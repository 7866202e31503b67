//! `camera.dv`: the events of a DV network stream, with their sensor timestamps, and the
//! camera geometry of the stream's description.

use super::endpoint::{self, EndpointParams};
use super::link::{Link, Message};
use flowgrasp_engine::operator::{Source, SourceOutput, SourceStatus};
use flowgrasp_engine::spec::{OperatorSpec, ParamSpec, PathRole, PortSpec};
use flowgrasp_engine::{
    CameraGeometry, Event, Intrinsics, OpError, Payload, PortKind, Resolution, Results,
};
use serde_json::json;
use std::path::PathBuf;
use std::sync::mpsc::TryRecvError;
use std::time::{Duration, Instant};

#[derive(serde::Deserialize)]
struct Params {
    #[serde(flatten)]
    endpoint: EndpointParams,
    on_close: String,
    on_error: String,
    connect_timeout_ms: u64,
    stall_ms: u64,
    calib: Option<PathBuf>,
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::source(
        "camera.dv",
        "events from a DV network stream (DV runtime / DV GUI output, dv-processing NetworkWriter, flowgrasp sim serve), with their sensor timestamps",
        |ctx| {
            let params: Params = ctx.params()?;
            if let Some(p) = endpoint::problems(&params.endpoint, DEFAULT_PORT).first() {
                return Err(OpError::new(format!("{}: {}", p.param, p.message)));
            }
            Ok(Box::new(CameraDv::new(params, ctx.results.clone())) as Box<dyn Source>)
        },
    )
    .output(PortSpec::new(
        "events",
        PortKind::Events,
        "the stream's events, one batch per packet, at their sensor timestamps (µs)",
    ))
    .output(PortSpec::new(
        "camera",
        PortKind::Camera,
        "the geometry: the description's sensor size, intrinsics from calib (once, at the first event)",
    ))
    .params(endpoint::params(
        DEFAULT_PORT,
        "host of the DV stream (an IP address or name)",
        "TCP port of the DV stream (30009: flowgrasp sim serve --camera on the standard ports)",
    ))
    .param(ParamSpec::choice(
        "on_close",
        &["end", "reconnect", "fail"],
        "end",
        "when the server closes the stream: end the input, connect again (for connect_timeout_ms), or fail",
    ))
    .param(crate::aedat4::on_error_param())
    .param(
        ParamSpec::int(
            "connect_timeout_ms",
            5000,
            "how long to keep trying to connect (and to reconnect), ms",
        )
        .range(0.0, 86_400_000.0),
    )
    .param(
        ParamSpec::int(
            "stall_ms",
            2000,
            "watchdog: fail when a connected stream sends no packet for this long, ms (0 = never)",
        )
        .range(0.0, 86_400_000.0),
    )
    .param(
        ParamSpec::path(
            "calib",
            PathRole::InputFile,
            "RPG calib.txt (fx fy cx cy k1 k2 p1 p2 k3) for the camera output; without it a centred ideal pinhole",
        )
        .unset(),
    )
    .validate(|p: &EndpointParams, _| endpoint::problems(p, DEFAULT_PORT))
}

/// The served cell's camera on the standard ports (`flowgrasp sim serve --camera`).
const DEFAULT_PORT: i64 = 30009;

/// How long the source waits before it looks at the channel again.
const IDLE: Duration = Duration::from_millis(1);
/// Events handed on per poll at most (the worker also runs the rest of the graph).
const POLL_EVENTS: usize = 1 << 18;

struct CameraDv {
    params: Params,
    name: String,
    link: Link,
    results: Results,
    resolution: Option<Resolution>,
    geometry_sent: bool,
    last_packet: Instant,
    connected: bool,
    connections: u64,
    packets: u64,
    events: u64,
    skipped: u64,
    first_skip: Option<String>,
    /// Last event time before each close, to measure what a reconnect missed.
    closed_at_t: Option<u64>,
    lost_us: u64,
    last_t: Option<u64>,
}

impl CameraDv {
    fn new(params: Params, results: Results) -> Self {
        let endpoint = params.endpoint.endpoint();
        let link = Link::start(
            endpoint.clone(),
            Duration::from_millis(params.connect_timeout_ms),
            params.on_close == "reconnect",
        );
        CameraDv {
            name: endpoint.to_string(),
            params,
            link,
            results,
            resolution: None,
            geometry_sent: false,
            last_packet: Instant::now(),
            connected: false,
            connections: 0,
            packets: 0,
            events: 0,
            skipped: 0,
            first_skip: None,
            closed_at_t: None,
            lost_us: 0,
            last_t: None,
        }
    }

    fn error(&self, what: impl std::fmt::Display) -> OpError {
        OpError::new(format!("DV stream {}: {what}", self.name))
    }

    fn report(&self) {
        self.results.section(
            "camera.dv",
            json!({
                "endpoint": self.name,
                "connections": self.connections,
                "packets": self.packets,
                "events": self.events,
                "skipped_packets": self.skipped,
                "first_skip": self.first_skip,
                "reconnect_gap_us": self.lost_us,
                "width": self.resolution.map(|r| r.width),
                "height": self.resolution.map(|r| r.height),
            }),
        );
    }

    fn geometry(&self, resolution: Resolution) -> Result<CameraGeometry, OpError> {
        if let Some(path) = &self.params.calib {
            return crate::rpg_calib::read(path, resolution);
        }
        // The served cell's ideal DAVIS346 pinhole, scaled to this sensor.
        let ideal = CameraGeometry::davis346_ideal();
        let scale = resolution.width as f64 / ideal.resolution.width as f64;
        Ok(CameraGeometry {
            resolution,
            intrinsics: Intrinsics {
                fx: ideal.intrinsics.fx * scale,
                fy: ideal.intrinsics.fy * scale,
                cx: resolution.width as f64 / 2.0,
                cy: resolution.height as f64 / 2.0,
            },
            ..ideal
        })
    }

    /// Events of a packet (or of a packet up to its fault) go out at the first one's time.
    fn emit(&mut self, events: Vec<Event>, out: &mut SourceOutput) -> Result<(), OpError> {
        let (Some(first), Some(last)) = (events.first().copied(), events.last().copied()) else {
            return Ok(());
        };
        if !self.geometry_sent {
            let resolution = self
                .resolution
                .ok_or_else(|| self.error("the stream's description gives no sensor size"))?;
            out.emit(1, first.t, Payload::Camera(self.geometry(resolution)?));
            self.geometry_sent = true;
        }
        if let Some(before) = self.closed_at_t.take() {
            self.lost_us += first.t.saturating_sub(before);
        }
        self.events += events.len() as u64;
        self.last_t = Some(last.t);
        out.emit(0, first.t, Payload::Events(events));
        out.advance_to(last.t);
        Ok(())
    }

    fn handle(&mut self, message: Message, out: &mut SourceOutput) -> Result<bool, OpError> {
        match message {
            Message::Connected { resolution } => {
                if let (Some(before), Some(now)) = (self.resolution, resolution)
                    && before != now
                {
                    return Err(self.error(format!(
                        "reconnected to a {}x{} sensor, was {}x{}",
                        now.width, now.height, before.width, before.height
                    )));
                }
                self.resolution = self.resolution.or(resolution);
                self.connected = true;
                self.connections += 1;
                self.last_packet = Instant::now();
            }
            Message::Packet(events) => {
                self.packets += 1;
                self.last_packet = Instant::now();
                self.emit(events, out)?;
            }
            Message::Fault { error, events } => {
                self.last_packet = Instant::now();
                if self.params.on_error == "skip" && error.resync {
                    // Skipped whole, as the AEDAT4 file reader skips a bad packet.
                    self.skipped += 1;
                    self.first_skip.get_or_insert_with(|| error.to_string());
                } else {
                    // Failing, the events before the fault still go downstream.
                    self.emit(events, out)?;
                    return Err(self.error(format!(
                        "{error}; delivered before it: {} events",
                        self.events
                    )));
                }
            }
            Message::Closed => {
                self.connected = false;
                match self.params.on_close.as_str() {
                    "end" => return Ok(true),
                    "fail" => {
                        return Err(self.error(format!(
                            "the server closed the stream (on_close: fail); delivered before it: {} events",
                            self.events
                        )));
                    }
                    _ => self.closed_at_t = self.last_t,
                }
            }
            Message::Failed(what) => return Err(OpError::new(what)),
        }
        Ok(false)
    }
}

impl Source for CameraDv {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        let start = self.events;
        while self.events - start < POLL_EVENTS as u64 {
            match self.link.messages.try_recv() {
                Ok(message) => {
                    let ended = self.handle(message, out);
                    self.report();
                    if ended? {
                        return Ok(SourceStatus::Done);
                    }
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.report();
                    return Err(self.error("the connection's thread ended"));
                }
            }
        }
        if self.events > start {
            return Ok(SourceStatus::Continue);
        }
        let stall = Duration::from_millis(self.params.stall_ms);
        if self.connected && !stall.is_zero() && self.last_packet.elapsed() >= stall {
            return Err(self.error(format!(
                "no packet for {} ms: the stream stalled (stall_ms watchdog); delivered before it: {} events",
                self.params.stall_ms, self.events
            )));
        }
        Ok(SourceStatus::WaitUntil(Instant::now() + IDLE))
    }
}
