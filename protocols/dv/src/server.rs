//! Serving a DV network stream to several clients, as dv-processing's `NetworkWriter` does:
//! each client gets the stream description when it connects, then every packet sent from
//! then on. Each client has its own writer thread and queue, so a slow client never holds
//! the sender: one whose queue fills is disconnected (a gap it could not see otherwise).

use std::fmt;
use std::io::Write;
use std::net::{TcpListener, TcpStream};
#[cfg(unix)]
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Where a stream is served or read: a TCP address or a UNIX socket path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Endpoint {
    Tcp { host: String, port: u16 },
    Unix(PathBuf),
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Endpoint::Tcp { host, port } => write!(f, "{host}:{port}"),
            Endpoint::Unix(path) => write!(f, "unix:{}", path.display()),
        }
    }
}

/// A connected socket of either kind.
pub enum Socket {
    Tcp(TcpStream),
    #[cfg(unix)]
    Unix(UnixStream),
}

impl Endpoint {
    /// Connects once (no retry).
    pub fn connect(&self) -> std::io::Result<Socket> {
        match self {
            Endpoint::Tcp { host, port } => {
                let s = TcpStream::connect((host.as_str(), *port))?;
                s.set_nodelay(true)?;
                Ok(Socket::Tcp(s))
            }
            #[cfg(unix)]
            Endpoint::Unix(path) => Ok(Socket::Unix(UnixStream::connect(path)?)),
            #[cfg(not(unix))]
            Endpoint::Unix(_) => Err(std::io::Error::other("UNIX sockets need a UNIX system")),
        }
    }
}

impl Socket {
    pub fn try_clone(&self) -> std::io::Result<Socket> {
        Ok(match self {
            Socket::Tcp(s) => Socket::Tcp(s.try_clone()?),
            #[cfg(unix)]
            Socket::Unix(s) => Socket::Unix(s.try_clone()?),
        })
    }

    pub fn set_read_timeout(&self, timeout: Option<Duration>) -> std::io::Result<()> {
        match self {
            Socket::Tcp(s) => s.set_read_timeout(timeout),
            #[cfg(unix)]
            Socket::Unix(s) => s.set_read_timeout(timeout),
        }
    }

    /// Closes both directions, which also ends a read blocked on another handle.
    pub fn shutdown(&self) {
        let _ = match self {
            Socket::Tcp(s) => s.shutdown(std::net::Shutdown::Both),
            #[cfg(unix)]
            Socket::Unix(s) => s.shutdown(std::net::Shutdown::Both),
        };
    }
}

impl std::io::Read for Socket {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self {
            Socket::Tcp(s) => s.read(buf),
            #[cfg(unix)]
            Socket::Unix(s) => s.read(buf),
        }
    }
}

impl Write for Socket {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Socket::Tcp(s) => s.write(buf),
            #[cfg(unix)]
            Socket::Unix(s) => s.write(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Socket::Tcp(s) => s.flush(),
            #[cfg(unix)]
            Socket::Unix(s) => s.flush(),
        }
    }
}

enum Listener {
    Tcp(TcpListener),
    #[cfg(unix)]
    Unix(UnixListener),
}

impl Listener {
    fn accept(&self) -> std::io::Result<Socket> {
        match self {
            Listener::Tcp(l) => {
                let (s, _) = l.accept()?;
                s.set_nonblocking(false)?;
                s.set_nodelay(true)?;
                Ok(Socket::Tcp(s))
            }
            #[cfg(unix)]
            Listener::Unix(l) => {
                let (s, _) = l.accept()?;
                s.set_nonblocking(false)?;
                Ok(Socket::Unix(s))
            }
        }
    }
}

/// Packets a client may be behind before it is disconnected.
pub const CLIENT_QUEUE: usize = 4096;
/// How often the accepting thread looks for a new client (and for the stop).
const ACCEPT_POLL: Duration = Duration::from_millis(5);

/// What the server has done, for reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ServerStats {
    pub accepted: u64,
    /// Packets handed to the clients' queues, counted once per packet.
    pub packets: u64,
    /// Clients disconnected because their queue was full.
    pub too_slow: u64,
}

struct Client {
    queue: SyncSender<Arc<Vec<u8>>>,
    writer: JoinHandle<()>,
    alive: Arc<AtomicBool>,
}

#[derive(Default)]
struct Shared {
    clients: Mutex<Vec<Client>>,
    accepted: AtomicU64,
    stop: AtomicBool,
    /// At the end, how long a client's connection stays open after its last packet, ms.
    linger_ms: AtomicU64,
}

