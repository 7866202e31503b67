//! DV network streams (`camera.dv`, `sink.dv`) against iniVation's dv-processing 2.0.4 from
//! PyPI (pinned in .ci/requirements.txt, installed into .venv by .ci/python-env): its
//! `NetworkWriter` serves a recording to `camera.dv`, its `NetworkReader` reads what
//! `sink.dv` serves, over TCP on 127.0.0.1 and over UNIX sockets. The faults (garbage, time
//! going back, a stall, a refused or closed connection) are served by a fake server made
//! here with the protocol crate. The tests fail, never skip, without the Python environment.

mod common;
mod ur_server;

use common::python::Script;
use common::{arg, flowgrasp, stderr, write};
use flowgrasp::engine::Event;
use flowgrasp_dv_protocol::Compression;
use flowgrasp_dv_protocol::net::{event_description, event_packet};
use serde_json::Value;
use std::io::Write;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::time::Duration;
use ur_server::{LineClient, Server, fresh_base};

const RECORDING: &str = "plugins/formats/tests/data/aedat4_lz4_346x260.aedat4";

fn recording() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(RECORDING)
}

/// Every event of a file, as flowgrasp decodes it.
fn decode(path: &Path) -> Vec<Event> {
    let mut reader = flowgrasp::formats::open(path).expect("open");
    let mut events = Vec::new();
    while reader.read(&mut events, 1 << 16).expect("decode") {}
    events
}

/// "t,x,y,p" lines as the Python reader writes them.
fn read_csv(path: &Path) -> Vec<Event> {
    std::fs::read_to_string(path)
        .expect("events file")
        .lines()
        .map(|line| {
            let f: Vec<u64> = line
                .split(',')
                .map(|v| v.parse().expect("number"))
                .collect();
            Event::new(f[0], f[1] as u16, f[2] as u16, f[3] == 1)
        })
        .collect()
}

/// The `camera.dv` params of an endpoint: `port: P` or `socket: PATH`.
fn at(port: Option<u16>, socket: Option<&Path>) -> String {
    match (port, socket) {
        (_, Some(path)) => format!("socket: {}", path.display()),
        (Some(port), None) => format!("port: {port}"),
        (None, None) => unreachable!("an endpoint"),
    }
}

/// The Python scripts' endpoint arguments: `--port P` or `--socket PATH`.
fn script_endpoint(port: Option<u16>, socket: Option<&Path>) -> [String; 2] {
    match (port, socket) {
        (_, Some(path)) => ["--socket".into(), arg(path).to_owned()],
        (Some(port), None) => ["--port".into(), port.to_string()],
        (None, None) => unreachable!("an endpoint"),
    }
}

/// A graph: `camera.dv` at `endpoint` (with more params) recorded to `out.fgr`.
fn camera_graph(dir: &Path, endpoint: &str, extra: &str) -> PathBuf {
    write(
        dir,
        "camera.yaml",
        &format!(
            "version: 1\nname: dv_in\nnodes:\n  - id: cam\n    op: camera.dv\n    params: {{ {endpoint}{extra} }}\n  - id: rec\n    op: record\n    inputs: {{ in: cam.events }}\n    params: {{ path: out.fgr }}\n  - id: geometry\n    op: sink.jsonl\n    inputs: {{ in: cam.camera }}\n    params: {{ path: camera.jsonl }}\n"
        ),
    )
}

fn report(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("report.json")).expect("report written");
    serde_json::from_str(&text).expect("report is JSON")
}

fn run_camera(dir: &Path, graph: &Path) -> std::process::Output {
    let report = dir.join("report.json");
    flowgrasp(&["run", arg(graph), "--report", arg(&report)])
}

