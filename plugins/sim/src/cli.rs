//! Library side of `flowgrasp sim render` and `flowgrasp sim record` (the binary parses the
//! arguments and calls these).

use crate::image_out::Image;
use crate::plugin::CellParams;
use crate::render::{Frame, Renderer};
use crate::scene::ObjectState;
use crate::trajectory::Trajectory;
use crate::world::World;
use flowgrasp_engine::output::Outputs;
use flowgrasp_engine::picture::{Corner, Rect, time_text};
use flowgrasp_engine::recording::{FlushPolicy, Header, RecordingWriter};
use flowgrasp_engine::{Payload, Resolution};
use nalgebra::Point2;
use std::path::{Path, PathBuf};

/// `flowgrasp sim render --scene S --seed N --out DIR`.
#[derive(Clone, Debug)]
pub struct RenderArgs {
    pub scene: String,
    pub seed: u64,
    pub lighting: String,
    pub out: PathBuf,
    /// Length of the event frame's time slice, milliseconds.
    pub window_ms: f64,
    /// Camera speed (along base y) during the slice, m/s.
    pub speed: f64,
}

impl Default for RenderArgs {
    fn default() -> Self {
        RenderArgs {
            scene: "three_boxes".into(),
            seed: 7,
            lighting: "normal".into(),
            out: PathBuf::from("."),
            window_ms: 30.0,
            speed: 0.1,
        }
    }
}

/// What `render` wrote.
#[derive(Clone, Debug)]
pub struct RenderReport {
    pub intensity: PathBuf,
    pub events: PathBuf,
    pub top: PathBuf,
    pub event_count: usize,
    /// The captions of events.png: its time window (top left) and colour legend (top right).
    pub events_time: Rect,
    pub events_legend: Rect,
}

const INK: [u8; 3] = [0, 0, 0];
const PAPER: [u8; 3] = [235, 235, 235];
pub const ON: [u8; 3] = [0, 0, 255];
pub const OFF: [u8; 3] = [255, 0, 0];

pub fn world_for(
    scene: &str,
    seed: u64,
    lighting: &str,
    trajectory: &str,
    speed: f64,
) -> Result<(World, CellParams), String> {
    let mut params = CellParams::defaults();
    params.scene = scene.to_owned();
    params.seed = seed;
    params.lighting = lighting.to_owned();
    params.trajectory = trajectory.to_owned();
    params.speed = speed;
    // The options set here are the cell's parameters of the same names.
    let config = params.world_config(Path::new(".")).map_err(|problems| {
        let lines: Vec<String> = problems
            .iter()
            .map(|p| format!("--{} {}", p.param, p.message))
            .collect();
        lines.join("; ")
    })?;
    Ok((World::new(config)?, params))
}

/// Writes `intensity.png` (the rendered view from the start pose), `events.png` (events of
/// one time slice while the camera moves: ON blue, OFF red on white, as in the paper's SAE
/// figure) and `top.png` (the scene from above with object ids) into `args.out`.
pub fn render(args: &RenderArgs) -> Result<RenderReport, String> {
    if !(args.window_ms > 0.0 && args.window_ms <= 10_000.0) {
        return Err(format!(
            "window_ms = {} must be in (0, 10000]",
            args.window_ms
        ));
    }
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let (mut world, _) = world_for(&args.scene, args.seed, &args.lighting, "linear", args.speed)?;
    let res = world.camera.geometry.resolution;

    // Intensity from the start pose, normalised by the lighting so both presets look alike.
    let renderer = Renderer::new(res, world.camera.geometry.intrinsics);
    let mut frame = Frame::default();
    renderer.render(
        &world.scene,
        &world.camera.true_pose(&world.arm.tcp()),
        &mut frame,
    );
    let scale = world.scene.lighting.scale();
    let mut intensity = Image::new(res.width as u32, res.height as u32, 1, 0);
    for (p, v) in intensity.data.iter_mut().zip(&frame.intensity) {
        *p = ((*v as f64 / scale).clamp(0.0, 1.0) * 255.0).round() as u8;
    }
    intensity.caption(Corner::TopLeft, &[(None, &time_text(0))], INK, PAPER);
    let intensity_path = args.out.join("intensity.png");
    intensity.write_png(&intensity_path)?;

    // Events over the slice.
    let mut events = Image::new(res.width as u32, res.height as u32, 3, 255);
    let slice_us = 10_000;
    let slices = ((args.window_ms * 1000.0) as u64).div_ceil(slice_us);
    let mut count = 0;
    for _ in 0..slices {
        for e in world.step(slice_us).events {
            events.put(e.x as i64, e.y as i64, if e.polarity { &ON } else { &OFF });
            count += 1;
        }
    }
    let end_us = slices * slice_us;
    let window = format!("t 0.000-{:.3} s", end_us as f64 * 1e-6);
    let events_time = events.caption(Corner::TopLeft, &[(None, &window)], INK, PAPER);
    let legend = [(Some(ON), "ON"), (Some(OFF), "OFF")];
    let events_legend = events.caption(Corner::TopRight, &legend, INK, PAPER);
    let events_path = args.out.join("events.png");
    events.write_png(&events_path)?;

    let top_path = args.out.join("top.png");
    let mut top = top_view(&world);
    top.caption(Corner::TopLeft, &[(None, &time_text(end_us))], INK, PAPER);
    let legend = [
        (Some(OBJECT_TINT), "object (id)"),
        (Some(TABLE_TINT), "table"),
    ];
    top.caption(Corner::TopRight, &legend, INK, PAPER);
    top.write_png(&top_path)?;
    Ok(RenderReport {
        intensity: intensity_path,
        events: events_path,
        top: top_path,
        event_count: count,
        events_time,
        events_legend,
    })
}

