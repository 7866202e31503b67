//! The `barrett.bh8` node against the served simulated hand (`flowgrasp sim serve`), over
//! its pseudo-terminal and over TCP: open, preshape, close on an object, the finger
//! positions read back against the simulator's; a finger stalled on an object; and the
//! line's faults (no answer, no prompt, a malformed reply) from a scripted fake hand. The
//! served hand's framing is also checked with pyserial, a serial client nobody here wrote.

mod common;
mod python_env;
mod ur_server;

use flowgrasp::engine::payload::{Command, GripperCommand, ObjectEstimate};
use flowgrasp::engine::spec::Constructor;
use flowgrasp::engine::{BuildContext, Device, Payload, SourceOutput, SourceStatus};
use flowgrasp::operators::control::barrett::{HandConfig, plan_object};
use flowgrasp_bh8_protocol::units::FINGERS;
use serde_json::{Value, json};
use std::io::{Read, Write};
use std::net::TcpListener;
use std::time::Duration;
use ur_server::{LineClient, Server, fresh_base, wait_for};

/// The scene and seed the served cell runs; the test plans its grasp on the same world.
const SCENE: &str = "single";
const SEED: u64 = 7;
const MAX_APERTURE: f64 = 0.30;

fn server() -> Server {
    Server::start(Some(fresh_base()), &["--scene", SCENE, "--seed", "7"])
}

/// The pseudo-terminal the server printed before its listening line.
fn pty_path(s: &mut Server) -> String {
    let line = s
        .drain_log()
        .iter()
        .find_map(|l| l.strip_prefix("serve: hand: BH8 supervisory protocol on pty "))
        .map(str::to_owned);
    line.unwrap_or_else(|| panic!("no pty line in {:?}", s.log))
}

fn tcp_addr(s: &Server) -> String {
    format!("127.0.0.1:{}", s.base + 6)
}

/// The node's `port` for a serial-to-TCP bridge at `addr`.
fn bridge(addr: &str) -> Value {
    json!({ "port": format!("tcp:{addr}") })
}

