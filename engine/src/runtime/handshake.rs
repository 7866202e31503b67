//! Start-up of a cluster run, before timely takes the sockets over.
//!
//! Every process connects to every other one, as timely's own `create_sockets` does (process
//! i dials the processes below it and accepts those above), but within a deadline, and the
//! two ends of each connection swap a hello first: graph hash, worker and process counts.
//! Left to timely, processes started with different `-w` panic (worker indices out of
//! bounds), processes running different graphs mix their outputs with exit 0, and a process
//! alone waits forever. The connected sockets then go to timely unchanged
//! (`initialize_networking_from_sockets`), so the hello is the only extra traffic.

use super::{Cluster, RunError};
use std::io::{ErrorKind, Read, Write};
use std::net::{TcpListener, TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// What a process says about itself when it meets another.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Hello {
    pub process: usize,
    pub processes: usize,
    pub workers: usize,
    pub graph_hash: u64,
}

/// Marks a flowgrasp hello (version 1), so that a stray connection is told apart.
const MAGIC: [u8; 8] = *b"FGHELLO1";
const HELLO_LEN: usize = 8 + 4 * 8;
/// Pause between attempts to reach a peer that is not listening yet.
const RETRY: Duration = Duration::from_millis(100);
/// Pause between polls of the listener.
const POLL: Duration = Duration::from_millis(20);
/// How long an accepted connection may take to say hello: a peer sends it as soon as it is
/// connected, so a silent one (not flowgrasp) must not hold up the processes behind it.
const HELLO_WAIT: Duration = Duration::from_secs(5);

impl Hello {
    fn encode(&self) -> [u8; HELLO_LEN] {
        let mut bytes = [0u8; HELLO_LEN];
        bytes[..8].copy_from_slice(&MAGIC);
        let fields = [
            self.process as u64,
            self.processes as u64,
            self.workers as u64,
            self.graph_hash,
        ];
        for (chunk, value) in bytes[8..].chunks_exact_mut(8).zip(fields) {
            chunk.copy_from_slice(&value.to_be_bytes());
        }
        bytes
    }

    /// `None` when the bytes are not a flowgrasp hello.
    fn decode(bytes: &[u8; HELLO_LEN]) -> Option<Hello> {
        if bytes[..8] != MAGIC {
            return None;
        }
        let field = |i: usize| {
            let mut word = [0u8; 8];
            word.copy_from_slice(&bytes[8 + 8 * i..16 + 8 * i]);
            u64::from_be_bytes(word)
        };
        Some(Hello {
            process: usize::try_from(field(0)).ok()?,
            processes: usize::try_from(field(1)).ok()?,
            workers: usize::try_from(field(2)).ok()?,
            graph_hash: field(3),
        })
    }
}

/// Connects this process to every other one of `cluster` and checks that they all run the
/// same graph on as many workers. Returns one socket per process, in process order, `None`
/// for this one (the form timely takes).
pub fn connect(cluster: &Cluster, me: Hello) -> Result<Vec<Option<TcpStream>>, RunError> {
    if me.process >= cluster.hosts.len() {
        return Err(RunError::Mismatch(format!(
            "process {} is not below the {} hosts",
            me.process,
            cluster.hosts.len()
        )));
    }
    let deadline = Instant::now() + cluster.connect_timeout;
    let peers = Peers {
        cluster,
        me,
        deadline,
    };
    // Listen before dialling, so that the processes above find this one while it dials.
    let listener = TcpListener::bind(&cluster.hosts[me.process]).map_err(|e| {
        RunError::Failed(format!(
            "process {} cannot listen on {}: {e}",
            me.process, cluster.hosts[me.process]
        ))
    })?;
    let mut sockets: Vec<Option<TcpStream>> = Vec::with_capacity(cluster.hosts.len());
    for process in 0..me.process {
        sockets.push(Some(peers.dial(process)?));
    }
    sockets.push(None);
    sockets.extend(peers.accept_all(&listener)?.into_iter().map(Some));
    for socket in sockets.iter().flatten() {
        // Back to plain blocking sockets: timely's network threads expect them.
        let restored = socket
            .set_read_timeout(None)
            .and_then(|_| socket.set_write_timeout(None))
            .and_then(|_| socket.set_nonblocking(false))
            .and_then(|_| socket.set_nodelay(true));
        restored.map_err(|e| RunError::Failed(format!("cluster socket: {e}")))?;
    }
    Ok(sockets)
}

struct Peers<'a> {
    cluster: &'a Cluster,
    me: Hello,
    deadline: Instant,
}