/// The legend's swatches of the top view: an object of albedo 0.8 and the bare table.
const OBJECT_TINT: [u8; 3] = [204, 204, 153];
const TABLE_TINT: [u8; 3] = [89, 89, 89];

/// Top view, 2 mm per pixel, of the region around the objects; image up = base +x, image
/// right = base -y (as seen standing behind the robot). Objects are filled grey by albedo
/// and labelled with their ids in black.
pub fn top_view(world: &World) -> Image {
    const RES: f64 = 0.002;
    let (x0, x1, y0, y1) = (0.3, 1.1, -0.45, 0.45);
    let (w, h) = (((y1 - y0) / RES) as u32, ((x1 - x0) / RES) as u32);
    let mut img = Image::new(w, h, 3, 0);
    let to_world = |u: u32, v: u32| (x1 - (v as f64 + 0.5) * RES, y1 - (u as f64 + 0.5) * RES);
    let footprints: Vec<(u8, Vec<Point2<f64>>)> = world
        .scene
        .objects
        .iter()
        .filter(|o| o.state != ObjectState::Placed)
        .map(|o| {
            let pts: Vec<Point2<f64>> =
                o.shape.points().iter().map(|p| (o.pose * p).xy()).collect();
            ((o.albedo * 255.0) as u8, convex_hull_2d(pts))
        })
        .collect();
    for v in 0..h {
        for u in 0..w {
            let (x, y) = to_world(u, v);
            let table = (world.scene.table.albedo
                * world.scene.table.texture.sample(x, y) as f64
                * 255.0) as u8;
            let mut c = [table, table, table];
            for (grey, hull) in &footprints {
                if inside(hull, &Point2::new(x, y)) {
                    c = [*grey, *grey, (*grey as u16 * 3 / 4) as u8];
                }
            }
            img.put(u as i64, v as i64, &c);
        }
    }
    for o in world
        .scene
        .objects
        .iter()
        .filter(|o| o.state != ObjectState::Placed)
    {
        let (x, y) = (o.pose.translation.x, o.pose.translation.y);
        let (u, v) = ((y1 - y) / RES, (x1 - x) / RES);
        let text = o.id.to_string();
        let scale = 4;
        let width = text.len() as i64 * 4 * scale;
        img.draw_digits(
            &text,
            u as i64 - width / 2,
            v as i64 - 5 * scale / 2,
            scale,
            &[0, 0, 0],
        );
    }
    img
}

/// Monotone-chain convex hull, counter-clockwise.
fn convex_hull_2d(mut pts: Vec<Point2<f64>>) -> Vec<Point2<f64>> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup_by(|a, b| (a.x - b.x).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12);
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Point2<f64>> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point2<f64>>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for p in iter {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop();
    }
    hull
}

fn inside(hull: &[Point2<f64>], p: &Point2<f64>) -> bool {
    hull.len() >= 3
        && (0..hull.len()).all(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x) >= 0.0
        })
}

/// `flowgrasp sim record --scene S --seed N --trajectory linear|slosh --out FILE`.
#[derive(Clone, Debug)]
pub struct RecordArgs {
    pub scene: String,
    pub seed: u64,
    pub lighting: String,
    pub trajectory: String,
    /// Linear trajectory speed, m/s.
    pub speed: f64,
    pub duration_s: f64,
    pub slice_us: u64,
    /// The events recording; the other streams go beside it (see `RecordReport`).
    pub out: PathBuf,
    /// When each stream's buffered blocks reach its file (what a killed recording loses).
    pub flush: FlushPolicy,
}

