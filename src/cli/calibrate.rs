//! `flowgrasp calibrate`: hand-eye calibration of the eye-in-hand camera. The calibration
//! graph (graphs/calibrate.yaml) scans a fixture that stands at a known place and estimates
//! its pose (EMVS, clustering, registration); this command runs it from several start poses
//! (heights), takes each scan's fixture estimate and mean TCP pose, fits the camera mounting
//! (operators' `control::hand_eye`) and writes the `hand_eye_calibration` parameter of
//! `sim.cell` (or of a real robot's pose source) to DIR/hand_eye.yaml.

use super::{Failure, child_run};
use clap::Args;
use flowgrasp_engine::CameraGeometry;
use flowgrasp_engine::payload::{ObjectEstimate, RobotState};
use flowgrasp_operators::control::barrett::object_axes;
use flowgrasp_operators::control::hand_eye::{Fixture, HandEyeFit, Sighting, calibrate};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct CalibrateArgs {
    /// Calibration graph: it must write the fixture estimates, robot states and camera
    /// geometry with sink nodes `estimates`, `states` and `camera` (their `path` is set here).
    #[arg(default_value = "graphs/calibrate.yaml")]
    graph: PathBuf,
    /// The fixture's true place: x, y (m), yaw (deg); its centre height is half its size z.
    #[arg(long, value_delimiter = ',', num_args = 3, allow_hyphen_values = true,
          default_values_t = flowgrasp_sim::scene::FIXTURE_POSE)]
    fixture: Vec<f64>,
    /// The fixture's size x, y, z (m): it tells the fixture from clutter in the cloud.
    #[arg(long, value_delimiter = ',', num_args = 3,
          default_values_t = flowgrasp_sim::scene::FIXTURE_SIZE)]
    fixture_size: Vec<f64>,
    /// Start poses of the scans, x,y,z,yaw_deg each (repeatable; at least 2 heights). The
    /// defaults span the grasping graphs' working heights; higher scans see the fixture
    /// smaller and their estimates scatter more (2-3 mm at TCP 0.8 m against 0.5 mm).
    #[arg(long = "pose", value_name = "X,Y,Z,YAW", allow_hyphen_values = true,
          default_values = ["0.60,0.18,0.45,0", "0.60,0.18,0.50,0", "0.60,0.18,0.55,0", "0.60,0.18,0.60,0", "0.60,0.18,0.65,0", "0.60,0.18,0.70,0"])]
    poses: Vec<String>,
    /// Output directory: hand_eye.yaml and scans/ (each scan's outputs and log).
    #[arg(long, default_value = "out/calibration")]
    out: PathBuf,
    /// An override for every scan, NODE.PARAM=VALUE (repeatable).
    #[arg(long = "set", value_name = "NODE.PARAM=VALUE")]
    set: Vec<String>,
}

fn parse_pose(text: &str) -> Result<[f64; 4], Failure> {
    let values: Result<Vec<f64>, _> = text.split(',').map(|v| v.trim().parse()).collect();
    match values {
        Ok(v) if v.len() == 4 => Ok([v[0], v[1], v[2], v[3]]),
        _ => Err(Failure::usage(format!(
            "error: --pose {text}: expected x,y,z,yaw_deg (4 numbers)"
        ))),
    }
}

/// The `data` of every line of kind `kind` in a JSONL sink file.
fn read_kind<T: DeserializeOwned>(path: &Path, kind: &str) -> Result<Vec<(u64, T)>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let where_ = || format!("{}:{}", path.display(), i + 1);
        let v: serde_json::Value =
            serde_json::from_str(line).map_err(|e| format!("{}: {e}", where_()))?;
        if v["kind"] != kind {
            continue;
        }
        let t = v["t"].as_u64().unwrap_or(0);
        let data = serde_json::from_value(v["data"].clone())
            .map_err(|e| format!("{}: {kind}: {e}", where_()))?;
        out.push((t, data));
    }
    Ok(out)
}

/// An estimate farther than this from the fixture's known place is not the fixture.
const MAX_FIXTURE_DISTANCE_M: f64 = 0.05;
/// Nor one whose edges differ from the fixture's by more than this in sum.
const MAX_SIZE_MISMATCH_M: f64 = 0.03;