impl Peers<'_> {
    /// `process N (HOST)`, as messages name a process.
    fn name(&self, process: usize) -> String {
        match self.cluster.hosts.get(process) {
            Some(host) => format!("process {process} ({host})"),
            None => format!("process {process}"),
        }
    }

    fn timeout(&self) -> String {
        format!("{} s", self.cluster.connect_timeout.as_secs_f64())
    }

    fn remaining(&self) -> Option<Duration> {
        self.deadline
            .checked_duration_since(Instant::now())
            .filter(|d| !d.is_zero())
    }

    /// Dials `process` until it answers or the deadline passes, then swaps hellos (ours first).
    fn dial(&self, process: usize) -> Result<TcpStream, RunError> {
        let host = &self.cluster.hosts[process];
        let mut stream = loop {
            let attempt = self.remaining().ok_or_else(|| {
                RunError::Failed(format!(
                    "cannot reach {} within {}",
                    self.name(process),
                    self.timeout()
                ))
            })?;
            match connect_once(host, attempt) {
                Ok(stream) => break stream,
                Err(e) if self.remaining().is_some_and(|r| r > RETRY) => {
                    tracing::debug!("{}: {e}; retrying", self.name(process));
                    std::thread::sleep(RETRY);
                }
                Err(e) => {
                    return Err(RunError::Failed(format!(
                        "cannot reach {} within {}: {e}",
                        self.name(process),
                        self.timeout()
                    )));
                }
            }
        };
        self.send_hello(&mut stream, process)?;
        // The peer may still be dialling the processes below it: wait up to the deadline.
        let wait = self.remaining().unwrap_or(Duration::from_millis(1));
        let theirs = self.read_hello(&mut stream, process, wait, &self.timeout())?;
        self.compare(theirs, Some(process))?;
        Ok(stream)
    }

    /// Accepts the processes above this one, in whatever order they come, each answered with
    /// our hello after theirs. A connection that is not a flowgrasp hello is dropped.
    fn accept_all(&self, listener: &TcpListener) -> Result<Vec<TcpStream>, RunError> {
        let above = self.cluster.hosts.len() - self.me.process - 1;
        let mut accepted: Vec<Option<TcpStream>> = (0..above).map(|_| None).collect();
        listener
            .set_nonblocking(true)
            .map_err(|e| RunError::Failed(format!("cluster listener: {e}")))?;
        while accepted.iter().any(Option::is_none) {
            let mut stream = match listener.accept() {
                Ok((stream, _)) => stream,
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    if self.remaining().is_none() {
                        return Err(self.not_connected(&accepted));
                    }
                    std::thread::sleep(POLL);
                    continue;
                }
                Err(e) => return Err(RunError::Failed(format!("cluster listener: {e}"))),
            };
            let unset = stream.set_nonblocking(false);
            unset.map_err(|e| RunError::Failed(format!("cluster socket: {e}")))?;
            let wait = self
                .remaining()
                .map_or(Duration::from_millis(1), |r| r.min(HELLO_WAIT));
            let limit = format!("{} s", wait.as_secs_f64());
            let theirs = match self.read_hello(&mut stream, usize::MAX, wait, &limit) {
                Ok(hello) => hello,
                Err(RunError::Failed(e)) => {
                    tracing::warn!("{e}: connection ignored");
                    continue;
                }
                Err(refused) => return Err(refused),
            };
            self.send_hello(&mut stream, theirs.process)?;
            self.compare(theirs, None)?;
            let slot = theirs.process - self.me.process - 1;
            if accepted[slot].is_some() {
                return Err(RunError::Mismatch(format!(
                    "two processes started as process {}",
                    theirs.process
                )));
            }
            accepted[slot] = Some(stream);
        }
        Ok(accepted.into_iter().flatten().collect())
    }

    fn not_connected(&self, accepted: &[Option<TcpStream>]) -> RunError {
        let missing: Vec<String> = accepted
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_none())
            .map(|(slot, _)| self.name(self.me.process + 1 + slot))
            .collect();
        RunError::Failed(format!(
            "{} did not connect to process {} within {}",
            missing.join(", "),
            self.me.process,
            self.timeout()
        ))
    }

    fn send_hello(&self, stream: &mut TcpStream, peer: usize) -> Result<(), RunError> {
        let timeout = self.remaining().unwrap_or(Duration::from_millis(1));
        stream
            .set_write_timeout(Some(timeout))
            .and_then(|_| stream.write_all(&self.me.encode()))
            .map_err(|e| RunError::Failed(format!("{}: start-up: {e}", self.peer_name(peer))))
    }

    /// Reads the peer's hello within `wait` (`limit` says how long that is, for the
    /// message). `peer` is `usize::MAX` when not known yet.
    fn read_hello(
        &self,
        stream: &mut TcpStream,
        peer: usize,
        wait: Duration,
        limit: &str,
    ) -> Result<Hello, RunError> {
        let mut bytes = [0u8; HELLO_LEN];
        let read = stream
            .set_read_timeout(Some(wait))
            .and_then(|_| stream.read_exact(&mut bytes));
        let who = || match stream.peer_addr() {
            Ok(addr) if peer == usize::MAX => format!("a connection from {addr}"),
            _ => self.peer_name(peer),
        };
        match read {
            Ok(()) => Hello::decode(&bytes)
                .ok_or_else(|| RunError::Failed(format!("{}: not a flowgrasp process", who()))),
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => Err(
                RunError::Failed(format!("{}: no answer within {limit}", who())),
            ),
            Err(e) => Err(RunError::Failed(format!("{}: start-up: {e}", who()))),
        }
    }

    fn peer_name(&self, peer: usize) -> String {
        if peer == usize::MAX {
            "a connection".to_owned()
        } else {
            self.name(peer)
        }
    }

    /// Refuses a peer that runs another graph, on another worker count or cluster size, or
    /// that is not the process it should be. Both ends build the same line: the processes in
    /// index order, each with its own values.
    fn compare(&self, theirs: Hello, expected: Option<usize>) -> Result<(), RunError> {
        let me = self.me;
        let unexpected = match expected {
            Some(p) => theirs.process != p,
            None => theirs.process <= me.process || theirs.process >= me.processes,
        };
        if unexpected && theirs.processes == me.processes {
            let met = match expected {
                Some(p) => format!("{} answered as process {}", self.name(p), theirs.process),
                None => format!(
                    "a process that says it is process {} dialled process {}",
                    theirs.process, me.process
                ),
            };
            return Err(RunError::Mismatch(format!(
                "{met} (are the hosts files the same?)"
            )));
        }
        let (low, high) = if theirs.process < me.process {
            (theirs, me)
        } else {
            (me, theirs)
        };
        let mut differences = Vec::new();
        if low.graph_hash != high.graph_hash {
            differences.push(format!(
                "graph hash {:016x} and {:016x}",
                low.graph_hash, high.graph_hash
            ));
        }
        if low.workers != high.workers {
            differences.push(format!("-w {} and {}", low.workers, high.workers));
        }
        if low.processes != high.processes {
            differences.push(format!(
                "--processes {} and {}",
                low.processes, high.processes
            ));
        }
        if differences.is_empty() {
            return Ok(());
        }
        Err(RunError::Mismatch(format!(
            "cluster mismatch between {} and {}: {}",
            self.name(low.process),
            self.name(high.process),
            differences.join(", ")
        )))
    }
}

