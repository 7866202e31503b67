//! The DV network nodes (docs/robots.md, "DV network streams"): `camera.dv` reads a DV
//! network event stream (the DV runtime's or DV GUI's network output, dv-processing's
//! `NetworkWriter`, `flowgrasp sim serve`'s camera), `sink.dv` serves any event stream of
//! a graph as one. The protocol is in flowgrasp-dv-protocol.

mod camera;
mod endpoint;
mod link;
mod sink;

use flowgrasp_engine::Registry;

pub fn register(registry: &mut Registry) {
    registry.register(camera::spec());
    registry.register(sink::spec());
}
