//! One RTDE client connection: setup requests answered on the reading thread, the output
//! stream written by a second thread from the controller's snapshots at each recipe's
//! frequency. Malformed packages get a text message ('M', error level) and are logged;
//! only a header whose size cannot be framed ends the connection.

use super::controller::ToWorld;
use super::snapshot::Snapshot;
use super::version::ControllerVersion;
use flowgrasp_ur_protocol::rtde::{
    ClientRequest, ControllerReply, FrameDecoder, IN_USE, MessageLevel, NOT_FOUND, Package, Recipe,
    WireType, input_type, output_type,
};
use std::collections::HashMap;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::mpsc::{Sender, sync_channel};
use std::sync::{Arc, Mutex, PoisonError};

/// Which connection holds each input variable.
pub type InputOwners = Arc<Mutex<HashMap<String, u64>>>;

/// Snapshots a stream may fall behind by before it loses samples.
const STREAM_BACKLOG: usize = 64;

/// Version 1 streams at a fixed rate (it has no frequency in its setup).
const V1_FREQUENCY: f64 = 125.0;

struct Session {
    protocol: u16,
    outputs: Vec<(Recipe, f64)>,
    inputs: Vec<Recipe>,
    started: bool,
}

/// Whether a stream at `frequency` sends at controller tick `tick` (500 Hz ticks).
fn due(tick: u64, frequency: f64) -> bool {
    let count = |k: u64| (k as f64 * frequency / 500.0).floor() as u64;
    tick == 0 || count(tick) > count(tick - 1)
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

pub struct RtdeConnection {
    conn: u64,
    peer: String,
    to_world: Sender<ToWorld>,
    owners: InputOwners,
    version: ControllerVersion,
    session: Arc<Mutex<Session>>,
    writer: Arc<Mutex<TcpStream>>,
    subscribed: bool,
}

impl RtdeConnection {
    pub fn serve(
        stream: TcpStream,
        conn: u64,
        to_world: Sender<ToWorld>,
        owners: InputOwners,
        version: ControllerVersion,
    ) {
        let peer = stream.peer_addr().map_or("?".into(), |a| a.to_string());
        let Ok(write_half) = stream.try_clone() else {
            return;
        };
        let _ = stream.set_nodelay(true);
        let mut c = RtdeConnection {
            conn,
            peer,
            to_world,
            owners,
            version,
            session: Arc::new(Mutex::new(Session {
                protocol: 1,
                outputs: Vec::new(),
                inputs: Vec::new(),
                started: false,
            })),
            writer: Arc::new(Mutex::new(write_half)),
            subscribed: false,
        };
        c.read_loop(stream);
        let held_inputs = {
            let mut owners = lock(&c.owners);
            let before = owners.len();
            owners.retain(|_, owner| *owner != conn);
            owners.len() < before
        };
        if let Ok(w) = lock(&c.writer).try_clone() {
            let _ = w.shutdown(std::net::Shutdown::Both);
        }
        let _ = c.to_world.send(ToWorld::Disconnected {
            conn,
            held_inputs,
            service: "rtde".into(),
        });
    }

    fn read_loop(&mut self, mut stream: TcpStream) {
        let mut decoder = FrameDecoder::default();
        let mut buf = [0u8; 4096];
        loop {
            let n = match stream.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => n,
            };
            decoder.push(&buf[..n]);
            loop {
                match decoder.next_package() {
                    Ok(Some(p)) => self.package(&p),
                    Ok(None) => break,
                    Err(e) => {
                        self.error(format!("{e}; closing the connection"));
                        return;
                    }
                }
            }
        }
        if let (pending @ 1.., size) = decoder.pending() {
            let size = size.map_or("an incomplete header".into(), |s| format!("{s} announced"));
            let e = format!(
                "rtde client {} ({}): connection closed inside a package ({pending} bytes, {size})",
                self.conn, self.peer
            );
            let _ = self.to_world.send(ToWorld::ProtocolError(e));
        }
    }

    fn send(&self, reply: &ControllerReply) {
        let protocol = lock(&self.session).protocol;
        let _ = lock(&self.writer).write_all(&reply.encode(protocol));
    }

    /// Answers a bad request with an error message and logs it.
    fn error(&self, text: String) {
        self.send(&ControllerReply::Message {
            text: text.clone(),
            source: "RTDE".into(),
            level: MessageLevel::Error,
        });
        let e = format!("rtde client {} ({}): {text}", self.conn, self.peer);
        let _ = self.to_world.send(ToWorld::ProtocolError(e));
    }

    fn package(&mut self, p: &Package) {
        let protocol = lock(&self.session).protocol;
        match ClientRequest::decode(p, protocol) {
            Ok(request) => self.request(request),
            Err(e) => self.error(e.to_string()),
        }
    }

    fn request(&mut self, request: ClientRequest) {
        match request {
            ClientRequest::RequestProtocolVersion(v) => {
                let accepted = v == 1 || v == 2;
                if accepted {
                    lock(&self.session).protocol = v;
                }
                self.send(&ControllerReply::ProtocolVersion { accepted });
            }
            ClientRequest::GetControllerVersion => {
                let v = self.version;
                self.send(&ControllerReply::ControllerVersion {
                    major: v.major,
                    minor: v.minor,
                    bugfix: v.bugfix,
                    build: v.build,
                });
            }
            ClientRequest::SetupOutputs { frequency, names } => {
                self.setup_outputs(frequency, names)
            }
            ClientRequest::SetupInputs { names } => self.setup_inputs(names),
            ClientRequest::Start => {
                let accepted = {
                    let mut s = lock(&self.session);
                    s.started = !(s.outputs.is_empty() && s.inputs.is_empty());
                    s.started
                };
                if accepted && !self.subscribed {
                    self.subscribed = true;
                    self.start_stream();
                }
                self.send(&ControllerReply::Start { accepted });
                if !accepted {
                    self.error("start without any recipe set up".into());
                }
            }
            ClientRequest::Pause => {
                lock(&self.session).started = false;
                self.send(&ControllerReply::Pause { accepted: true });
            }
            ClientRequest::Data { recipe_id, body } => self.data(recipe_id, &body),
            ClientRequest::Message { text, source, .. } => {
                eprintln!(
                    "serve: rtde client {} message from {source}: {text}",
                    self.conn
                );
            }
        }
    }

    fn setup_outputs(&mut self, frequency: Option<f64>, names: Vec<String>) {
        let types: Vec<Option<WireType>> = names.iter().map(|n| output_type(n)).collect();
        let type_names = types
            .iter()
            .map(|t| t.map_or(NOT_FOUND, |t| t.name()).to_owned())
            .collect();
        let max = self.version.max_frequency();
        let frequency = frequency.unwrap_or(V1_FREQUENCY);
        let missing: Vec<&str> = names
            .iter()
            .zip(&types)
            .filter(|(_, t)| t.is_none())
            .map(|(n, _)| n.as_str())
            .collect();
        let mut s = lock(&self.session);
        let ok = missing.is_empty() && !names.is_empty() && frequency > 0.0 && frequency <= max;
        let recipe_id = if ok && s.outputs.len() < 255 {
            let id = s.outputs.len() as u8 + 1;
            let recipe = Recipe {
                id,
                names: names.clone(),
                types: types.into_iter().flatten().collect(),
            };
            // Version 1 has a single recipe per direction: the new one replaces it.
            if s.protocol < 2 {
                s.outputs.clear();
            }
            s.outputs.push((recipe, frequency));
            id
        } else {
            0
        };
        drop(s);
        self.send(&ControllerReply::SetupOutputs {
            recipe_id: Some(recipe_id),
            types: type_names,
        });
        if !missing.is_empty() {
            self.error(format!(
                "output setup: variables not found: {}",
                missing.join(", ")
            ));
        } else if !(frequency > 0.0 && frequency <= max) {
            self.error(format!(
                "output setup: frequency {frequency} Hz outside (0, {max}] Hz"
            ));
        }
    }

    fn setup_inputs(&mut self, names: Vec<String>) {
        let mut owners = lock(&self.owners);
        let types: Vec<String> = names
            .iter()
            .map(|n| match (input_type(n), owners.get(n)) {
                (None, _) => NOT_FOUND.to_owned(),
                (Some(_), Some(owner)) if *owner != self.conn => IN_USE.to_owned(),
                (Some(t), _) => t.name().to_owned(),
            })
            .collect();
        let ok = !names.is_empty() && types.iter().all(|t| t != NOT_FOUND && t != IN_USE);
        let mut s = lock(&self.session);
        let recipe_id = if ok && s.inputs.len() < 255 {
            for n in &names {
                owners.insert(n.clone(), self.conn);
            }
            if s.protocol < 2 {
                s.inputs.clear();
            }
            let id = s.inputs.len() as u8 + 1;
            s.inputs.push(Recipe {
                id,
                names: names.clone(),
                types: types
                    .iter()
                    .filter_map(|t| WireType::from_name(t))
                    .collect(),
            });
            id
        } else {
            0
        };
        drop(s);
        drop(owners);
        self.send(&ControllerReply::SetupInputs {
            recipe_id: Some(recipe_id),
            types: types.clone(),
        });
        if recipe_id == 0 {
            let refused: Vec<String> = names
                .iter()
                .zip(&types)
                .filter(|(_, t)| *t == NOT_FOUND || *t == IN_USE)
                .map(|(n, t)| format!("{n} ({t})"))
                .collect();
            self.error(format!("input setup refused: {}", refused.join(", ")));
        }
    }

    fn data(&mut self, recipe_id: Option<u8>, body: &[u8]) {
        let recipe = {
            let s = lock(&self.session);
            match recipe_id {
                Some(id) => s.inputs.iter().find(|r| r.id == id).cloned(),
                None => s.inputs.last().cloned(),
            }
        };
        let Some(recipe) = recipe else {
            let id = recipe_id.map_or("(version 1)".into(), |i| i.to_string());
            self.error(format!(
                "data package for input recipe {id}, which was never set up"
            ));
            return;
        };
        match recipe.decode(body) {
            Ok(values) => {
                let values = recipe.names.iter().cloned().zip(values).collect();
                let _ = self.to_world.send(ToWorld::Inputs {
                    conn: self.conn,
                    values,
                });
            }
            Err(e) => self.error(e.to_string()),
        }
    }

    /// The writing thread: every snapshot, each output recipe that is due.
    fn start_stream(&mut self) {
        let (tx, rx) = sync_channel::<Arc<Snapshot>>(STREAM_BACKLOG);
        if self.to_world.send(ToWorld::Subscribe(tx)).is_err() {
            return;
        }
        let session = self.session.clone();
        let writer = self.writer.clone();
        std::thread::spawn(move || {
            for snapshot in rx {
                let packages: Vec<u8> = {
                    let s = lock(&session);
                    if !s.started {
                        continue;
                    }
                    s.outputs
                        .iter()
                        .filter(|(_, f)| due(snapshot.tick, *f))
                        .flat_map(|(recipe, _)| {
                            let values: Vec<_> = recipe
                                .names
                                .iter()
                                .map(|n| snapshot.value(n).unwrap_or(WireType::Int32.zero()))
                                .collect();
                            let body = recipe.encode(&values).unwrap_or_default();
                            ControllerReply::Data {
                                recipe_id: Some(recipe.id),
                                body,
                            }
                            .encode(s.protocol)
                        })
                        .collect()
                };
                if !packages.is_empty() && lock(&writer).write_all(&packages).is_err() {
                    break;
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::due;

    #[test]
    fn streams_send_at_their_frequency_on_the_500_hz_ticks() {
        let count = |f: f64| (1..=500).filter(|k| due(*k, f)).count();
        assert_eq!(count(500.0), 500);
        assert_eq!(count(125.0), 125);
        assert_eq!(count(10.0), 10);
        assert_eq!(count(300.0), 300);
        assert!(due(4, 125.0) && !due(5, 125.0));
    }
}