impl Default for RecordArgs {
    fn default() -> Self {
        RecordArgs {
            scene: "three_boxes".into(),
            seed: 7,
            lighting: "normal".into(),
            trajectory: "linear".into(),
            speed: 0.1,
            duration_s: 1.0,
            slice_us: 10_000,
            out: PathBuf::from("sim.fgr"),
            flush: FlushPolicy::default(),
        }
    }
}

/// The files `record` wrote: one native recording per stream (the format holds one kind per
/// file): `FILE` (events) and `FILE` with `.labels`, `.poses`, `.objects`, `.robot_state` and
/// `.camera` before its extension.
#[derive(Clone, Debug)]
pub struct RecordReport {
    pub files: Vec<(String, PathBuf)>,
    pub events: u64,
}

/// The path of a stream's recording beside `events`: `run.fgr` -> `run.poses.fgr`.
pub fn sibling(events: &Path, kind: &str) -> PathBuf {
    let stem = events
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sim".into());
    let ext = events
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "fgr".into());
    events.with_file_name(format!("{stem}.{kind}.{ext}"))
}

pub fn record(args: &RecordArgs) -> Result<RecordReport, String> {
    if Trajectory::parse(&args.trajectory, args.speed)? == Trajectory::None {
        return Err(
            "record: trajectory 'none' gives a static camera; use linear, slosh or circle".into(),
        );
    }
    if !(args.duration_s > 0.0 && args.duration_s <= 3600.0) {
        return Err(format!(
            "record: duration {} s must be in (0, 3600]",
            args.duration_s
        ));
    }
    if args.slice_us == 0 || !args.slice_us.is_multiple_of(crate::arm::TICK_US) {
        return Err(format!(
            "record: slice_us = {} must be a positive multiple of 2000",
            args.slice_us
        ));
    }
    let (mut world, _) = world_for(
        &args.scene,
        args.seed,
        &args.lighting,
        &args.trajectory,
        args.speed,
    )?;
    let kinds = [
        "events",
        "labels",
        "poses",
        "objects",
        "robot_state",
        "camera",
    ];
    // The six files replace their targets together, only once all are complete.
    let outputs = Outputs::deferred();
    let recorded = record_streams(&mut world, args, &kinds, &outputs);
    let settled = outputs.conclude(recorded.is_ok());
    let (files, events) = recorded?;
    match settled.is_empty() {
        true => Ok(RecordReport { files, events }),
        false => Err(settled.join("\n")),
    }
}

/// Writes each stream of `kinds` to its recording (through `outputs`) until the scene's end;
/// returns the files and the number of events.
fn record_streams(
    world: &mut World,
    args: &RecordArgs,
    kinds: &[&str],
    outputs: &Outputs,
) -> Result<(Vec<(String, PathBuf)>, u64), String> {
    let res: Resolution = world.camera.geometry.resolution;
    let mut files = Vec::new();
    let mut writers = Vec::new();
    for kind in kinds {
        let path = if *kind == "events" {
            args.out.clone()
        } else {
            sibling(&args.out, kind)
        };
        let output = outputs.create(&path).map_err(|e| e.to_string())?;
        let writer = RecordingWriter::create(output, &Header::new(kind, Some(res), 0))
            .map_err(|e| e.to_string())?
            .with_flush(args.flush);
        writers.push(writer);
        files.push((kind.to_string(), path));
    }
    let write = |w: &mut RecordingWriter<_>, t: u64, p: &Payload| {
        w.write_payload(t, p).map_err(|e| e.to_string())
    };
    write(&mut writers[5], 0, &Payload::Camera(world.geometry()))?;
    let end = (args.duration_s * 1e6) as u64;
    let mut events = 0u64;
    while world.now_us() < end {
        let t = world.now_us();
        let slice = world.step(args.slice_us);
        events += slice.events.len() as u64;
        write(&mut writers[0], t, &Payload::Events(slice.events))?;
        write(&mut writers[1], t, &Payload::Labels(slice.labels))?;
        write(&mut writers[2], t, &Payload::Poses(slice.poses))?;
        write(&mut writers[3], t, &Payload::Objects(slice.objects))?;
        write(&mut writers[4], t, &Payload::RobotState(slice.states))?;
    }
    for w in &mut writers {
        w.commit().map_err(|e| e.to_string())?;
    }
    Ok((files, events))
}
