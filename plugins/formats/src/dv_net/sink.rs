//! `sink.dv`: serves an event stream of the graph as a DV network stream, to any number of
//! clients (the DV GUI, dv-processing's `NetworkReader`, another flowgrasp's `camera.dv`).

use super::endpoint::{self, EndpointParams};
use flowgrasp_dv_protocol::Compression;
use flowgrasp_dv_protocol::net::{event_description, event_packet};
use flowgrasp_dv_protocol::server::Server;
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{Event, OpError, Operator, Output, Payload, PortKind, Resolution, Results};
use serde_json::json;
use std::time::Duration;

#[derive(serde::Deserialize)]
struct Params {
    #[serde(flatten)]
    endpoint: EndpointParams,
    width: u16,
    height: u16,
    compression: String,
    clients: u64,
    wait_ms: u64,
    linger_ms: u64,
}

/// Events per packet at most, as flowgrasp's AEDAT4 files.
const PACKET_EVENTS: usize = crate::aedat4::PACKET_EVENTS;

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "sink.dv",
        "serve an event stream as a DV network stream (TCP or UNIX socket, several clients): the DV GUI or dv-processing can watch it",
        |ctx| {
            let params: Params = ctx.params()?;
            if let Some(p) = endpoint::problems(&params.endpoint, 0).first() {
                return Err(OpError::new(format!("{}: {}", p.param, p.message)));
            }
            Ok(Box::new(SinkDv::new(params, ctx.results.clone())?) as Box<dyn Operator>)
        },
    )
    .input(PortSpec::new("events", PortKind::Events, "the events to serve"))
    .params(endpoint::params(
        0,
        "address to listen on (127.0.0.1: this machine only)",
        "TCP port to listen on (0: any free port, named in the log and the report)",
    ))
    .param(ParamSpec::int("width", 346, "sensor width in the stream description").range(1.0, 32767.0))
    .param(ParamSpec::int("height", 260, "sensor height in the stream description").range(1.0, 32767.0))
    .param(ParamSpec::choice(
        "compression",
        &["lz4", "zstd", "none"],
        "lz4",
        "packet compression (dv-processing's default is LZ4)",
    ))
    .param(
        ParamSpec::int(
            "clients",
            0,
            "wait for this many clients before the first packet (0: serve whoever is connected)",
        )
        .range(0.0, 1024.0),
    )
    .param(
        ParamSpec::int("wait_ms", 10_000, "how long to wait for them, ms; then fail")
            .range(0.0, 86_400_000.0),
    )
    .param(
        ParamSpec::int(
            "linger_ms",
            2000,
            "at the end, time for the clients to receive what is queued before the connections close, ms",
        )
        .range(0.0, 86_400_000.0),
    )
    .validate(|p: &EndpointParams, _| endpoint::problems(p, 0))
    // One server, the packets in time order.
    .exchange(Exchange::Single)
    .ordered()
}

struct SinkDv {
    params: Params,
    server: Option<Server>,
    compression: Compression,
    resolution: Resolution,
    waited: bool,
    pending: Vec<Event>,
    plain: Vec<u8>,
    events: u64,
    results: Results,
}

impl SinkDv {
    fn new(params: Params, results: Results) -> Result<Self, OpError> {
        let compression = match params.compression.as_str() {
            "zstd" => Compression::Zstd,
            "none" => Compression::None,
            _ => Compression::Lz4,
        };
        let resolution = Resolution {
            width: params.width,
            height: params.height,
        };
        let server = Server::bind(
            &params.endpoint.endpoint(),
            event_description(compression, resolution),
        )
        .map_err(OpError::new)?;
        tracing::info!("sink.dv: serving on {}", server.address());
        eprintln!("sink.dv: serving on {}", server.address());
        let sink = SinkDv {
            params,
            server: Some(server),
            compression,
            resolution,
            waited: false,
            pending: Vec::new(),
            plain: Vec::new(),
            events: 0,
            results,
        };
        sink.report();
        Ok(sink)
    }

    fn report(&self) {
        let Some(server) = &self.server else { return };
        let stats = server.stats();
        self.results.section(
            "sink.dv",
            json!({
                "address": server.address(),
                "clients_accepted": stats.accepted,
                "packets": stats.packets,
                "events": self.events,
                "slow_clients_dropped": stats.too_slow,
            }),
        );
    }

    fn server(&mut self) -> Result<&mut Server, OpError> {
        let wait = Duration::from_millis(self.params.wait_ms);
        let clients = self.params.clients as usize;
        let server = self
            .server
            .as_mut()
            .ok_or_else(|| OpError::new("sink.dv: the server is closed"))?;
        if !self.waited {
            self.waited = true;
            if !server.wait_for_clients(clients, wait) {
                return Err(OpError::new(format!(
                    "sink.dv {}: {} of {clients} clients connected within {} ms (clients, wait_ms)",
                    server.address(),
                    server.clients(),
                    self.params.wait_ms
                )));
            }
        }
        Ok(server)
    }

    fn send(&mut self, events: &[Event]) -> Result<(), OpError> {
        let packet = event_packet(self.compression, events, &mut self.plain)
            .map_err(|e| OpError::new(format!("sink.dv: {e}")))?;
        self.server()?.send(packet);
        self.events += events.len() as u64;
        Ok(())
    }

    fn flush(&mut self) -> Result<(), OpError> {
        let pending = std::mem::take(&mut self.pending);
        for chunk in pending.chunks(PACKET_EVENTS) {
            self.send(chunk)?;
        }
        Ok(())
    }
}

impl Operator for SinkDv {
    fn on_data(&mut self, _: usize, _: u64, data: Payload, _: &mut Output) -> Result<(), OpError> {
        let Payload::Events(events) = data else {
            return Err(OpError::unexpected_input("sink.dv", 0, data.kind()));
        };
        let r = self.resolution;
        if let Some(e) = events
            .iter()
            .find(|e| !r.contains(e.x, e.y) || e.t > i64::MAX as u64)
        {
            return Err(OpError::new(format!(
                "sink.dv: event (t {} µs, x {}, y {}) does not fit the {}x{} stream (width, height)",
                e.t, e.x, e.y, r.width, r.height
            )));
        }
        self.pending.extend_from_slice(&events);
        Ok(())
    }

    fn on_frontier(&mut self, frontier: Option<u64>, _: &mut Output) -> Result<(), OpError> {
        // A timestamp's events are all in once the frontier has passed it: one packet each
        // (split when large), so a live stream goes out as soon as it is complete.
        self.flush()?;
        if frontier.is_none()
            && let Some(server) = self.server.take()
        {
            let stats = server.close(Duration::from_millis(self.params.linger_ms));
            self.results.section(
                "sink.dv",
                json!({
                    "clients_accepted": stats.accepted,
                    "packets": stats.packets,
                    "events": self.events,
                    "slow_clients_dropped": stats.too_slow,
                }),
            );
        } else {
            self.report();
        }
        Ok(())
    }
}
