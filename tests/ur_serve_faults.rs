//! `flowgrasp sim serve` against clients that misbehave on the wire in ways the packages
//! themselves do not show (tests/ur_serve.rs has the malformed packages and scripts): a
//! slow RTDE client, RTDE and script connections that drop in the middle.

mod ur_server;

use flowgrasp_ur_protocol::rtde::{ClientRequest, ControllerReply, Recipe, WireType};
use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};
use ur_server::{LineClient, RtdeClient, Server, fresh_base};

/// Subscribes `c` to `names` at 500 Hz and starts the stream; the recipe.
fn subscribe(c: &mut RtdeClient, names: &[String]) -> Recipe {
    c.negotiate();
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
    c.request(&ClientRequest::Start);
    assert_eq!(c.answer(), ControllerReply::Start { accepted: true });
    Recipe {
        id,
        names: names.to_vec(),
        types: types.iter().filter_map(|t| WireType::from_name(t)).collect(),
    }
}

/// The timestamp (first variable) of the next data package.
fn next_stamp(c: &mut RtdeClient, recipe: &Recipe) -> f64 {
    loop {
        if let ControllerReply::Data { body, .. } = c.reply() {
            let v = recipe.decode(&body).expect("recipe values");
            return v[0].as_f64().unwrap_or(f64::NAN);
        }
    }
}

#[test]
fn a_slow_client_loses_samples_and_never_slows_the_controller_or_the_others() {
    let s = Server::start(Some(fresh_base()), &[]);
    let port = s.port(30004);
    // About 1.1 kB a package at 500 Hz into a receive buffer of a few kB: the slow
    // client's connection is full within a second.
    let mut big = vec!["timestamp".to_owned()];
    big.extend((0..48).map(|i| format!("output_double_register_{i}")));
    big.extend((0..48).map(|i| format!("output_int_register_{i}")));
    big.extend(
        ["actual_q", "actual_qd", "target_q", "actual_TCP_pose", "actual_TCP_speed", "target_TCP_pose"]
            .map(String::from),
    );
    let mut slow = RtdeClient::connect(port);
    let size: libc::c_int = 4096;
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
    let slow_recipe = subscribe(&mut slow, &big);
    let mut fast = RtdeClient::connect(port);
    let fast_recipe = subscribe(&mut fast, &["timestamp".to_owned()]);
    // The fast client reads every sample for 3 s while the slow one reads nothing.
    let started = Instant::now();
    let mut stamps = vec![next_stamp(&mut fast, &fast_recipe)];
    while started.elapsed() < Duration::from_secs(3) {
        stamps.push(next_stamp(&mut fast, &fast_recipe));
    }
    for w in stamps.windows(2) {
        assert!((w[1] - w[0] - 0.002).abs() < 1e-9, "a tick missing: {w:?}");
    }
    // The slow client, reading at last: a gap where its samples were dropped, then the
    // live stream again (it was never disconnected).
    let mut seen = vec![next_stamp(&mut slow, &slow_recipe)];
    let gap_found = loop {
        let t = next_stamp(&mut slow, &slow_recipe);
        let gap = t - seen[seen.len() - 1] > 0.003;
        seen.push(t);
        if gap {
            break true;
        }
        if seen.len() > 5000 {
            break false;
        }
    };
    assert!(gap_found, "no sample lost in {} read", seen.len());
    let live = next_stamp(&mut fast, &fast_recipe);
    let caught_up = loop {
        let t = next_stamp(&mut slow, &slow_recipe);
        if t >= live {
            break t;
        }
    };
    assert!(caught_up - live < 0.5, "{caught_up} vs {live}");
    // The slow client drops without a word; the fast one streams on.
    drop(slow);
    let after = next_stamp(&mut fast, &fast_recipe);
    assert!(next_stamp(&mut fast, &fast_recipe) - after - 0.002 < 1e-9);
    drop(fast);
    let f = s.shutdown();
    let serve = &f.report["serve"];
    assert!(serve["dropped_samples"].as_u64().unwrap_or(0) > 0, "{serve}");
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
