//! The `host` / `port` / `socket` parameters both DV nodes take.

use flowgrasp_dv_protocol::server::Endpoint;
use flowgrasp_engine::spec::{ParamProblem, ParamSpec};

#[derive(serde::Deserialize)]
pub struct EndpointParams {
    pub host: String,
    pub port: i64,
    pub socket: Option<String>,
}

/// `default_port` is what `port` is when not given.
pub fn params(default_port: i64, host_doc: &'static str, port_doc: &'static str) -> Vec<ParamSpec> {
    vec![
        ParamSpec::string("host", "127.0.0.1", host_doc),
        ParamSpec::int("port", default_port, port_doc).range(0.0, 65535.0),
        ParamSpec::string("socket", "", "a UNIX socket path, instead of host and port").unset(),
    ]
}

/// A socket and a port other than the default: which one was meant?
pub fn problems(p: &EndpointParams, default_port: i64) -> Vec<ParamProblem> {
    if p.socket.is_some() && p.port != default_port {
        return vec![ParamProblem::new(
            "socket",
            "is given together with port: give one of them",
        )];
    }
    Vec::new()
}

impl EndpointParams {
    pub fn endpoint(&self) -> Endpoint {
        match &self.socket {
            Some(path) => Endpoint::Unix(path.into()),
            None => Endpoint::Tcp {
                host: self.host.clone(),
                port: self.port as u16,
            },
        }
    }
}
