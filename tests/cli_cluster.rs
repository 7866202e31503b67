//! Cluster runs that go wrong, on loopback: processes started differently, a process alone,
//! a peer killed during the run, a bad `--processes`. Each ends with its exit status and one
//! line, bounded in time.

mod common;
use common::*;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::time::{Duration, Instant};

const BOUND: Duration = Duration::from_secs(60);

/// The sample replayed at `speed` (0: as fast as possible, 0.25: 4 s), written to
/// `events.jsonl` beside the graph.
fn graph(dir: &Path, speed: f64) -> std::path::PathBuf {
    let sample = std::fs::canonicalize("data/sample.txt").unwrap();
    write(
        dir,
        "g.yaml",
        &format!(
            "version: 1\nname: cluster\nnodes:\n  - id: src\n    op: replay.text\n    params: {{ path: {}, batch_events: 500, speed: {speed} }}\n  - id: log\n    op: sink.jsonl\n    inputs: {{ in: src.events }}\n    params: {{ path: events.jsonl }}\n",
            sample.display()
        ),
    )
}

/// The graph hash a single-process run of `graph` with `sets` reports.
fn graph_hash(graph: &Path, sets: &[&str]) -> String {
    let report = graph.with_file_name("report.json");
    let mut args = vec!["run", arg(graph), "--report", arg(&report)];
    args.extend(sets);
    let out = flowgrasp(&args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    std::fs::remove_file(graph.with_file_name("events.jsonl")).unwrap();
    json["graph_hash"].as_str().expect("graph_hash").to_owned()
}

/// Starts process 1 with `hosts1` and `args1`, then process 0 with `hosts0` and `args0`
/// (clusters of as many processes as their hosts files have lines), and checks that both
/// refuse to run with exit 2 and the line `cluster mismatch between process 0 and process 1:
/// DIFFERENCE`. Nothing may have run.
fn both_refuse(
    dir: &Path,
    (hosts0, args0): (&[u16], &[&str]),
    (hosts1, args1): (&[u16], &[&str]),
    difference: &str,
) {
    let g = graph(dir, 0.0);
    let file1 = hosts_file(dir, "hosts1.txt", hosts1);
    let one = spawn_cluster_process(&g, &file1, hosts1.len(), 1, args1);
    let file0 = hosts_file(dir, "hosts0.txt", hosts0);
    let zero = spawn_cluster_process(&g, &file0, hosts0.len(), 0, args0);
    let line = format!(
        "error: cluster mismatch between process 0 (127.0.0.1:{}) and process 1 (127.0.0.1:{}): {difference}\n",
        hosts0[0], hosts0[1]
    );
    for child in [zero, one] {
        let out = wait_at_most(child, BOUND);
        assert_eq!((out.status.code(), stderr(&out)), (Some(2), line.clone()));
    }
    assert!(!dir.join("events.jsonl").exists(), "nothing may run");
}

#[test]
fn different_worker_counts_are_refused_by_both_processes_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let ports = free_ports(2);
    let (zero, one) = (
        (&ports[..], &["-w", "2"][..]),
        (&ports[..], &["-w", "1"][..]),
    );
    both_refuse(dir.path(), zero, one, "-w 2 and 1");
}

#[test]
fn different_overrides_are_refused_by_both_processes_with_both_graph_hashes() {
    let dir = tempfile::tempdir().unwrap();
    let g = graph(dir.path(), 0.0);
    let set = ["--set", "src.batch_events=400"];
    let (changed, plain) = (graph_hash(&g, &set), graph_hash(&g, &[]));
    assert_ne!(changed, plain);
    let ports = free_ports(2);
    let (zero, one) = ((&ports[..], &set[..]), (&ports[..], &[][..]));
    both_refuse(
        dir.path(),
        zero,
        one,
        &format!("graph hash {changed} and {plain}"),
    );
}

#[test]
fn different_process_counts_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Process 1 believes in a cluster of three, process 0 in one of two: same first lines.
    let ports = free_ports(3);
    let (zero, one) = ((&ports[..2], &[][..]), (&ports[..], &[][..]));
    both_refuse(dir.path(), zero, one, "--processes 2 and 3");
}

#[test]
fn a_process_alone_gives_up_after_the_connect_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let g = graph(dir.path(), 0.0);
    let ports = free_ports(2);
    let hosts = hosts_file(dir.path(), "hosts.txt", &ports);

    // Process 0 listens and nobody comes.
    let started = Instant::now();
    let zero = spawn_cluster_process(&g, &hosts, 2, 0, &["--connect-timeout", "0.5"]);
    let out = wait_at_most(zero, BOUND);
    let waited = started.elapsed();
    assert_eq!(
        (out.status.code(), stderr(&out)),
        (
            Some(1),
            format!(
                "error: process 1 (127.0.0.1:{}) did not connect to process 0 within 0.5 s\n",
                ports[1]
            )
        )
    );
    assert!(waited >= Duration::from_millis(500), "{waited:?}");
    assert!(waited < Duration::from_secs(10), "{waited:?}");

    // Process 1 dials a port where nobody listens.
    let one = spawn_cluster_process(&g, &hosts, 2, 1, &["--connect-timeout", "0.5"]);
    let out = wait_at_most(one, BOUND);
    assert_eq!(
        (out.status.code(), stderr(&out)),
        (
            Some(1),
            format!(
                "error: cannot reach process 0 (127.0.0.1:{}) within 0.5 s: Connection refused (os error 111)\n",
                ports[0]
            )
        )
    );
}