fn dv_writer_to_camera_dv(port: Option<u16>, socket: Option<&Path>) {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec![arg(&recording()).to_owned()];
    args.extend(script_endpoint(port, socket));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let server = Script::start("dv_serve_recording.py", &args, dir.path());
    let graph = camera_graph(dir.path(), &at(port, socket), ", connect_timeout_ms: 20000");
    let out = run_camera(dir.path(), &graph);
    assert!(out.status.success(), "{}", stderr(&out));
    let served = server.finish(Duration::from_secs(30));
    assert_eq!(
        (served["events"].as_u64(), served["batches"].as_u64()),
        (Some(20_000), Some(20))
    );
    let expected = decode(&recording());
    assert_eq!(expected.len(), 20_000);
    let received = decode(&dir.path().join("out.fgr"));
    assert!(
        received == expected,
        "camera.dv's events differ from the file's decode"
    );
    let section = &report(dir.path())["camera.dv"];
    assert_eq!(section["packets"], 20, "{section}");
    assert_eq!(section["events"], 20_000);
    assert_eq!(section["connections"], 1);
    assert_eq!(
        (section["width"].as_u64(), section["height"].as_u64()),
        (Some(346), Some(260))
    );
    // The geometry of the description, once, at the first event.
    let camera: Vec<Value> = std::fs::read_to_string(dir.path().join("camera.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(camera.len(), 1);
    assert_eq!(camera[0]["t"], expected[0].t);
    assert_eq!(camera[0]["data"]["resolution"]["width"], 346);
    assert_eq!(camera[0]["data"]["resolution"]["height"], 260);
}

#[test]
fn camera_dv_receives_every_event_a_dv_processing_network_writer_serves_over_tcp() {
    dv_writer_to_camera_dv(Some(common::free_ports(1)[0]), None);
}

#[test]
fn camera_dv_receives_every_event_a_dv_processing_network_writer_serves_over_a_unix_socket() {
    let sockets = tempfile::tempdir().unwrap();
    dv_writer_to_camera_dv(None, Some(&sockets.path().join("dv.sock")));
}

fn sink_dv_to_dv_reader(port: Option<u16>, socket: Option<&Path>) {
    let dir = tempfile::tempdir().unwrap();
    let graph = write(
        dir.path(),
        "serve.yaml",
        &format!(
            "version: 1\nname: dv_out\nnodes:\n  - id: rec\n    op: replay.aedat4\n    params: {{ path: {} }}\n  - id: serve\n    op: sink.dv\n    inputs: {{ events: rec.events }}\n    params: {{ {}, clients: 1, wait_ms: 20000, linger_ms: 10000 }}\n",
            recording().display(),
            at(port, socket)
        ),
    );
    let events_out = dir.path().join("received.csv");
    let mut args = vec![
        arg(&events_out).to_owned(),
        "--count".into(),
        "20000".into(),
    ];
    args.extend(script_endpoint(port, socket));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let reader = Script::start("dv_read_stream.py", &args, dir.path());
    let report = dir.path().join("report.json");
    let out = flowgrasp(&["run", arg(&graph), "--report", arg(&report)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let read = reader.finish(Duration::from_secs(30));
    assert_eq!(read["count"], 20_000, "{read}");
    assert_eq!(
        (read["width"].as_u64(), read["height"].as_u64()),
        (Some(346), Some(260))
    );
    assert_eq!(read["camera_name"], "flowgrasp");
    let expected = decode(&recording());
    assert!(
        read_csv(&events_out) == expected,
        "dv-processing's events differ from flowgrasp's decode"
    );
    let section = &self::report(dir.path())["sink.dv"];
    assert_eq!(section["clients_accepted"], 1, "{section}");
    assert_eq!(section["events"], 20_000);
    // One packet per batch of the replay (at most 8192 events each).
    assert_eq!(section["slow_clients_dropped"], 0);
}

#[test]
fn dv_processing_network_reader_receives_every_event_sink_dv_serves_over_tcp() {
    sink_dv_to_dv_reader(Some(common::free_ports(1)[0]), None);
}

#[test]
fn dv_processing_network_reader_receives_every_event_sink_dv_serves_over_a_unix_socket() {
    let sockets = tempfile::tempdir().unwrap();
    sink_dv_to_dv_reader(None, Some(&sockets.path().join("flowgrasp.sock")));
}

/// A fake DV server on a free port: it sends `bytes` to the first client, then holds the
/// connection `hold` and closes it.
fn fake_server(bytes: Vec<u8>, hold: Duration) -> (u16, std::thread::JoinHandle<()>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let thread = std::thread::spawn(move || {
        let (mut socket, _) = listener.accept().unwrap();
        let _ = socket.write_all(&bytes);
        std::thread::sleep(hold);
    });
    (port, thread)
}

fn stream(packets: &[&[Event]]) -> (Vec<u8>, Vec<u64>) {
    let mut bytes = event_description(Compression::Lz4, flowgrasp::engine::Resolution::DAVIS346);
    let mut offsets = Vec::new();
    let mut plain = Vec::new();
    for p in packets {
        offsets.push(bytes.len() as u64);
        bytes.extend(event_packet(Compression::Lz4, p, &mut plain).unwrap());
    }
    (bytes, offsets)
}

/// Runs `camera.dv` against the fake server; it must fail with exit 1 and this one line.
fn camera_fails(
    bytes: Vec<u8>,
    hold: Duration,
    extra: &str,
    before: &[Event],
    line: impl Fn(u16) -> String,
) {
    let dir = tempfile::tempdir().unwrap();
    let (port, server) = fake_server(bytes, hold);
    let graph = camera_graph(dir.path(), &format!("port: {port}"), extra);
    let out = run_camera(dir.path(), &graph);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let expected = line(port);
    assert!(
        stderr(&out).lines().any(|l| l == expected),
        "wanted the line\n{expected}\nin\n{}",
        stderr(&out)
    );
    assert!(
        !dir.path().join("out.fgr").exists(),
        "a failed run leaves no output"
    );
    // Nothing read before the fault is lost: it is in what the failed run kept aside.
    assert_eq!(decode(&dir.path().join("out.fgr.partial")), before);
    server.join().unwrap();
}

fn events(ts: &[u64]) -> Vec<Event> {
    ts.iter().map(|&t| Event::new(t, 3, 4, true)).collect()
}

#[test]
fn a_packet_that_goes_back_in_time_fails_naming_it_after_the_events_before() {
    let (a, b) = (events(&[100, 110, 120]), events(&[130, 90]));
    let (bytes, offsets) = stream(&[&a, &b]);
    camera_fails(
        bytes,
        Duration::from_millis(200),
        "",
        &[&a[..], &b[..1]].concat(),
        |port| {
            format!(
                "error: node 'cam': DV stream 127.0.0.1:{port}: packet 1 at byte offset {}: event 1 of the packet at t = 90 µs goes back in time (event 0 of the packet is at 130 µs); delivered before it: 4 events",
                offsets[1]
            )
        },
    );
}

#[test]
fn garbage_in_the_stream_fails_naming_the_packet_after_the_events_before() {
    let a = events(&[100, 110]);
    let (mut bytes, _) = stream(&[&a]);
    let at = bytes.len();
    bytes.extend_from_slice(b"GARBAGE!GARBAGE!");
    camera_fails(bytes, Duration::from_millis(200), "", &a, |port| {
        format!(
            "error: node 'cam': DV stream 127.0.0.1:{port}: packet 1 at byte offset {at}: impossible packet size 558188353 (stream 1112686919): not a DV stream, or out of step; delivered before it: 2 events"
        )
    });
}

#[test]
fn a_stalled_stream_trips_the_watchdog() {
    let a = events(&[100, 110]);
    let (bytes, _) = stream(&[&a]);
    camera_fails(
        bytes,
        Duration::from_millis(1500),
        ", stall_ms: 300",
        &a,
        |port| {
            format!(
                "error: node 'cam': DV stream 127.0.0.1:{port}: no packet for 300 ms: the stream stalled (stall_ms watchdog); delivered before it: 2 events"
            )
        },
    );
}

#[test]
fn a_closed_stream_fails_with_on_close_fail() {
    let a = events(&[100, 110, 111]);
    let (bytes, _) = stream(&[&a]);
    camera_fails(bytes, Duration::ZERO, ", on_close: fail", &a, |port| {
        format!(
            "error: node 'cam': DV stream 127.0.0.1:{port}: the server closed the stream (on_close: fail); delivered before it: 3 events"
        )
    });
}

#[test]
fn no_server_fails_after_the_connect_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let port = common::free_ports(1)[0];
    let graph = camera_graph(
        dir.path(),
        &format!("port: {port}"),
        ", connect_timeout_ms: 200",
    );
    let out = run_camera(dir.path(), &graph);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let expected = format!(
        "error: node 'cam': cannot connect to 127.0.0.1:{port}: Connection refused (os error 111) (tried for 200 ms, connect_timeout_ms)"
    );
    assert!(
        stderr(&out).lines().any(|l| l == expected),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_bad_packet_is_skipped_and_counted_with_on_error_skip() {
    // The bad packet is skipped whole, its good first event too.
    let (a, b, c) = (
        events(&[100, 110]),
        events(&[115, 105]),
        events(&[120, 130]),
    );
    let (bytes, offsets) = stream(&[&a, &b, &c]);
    let dir = tempfile::tempdir().unwrap();
    let (port, server) = fake_server(bytes, Duration::ZERO);
    let graph = camera_graph(dir.path(), &format!("port: {port}"), ", on_error: skip");
    let out = run_camera(dir.path(), &graph);
    assert!(out.status.success(), "{}", stderr(&out));
    server.join().unwrap();
    assert_eq!(decode(&dir.path().join("out.fgr")), [a, c].concat());
    let section = &report(dir.path())["camera.dv"];
    assert_eq!(section["skipped_packets"], 1, "{section}");
    assert_eq!(
        section["first_skip"],
        format!(
            "packet 1 at byte offset {}: event 1 of the packet at t = 105 µs goes back in time (event 0 of the packet is at 115 µs)",
            offsets[1]
        )
    );
    assert_eq!(section["packets"], 2);
}

#[test]
fn camera_dv_reconnects_with_on_close_reconnect_until_a_server_describes_no_stream() {
    // Two connections one after the other, the second continuing in time; a third is
    // accepted but sends nothing.
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let (a, b) = (events(&[100, 110]), events(&[500, 510]));
    let (first, _) = stream(&[&a]);
    let (second, _) = stream(&[&b]);
    let server = std::thread::spawn(move || {
        for bytes in [first, second] {
            let (mut socket, _) = listener.accept().unwrap();
            socket.write_all(&bytes).unwrap();
        }
        let (_silent, _) = listener.accept().unwrap();
        std::thread::sleep(Duration::from_millis(1500));
    });
    let dir = tempfile::tempdir().unwrap();
    let graph = camera_graph(
        dir.path(),
        &format!("port: {port}"),
        ", on_close: reconnect, connect_timeout_ms: 300",
    );
    let out = run_camera(dir.path(), &graph);
    server.join().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let expected = format!(
        "error: node 'cam': 127.0.0.1:{port}: connected, but no stream description came within 300 ms (connect_timeout_ms)"
    );
    assert!(
        stderr(&out).lines().any(|l| l == expected),
        "{}",
        stderr(&out)
    );
    assert_eq!(decode(&dir.path().join("out.fgr.partial")), [a, b].concat());
}

#[test]
fn dv_processing_reads_the_served_cameras_events_while_the_arm_moves() {
    let server = Server::start(Some(fresh_base()), &["--camera"]);
    let camera_port = server.base + flowgrasp::sim::serve::CAMERA_OFFSET;
    let dir = tempfile::tempdir().unwrap();
    let events_out = dir.path().join("camera.csv");
    let port = camera_port.to_string();
    let mut reader = Script::start(
        "dv_read_stream.py",
        &[arg(&events_out), "--port", &port, "--seconds", "60"],
        dir.path(),
    );
    reader.wait_for("connected", Duration::from_secs(20));
    // Down and aside over the table, as tests/ur_serve.rs moves it.
    let mut script = LineClient::connect(server.port(30002));
    script.send("def sweep():\n  movel(p[0.75, 0.08, 0.5, 3.14159265358979, 0, 0], a=1.2, v=0.25)\n  movel(p[0.75, 0.13, 0.5, 3.14159265358979, 0, 0], a=1.2, v=0.25)\nend\n");
    std::thread::sleep(Duration::from_millis(2500));
    let finished = server.shutdown();
    assert_eq!(finished.code, Some(0), "{:?}", finished.log);
    let read = reader.finish(Duration::from_secs(30));
    // What the server sent, from its log: "serve: camera: N events in K packets to 1 client(s)".
    let sent: u64 = finished
        .log
        .iter()
        .find_map(|l| l.strip_prefix("serve: camera: "))
        .and_then(|l| l.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no camera line in {:?}", finished.log));
    assert_eq!(read["count"].as_u64(), Some(sent), "{read}");
    // The moving camera sees the boxes' edges: far more than the sensor noise of a still one.
    assert!(sent > 20_000, "only {sent} events while the arm moved");
    assert_eq!(read["monotonic"], true);
    assert_eq!(
        (read["width"].as_u64(), read["height"].as_u64()),
        (Some(346), Some(260))
    );
    let events = read_csv(&events_out);
    assert!(events.iter().all(|e| e.x < 346 && e.y < 260));
    assert_eq!(events.len() as u64, sent);
}

#[test]
fn check_refuses_a_port_and_a_socket_together() {
    let dir = tempfile::tempdir().unwrap();
    let graph = write(
        dir.path(),
        "bad.yaml",
        "version: 1\nname: bad\nnodes:\n  - id: cam\n    op: camera.dv\n    params: { port: 7777, socket: /tmp/x.sock }\n  - id: serve\n    op: sink.dv\n    inputs: { events: cam.events }\n    params: { port: 5000, socket: /tmp/y.sock }\n",
    );
    let out = flowgrasp(&["check", arg(&graph)]);
    assert_eq!(out.status.code(), Some(2));
    let g = graph.display();
    assert_eq!(
        stderr(&out),
        format!(
            "{g}:6:35: error: node 'cam': parameter 'socket' is given together with port: give one of them\n{g}:10:35: error: node 'serve': parameter 'socket' is given together with port: give one of them\n"
        )
    );
}