/// How far an estimate's edges are from `size` (both sorted: the axes' order is free).
fn size_mismatch(estimate: &[f64; 3], size: &[f64; 3]) -> f64 {
    let (mut a, mut b) = (*estimate, *size);
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum()
}

/// One scan: the fixture's estimate (of the first estimates, the one near the fixture's
/// known place that matches its size best; the others are clutter of the cloud) and the
/// mean TCP pose over the scan before it.
fn sighting(
    scan: &Path,
    known_xy: [f64; 2],
    size: &[f64; 3],
) -> Result<(Sighting, Isometry3<f64>), String> {
    let estimates: Vec<(u64, Vec<ObjectEstimate>)> =
        read_kind(&scan.join("estimates.jsonl"), "objects")?;
    let t = estimates
        .first()
        .map(|(t, _)| *t)
        .ok_or_else(|| format!("{}: no object estimates", scan.display()))?;
    let distance = |o: &ObjectEstimate| {
        (o.pose.translation.x - known_xy[0]).hypot(o.pose.translation.y - known_xy[1])
    };
    let fixture = estimates
        .iter()
        .filter(|(at, _)| *at == t)
        .flat_map(|(_, o)| o.iter())
        .filter(|o| distance(o) < MAX_FIXTURE_DISTANCE_M)
        .map(|o| (size_mismatch(&o.size, size), o))
        .filter(|(m, _)| *m < MAX_SIZE_MISMATCH_M)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, o)| o)
        .ok_or_else(|| {
            format!(
                "{}: no estimate within {} cm of the fixture's place with its size",
                scan.display(),
                MAX_FIXTURE_DISTANCE_M * 100.0
            )
        })?;
    let states: Vec<(u64, Vec<RobotState>)> = read_kind(&scan.join("states.jsonl"), "robot_state")?;
    let scan_states: Vec<&RobotState> = states
        .iter()
        .flat_map(|(_, s)| s.iter())
        .filter(|s| s.t <= t)
        .collect();
    if scan_states.is_empty() {
        return Err(format!(
            "{}: no robot states before the estimate",
            scan.display()
        ));
    }
    let n = scan_states.len() as f64;
    let mean: Vector3<f64> = scan_states
        .iter()
        .map(|s| s.tcp_pose.translation.vector)
        .sum::<Vector3<f64>>()
        / n;
    // The scan keeps the orientation: the first state's is the scan's.
    let tcp = Isometry3::from_parts(Translation3::from(mean), scan_states[0].tcp_pose.rotation);
    let cameras: Vec<(u64, CameraGeometry)> = read_kind(&scan.join("camera.jsonl"), "camera")?;
    let believed = cameras
        .first()
        .and_then(|(_, c)| c.hand_eye)
        .ok_or_else(|| {
            format!(
                "{}: the camera geometry has no hand-eye transform",
                scan.display()
            )
        })?;
    let (axis_yaw, _, _) = object_axes(fixture);
    Ok((
        Sighting {
            tcp,
            centre: Point3::from(fixture.pose.translation.vector),
            yaw: axis_yaw,
        },
        believed,
    ))
}

/// x, y, z (m) and roll, pitch, yaw (deg): the `hand_eye_calibration` parameter's order.
fn as_parameter(pose: &Isometry3<f64>) -> [f64; 6] {
    let t = pose.translation.vector;
    let (rx, ry, rz) = pose.rotation.euler_angles();
    [
        t.x,
        t.y,
        t.z,
        rx.to_degrees(),
        ry.to_degrees(),
        rz.to_degrees(),
    ]
}

fn write_result(out: &Path, fit: &HandEyeFit, sightings: usize) -> Result<PathBuf, String> {
    let p = as_parameter(&fit.hand_eye);
    let list: Vec<String> = p.iter().map(|v| format!("{v:.6}")).collect();
    let text = format!(
        "# flowgrasp calibrate: hand-eye transform (camera in the TCP frame) from {sightings} scans of the fixture.\n\
         # Horizontal error of the fixture estimates: rms {:.2} mm before, {:.2} mm after (fit); scans left out as outliers: {:?}.\n\
         # x, y, z (m), rotations about the camera's x, y, z (deg): sim.cell's hand_eye_calibration.\n\
         hand_eye_calibration: [{}]\n",
        fit.rms_before_m * 1e3,
        fit.rms_after_m * 1e3,
        fit.rejected.iter().map(|i| i + 1).collect::<Vec<_>>(),
        list.join(", ")
    );
    let path = out.join("hand_eye.yaml");
    flowgrasp_engine::output::write_file(&path, text.as_bytes()).map_err(|e| e.to_string())?;
    Ok(path)
}

