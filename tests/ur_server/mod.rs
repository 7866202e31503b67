//! Helpers of the served-controller tests: `flowgrasp sim serve` as a child process (ready
//! when it prints its listening line, shut down through the dashboard, killed on drop),
//! its report and tick trace, a raw RTDE client and line clients for the text ports.
#![allow(dead_code)]

use flowgrasp_ur_protocol::rtde::{ClientRequest, ControllerReply, FrameDecoder};
use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU16, Ordering};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

/// Safety bound on every served session (the tests shut it down long before).
const SERVE_LIMIT_S: &str = "120";

pub struct Server {
    child: Child,
    pub base: u16,
    pub dir: tempfile::TempDir,
    stderr: Receiver<String>,
    pub log: Vec<String>,
}

/// A ports base no other test of this process uses (ports base..base+5), varied by
/// process so parallel test binaries rarely meet.
pub fn fresh_base() -> u16 {
    static NEXT: AtomicU16 = AtomicU16::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    20_000 + ((std::process::id() % 3000) as u16 * 10 + n * 7) % 30_000
}

impl Server {
    /// Starts a server on `base` (`None`: the standard ports, waiting up to 60 s while
    /// another session holds them); fresh bases are tried again when one is taken.
    pub fn start(base: Option<u16>, extra: &[&str]) -> Server {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let b = base.unwrap_or(29_999);
            match Server::try_start(b, extra) {
                Ok(s) => return s,
                Err(e) if e.contains("Address already in use") && Instant::now() < deadline => {
                    if base.is_some() {
                        return Server::start(Some(fresh_base()), extra);
                    }
                    std::thread::sleep(Duration::from_millis(500));
                }
                Err(e) => panic!("flowgrasp sim serve did not start: {e}"),
            }
        }
    }

    fn try_start(base: u16, extra: &[&str]) -> Result<Server, String> {
        let dir = tempfile::tempdir().expect("temp dir");
        let base_arg = base.to_string();
        let mut args = vec![
            "sim",
            "serve",
            "--ports-base",
            &base_arg,
            "--duration-s",
            SERVE_LIMIT_S,
        ];
        let report = dir.path().join("report.json");
        let trace = dir.path().join("trace.csv");
        let (report_s, trace_s) = (
            report.to_string_lossy().into_owned(),
            trace.to_string_lossy().into_owned(),
        );
        args.extend(["--report", &report_s, "--trace", &trace_s]);
        args.extend(extra);
        let mut child = Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
            .args(&args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn flowgrasp");
        let stderr = child.stderr.take().expect("stderr piped");
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut log = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let wait = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(wait) {
                Ok(line) => {
                    let ready = line.starts_with("serve: listening");
                    log.push(line);
                    if ready {
                        return Ok(Server {
                            child,
                            base,
                            dir,
                            stderr: rx,
                            log,
                        });
                    }
                }
                Err(_) => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(log.join("\n"));
                }
            }
        }
    }

    /// The server's process id (to pause it: a stalled controller).
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    pub fn port(&self, standard: u16) -> u16 {
        self.base + (standard - 29_999)
    }

    pub fn report_path(&self) -> PathBuf {
        self.dir.path().join("report.json")
    }

    /// The log lines printed so far.
    pub fn drain_log(&mut self) -> &[String] {
        while let Ok(line) = self.stderr.try_recv() {
            self.log.push(line);
        }
        &self.log
    }

    /// `shutdown` on the dashboard; the exit status, the report and the trace.
    pub fn shutdown(mut self) -> Finished {
        let mut d = LineClient::dashboard(self.port(29_999));
        let answer = d.ask("shutdown");
        assert_eq!(answer, "Shutting down", "{:?}", self.drain_log());
        let deadline = Instant::now() + Duration::from_secs(20);
        let status = loop {
            if let Some(status) = self.child.try_wait().expect("wait") {
                break status;
            }
            assert!(
                Instant::now() < deadline,
                "the server did not stop after shutdown"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        // The rest of the log (the reader thread ends with the process).
        while let Ok(line) = self.stderr.recv_timeout(Duration::from_secs(2)) {
            self.log.push(line);
        }
        let report: Value = serde_json::from_str(
            &std::fs::read_to_string(self.report_path()).expect("the report was written"),
        )
        .expect("report JSON");
        let trace = Trace::read(&self.dir.path().join("trace.csv"));
        Finished {
            code: status.code(),
            report,
            trace,
            log: std::mem::take(&mut self.log),
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub struct Finished {
    pub code: Option<i32>,
    pub report: Value,
    pub trace: Trace,
    pub log: Vec<String>,
}

impl Finished {
    pub fn logged(&self, text: &str) -> bool {
        self.log.iter().any(|l| l.contains(text))
    }
}

/// The served state of every tick: time (us), joints, TCP pose.
pub struct Trace {
    pub rows: Vec<(u64, [f64; 6], [f64; 6])>,
}

impl Trace {
    fn read(path: &Path) -> Trace {
        let text = std::fs::read_to_string(path).expect("the trace was written");
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t_us,q0,q1,q2,q3,q4,q5,x,y,z,rx,ry,rz"));
        let rows = lines
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
                assert_eq!(v.len(), 13, "{l}");
                (
                    v[0] as u64,
                    std::array::from_fn(|i| v[1 + i]),
                    std::array::from_fn(|i| v[7 + i]),
                )
            })
            .collect();
        Trace { rows }
    }

    /// The row of time `t_us`.
    pub fn at(&self, t_us: u64) -> Option<&(u64, [f64; 6], [f64; 6])> {
        self.rows
            .binary_search_by_key(&t_us, |r| r.0)
            .ok()
            .map(|i| &self.rows[i])
    }
}

/// A client of a line protocol (dashboard, script ports).
pub struct LineClient {
    reader: BufReader<TcpStream>,
    writer: TcpStream,
}

impl LineClient {
    pub fn connect(port: u16) -> LineClient {
        let stream = TcpStream::connect(("127.0.0.1", port)).expect("connect");
        stream
            .set_read_timeout(Some(Duration::from_secs(5)))
            .expect("timeout");
        LineClient {
            writer: stream.try_clone().expect("clone"),
            reader: BufReader::new(stream),
        }
    }

    /// Connects to the dashboard and checks the greeting.
    pub fn dashboard(port: u16) -> LineClient {
        let mut c = LineClient::connect(port);
        assert_eq!(c.line(), "Connected: Universal Robots Dashboard Server");
        c
    }

    pub fn send(&mut self, text: &str) {
        self.writer.write_all(text.as_bytes()).expect("send");
    }

    pub fn line(&mut self) -> String {
        let mut s = String::new();
        self.reader.read_line(&mut s).expect("a reply line");
        s.trim_end_matches(['\n', '\r']).to_owned()
    }

    pub fn ask(&mut self, command: &str) -> String {
        self.send(&format!("{command}\n"));
        self.line()
    }
}

/// A raw RTDE client: packages out, replies in (for the fault tests).
pub struct RtdeClient {
    pub stream: TcpStream,
    decoder: FrameDecoder,
    pub version: u16,
}

impl RtdeClient {
    pub fn connect(port: u16) -> RtdeClient {
        let stream = TcpStream::connect(("127.0.0.1", port)).expect("connect rtde");
        stream
            .set_read_timeout(Some(Duration::from_secs(5)))
            .expect("timeout");
        RtdeClient {
            stream,
            decoder: FrameDecoder::default(),
            version: 1,
        }
    }

    pub fn raw(&mut self, bytes: &[u8]) {
        self.stream.write_all(bytes).expect("send");
    }

    pub fn request(&mut self, r: &ClientRequest) {
        let bytes = r.encode(self.version);
        self.raw(&bytes);
    }

    /// The next package from the controller.
    pub fn reply(&mut self) -> ControllerReply {
        let mut buf = [0u8; 4096];
        loop {
            if let Some(p) = self.decoder.next_package().expect("framed") {
                return ControllerReply::decode(&p, self.version).expect("a valid reply");
            }
            let n = self.stream.read(&mut buf).expect("read a reply");
            assert!(n > 0, "the controller closed the connection");
            self.decoder.push(&buf[..n]);
        }
    }

    /// The next reply that is not a data package.
    pub fn answer(&mut self) -> ControllerReply {
        loop {
            let r = self.reply();
            if !matches!(r, ControllerReply::Data { .. }) {
                return r;
            }
        }
    }

    pub fn negotiate(&mut self) {
        self.request(&ClientRequest::RequestProtocolVersion(2));
        assert_eq!(
            self.reply(),
            ControllerReply::ProtocolVersion { accepted: true }
        );
        self.version = 2;
    }

    /// Whether the controller closed the connection (within the read timeout).
    pub fn closed(&mut self) -> bool {
        let mut buf = [0u8; 256];
        loop {
            match self.stream.read(&mut buf) {
                Ok(0) => return true,
                Ok(_) => continue,
                Err(_) => return false,
            }
        }
    }
}

/// The text of an error message reply.
pub fn message_text(r: &ControllerReply) -> &str {
    match r {
        ControllerReply::Message { text, .. } => text,
        other => panic!("expected a text message, got {other:?}"),
    }
}

/// Asks the dashboard `command` until it answers `expected` (at most 10 s: the controller's
/// clock runs behind the wall on a loaded machine).
pub fn wait_for(d: &mut LineClient, command: &str, expected: &str) {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let answer = d.ask(command);
        if answer == expected {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "{command}: still '{answer}', not '{expected}'"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}
