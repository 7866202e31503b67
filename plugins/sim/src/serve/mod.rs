//! `flowgrasp sim serve`: the simulated cell in real time, served as a Universal Robots
//! controller on loopback (docs/robots.md): dashboard, script ports and RTDE, with the
//! controller's safety envelope. The world runs on the calling thread, one 500 Hz tick per
//! 2 ms of wall time; each connection has its own thread and talks to the world through a
//! channel, so a slow or broken client never holds the arm.

mod camera;
mod controller;
mod files;
mod hand;
mod hand_conn;
mod hand_pty;
mod motion;
mod ports;
mod program;
mod registers;
mod report;
mod rtde_conn;
mod rtde_control;
mod snapshot;
mod text_conn;
mod version;

pub use camera::CAMERA_OFFSET;
pub use ports::{STANDARD_BASE, Service};

use controller::{Controller, ToWorld};
use files::AtomicFile;
use rtde_conn::{InputOwners, RtdeConnection};
use std::net::{IpAddr, TcpListener};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::{Duration, Instant};

#[derive(Clone, Debug)]
pub struct ServeArgs {
    pub scene: String,
    pub seed: u64,
    pub lighting: String,
    pub bind: String,
    /// Ports are `ports_base + (standard - 29999)`.
    pub ports_base: u16,
    /// Wall-clock seconds to serve; `None` until the dashboard's `shutdown`.
    pub duration_s: Option<f64>,
    pub report: Option<PathBuf>,
    /// Every tick's time, joints and TCP pose as CSV (for comparing clients' readings).
    pub trace: Option<PathBuf>,
    /// Answer as a CB3 controller (RTDE output at most 125 Hz).
    pub cb3: bool,
    /// Render the camera and serve it as a DV network stream on `ports_base + CAMERA_OFFSET`.
    pub camera: bool,
}

impl Default for ServeArgs {
    fn default() -> Self {
        ServeArgs {
            scene: "three_boxes".into(),
            seed: 7,
            lighting: "normal".into(),
            bind: "127.0.0.1".into(),
            ports_base: STANDARD_BASE,
            duration_s: None,
            report: None,
            trace: None,
            cb3: false,
            camera: false,
        }
    }
}

/// What `serve` leaves behind: the report and its text block.
pub struct ServeOutcome {
    pub report: serde_json::Value,
    pub text: String,
}

const TICK: Duration = Duration::from_micros(crate::arm::TICK_US);
/// A tick this late is counted, and the schedule starts again from now (no catch-up burst).
const LATE: Duration = Duration::from_millis(10);
/// After `shutdown`, time for the connection threads to deliver their last answers.
const LINGER: Duration = Duration::from_millis(100);