#[test]
fn a_peer_that_listens_but_never_answers_is_a_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let g = graph(dir.path(), 0.0);
    // A listener that accepts (the kernel's backlog) but never says hello.
    let silent = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = silent.local_addr().unwrap().port();
    let hosts = hosts_file(dir.path(), "hosts.txt", &[port, free_ports(1)[0]]);
    let one = spawn_cluster_process(&g, &hosts, 2, 1, &["--connect-timeout", "0.5"]);
    let out = wait_at_most(one, BOUND);
    assert_eq!(
        (out.status.code(), stderr(&out)),
        (
            Some(1),
            format!("error: process 0 (127.0.0.1:{port}): no answer within 0.5 s\n")
        )
    );
}

#[test]
fn a_stray_connection_is_ignored_and_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let g = graph(dir.path(), 0.0);
    let ports = free_ports(2);
    let hosts = hosts_file(dir.path(), "hosts.txt", &ports);
    let zero = spawn_cluster_process(&g, &hosts, 2, 0, &[]);
    // Something else knocks on process 0's port first and says nonsense.
    let address = format!("127.0.0.1:{}", ports[0]);
    let started = Instant::now();
    let mut stray = loop {
        match std::net::TcpStream::connect(&address) {
            Ok(stream) => break stream,
            Err(_) if started.elapsed() < BOUND => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => panic!("process 0 never listened: {e}"),
        }
    };
    stray
        .write_all(b"GET / HTTP/1.0\r\n\r\n0123456789012345678901234")
        .unwrap();
    let one = spawn_cluster_process(&g, &hosts, 2, 1, &[]);
    for child in [zero, one] {
        let out = wait_at_most(child, BOUND);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    }
    let lines = std::fs::read_to_string(dir.path().join("events.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 126, "every batch of the sample");
}

/// Kills process `victim` of a two-process run once it has started its workers; the other
/// one must end with exit 1 and one line naming the victim.
fn kill_during_the_run(victim: usize) {
    let dir = tempfile::tempdir().unwrap();
    let g = graph(dir.path(), 0.25);
    let ports = free_ports(2);
    let hosts = hosts_file(dir.path(), "hosts.txt", &ports);
    let survivor = 1 - victim;
    let mut children: Vec<_> = (0..2)
        .map(|process| {
            let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_flowgrasp"));
            child
                .args(["run", arg(&g), "--hosts", arg(&hosts), "--processes", "2"])
                .args(["--process", &process.to_string()])
                .stdin(std::process::Stdio::null())
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped());
            // The victim logs when its workers start, so that it is killed mid-run.
            if process == victim {
                child.env("RUST_LOG", "info");
            } else {
                child.env_remove("RUST_LOG");
            }
            Some(child.spawn().expect("start flowgrasp"))
        })
        .collect();
    let mut victim_child = children[victim].take().unwrap();
    let log = BufReader::new(victim_child.stderr.take().unwrap());
    let running = log
        .lines()
        .map_while(Result::ok)
        .any(|line| line.contains("running graph 'cluster'"));
    assert!(running, "process {victim} never started its workers");
    victim_child.kill().unwrap();
    victim_child.wait().unwrap();
    let out = wait_at_most(children[survivor].take().unwrap(), BOUND);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    // One line; what timely saw last ("socket closed", "Connection reset by peer") depends
    // on whether the victim had unread data when it died.
    let text = stderr(&out);
    let prefix = format!(
        "error: lost process {victim} (127.0.0.1:{}): ",
        ports[victim]
    );
    let cause = text
        .strip_prefix(&prefix)
        .and_then(|rest| rest.strip_suffix('\n'))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(!cause.contains('\n'), "{text}");
    assert!(
        ["reading data: ", "writing data: ", "flushing writer: "]
            .iter()
            .any(|context| cause.starts_with(context)),
        "{text}"
    );
}

#[test]
fn a_killed_peer_ends_process_0_with_exit_1_naming_it() {
    kill_during_the_run(1);
}

#[test]
fn a_killed_process_0_ends_its_peer_with_exit_1_naming_it() {
    kill_during_the_run(0);
}

#[test]
fn bad_process_counts_and_timeouts_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let g = graph(dir.path(), 0.0);
    let out = flowgrasp(&["run", arg(&g), "--processes", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out).lines().next(),
        Some("error: invalid value '0' for '--processes <PROCESSES>': 0 is not in 1..=65535")
    );
    let out = flowgrasp(&["run", arg(&g), "--connect-timeout", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out).lines().next(),
        Some(
            "error: invalid value '0' for '--connect-timeout <SECONDS>': expected a number of seconds above 0, got '0'"
        )
    );
    assert!(!dir.path().join("events.jsonl").exists());
}
