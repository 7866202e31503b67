//! `flowgrasp sim serve` with this repo's own raw clients: RTDE streams and faults,
//! input ownership, the script ports' subset and errors, the dashboard, the safety
//! envelope. Each test has its own ports base, so they run side by side.

mod ur_server;

use flowgrasp_ur_protocol::rtde::{ClientRequest, ControllerReply, Recipe, Value, WireType};
use std::time::{Duration, Instant};
use ur_server::{LineClient, RtdeClient, Server, fresh_base, message_text, wait_for};

fn server() -> Server {
    Server::start(Some(fresh_base()), &[])
}

fn setup_inputs(c: &mut RtdeClient, names: &[&str]) -> ControllerReply {
    c.request(&ClientRequest::SetupInputs {
        names: names.iter().map(|n| n.to_string()).collect(),
    });
    c.answer()
}

#[test]
fn malformed_rtde_packages_get_error_messages_and_never_move_the_arm() {
    let s = server();
    let port = s.port(30004);
    let mut c = RtdeClient::connect(port);
    c.negotiate();
    // Wrong size: a protocol version request with 3 payload bytes.
    c.raw(&[0, 6, b'V', 0, 2, 0]);
    assert_eq!(
        message_text(&c.answer()),
        "package 'V': expected 2 payload bytes, got 3"
    );
    c.raw(&[0, 3, b'x']);
    assert_eq!(message_text(&c.answer()), "unknown package type 0x78");
    // A data package for a recipe never set up.
    c.raw(&[0, 8, b'U', 9, 0, 0, 0, 10]);
    assert_eq!(
        message_text(&c.answer()),
        "data package for input recipe 9, which was never set up"
    );
    assert_eq!(
        setup_inputs(&mut c, &["input_int_register_0", "input_double_register_0"]),
        ControllerReply::SetupInputs {
            recipe_id: Some(1),
            types: vec!["INT32".into(), "DOUBLE".into()]
        }
    );
    // Recipe 1 holds 12 bytes of values: 11 is the wrong size.
    let mut short = vec![0, 15, b'U', 1];
    short.extend_from_slice(&[0; 11]);
    c.raw(&short);
    assert_eq!(
        message_text(&c.answer()),
        "data package for recipe 1: expected 12 bytes of values, got 11"
    );
    // A name the controller does not serve.
    c.request(&ClientRequest::SetupOutputs {
        frequency: Some(125.0),
        names: vec!["timestamp".into(), "warp_drive".into()],
    });
    assert_eq!(
        c.answer(),
        ControllerReply::SetupOutputs {
            recipe_id: Some(0),
            types: vec!["DOUBLE".into(), "NOT_FOUND".into()]
        }
    );
    assert_eq!(
        message_text(&c.answer()),
        "output setup: variables not found: warp_drive"
    );
    // Truncated: a header announcing 20 bytes, 8 sent, then the connection drops.
    c.raw(&[0, 20, b'U', 1, 0, 0, 0, 3]);
    drop(c);
    // A size below the header cannot be framed: answered, then the connection closes.
    let mut d = RtdeClient::connect(port);
    d.raw(&[0, 2, b'V']);
    assert_eq!(
        message_text(&d.reply()),
        "package at byte 0: size 2 is smaller than the 3-byte header; closing the connection"
    );
    assert!(d.closed());
    std::thread::sleep(Duration::from_millis(100));
    let f = s.shutdown();
    assert_eq!(f.code, Some(0));
    let serve = &f.report["serve"];
    assert_eq!(serve["protocol_errors"], 7, "{serve}");
    let errors: Vec<&str> = serve["errors"]
        .as_array()
        .expect("errors")
        .iter()
        .filter_map(|e| e.as_str())
        .collect();
    assert!(
        errors
            .iter()
            .any(|e| e.ends_with("connection closed inside a package (8 bytes, 20 announced)")),
        "{errors:?}"
    );
    assert!(
        errors
            .iter()
            .any(|e| e.ends_with("unknown package type 0x78")),
        "{errors:?}"
    );
    assert!(f.logged("unknown package type 0x78"));
    // The arm never moved.
    let (first, last) = (&f.trace.rows[0], &f.trace.rows[f.trace.rows.len() - 1]);
    assert_eq!((first.1, first.2), (last.1, last.2));
    assert_eq!(serve["commands"], 0);
}