pub fn run(args: CalibrateArgs) -> Result<(), Failure> {
    let poses = args
        .poses
        .iter()
        .map(|p| parse_pose(p))
        .collect::<Result<Vec<_>, _>>()?;
    // Absolute: the scans' sink paths are --set values, which resolve against the graph's
    // folder, not the current one.
    let out = std::path::absolute(&args.out)
        .map_err(|e| Failure::usage(format!("error: {}: {e}", args.out.display())))?;
    let scans_dir = out.join("scans");
    let mut sightings = Vec::new();
    let mut believed = None;
    for (i, pose) in poses.iter().enumerate() {
        let scan = scans_dir.join(format!("scan{}", i + 1));
        std::fs::create_dir_all(&scan).map_err(|e| {
            Failure::runtime(format!("error: {}: cannot create: {e}", scan.display()))
        })?;
        let mut sets = args.set.clone();
        sets.push(format!(
            "cell.start_pose=[{}, {}, {}, {}]",
            pose[0], pose[1], pose[2], pose[3]
        ));
        for sink in ["estimates", "states", "camera"] {
            sets.push(format!(
                "{sink}.path={}",
                scan.join(format!("{sink}.jsonl")).display()
            ));
        }
        child_run::run_graph(
            &args.graph,
            &sets,
            None,
            &scan.join("run.out"),
            &scan.join("run.log"),
        )
        .map_err(|e| Failure::runtime(format!("error: scan {} ({}): {e}", i + 1, args.poses[i])))?;
        let size = [
            args.fixture_size[0],
            args.fixture_size[1],
            args.fixture_size[2],
        ];
        let (s, b) = sighting(&scan, [args.fixture[0], args.fixture[1]], &size)
            .map_err(|e| Failure::runtime(format!("error: {e}")))?;
        eprintln!(
            "scan {}: TCP ({:.3}, {:.3}, {:.3}), fixture at ({:.4}, {:.4}), yaw {:.2} deg",
            i + 1,
            s.tcp.translation.x,
            s.tcp.translation.y,
            s.tcp.translation.z,
            s.centre.x,
            s.centre.y,
            s.yaw.to_degrees()
        );
        sightings.push(s);
        believed.get_or_insert(b);
    }
    let z = args.fixture_size[2] / 2.0;
    let Some(believed) = believed else {
        return Err(Failure::usage("error: no --pose given".to_string()));
    };
    let fixture = Fixture {
        centre: Point3::new(args.fixture[0], args.fixture[1], z),
        yaw: args.fixture[2].to_radians(),
    };
    let fit = calibrate(&believed, &fixture, &sightings)
        .map_err(|e| Failure::runtime(format!("error: {e}")))?;
    let path = write_result(&out, &fit, sightings.len())
        .map_err(|e| Failure::runtime(format!("error: {e}")))?;
    let p = as_parameter(&fit.hand_eye);
    let b = as_parameter(&believed);
    eprintln!(
        "fixture error rms {:.2} mm -> {:.2} mm; camera moves by ({:+.2}, {:+.2}, {:+.2}) mm and turns by ({:+.3}, {:+.3}, {:+.3}) deg",
        fit.rms_before_m * 1e3,
        fit.rms_after_m * 1e3,
        (p[0] - b[0]) * 1e3,
        (p[1] - b[1]) * 1e3,
        (p[2] - b[2]) * 1e3,
        p[3] - b[3],
        p[4] - b[4],
        p[5] - b[5]
    );
    for i in &fit.rejected {
        eprintln!(
            "scan {} left out: its estimate disagrees with the others (an outlier)",
            i + 1
        );
    }
    eprintln!("wrote {}", path.display());
    println!(
        "hand_eye_calibration: [{}]",
        p.iter()
            .map(|v| format!("{v:.6}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
