//! RPG/UZH Event Camera Dataset `calib.txt`: `fx fy cx cy k1 k2 p1 p2 k3` on one line
//! (pinhole intrinsics in pixels and radial-tangential distortion, OpenCV order), and the
//! `replay.camera` source that emits it once as `Payload::Camera`.
//!
//! The file holds no resolution (the dataset's DAVIS240C is 240x180, the default here) and
//! no hand-eye transform; both are parameters of the source.

use flowgrasp_engine::operator::{Source, SourceOutput, SourceStatus};
use flowgrasp_engine::spec::{OperatorSpec, ParamProblem, ParamSpec, PathRole, PortSpec};
use flowgrasp_engine::{
    CameraGeometry, Distortion, Intrinsics, OpError, Payload, PortKind, Resolution,
};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::path::{Path, PathBuf};

/// Parses a calib.txt: the first non-comment line, with 4 (no distortion), 8 (no k3) or 9
/// numbers.
pub fn parse(text: &str, name: &str, resolution: Resolution) -> Result<CameraGeometry, OpError> {
    let Some((index, line)) = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .find(|(_, l)| !l.is_empty() && !l.starts_with('#'))
    else {
        return Err(OpError::new(format!(
            "{name}: no calibration line (expected 'fx fy cx cy k1 k2 p1 p2 k3')"
        )));
    };
    let fail = |what: String| OpError::new(format!("{name}:{index}: {what}"));
    let mut values = Vec::new();
    for field in line.split_whitespace() {
        let value: f64 = field
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| fail(format!("bad number '{field}'")))?;
        values.push(value);
    }
    if ![4, 8, 9].contains(&values.len()) {
        return Err(fail(format!(
            "expected 'fx fy cx cy k1 k2 p1 p2 k3' (4, 8 or 9 numbers), found {}",
            values.len()
        )));
    }
    let at = |i: usize| values.get(i).copied().unwrap_or(0.0);
    if at(0) <= 0.0 || at(1) <= 0.0 {
        return Err(fail(format!(
            "focal lengths must be positive, got fx {} fy {}",
            at(0),
            at(1)
        )));
    }
    Ok(CameraGeometry {
        resolution,
        intrinsics: Intrinsics {
            fx: at(0),
            fy: at(1),
            cx: at(2),
            cy: at(3),
        },
        distortion: Distortion {
            k1: at(4),
            k2: at(5),
            p1: at(6),
            p2: at(7),
            k3: at(8),
        },
        hand_eye: None,
    })
}

pub fn read(path: &Path, resolution: Resolution) -> Result<CameraGeometry, OpError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| OpError::new(format!("{}: cannot read: {e}", path.display())))?;
    parse(&text, &path.display().to_string(), resolution)
}

/// The hand-eye transform from `[px, py, pz, qx, qy, qz, qw]` (camera in the gripper frame).
/// The `hand_eye` parameter as a pose; errors are the rest of "parameter 'hand_eye' ...".
fn hand_eye(values: &[f64]) -> Result<Option<Isometry3<f64>>, String> {
    match values {
        [] => Ok(None),
        [px, py, pz, qx, qy, qz, qw] => {
            let q = Quaternion::new(*qw, *qx, *qy, *qz);
            if !(q.norm() > 1e-9) {
                return Err("has a zero quaternion (qx, qy, qz, qw)".into());
            }
            Ok(Some(Isometry3::from_parts(
                Translation3::new(*px, *py, *pz),
                UnitQuaternion::from_quaternion(q),
            )))
        }
        _ => Err(format!(
            "must be 7 numbers [px, py, pz, qx, qy, qz, qw] or empty, got {}",
            values.len()
        )),
    }
}