/// Serves until `duration_s` has passed or a dashboard client sends `shutdown`.
pub fn serve(args: &ServeArgs) -> Result<ServeOutcome, String> {
    if let Some(d) = args.duration_s
        && !(d > 0.0 && d <= 86_400.0)
    {
        return Err(format!("--duration-s {d} must be in (0, 86400]"));
    }
    let ip: IpAddr = args
        .bind
        .parse()
        .map_err(|_| format!("--bind {}: not an IP address", args.bind))?;
    let (mut world, _) =
        crate::cli::world_for(&args.scene, args.seed, &args.lighting, "none", 0.1)?;
    // Without the camera: no rendering (kinematics, grasps and ground truth only).
    world.config.render = args.camera;
    let mut camera = match args.camera {
        true => Some(camera::CameraServer::start(
            ip,
            args.ports_base,
            world.geometry().resolution,
        )?),
        false => None,
    };
    let version = if args.cb3 {
        version::CB3
    } else {
        version::E_SERIES
    };
    let mut listeners = Vec::new();
    for service in Service::ALL {
        let port = service.port(args.ports_base).ok_or_else(|| {
            format!(
                "--ports-base {}: the {service} port passes 65535",
                args.ports_base
            )
        })?;
        let listener = TcpListener::bind((ip, port))
            .map_err(|e| format!("cannot listen on {ip}:{port} ({service}): {e}"))?;
        listeners.push((service, listener));
    }
    let mut trace = args.trace.as_deref().map(AtomicFile::create).transpose()?;
    if let Some(t) = &mut trace {
        t.write_all(b"t_us,q0,q1,q2,q3,q4,q5,x,y,z,rx,ry,rz\n")?;
    }
    let (to_world, from_connections) = channel();
    let owners = InputOwners::default();
    let ids = Arc::new(AtomicU64::new(1));
    let listening: Vec<String> = listeners
        .iter()
        .map(|(s, l)| {
            format!(
                "{s} {}",
                l.local_addr().map_or("?".into(), |a| a.to_string())
            )
        })
        .collect();
    for (service, listener) in listeners {
        accept(
            service,
            listener,
            to_world.clone(),
            owners.clone(),
            ids.clone(),
            version,
        );
    }
    let pty = hand_pty::HandPty::open()?;
    let pty_path = pty.path.display().to_string();
    // Before the listening line: a client that waits for that line knows the path.
    eprintln!("serve: hand: BH8 supervisory protocol on pty {pty_path}");
    pty.serve(to_world.clone());
    drop(to_world);
    let mut listening = listening;
    if let Some(c) = &camera {
        listening.push(format!("camera {}", c.address()));
    }
    eprintln!("serve: listening: {}", listening.join(", "));
    let mut controller = Controller::new(world, version);
    let end = args
        .duration_s
        .map(|d| Instant::now() + Duration::from_secs_f64(d));
    run(
        &mut controller,
        &from_connections,
        end,
        trace.as_mut(),
        camera.as_mut(),
    )?;
    if let Some(c) = camera.take() {
        let events = c.events;
        let stats = c.close();
        eprintln!(
            "serve: camera: {events} events in {} packets to {} client(s)",
            stats.packets, stats.accepted
        );
    }
    if let Some(t) = trace {
        t.finish()?;
    }
    let (mut report, text) = report::build(&controller, args.ports_base, &args.bind);
    report["serve"]["hand"]["pty"] = pty_path.into();
    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&report).unwrap_or_default() + "\n";
        files::write(path, json.as_bytes()).map_err(|e| format!("cannot write the report: {e}"))?;
    }
    Ok(ServeOutcome { report, text })
}

/// The world's thread: messages, one tick, the trace; every 2 ms of wall time.
fn run(
    c: &mut Controller,
    messages: &Receiver<ToWorld>,
    end: Option<Instant>,
    mut trace: Option<&mut AtomicFile>,
    mut camera: Option<&mut camera::CameraServer>,
) -> Result<(), String> {
    let mut next = Instant::now();
    let mut stopping: Option<Instant> = None;
    loop {
        while let Ok(m) = messages.try_recv() {
            c.handle(m);
        }
        let s = c.tick();
        if let Some(camera) = camera.as_deref_mut() {
            camera.send(&c.camera_events);
        }
        if let Some(t) = trace.as_deref_mut() {
            let values: Vec<String> =
                s.q.iter()
                    .chain(&s.tcp_pose)
                    .map(|v| v.to_string())
                    .collect();
            t.write_all(format!("{},{}\n", c.world.now_us(), values.join(",")).as_bytes())?;
        }
        let now = Instant::now();
        if c.shutdown {
            let since = *stopping.get_or_insert(now);
            if now - since >= LINGER {
                return Ok(());
            }
        }
        if end.is_some_and(|e| now >= e) {
            return Ok(());
        }
        next += TICK;
        if next > now {
            std::thread::sleep(next - now);
        } else if now - next > LATE {
            c.stats.late_ticks += 1;
            next = now;
        }
    }
}

/// Accepts connections of one service, each on its own thread.
fn accept(
    service: Service,
    listener: TcpListener,
    to_world: Sender<ToWorld>,
    owners: InputOwners,
    ids: Arc<AtomicU64>,
    version: version::ControllerVersion,
) {
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(stream) = stream else {
                continue;
            };
            let conn = ids.fetch_add(1, Ordering::Relaxed);
            let (to_world, owners) = (to_world.clone(), owners.clone());
            std::thread::spawn(move || match service {
                Service::Dashboard => text_conn::dashboard(stream, to_world),
                Service::Rtde => RtdeConnection::serve(stream, conn, to_world, owners, version),
                Service::Hand => {
                    // The echo and the rest of a reply are two writes: send each at once.
                    let _ = stream.set_nodelay(true);
                    if let Ok(output) = stream.try_clone() {
                        hand_conn::session(stream, output, to_world);
                    }
                }
                _ => text_conn::script(stream, service.to_string(), to_world),
            });
        }
    });
}
