//! The served cell's camera as a DV network stream (docs/robots.md): what a DV runtime
//! sends for a DAVIS346, so `camera.dv`, dv-processing's `NetworkReader` or the DV GUI read
//! the simulated camera as they would the real one. Port `ports_base + CAMERA_OFFSET`
//! (30009 on the standard base); one LZ4 packet per 2 ms tick, with the tick's events at
//! their simulated sensor times (µs since the start of the serve).

use flowgrasp_dv_protocol::Compression;
use flowgrasp_dv_protocol::net::{event_description, event_packet};
use flowgrasp_dv_protocol::server::{Endpoint, Server, ServerStats};
use flowgrasp_engine::{Event, Resolution};
use std::net::IpAddr;
use std::time::Duration;

/// The camera's port is the port base plus this (past the controller's 29999-30004).
pub const CAMERA_OFFSET: u16 = 10;

/// After the serve ends, time for the clients to take the last packets.
const LINGER: Duration = Duration::from_millis(500);

pub struct CameraServer {
    server: Server,
    plain: Vec<u8>,
    /// Events sent, for the report.
    pub events: u64,
}

impl CameraServer {
    pub fn start(ip: IpAddr, ports_base: u16, resolution: Resolution) -> Result<Self, String> {
        let port = ports_base
            .checked_add(CAMERA_OFFSET)
            .ok_or_else(|| format!("--ports-base {ports_base}: the camera port passes 65535"))?;
        let endpoint = Endpoint::Tcp {
            host: ip.to_string(),
            port,
        };
        let server = Server::bind(&endpoint, event_description(Compression::Lz4, resolution))
            .map_err(|e| format!("{e} (camera)"))?;
        Ok(CameraServer {
            server,
            plain: Vec::new(),
            events: 0,
        })
    }

    pub fn address(&self) -> &str {
        self.server.address()
    }

    /// One tick's events, as one packet (empty packets too: they tell a watchdog the
    /// camera is alive while nothing moves).
    pub fn send(&mut self, events: &[Event]) {
        if self.server.clients() == 0 {
            return;
        }
        if let Ok(packet) = event_packet(Compression::Lz4, events, &mut self.plain) {
            self.server.send(packet);
            self.events += events.len() as u64;
        }
    }

    pub fn close(self) -> ServerStats {
        self.server.close(LINGER)
    }
}