/// One attempt at every address `host` resolves to, each bounded by `timeout`.
fn connect_once(host: &str, timeout: Duration) -> std::io::Result<TcpStream> {
    let mut last = None;
    for addr in host.to_socket_addrs()? {
        match TcpStream::connect_timeout(&addr, timeout) {
            Ok(stream) => return Ok(stream),
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::new(ErrorKind::NotFound, "no address")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hello_reads_back_and_a_stray_one_is_refused() {
        let hello = Hello {
            process: 2,
            processes: 3,
            workers: 4,
            graph_hash: 0x0123_4567_89ab_cdef,
        };
        let bytes = hello.encode();
        assert_eq!(Hello::decode(&bytes), Some(hello));
        let mut stray = bytes;
        stray[0] = b'G';
        assert_eq!(Hello::decode(&stray), None);
    }

    fn peers(cluster: &Cluster, me: Hello) -> Peers<'_> {
        Peers {
            cluster,
            me,
            deadline: Instant::now(),
        }
    }

    #[test]
    fn both_ends_of_a_mismatch_name_it_alike_and_a_wrong_index_is_refused() {
        let cluster = |process| Cluster {
            process,
            hosts: vec!["h0:1".into(), "h1:2".into(), "h2:3".into()],
            connect_timeout: Duration::from_secs(1),
        };
        let hello = |process, workers, graph_hash| Hello {
            process,
            processes: 3,
            workers,
            graph_hash,
        };
        let (zero, two) = (hello(0, 2, 0xa), hello(2, 1, 0xb));
        let (c0, c2) = (cluster(0), cluster(2));
        let line = "cluster mismatch between process 0 (h0:1) and process 2 (h2:3): \
                    graph hash 000000000000000a and 000000000000000b, -w 2 and 1";
        let at_zero = peers(&c0, zero).compare(two, None);
        let at_two = peers(&c2, two).compare(zero, Some(0));
        assert_eq!(at_zero, Err(RunError::Mismatch(line.into())));
        assert_eq!(at_two, Err(RunError::Mismatch(line.into())));
        let same = hello(2, 2, 0xa);
        assert_eq!(peers(&c0, zero).compare(same, None), Ok(()));
        assert_eq!(
            peers(&c2, same).compare(hello(1, 2, 0xa), Some(0)),
            Err(RunError::Mismatch(
                "process 0 (h0:1) answered as process 1 (are the hosts files the same?)".into()
            ))
        );
        assert_eq!(
            peers(&c2, same).compare(hello(0, 2, 0xa), None),
            Err(RunError::Mismatch(
                "a process that says it is process 0 dialled process 2 (are the hosts files the same?)"
                    .into()
            ))
        );
    }
}