#[test]
fn an_input_held_by_one_client_is_in_use_for_another_until_it_leaves() {
    let s = server();
    let mut a = RtdeClient::connect(s.port(30004));
    a.negotiate();
    assert!(matches!(
        setup_inputs(&mut a, &["input_int_register_0"]),
        ControllerReply::SetupInputs {
            recipe_id: Some(1),
            ..
        }
    ));
    let mut b = RtdeClient::connect(s.port(30004));
    b.negotiate();
    assert_eq!(
        setup_inputs(&mut b, &["input_int_register_0", "input_double_register_1"]),
        ControllerReply::SetupInputs {
            recipe_id: Some(0),
            types: vec!["IN_USE".into(), "DOUBLE".into()]
        }
    );
    assert_eq!(
        message_text(&b.answer()),
        "input setup refused: input_int_register_0 (IN_USE)"
    );
    assert_eq!(
        setup_inputs(&mut b, &["actual_q"]),
        ControllerReply::SetupInputs {
            recipe_id: Some(0),
            types: vec!["NOT_FOUND".into()]
        }
    );
    b.answer();
    drop(a);
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        match setup_inputs(&mut b, &["input_int_register_0", "input_double_register_1"]) {
            ControllerReply::SetupInputs {
                recipe_id: Some(1),
                types,
            } => {
                assert_eq!(types, ["INT32", "DOUBLE"]);
                break;
            }
            _ => {
                b.answer();
                assert!(Instant::now() < deadline, "the register was never released");
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
    // The written registers read back through an output recipe.
    b.request(&ClientRequest::SetupOutputs {
        frequency: Some(50.0),
        names: vec![
            "input_int_register_0".into(),
            "input_double_register_1".into(),
        ],
    });
    let ControllerReply::SetupOutputs {
        recipe_id: Some(1),
        types,
    } = b.answer()
    else {
        panic!("output recipe");
    };
    assert_eq!(types, ["INT32", "DOUBLE"]);
    let names = vec![
        "input_int_register_0".to_owned(),
        "input_double_register_1".to_owned(),
    ];
    let input = Recipe {
        id: 1,
        names: names.clone(),
        types: vec![WireType::Int32, WireType::Double],
    };
    let body = input
        .encode(&[Value::Int32(42), Value::Double(-1.25)])
        .expect("values");
    b.request(&ClientRequest::Data {
        recipe_id: Some(1),
        body,
    });
    b.request(&ClientRequest::Start);
    assert_eq!(b.answer(), ControllerReply::Start { accepted: true });
    let output = Recipe {
        id: 1,
        names,
        types: vec![WireType::Int32, WireType::Double],
    };
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        if let ControllerReply::Data {
            recipe_id: Some(1),
            body,
        } = b.reply()
        {
            if output.decode(&body).expect("recipe values")
                == [Value::Int32(42), Value::Double(-1.25)]
            {
                break;
            }
        }
        assert!(
            Instant::now() < deadline,
            "the written registers never came back"
        );
    }
    s.shutdown();
}

#[test]
fn outputs_stream_at_the_requested_frequency_up_to_the_controllers() {
    let s = server();
    let mut c = RtdeClient::connect(s.port(30004));
    c.negotiate();
    c.request(&ClientRequest::GetControllerVersion);
    assert_eq!(
        c.answer(),
        ControllerReply::ControllerVersion {
            major: 5,
            minor: 4,
            bugfix: 3,
            build: 0
        }
    );
    c.request(&ClientRequest::SetupOutputs {
        frequency: Some(600.0),
        names: vec!["timestamp".into()],
    });
    assert_eq!(
        c.answer(),
        ControllerReply::SetupOutputs {
            recipe_id: Some(0),
            types: vec!["DOUBLE".into()]
        }
    );
    assert_eq!(
        message_text(&c.answer()),
        "output setup: frequency 600 Hz outside (0, 500] Hz"
    );
    let names = [
        "timestamp",
        "actual_q",
        "robot_status_bits",
        "safety_status_bits",
        "runtime_state",
        "output_int_register_0",
    ];
    c.request(&ClientRequest::SetupOutputs {
        frequency: Some(100.0),
        names: names.iter().map(|n| n.to_string()).collect(),
    });
    let ControllerReply::SetupOutputs {
        recipe_id: Some(1),
        types,
    } = c.answer()
    else {
        panic!("output recipe");
    };
    assert_eq!(
        types,
        ["DOUBLE", "VECTOR6D", "UINT32", "UINT32", "UINT32", "INT32"]
    );
    let recipe = Recipe {
        id: 1,
        names: names.iter().map(|n| n.to_string()).collect(),
        types: types
            .iter()
            .filter_map(|t| WireType::from_name(t))
            .collect(),
    };
    c.request(&ClientRequest::Start);
    assert_eq!(c.answer(), ControllerReply::Start { accepted: true });
    let mut stamps = Vec::new();
    while stamps.len() < 30 {
        if let ControllerReply::Data {
            recipe_id: Some(1),
            body,
        } = c.reply()
        {
            let v = recipe.decode(&body).expect("recipe values");
            stamps.push(v[0].as_f64().unwrap_or(f64::NAN));
            // Power on, no program; normal safety; stopped.
            assert_eq!(
                &v[2..],
                [
                    Value::Uint32(1),
                    Value::Uint32(1),
                    Value::Uint32(1),
                    Value::Int32(0)
                ]
            );
        }
    }
    for w in stamps.windows(2) {
        assert!((w[1] - w[0] - 0.01).abs() < 1e-9, "{stamps:?}");
    }
    c.request(&ClientRequest::Pause);
    assert_eq!(c.answer(), ControllerReply::Pause { accepted: true });
    s.shutdown();
}

#[test]
fn malformed_urscript_is_refused_with_its_error_and_never_moves_the_arm() {
    let s = server();
    let mut script = LineClient::connect(s.port(30002));
    script.send("movel(p[0.5, 0.1], a=1)\n");
    assert_eq!(
        script.line(),
        "error: secondary: script refused: line 1:1: movel pose needs 6 numbers, got 2"
    );
    script.send("def f():\n  movel(p[0.6,0,0.3,3.14,0,0])\n  fly()\nend\n");
    assert!(
        script
            .line()
            .starts_with("error: secondary: script refused: line 3:1: unknown function 'fly'")
    );
    script.send("movej([0,0,0,0,0,0]\n");
    assert_eq!(
        script.line(),
        "error: secondary: script refused: line 1:20: expected ',' or ')'"
    );
    let mut d = LineClient::dashboard(s.port(29999));
    assert_eq!(d.ask("running"), "Program running: false");
    drop(d);
    let f = s.shutdown();
    assert_eq!(f.report["serve"]["protocol_errors"], 3);
    assert_eq!(f.report["serve"]["commands"], 0);
    let (first, last) = (&f.trace.rows[0], &f.trace.rows[f.trace.rows.len() - 1]);
    assert_eq!((first.1, first.2), (last.1, last.2));
}

/// The TCP's y at the trace row nearest after `t_us`.
fn y_at(f: &ur_server::Finished, t_us: u64) -> f64 {
    f.trace
        .rows
        .iter()
        .find(|r| r.0 >= t_us)
        .map_or(f64::NAN, |r| r.2[1])
}

#[test]
fn a_speedl_whose_time_runs_out_stops_the_arm_by_itself() {
    let s = server();
    let mut script = LineClient::connect(s.port(30003));
    // 0.05 m/s along y for 0.5 s, then no further command: the client stopped sending.
    script.send("speedl([0, 0.05, 0, 0, 0, 0], 1.0, 0.5)\n");
    let mut d = LineClient::dashboard(s.port(29999));
    wait_for(&mut d, "running", "Program running: true");
    wait_for(&mut d, "running", "Program running: false");
    // The ramp down (0.05 s), then half a second at rest.
    std::thread::sleep(Duration::from_millis(600));
    drop(d);
    let f = s.shutdown();
    let rows = &f.trace.rows;
    let moved = rows[rows.len() - 1].2[1] - rows[0].2[1];
    assert!((moved - 0.025).abs() < 0.0005, "moved {moved} m");
    // At rest well before the end: the last 0.5 s of the trace did not move.
    let end = rows[rows.len() - 1].0;
    assert_eq!(y_at(&f, end - 500_000), rows[rows.len() - 1].2[1]);
}

#[test]
fn a_script_program_runs_its_moves_in_order_and_the_dashboard_follows_it() {
    let s = server();
    let mut d = LineClient::dashboard(s.port(29999));
    assert_eq!(d.ask("PolyscopeVersion"), "URSoftware 5.4.3.0");
    assert_eq!(d.ask("robotmode"), "Robotmode: RUNNING");
    assert_eq!(d.ask("safetymode"), "Safetymode: NORMAL");
    assert_eq!(d.ask("programState"), "STOPPED <unnamed>");
    assert_eq!(d.ask("is in remote control"), "true");
    assert_eq!(d.ask("fly away"), "could not understand: 'fly away'");
    assert_eq!(d.ask("stop"), "Failed to execute: stop");
    let mut script = LineClient::connect(s.port(30001));
    script.send("def square():\n  movel(p[0.75, 0.08, 0.5, 3.14159265358979, 0, 0], a=1.2, v=0.25)\n  movel(p[0.75, 0.13, 0.5, 3.14159265358979, 0, 0], a=1.2, v=0.25)\n  textmsg(\"done\")\nend\n");
    wait_for(&mut d, "running", "Program running: true");
    assert_eq!(d.ask("programState"), "PLAYING square");
    assert_eq!(d.ask("pause"), "Pausing program");
    assert_eq!(d.ask("programState"), "PAUSED square");
    assert_eq!(d.ask("play"), "Starting program");
    wait_for(&mut d, "running", "Program running: false");
    assert_eq!(d.ask("quit"), "Disconnected");
    let f = s.shutdown();
    let last = f.trace.rows[f.trace.rows.len() - 1].2;
    assert!(
        (last[0] - 0.75).abs() < 1e-6
            && (last[1] - 0.13).abs() < 1e-6
            && (last[2] - 0.5).abs() < 1e-6,
        "{last:?}"
    );
    assert!(f.logged("textmsg: done"), "{:?}", f.log);
    assert_eq!(f.report["serve"]["commands"], 3);
}

#[test]
fn leaving_the_safety_envelope_latches_a_protective_stop_until_unlocked() {
    let s = server();
    let mut d = LineClient::dashboard(s.port(29999));
    let mut script = LineClient::connect(s.port(30002));
    // Into the table: the target is below the workspace floor.
    script.send("movel(p[0.7, 0.08, -0.05, 3.14159265358979, 0, 0])\n");
    wait_for(&mut d, "safetymode", "Safetymode: PROTECTIVE_STOP");
    // Latched: a valid move is refused too.
    script.send("movel(p[0.7, 0.1, 0.5, 3.14159265358979, 0, 0])\n");
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(d.ask("safetystatus"), "Safetystatus: PROTECTIVE_STOP");
    assert_eq!(d.ask("unlock protective stop"), "Protective stop releasing");
    assert_eq!(d.ask("safetymode"), "Safetymode: NORMAL");
    // Faster than the TCP speed limit: refused.
    script.send("speedl([2.0, 0, 0, 0, 0, 0], 1.0, 1.0)\n");
    wait_for(&mut d, "safetymode", "Safetymode: PROTECTIVE_STOP");
    d.ask("unlock protective stop");
    // A speedl down into the table: stopped at the workspace floor, latched.
    script.send("speedl([0, 0, -0.5, 0, 0, 0], 2.0, 2.0)\n");
    wait_for(&mut d, "safetymode", "Safetymode: PROTECTIVE_STOP");
    drop(d);
    let f = s.shutdown();
    let summary = &f.report["summary"];
    assert_eq!(summary["refused"], 3, "{summary}");
    assert_eq!(summary["protective_stops"], 3, "{summary}");
    let z = f.trace.rows[f.trace.rows.len() - 1].2[2];
    assert!((0.02..0.03).contains(&z), "stopped at z = {z}");
    assert!(f.logged("outside the workspace box"), "{:?}", f.log);
}