/// `replay.camera`: the camera geometry of a calib.txt, emitted once at time `t_us`.
pub fn replay_camera_spec() -> OperatorSpec {
    OperatorSpec::source(
        "replay.camera",
        "camera geometry from an RPG/UZH calib.txt (fx fy cx cy k1 k2 p1 p2 k3), emitted once",
        |ctx| {
            let get = |key: &str| ctx.params.get(key);
            let path = PathBuf::from(get("path").and_then(|p| p.as_str()).unwrap_or_default());
            let width = get("width").and_then(|v| v.as_u64()).unwrap_or(240) as u16;
            let height = get("height").and_then(|v| v.as_u64()).unwrap_or(180) as u16;
            let t = get("t_us").and_then(|v| v.as_u64()).unwrap_or(0);
            let extrinsic: Vec<f64> = get("hand_eye")
                .and_then(|v| v.as_array())
                .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
                .unwrap_or_default();
            let mut camera = read(&path, Resolution { width, height })?;
            camera.hand_eye = hand_eye(&extrinsic)
                .map_err(|e| OpError::new(format!("parameter 'hand_eye' {e}")))?;
            Ok(Box::new(CameraOnce {
                camera: Some(camera),
                t,
            }) as Box<dyn Source>)
        },
    )
    .output(PortSpec::new(
        "camera",
        PortKind::Camera,
        "the camera geometry",
    ))
    .param(ParamSpec::path("path", PathRole::InputFile, "calib.txt"))
    .param(
        ParamSpec::int("width", 240, "sensor width in pixels (calib.txt has none)")
            .range(1.0, 65535.0),
    )
    .param(
        ParamSpec::int(
            "height",
            180,
            "sensor height in pixels (calib.txt has none)",
        )
        .range(1.0, 65535.0),
    )
    .param(ParamSpec::int("t_us", 0, "time at which the geometry is emitted (µs)").min(0.0))
    .param(ParamSpec::new(
        "hand_eye",
        flowgrasp_engine::spec::ParamType::FloatList,
        flowgrasp_engine::spec::ParamDefault::FloatList(&[]),
        "camera pose in the gripper frame [px, py, pz, qx, qy, qz, qw]; empty = none",
    ))
    .validate(|p: &HandEyeParam, _| match hand_eye(&p.hand_eye) {
        Ok(_) => Vec::new(),
        Err(e) => vec![ParamProblem::new("hand_eye", e)],
    })
}

#[derive(serde::Deserialize)]
struct HandEyeParam {
    hand_eye: Vec<f64>,
}

/// Emits one camera geometry, then is done.
pub struct CameraOnce {
    pub camera: Option<CameraGeometry>,
    pub t: u64,
}

impl Source for CameraOnce {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        if let Some(camera) = self.camera.take() {
            let t = self.t.max(out.frontier());
            out.emit(0, t, Payload::Camera(camera));
            out.advance_to(t + 1);
        }
        Ok(SourceStatus::Done)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_rpg_line() {
        // A DAVIS240C line as the dataset writes it (nine numbers, k3 = 0).
        let camera = parse(
            "199.092366542 198.82882047 132.192071378 110.712660011 -0.368436311798 0.150947243557 -0.000296130534385 -0.000759431726241 0.0\n",
            "calib.txt",
            Resolution::DAVIS240,
        )
        .unwrap();
        assert_eq!(
            camera.intrinsics,
            Intrinsics {
                fx: 199.092366542,
                fy: 198.82882047,
                cx: 132.192071378,
                cy: 110.712660011
            }
        );
        assert_eq!(camera.distortion.k1, -0.368436311798);
        assert_eq!(camera.distortion.p2, -0.000759431726241);
        assert_eq!(camera.resolution, Resolution::DAVIS240);
    }

    #[test]
    fn bad_calibration_is_named() {
        let err = parse("# c\n200 200 120\n", "calib.txt", Resolution::DAVIS240).unwrap_err();
        assert_eq!(
            err.message(),
            "calib.txt:2: expected 'fx fy cx cy k1 k2 p1 p2 k3' (4, 8 or 9 numbers), found 3"
        );
        let err = parse("200 abc 120 90\n", "calib.txt", Resolution::DAVIS240).unwrap_err();
        assert_eq!(err.message(), "calib.txt:1: bad number 'abc'");
        assert!(parse("\n", "calib.txt", Resolution::DAVIS240).is_err());
    }

    #[test]
    fn source_emits_the_camera_once() {
        let camera = parse("200 200 120 90", "c", Resolution::DAVIS240).unwrap();
        let mut source = CameraOnce {
            camera: Some(camera.clone()),
            t: 5,
        };
        let mut out = SourceOutput::new(0);
        assert_eq!(source.poll(&mut out).unwrap(), SourceStatus::Done);
        let records = out.take();
        assert_eq!(records.len(), 1);
        assert_eq!(records[0].1, 5);
        assert_eq!(records[0].2, Payload::Camera(camera));
        let he = hand_eye(&[0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0])
            .unwrap()
            .unwrap();
        assert_eq!(he.translation.vector.z, 0.1);
        assert!(hand_eye(&[1.0]).is_err());
    }
}