/// A listening DV stream server.
pub struct Server {
    shared: Arc<Shared>,
    acceptor: Option<JoinHandle<()>>,
    address: String,
    stats: ServerStats,
    unix_path: Option<PathBuf>,
}

impl Server {
    /// Listens on `endpoint` (TCP port 0: any free port, see [`Server::address`]). A UNIX
    /// socket path must not exist yet (as with dv-processing: the caller decides whether
    /// an old socket file may go).
    pub fn bind(endpoint: &Endpoint, description: Vec<u8>) -> Result<Server, String> {
        let (listener, address, unix_path) = match endpoint {
            Endpoint::Tcp { host, port } => {
                let l = TcpListener::bind((host.as_str(), *port))
                    .map_err(|e| format!("cannot listen on {endpoint}: {e}"))?;
                let address = l
                    .local_addr()
                    .map_or_else(|_| endpoint.to_string(), |a| a.to_string());
                (Listener::Tcp(l), address, None)
            }
            #[cfg(unix)]
            Endpoint::Unix(path) => {
                if path.exists() {
                    return Err(format!(
                        "cannot listen on {endpoint}: the path exists (remove it if it is an old socket)"
                    ));
                }
                let l = UnixListener::bind(path)
                    .map_err(|e| format!("cannot listen on {endpoint}: {e}"))?;
                (Listener::Unix(l), endpoint.to_string(), Some(path.clone()))
            }
            #[cfg(not(unix))]
            Endpoint::Unix(_) => return Err("UNIX sockets need a UNIX system".into()),
        };
        match &listener {
            Listener::Tcp(l) => l.set_nonblocking(true),
            #[cfg(unix)]
            Listener::Unix(l) => l.set_nonblocking(true),
        }
        .map_err(|e| format!("{endpoint}: {e}"))?;
        let shared = Arc::new(Shared::default());
        let description = Arc::new(description);
        let acceptor = {
            let shared = shared.clone();
            std::thread::Builder::new()
                .name("dv-accept".into())
                .spawn(move || accept_loop(&listener, &shared, &description))
                .map_err(|e| format!("cannot start the accepting thread: {e}"))?
        };
        Ok(Server {
            shared,
            acceptor: Some(acceptor),
            address,
            stats: ServerStats::default(),
            unix_path,
        })
    }

    /// The address served (`IP:PORT` with the port bound, or `unix:PATH`).
    pub fn address(&self) -> &str {
        &self.address
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        let mut clients = lock(&self.shared.clients);
        clients.retain(|c| c.alive.load(Ordering::Relaxed));
        clients.len()
    }

    pub fn stats(&self) -> ServerStats {
        ServerStats {
            accepted: self.shared.accepted.load(Ordering::Relaxed),
            ..self.stats
        }
    }

    /// Waits until at least `n` clients are connected, at most `limit`. Whether they are.
    pub fn wait_for_clients(&self, n: usize, limit: Duration) -> bool {
        let end = Instant::now() + limit;
        while self.clients() < n {
            if Instant::now() >= end {
                return false;
            }
            std::thread::sleep(ACCEPT_POLL);
        }
        true
    }

