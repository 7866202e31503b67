//! The `host` / `port` / `socket` parameters both DV nodes take.

use flowgrasp_dv_protocol::server::Endpoint;
use flowgrasp_engine::spec::{ParamProblem, ParamSpec};

#[derive(serde::Deserialize)]
pub struct EndpointParams {
    pub host: String,
    pub port: Option<i64>,
    pub socket: Option<String>,
}

pub fn params(host_doc: &'static str, port_doc: &'static str) -> Vec<ParamSpec> {
    vec![
        ParamSpec::string("host", "127.0.0.1", host_doc),
        ParamSpec::int("port", 0, port_doc).range(0.0, 65535.0).unset(),
        ParamSpec::string(
            "socket",
            "",
            "UNIX socket path instead of host and port",
        )
        .unset(),
    ]
}

/// Exactly one of `port` and `socket`.
pub fn problems(p: &EndpointParams) -> Vec<ParamProblem> {
    match (&p.port, &p.socket) {
        (Some(_), Some(_)) => vec![ParamProblem::new(
            "socket",
            "is given together with port: give one of them",
        )],
        (None, None) => vec![ParamProblem::new(
            "port",
            "is missing: give port (TCP, with host) or socket (a UNIX socket path)",
        )],
        _ => Vec::new(),
    }
}

impl EndpointParams {
    pub fn endpoint(&self) -> Endpoint {
        match (&self.socket, self.port) {
            (Some(path), _) => Endpoint::Unix(path.into()),
            (None, port) => Endpoint::Tcp {
                host: self.host.clone(),
                port: port.unwrap_or(0) as u16,
            },
        }
    }
}
