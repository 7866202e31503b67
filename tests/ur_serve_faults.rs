//! `flowgrasp sim serve` against clients that misbehave on the wire in ways the packages
//! themselves do not show (tests/ur_serve.rs has the malformed packages and scripts): a
//! slow RTDE client, RTDE and script connections that drop in the middle.

mod ur_server;

use flowgrasp_ur_protocol::rtde::{ClientRequest, ControllerReply, Recipe, WireType};
use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};
use ur_server::{LineClient, RtdeClient, Server, fresh_base};

/// Subscribes `c` to `copies` recipes of `names` at 500 Hz and starts the stream; the
/// first recipe.
fn subscribe(c: &mut RtdeClient, names: &[String], copies: u8) -> Recipe {
    c.negotiate();
    let mut first = None;
    for _ in 0..copies {
        c.request(&ClientRequest::SetupOutputs {
            frequency: Some(500.0),
            names: names.to_vec(),
        });
        let ControllerReply::SetupOutputs {
            recipe_id: Some(id),
            types,
        } = c.answer()
        else {
            panic!("output recipe");
        };
        assert!(id > 0, "{types:?}");
        first.get_or_insert((id, types));
    }
    let (id, types) = first.expect("one recipe at least");
    c.request(&ClientRequest::Start);
    assert_eq!(c.answer(), ControllerReply::Start { accepted: true });
    Recipe {
        id,
        names: names.to_vec(),
        types: types
            .iter()
            .filter_map(|t| WireType::from_name(t))
            .collect(),
    }
}

/// The timestamp (first variable) of the next data package of `recipe`.
fn next_stamp(c: &mut RtdeClient, recipe: &Recipe) -> f64 {
    loop {
        if let ControllerReply::Data {
            recipe_id: Some(id),
            body,
        } = c.reply()
            && id == recipe.id
        {
            let v = recipe.decode(&body).expect("recipe values");
            return v[0].as_f64().unwrap_or(f64::NAN);
        }
    }
}

#[test]
fn a_slow_client_loses_samples_and_never_slows_the_controller_or_the_others() {
    let s = Server::start(Some(fresh_base()), &[]);
    let port = s.port(30004);
    // Three recipes of about 1.8 kB at 500 Hz (2.7 MB/s) into a receive buffer of 128 kB
    // (the kernel doubles what is asked; windows smaller than two loopback segments of
    // 64 kB would crawl once read): the slow client's connection, with the controller's
    // send buffer of a few MB, is full within 3 s.
    let mut big = vec!["timestamp".to_owned()];
    big.extend((0..48).map(|i| format!("output_double_register_{i}")));
    big.extend((0..48).map(|i| format!("output_int_register_{i}")));
    big.extend(
        [
            "actual_q",
            "actual_qd",
            "target_q",
            "actual_TCP_pose",
            "actual_TCP_speed",
            "target_TCP_pose",
            "target_qd",
            "target_qdd",
            "target_current",
            "target_moment",
            "actual_current",
            "joint_control_output",
            "actual_TCP_force",
            "target_TCP_speed",
            "joint_temperatures",
            "actual_joint_voltage",
            "actual_current_as_torque",
            "ft_raw_wrench",
            "payload_inertia",
        ]
        .map(String::from),
    );
    let mut slow = RtdeClient::connect(port);
    let size: libc::c_int = 65_536;
    // SAFETY: a valid socket of this test and a c_int option value.
    let set = unsafe {
        libc::setsockopt(
            slow.stream.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_RCVBUF,
            (&size as *const libc::c_int).cast(),
            std::mem::size_of::<libc::c_int>() as libc::socklen_t,
        )
    };
    assert_eq!(set, 0);
    let slow_recipe = subscribe(&mut slow, &big, 3);
    let mut fast = RtdeClient::connect(port);
    let fast_recipe = subscribe(&mut fast, &["timestamp".to_owned()], 1);
    // The fast client reads every sample for 3 s while the slow one reads nothing.
    let started = Instant::now();
    let mut stamps = vec![next_stamp(&mut fast, &fast_recipe)];
    while started.elapsed() < Duration::from_secs(3) {
        stamps.push(next_stamp(&mut fast, &fast_recipe));
    }
    // The slow client, reading at last for a second: samples in order, with gaps where
    // they were dropped.
    let started = Instant::now();
    let mut seen = vec![next_stamp(&mut slow, &slow_recipe)];
    while started.elapsed() < Duration::from_secs(1) {
        seen.push(next_stamp(&mut slow, &slow_recipe));
    }
    assert!(seen.windows(2).all(|w| w[1] > w[0]), "out of order");
    let gaps = seen.windows(2).filter(|w| w[1] - w[0] > 0.003).count();
    assert!(gaps > 0, "no sample lost in {} read", seen.len());
    // The slow client drops without a word. The fast one lost nothing all along, though
    // it too was not read during that second (its few bytes a sample fit its buffer).
    drop(slow);
    for _ in 0..1000 {
        stamps.push(next_stamp(&mut fast, &fast_recipe));
    }
    for w in stamps.windows(2) {
        assert!((w[1] - w[0] - 0.002).abs() < 1e-9, "a tick missing: {w:?}");
    }
    drop(fast);
    let f = s.shutdown();
    let serve = &f.report["serve"];
    assert!(
        serve["dropped_samples"].as_u64().unwrap_or(0) > 0,
        "{serve}"
    );
    assert_eq!(serve["protocol_errors"], 0, "{serve}");
}

#[test]
fn a_script_connection_that_drops_leaves_its_program_running_as_a_controller_does() {
    let s = Server::start(Some(fresh_base()), &[]);
    let mut script = LineClient::connect(s.port(30002));
    script.send("movel(p[0.75, 0.08, 0.5, 3.14159265358979, 0, 0], a=1.2, v=0.25)\n");
    let mut d = LineClient::dashboard(s.port(29999));
    let deadline = Instant::now() + Duration::from_secs(10);
    while d.ask("running") != "Program running: true" {
        assert!(Instant::now() < deadline, "the movel never started");
        std::thread::sleep(Duration::from_millis(10));
    }
    drop(script);
    while d.ask("running") != "Program running: false" {
        assert!(Instant::now() < deadline, "the movel never ended");
        std::thread::sleep(Duration::from_millis(20));
    }
    drop(d);
    let f = s.shutdown();
    let last = f.trace.rows[f.trace.rows.len() - 1].2;
    assert!((last[0] - 0.75).abs() < 1e-6, "{last:?}");
    assert_eq!(f.report["serve"]["protocol_errors"], 0);
}