    /// Queues one framed packet for every connected client.
    pub fn send(&mut self, packet: Vec<u8>) {
        let packet = Arc::new(packet);
        let mut clients = lock(&self.shared.clients);
        let mut too_slow = 0;
        clients.retain(|c| {
            if !c.alive.load(Ordering::Relaxed) {
                return false;
            }
            match c.queue.try_send(packet.clone()) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) => {
                    too_slow += 1;
                    c.alive.store(false, Ordering::Relaxed);
                    false
                }
                Err(TrySendError::Disconnected(_)) => false,
            }
        });
        self.stats.too_slow += too_slow;
        self.stats.packets += 1;
    }

    /// Stops accepting, lets each client's writer send what is queued, then keeps each
    /// connection open until the client closes it or `linger` has passed: dv-processing's
    /// `NetworkReader` hands out nothing more once the socket is closed, so a reader must
    /// get time to take what it has received.
    pub fn close(mut self, linger: Duration) -> ServerStats {
        self.stop(linger);
        self.stats()
    }

    fn stop(&mut self, linger: Duration) {
        self.shared.stop.store(true, Ordering::Relaxed);
        self.shared
            .linger_ms
            .store(linger.as_millis() as u64, Ordering::Relaxed);
        if let Some(a) = self.acceptor.take() {
            let _ = a.join();
        }
        let clients = std::mem::take(&mut *lock(&self.shared.clients));
        // Dropping a queue's sender ends its writer after the queued packets and the linger;
        // all at once, so that the clients linger side by side.
        let writers: Vec<_> = clients
            .into_iter()
            .map(|c| {
                drop(c.queue);
                (c.writer, c.alive)
            })
            .collect();
        let end = Instant::now() + linger + Duration::from_secs(1);
        for (writer, alive) in writers {
            while !writer.is_finished() && Instant::now() < end {
                std::thread::sleep(Duration::from_millis(1));
            }
            alive.store(false, Ordering::Relaxed);
            if writer.is_finished() {
                let _ = writer.join();
            }
        }
        if let Some(path) = self.unix_path.take() {
            let _ = std::fs::remove_file(path);
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if self.acceptor.is_some() {
            self.stop(Duration::ZERO);
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn accept_loop(listener: &Listener, shared: &Arc<Shared>, description: &Arc<Vec<u8>>) {
    while !shared.stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok(socket) => {
                let (queue, packets) = sync_channel(CLIENT_QUEUE);
                let alive = Arc::new(AtomicBool::new(true));
                let writer = {
                    let (alive, description) = (alive.clone(), description.clone());
                    let shared = shared.clone();
                    std::thread::Builder::new()
                        .name("dv-client".into())
                        .spawn(move || write_loop(socket, &description, &packets, &alive, &shared))
                };
                if let Ok(writer) = writer {
                    shared.accepted.fetch_add(1, Ordering::Relaxed);
                    lock(&shared.clients).push(Client {
                        queue,
                        writer,
                        alive,
                    });
                }
            }
            Err(_) => std::thread::sleep(ACCEPT_POLL),
        }
    }
}

/// One client: the description, then each queued packet, until the queue closes, the
/// client goes away or the server gives up on it; after the last packet, the linger.
fn write_loop(
    mut socket: Socket,
    description: &[u8],
    packets: &Receiver<Arc<Vec<u8>>>,
    alive: &AtomicBool,
    shared: &Shared,
) {
    let mut ok = socket.write_all(description).is_ok();
    let mut ended = false;
    while ok {
        let Ok(packet) = packets.recv() else {
            ended = true;
            break;
        };
        if !alive.load(Ordering::Relaxed) {
            break;
        }
        ok = socket.write_all(&packet).is_ok();
    }
    if ended && alive.load(Ordering::Relaxed) {
        let linger = Duration::from_millis(shared.linger_ms.load(Ordering::Relaxed));
        wait_for_close(&mut socket, linger);
    }
    alive.store(false, Ordering::Relaxed);
    socket.shutdown();
}

/// Reads (and drops) what the client sends until it closes or `linger` has passed.
fn wait_for_close(socket: &mut Socket, linger: Duration) {
    use std::io::Read;
    let end = Instant::now() + linger;
    let mut scratch = [0u8; 256];
    loop {
        let left = end.saturating_duration_since(Instant::now());
        if left.is_zero() || socket.set_read_timeout(Some(left)).is_err() {
            return;
        }
        match socket.read(&mut scratch) {
            Ok(0) => return,
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Compression;
    use crate::net::{StreamReader, event_description, event_packet};
    use flowgrasp_engine::{Event, Resolution};

    #[test]
    fn every_client_gets_the_description_and_the_packets_sent_after_it_connected() {
        let endpoint = Endpoint::Tcp {
            host: "127.0.0.1".into(),
            port: 0,
        };
        let mut server = Server::bind(
            &endpoint,
            event_description(Compression::Lz4, Resolution::DAVIS346),
        )
        .unwrap();
        let port: u16 = server
            .address()
            .rsplit(':')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let at = Endpoint::Tcp {
            host: "127.0.0.1".into(),
            port,
        };
        let readers: Vec<_> = (0..2)
            .map(|_| {
                let socket = at.connect().unwrap();
                std::thread::spawn(move || {
                    let mut reader = StreamReader::new(socket).unwrap();
                    let mut out = Vec::new();
                    while reader.next(&mut out).unwrap().is_some() {}
                    out
                })
            })
            .collect();
        assert!(server.wait_for_clients(2, Duration::from_secs(5)));
        let mut plain = Vec::new();
        let events: Vec<Event> = (0..10).map(|i| Event::new(i, i as u16, 1, true)).collect();
        for chunk in events.chunks(3) {
            server.send(event_packet(Compression::Lz4, chunk, &mut plain).unwrap());
        }
        // The readers read until the connection closes: a short linger.
        let stats = server.close(Duration::from_millis(200));
        assert_eq!((stats.accepted, stats.packets, stats.too_slow), (2, 4, 0));
        for r in readers {
            assert_eq!(r.join().unwrap(), events);
        }
    }
}
