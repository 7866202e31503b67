//! `camera.dv`'s connection: a thread that connects, reads the stream packet by packet with
//! blocking reads and hands each packet to the source over a channel, so that the worker
//! never blocks on the socket and a stalled stream is seen by the source's clock.

use flowgrasp_dv_protocol::net::{PacketError, StreamReader};
use flowgrasp_dv_protocol::server::{Endpoint, Socket};
use flowgrasp_engine::{Event, Resolution};
use std::io::BufReader;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub enum Message {
    /// A connection is up and its description read.
    Connected {
        resolution: Option<Resolution>,
    },
    Packet(Vec<Event>),
    /// A bad packet; `events` are those of the packet before the fault.
    Fault {
        error: PacketError,
        events: Vec<Event>,
    },
    /// The server closed the connection between two packets.
    Closed,
    /// No connection could be made (or its description was bad): the link has stopped.
    Failed(String),
}

/// How long between connection attempts.
const RETRY: Duration = Duration::from_millis(50);

/// The reading thread and a handle on its socket, closed on drop to end a blocked read.
pub struct Link {
    pub messages: Receiver<Message>,
    socket: Arc<Mutex<Option<Socket>>>,
}

impl Link {
    /// Starts reading `endpoint`. Connecting is tried for `connect_timeout`; with
    /// `reconnect`, again (as long) after each close or broken connection.
    pub fn start(endpoint: Endpoint, connect_timeout: Duration, reconnect: bool) -> Link {
        let (tx, messages) = channel();
        let socket = Arc::new(Mutex::new(None));
        let held = socket.clone();
        let spawned = std::thread::Builder::new()
            .name("camera.dv".into())
            .spawn(move || run(&endpoint, connect_timeout, reconnect, &tx, &held));
        if let Err(e) = spawned {
            let (tx, rx) = channel();
            let _ = tx.send(Message::Failed(format!("cannot start its thread: {e}")));
            return Link {
                messages: rx,
                socket,
            };
        }
        Link { messages, socket }
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        if let Some(s) = lock(&self.socket).as_ref() {
            s.shutdown();
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn run(
    endpoint: &Endpoint,
    connect_timeout: Duration,
    reconnect: bool,
    tx: &Sender<Message>,
    held: &Mutex<Option<Socket>>,
) {
    loop {
        let socket = match connect(endpoint, connect_timeout) {
            Ok(s) => s,
            Err(e) => {
                let _ = tx.send(Message::Failed(e));
                return;
            }
        };
        let Ok(handle) = socket.try_clone() else {
            let _ = tx.send(Message::Failed(format!(
                "{endpoint}: cannot clone the socket"
            )));
            return;
        };
        // A server that accepts but never describes its stream must not hold us forever.
        let described_by = Instant::now() + connect_timeout;
        let _ = handle.set_read_timeout(Some(connect_timeout.max(Duration::from_millis(1))));
        let described = StreamReader::new(BufReader::with_capacity(1 << 16, socket));
        let _ = handle.set_read_timeout(None);
        *lock(held) = Some(handle);
        let mut reader = match described {
            Ok(r) => r,
            Err(_) if Instant::now() >= described_by => {
                let _ = tx.send(Message::Failed(format!(
                    "{endpoint}: connected, but no stream description came within {} ms (connect_timeout_ms)",
                    connect_timeout.as_millis()
                )));
                return;
            }
            Err(e) => {
                let _ = tx.send(Message::Failed(format!("{endpoint}: {e}")));
                return;
            }
        };
        if tx
            .send(Message::Connected {
                resolution: reader.resolution(),
            })
            .is_err()
        {
            return;
        }
        loop {
            let mut events = Vec::new();
            let message = match reader.next(&mut events) {
                Ok(Some(_)) => Message::Packet(events),
                Ok(None) => Message::Closed,
                Err(error) => {
                    let resync = error.resync;
                    let message = Message::Fault { error, events };
                    if tx.send(message).is_err() || !resync {
                        break;
                    }
                    continue;
                }
            };
            let closed = matches!(message, Message::Closed);
            if tx.send(message).is_err() {
                return;
            }
            if closed {
                break;
            }
        }
        if !reconnect {
            return;
        }
    }
}

/// Connects, trying again until `timeout` has passed (the server may start later).
fn connect(endpoint: &Endpoint, timeout: Duration) -> Result<Socket, String> {
    let end = Instant::now() + timeout;
    loop {
        match endpoint.connect() {
            Ok(s) => return Ok(s),
            Err(e) if Instant::now() >= end => {
                return Err(format!(
                    "cannot connect to {endpoint}: {e} (tried for {} ms, connect_timeout_ms)",
                    timeout.as_millis()
                ));
            }
            Err(_) => std::thread::sleep(RETRY),
        }
    }
}