/// The node, built as the engine builds it (declared defaults filled in).
fn hand_node(link: Value, timeout_s: f64) -> Box<dyn Device> {
    let registry = flowgrasp::registry();
    let spec = registry.get("barrett.bh8").expect("barrett.bh8 registered");
    let mut params = link.as_object().cloned().unwrap_or_default();
    params.insert("timeout_s".into(), timeout_s.into());
    for p in &spec.params {
        if let Some(v) = p.default.to_json() {
            params.entry(p.name).or_insert(v);
        }
    }
    let Constructor::Device(make) = spec.constructor.clone() else {
        panic!("barrett.bh8 is a device")
    };
    make(&mut BuildContext::for_test("hand", Value::Object(params)))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Drives a device poll by poll: one poll per batch of gripper commands.
struct Driver {
    node: Box<dyn Device>,
    out: SourceOutput,
    t: u64,
}

impl Driver {
    fn new(node: Box<dyn Device>) -> Driver {
        Driver {
            node,
            out: SourceOutput::new(0),
            t: 0,
        }
    }

    /// Delivers `commands`, polls once and returns the state records it emitted.
    fn run(&mut self, commands: &[GripperCommand]) -> Result<Vec<Value>, String> {
        let batch = commands
            .iter()
            .map(|c| Command::Gripper {
                t: self.t,
                command: c.clone(),
            })
            .collect();
        self.node
            .on_data(0, self.t, Payload::Commands(batch))
            .map_err(|e| e.to_string())?;
        self.t += 1000;
        let status = self
            .node
            .poll(Some(self.t), &mut self.out)
            .map_err(|e| e.to_string())?;
        assert_eq!(status, SourceStatus::WaitForInputs);
        Ok(self
            .out
            .take()
            .into_iter()
            .flat_map(|(port, _, payload)| {
                assert_eq!(port, 0);
                match payload {
                    Payload::Records(r) => r.into_iter().map(|r| r.0).collect::<Vec<_>>(),
                    other => panic!("state is records, got {other:?}"),
                }
            })
            .collect())
    }
}

fn positions(state: &Value) -> Vec<i64> {
    state["positions"]
        .as_array()
        .expect("positions")
        .iter()
        .map(|v| v.as_i64().expect("counts"))
        .collect()
}

/// The grasp plan of the scene's object, as the controller would make it from ground truth.
fn plan() -> (flowgrasp::engine::payload::GraspPlan, [f64; 6]) {
    let (world, _) =
        flowgrasp::sim::cli::world_for(SCENE, SEED, "normal", "none", 0.1).expect("world");
    let o = &world.scene.objects[0];
    let estimate = ObjectEstimate {
        id: o.id,
        pose: o.pose,
        size: o.size,
        residual: 0.0,
    };
    let plan = plan_object(&HandConfig::default(), &estimate, 0.0).expect("a grasp plan");
    let pose = flowgrasp_ur_protocol::pose::from_isometry(&plan.pose);
    (plan, pose)
}

/// Moves the served arm to `pose` with a movel through the secondary script port.
fn move_arm(s: &Server, pose: [f64; 6]) {
    let mut d = LineClient::dashboard(s.port(29999));
    let mut script = LineClient::connect(s.port(30002));
    let p: Vec<String> = pose.iter().map(|v| v.to_string()).collect();
    script.send(&format!("movel(p[{}], a=1.2, v=0.25)\n", p.join(", ")));
    wait_for(&mut d, "running", "Program running: true");
    wait_for(&mut d, "running", "Program running: false");
}

/// Open, preshape, descend, close on the object, open: every state read back exactly.
fn grasp_through(link: impl Fn(&mut Server) -> Value) {
    let mut s = server();
    let (plan, pose) = plan();
    let mut hand = Driver::new(hand_node(link(&mut s), 10.0));
    let connected = hand.run(&[]).expect("connect");
    assert_eq!(connected.len(), 1);
    assert_eq!(connected[0]["after"], "connect");
    assert_eq!(positions(&connected[0]), vec![0, 0, 0, 0]);
    // The preshape: the opening as the closure of all three fingers, in counts.
    let counts = FINGERS.to_counts(1.0 - plan.aperture / MAX_APERTURE) as i64;
    let shaped = hand
        .run(&[
            GripperCommand::Spread(0.0),
            GripperCommand::Preshape(plan.aperture),
        ])
        .expect("preshape");
    assert_eq!(shaped.len(), 2);
    assert_eq!(shaped[0]["after"], "SM 0");
    assert_eq!(shaped[1]["after"], format!("GM {counts}"));
    assert_eq!(positions(&shaped[1]), vec![counts, counts, counts, 0]);
    move_arm(&s, pose);
    let closed = hand.run(&[GripperCommand::Close]).expect("close");
    assert_eq!(closed[0]["after"], "GC");
    let held = positions(&closed[0]);
    // Stopped on the object: short of closed, past the preshape, the fingers together.
    assert!(held[0] > counts && held[0] < 17_500, "{held:?}");
    assert_eq!(held[..3], [held[0]; 3]);
    // The report's final hand, as the simulator has it, reads the same counts.
    let f = s.shutdown();
    let served = &f.report["serve"]["hand"];
    assert_eq!(served["final"]["positions"], json!(held), "{served}");
    assert_eq!(
        FINGERS.to_counts(served["final"]["closure"].as_f64().expect("closure")) as i64,
        held[0]
    );
    assert_eq!(served["final"]["holding"], 1);
    assert_eq!(served["errors"], 0);
    // HI, FGET P after connecting; SM, FGET, GM, FGET; GC, FGET.
    assert_eq!(served["commands"], 8);
    let grasps = f.report["grasps"].as_array().expect("grasps");
    assert_eq!(grasps.len(), 1, "{grasps:?}");
    assert_eq!(grasps[0]["success"], true, "{grasps:?}");
}

#[test]
fn the_node_grasps_through_the_served_pty() {
    grasp_through(|s| json!({ "port": pty_path(s) }));
}

#[test]
fn the_node_grasps_through_the_served_tcp_line() {
    grasp_through(|s| bridge(&tcp_addr(s)));
}

#[test]
fn a_finger_stalled_on_an_object_stops_there_and_stops_the_task() {
    let s = server();
    let (_, pose) = plan();
    let mut hand = Driver::new(hand_node(bridge(&tcp_addr(&s)), 10.0));
    hand.run(&[]).expect("connect");
    // The open hand around the object, then a preshape narrower than the object.
    move_arm(&s, pose);
    let err = hand
        .run(&[GripperCommand::Preshape(0.01)])
        .expect_err("the fingers meet the object");
    let commanded = FINGERS.to_counts(1.0 - 0.01 / MAX_APERTURE);
    let f = s.shutdown();
    let served = &f.report["serve"]["hand"];
    let stopped = served["final"]["positions"][0].as_i64().expect("counts");
    let finger = (1..=3)
        .find(|n| {
            err == format!(
                "'GM {commanded}': hand error ERR 64 finger {n} stalled on object 1 at {stopped} counts (commanded {commanded})"
            )
        })
        .unwrap_or_else(|| panic!("unexpected error line: {err} (fingers at {stopped})"));
    assert!(stopped > 0 && i64::from(commanded) > stopped, "{stopped}");
    assert_eq!(served["stalls"], 1);
    assert!(
        f.logged(&format!(
            "serve: hand: GM {commanded}: ERR 64 finger {finger} stalled"
        )),
        "{:?}",
        f.log
    );
}

/// A scripted hand on TCP: answers each command line it knows with its bytes; lines it
/// does not know get nothing.
fn fake_hand(script: &'static [(&'static str, &'static str)]) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = listener.local_addr().expect("addr").to_string();
    std::thread::spawn(move || {
        let Ok((mut stream, _)) = listener.accept() else {
            return;
        };
        let mut line = Vec::new();
        let mut byte = [0u8; 1];
        while let Ok(1) = stream.read(&mut byte) {
            if byte[0] != b'\r' {
                line.push(byte[0]);
                continue;
            }
            let text = String::from_utf8_lossy(&line).into_owned();
            line.clear();
            if let Some((_, reply)) = script.iter().find(|(l, _)| *l == text) {
                let _ = stream.write_all(reply.as_bytes());
            }
        }
    });
    addr
}

fn fault(script: &'static [(&'static str, &'static str)], commands: &[GripperCommand]) -> String {
    let addr = fake_hand(script);
    let mut hand = Driver::new(hand_node(bridge(&addr), 0.5));
    match hand.run(&[]) {
        Err(e) => e,
        Ok(_) => hand.run(commands).expect_err("a fault"),
    }
}

#[test]
fn a_hand_that_does_not_answer_is_a_timeout() {
    assert_eq!(
        fault(&[], &[]),
        "a bare CR: no answer from the hand within 0.5 s (is it powered, on this port, at this baud?)"
    );
}

#[test]
fn a_reply_without_its_prompt_is_an_error_naming_what_came() {
    static SCRIPT: &[(&str, &str)] = &[
        ("", "\r\n\r=> "),
        ("HI", "HI\r\n\r=> "),
        ("FGET P", "FGET P\r\n\r0 0 0 0\n\r=> "),
        ("GC", "GC\r\n\r"),
    ];
    assert_eq!(
        fault(SCRIPT, &[GripperCommand::Close]),
        "'GC': the reply has no '=> ' prompt within 0.5 s: got \"GC\\r\\n\\r\""
    );
}

#[test]
fn a_malformed_reply_is_an_error_naming_it() {
    static SCRIPT: &[(&str, &str)] = &[
        ("", "\r\n\r=> "),
        ("HI", "HI\r\n\r=> "),
        ("FGET P", "FGET P\r\n\r0 0 zero 0\n\r=> "),
    ];
    assert_eq!(
        fault(SCRIPT, &[]),
        "'FGET P': malformed reply: expected 4 integers, got \"0 0 zero 0\""
    );
    static NO_ECHO: &[(&str, &str)] = &[("", "\r\n\r=> "), ("HI", "\r\n\r=> ")];
    assert_eq!(
        fault(NO_ECHO, &[]),
        "'HI': malformed reply: no echo of 'HI' in \"\\r\\n\\r=> \""
    );
}

#[test]
fn a_hand_error_stops_the_task_with_its_text() {
    static SCRIPT: &[(&str, &str)] = &[
        ("", "\r\n\r=> "),
        ("HI", "HI\r\n\r=> "),
        ("FGET P", "FGET P\r\n\r0 0 0 0\n\r=> "),
        ("GM 8750", "GM 8750\r\n\rERR 4\n\r=> "),
    ];
    assert_eq!(
        fault(SCRIPT, &[GripperCommand::Preshape(0.15)]),
        "'GM 8750': hand error ERR 4"
    );
}

/// pyserial on the pty and on `socket://` (its TCP transport): the served replies, byte
/// for byte.
#[test]
fn pyserial_reads_the_served_replies_on_the_pty_and_over_tcp() {
    let mut s = server();
    let pty = pty_path(&mut s);
    let socket = format!("socket://{}", tcp_addr(&s));
    let lines = ["", "HI", "GM 7000", "FGET P", "1M 100", "RESET"];
    let expected = json!([
        "\r\n\r=> ",
        "HI\r\n\r=> ",
        "GM 7000\r\n\r=> ",
        "FGET P\r\n\r7000 7000 7000 0\n\r=> ",
        "1M 100\r\n\rERR 128 a move of finger(s) 1 alone: the simulated fingers move together (use G)\n\r=> ",
        "RESET\r\n\rflowgrasp simulated BarrettHand BH8-262 (supervisory subset)\n\r=> ",
    ]);
    for target in [pty.as_str(), socket.as_str()] {
        let mut args = vec![target];
        args.extend(lines);
        let out = python_env::run_python("bh8_pyserial.py", &args, Duration::from_secs(60));
        assert_eq!(out["replies"], expected, "{target}");
    }
    let f = s.shutdown();
    assert_eq!(f.report["serve"]["hand"]["errors"], 2);
    assert_eq!(f.report["serve"]["hand"]["pty"], json!(pty));
}

/// A graph with the hand alone: the checker refuses a bad `port` (exit 2), a run with no
/// hand there fails with one line naming it (exit 1), a run with the served hand connects,
/// initialises and logs the positions (exit 0).
#[test]
fn a_graph_with_the_hand_checks_its_port_and_runs_against_the_served_hand() {
    let dir = tempfile::tempdir().expect("temp dir");
    let graph = |port: &str| {
        format!(
            "version: 1\nname: hand\nnodes:\n  - id: hand\n    op: barrett.bh8\n    params: {{ port: \"{port}\", timeout_s: 5 }}\n  - id: log\n    op: sink.log\n    inputs: {{ in: hand.state }}\n    params: {{ path: state.log }}\n"
        )
    };
    let bad = common::write(dir.path(), "bad.yaml", &graph("tcp:localhost"));
    let out = common::flowgrasp(&["check", common::arg(&bad)]);
    assert_eq!(
        common::stderr(&out),
        format!(
            "{}:6:21: error: node 'hand': parameter 'port' 'tcp:localhost' is not tcp:HOST:PORT\n",
            common::arg(&bad)
        )
    );
    assert_eq!(out.status.code(), Some(2));
    // A port where nothing listens.
    let free = TcpListener::bind("127.0.0.1:0").expect("bind");
    let nobody = free.local_addr().expect("addr").to_string();
    drop(free);
    let absent = common::write(dir.path(), "absent.yaml", &graph(&format!("tcp:{nobody}")));
    let out = common::flowgrasp(&["run", common::arg(&absent)]);
    let err = common::stderr(&out);
    assert_eq!(
        err.lines().last(),
        Some(
            format!(
                "error: node 'hand': cannot connect to {nobody}: Connection refused (os error 111)"
            )
            .as_str()
        ),
        "{err}"
    );
    assert_eq!(out.status.code(), Some(1));
    let s = server();
    let served = common::write(
        dir.path(),
        "served.yaml",
        &graph(&format!("tcp:{}", tcp_addr(&s))),
    );
    let out = common::flowgrasp(&["run", common::arg(&served)]);
    assert_eq!(out.status.code(), Some(0), "{}", common::stderr(&out));
    let log = std::fs::read_to_string(dir.path().join("state.log")).expect("state log");
    assert_eq!(
        log,
        "[    0.000 s] hand after=connect positions=[0, 0, 0, 0] closure=0 spread=0\n"
    );
}

/// A fault in a run stops it: exit 1 and the fault's line last.
#[test]
fn a_hand_fault_in_a_run_stops_it_with_its_line() {
    static SCRIPT: &[(&str, &str)] = &[
        ("", "\r\n\r=> "),
        ("HI", "HI\r\n\r=> "),
        ("FGET P", "FGET P\r\n\r0 0 zero 0\n\r=> "),
    ];
    let addr = fake_hand(SCRIPT);
    let dir = tempfile::tempdir().expect("temp dir");
    let graph = common::write(
        dir.path(),
        "hand.yaml",
        &format!(
            "version: 1\nname: hand\nnodes:\n  - id: hand\n    op: barrett.bh8\n    params: {{ port: \"tcp:{addr}\", timeout_s: 2 }}\n"
        ),
    );
    let out = common::flowgrasp(&["run", common::arg(&graph)]);
    let err = common::stderr(&out);
    assert_eq!(
        err.lines().last(),
        Some(
            "error: node 'hand': 'FGET P': malformed reply: expected 4 integers, got \"0 0 zero 0\""
        ),
        "{err}"
    );
    assert_eq!(out.status.code(), Some(1));
}
