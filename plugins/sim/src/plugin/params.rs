//! Parameters of `sim.cell`: their declarations (for the graph checker and `describe`) and
//! the typed struct they deserialise into.

use crate::events::EventConfig;
use crate::kinematics::Workspace;
use crate::render::MountingErrors;
use crate::scene::{Lighting, PRESETS, SceneSpec, load_scene_file};
use crate::trajectory::Trajectory;
use crate::world::WorldConfig;
use flowgrasp_engine::spec::{ParamDefault, ParamProblem, ParamSpec, ParamType};
use serde::Deserialize;
use std::path::Path;

pub fn cell_params() -> Vec<ParamSpec> {
    let list = |name, default: &'static [f64], doc| {
        ParamSpec::new(
            name,
            ParamType::FloatList,
            ParamDefault::FloatList(default),
            doc,
        )
    };
    vec![
        ParamSpec::string(
            "scene",
            "three_boxes",
            "scene preset (three_boxes, sizes, shapes, single, cluttered, fixture) or a .yaml scene file",
        ),
        ParamSpec::int("seed", 7, "seed of object placement, thresholds and noise").min(0.0),
        ParamSpec::choice(
            "lighting",
            &["normal", "low"],
            "normal",
            "lighting; low dims the scene and uses v2e's noisy preset",
        ),
        ParamSpec::int(
            "slice_us",
            10_000,
            "lock-step slice length (us, multiple of 2000): commands act at the next slice",
        )
        .range(2000.0, 1_000_000.0),
        ParamSpec::float(
            "duration_s",
            120.0,
            "simulated time after which the cell stops",
        )
        .range(0.0, 86_400.0),
        ParamSpec::bool(
            "stop_when_done",
            true,
            "stop once every object lies in the drop box",
        ),
        ParamSpec::choice(
            "trajectory",
            &["none", "linear", "slosh", "circle"],
            "none",
            "scripted camera motion (none: driven by the commands input)",
        ),
        ParamSpec::float("speed", 0.1, "speed of the linear trajectory, m/s").range(0.0, 1.0),
        list(
            "start_pose",
            &[0.7, 0.08, 0.5, 0.0],
            "initial TCP pose pointing down: x, y, z (m), yaw (deg); the default centres the camera over the objects",
        ),
        list(
            "hand_eye_m",
            &crate::render::NOMINAL_HAND_EYE,
            "nominal camera position in the TCP frame (m), looking along the tool axis",
        ),
        list(
            "hand_eye_calibration",
            &[],
            "the software's hand-eye transform from a calibration (`flowgrasp calibrate`): x, y, z (m, TCP frame), rotations about the camera's x, y, z (deg); empty: the nominal one",
        ),
        list(
            "tilt_deg",
            &[0.0, 0.0],
            "camera mounting tilt about its x and y axes, degrees",
        ),
        list(
            "offset_m",
            &[0.0, 0.0, 0.0],
            "camera mounting offset from its nominal place in the TCP frame, metres",
        ),
        list(
            "workspace",
            &[-1.2, 1.2, -1.2, 1.2, 0.02, 1.2],
            "TCP workspace box: xmin xmax ymin ymax zmin zmax (m)",
        ),
        ParamSpec::float(
            "threshold",
            0.2,
            "mean contrast threshold C (log intensity)",
        )
        .range(0.01, 2.0),
        ParamSpec::float(
            "threshold_sigma",
            0.0,
            "per-pixel threshold sigma; unset: 0.03 (normal) or 0.05 (low)",
        )
        .min(0.0)
        .unset(),
        ParamSpec::int("refractory_us", 500, "refractory period, microseconds")
            .range(0.0, 100_000.0),
        ParamSpec::float(
            "leak_hz",
            0.0,
            "leak event rate per pixel; unset: 0.01 (normal) or 0.1 (low)",
        )
        .min(0.0)
        .unset(),
        ParamSpec::float(
            "shot_noise_hz",
            0.0,
            "shot noise rate per pixel; unset: 0.001 (normal) or 5 (low)",
        )
        .min(0.0)
        .unset(),
        ParamSpec::float(
            "cutoff_hz",
            0.0,
            "photoreceptor low-pass cutoff (0 off); unset: 0 (normal) or 30 (low)",
        )
        .min(0.0)
        .unset(),
        ParamSpec::float(
            "lambda_flow_px",
            0.5,
            "adaptive sampling: image motion between renders, pixels (ESIM)",
        )
        .range(0.01, 10.0),
        ParamSpec::float(
            "lambda_intensity",
            0.0,
            "adaptive sampling: log change between renders as a fraction of C (0 off)",
        )
        .range(0.0, 10.0),
        ParamSpec::int(
            "max_render_dt_us",
            10_000,
            "longest interval between renders while moving, us",
        )
        .range(100.0, 1_000_000.0),
        ParamSpec::float(
            "max_aperture",
            0.30,
            "Barrett hand opening between the finger sides, metres",
        )
        .range(0.02, 0.5),
        ParamSpec::float("closing_time_s", 1.0, "time for the fingers to close fully")
            .range(0.01, 10.0),
        ParamSpec::bool(
            "true_poses",
            false,
            "emit camera poses of the true mounting instead of the nominal one",
        ),
        ParamSpec::bool("labels", true, "emit per-event object labels"),
        ParamSpec::int(
            "binning",
            1,
            "camera pixel binning (1 = DAVIS346 346 x 260; 2, 4: coarser, faster)",
        )
        .range(1.0, 8.0),
    ]
}

#[derive(Clone, Debug, Deserialize)]
pub struct CellParams {
    pub scene: String,
    pub seed: u64,
    pub lighting: String,
    pub slice_us: u64,
    pub duration_s: f64,
    pub stop_when_done: bool,
    pub trajectory: String,
    pub speed: f64,
    pub start_pose: Vec<f64>,
    pub hand_eye_m: Vec<f64>,
    pub hand_eye_calibration: Vec<f64>,
    pub tilt_deg: Vec<f64>,
    pub offset_m: Vec<f64>,
    pub workspace: Vec<f64>,
    pub threshold: f64,
    #[serde(default)]
    pub threshold_sigma: Option<f64>,
    pub refractory_us: u64,
    #[serde(default)]
    pub leak_hz: Option<f64>,
    #[serde(default)]
    pub shot_noise_hz: Option<f64>,
    #[serde(default)]
    pub cutoff_hz: Option<f64>,
    pub lambda_flow_px: f64,
    pub lambda_intensity: f64,
    pub max_render_dt_us: u64,
    pub max_aperture: f64,
    pub closing_time_s: f64,
    pub true_poses: bool,
    pub labels: bool,
    pub binning: u16,
}

impl CellParams {
    /// The defaults, as the engine fills them in (for the CLI and tests).
    pub fn defaults() -> Self {
        let mut map = serde_json::Map::new();
        for p in cell_params() {
            if let Some(v) = p.default.to_json() {
                map.insert(p.name.into(), v);
            }
        }
        serde_json::from_value(serde_json::Value::Object(map))
            .expect("defaults match the params struct")
    }

    /// The world this cell simulates; `base` resolves relative scene file paths. Every
    /// parameter rule the declarations cannot state is here, each problem naming its
    /// parameter: the graph checker calls this before a run, the constructor again.
    pub fn world_config(&self, base: &Path) -> Result<WorldConfig, Vec<ParamProblem>> {
        let mut problems = Vec::new();
        let p = &mut problems;
        let scene = take(p, "scene", self.scene(base));
        let lighting = take(p, "lighting", Lighting::parse(&self.lighting));
        let slice = take(
            p,
            "slice_us",
            if self.slice_us.is_multiple_of(crate::arm::TICK_US) {
                Ok(())
            } else {
                Err(format!(
                    "= {} must be a multiple of 2000 (the 500 Hz state period)",
                    self.slice_us
                ))
            },
        );
        let tilt_deg = take(p, "tilt_deg", fixed(&self.tilt_deg, "(about x, about y)"));
        let offset_m = take(p, "offset_m", fixed(&self.offset_m, "(x, y, z)"));
        let start_pose = take(p, "start_pose", fixed(&self.start_pose, "(x, y, z, yaw)"));
        let hand_eye = take(p, "hand_eye_m", fixed(&self.hand_eye_m, "(x, y, z)"));
        let calibration = take(
            p,
            "hand_eye_calibration",
            match self.hand_eye_calibration.as_slice() {
                [] => Ok(None),
                v => fixed(v, "(x, y, z, rx, ry, rz) or empty").map(Some),
            },
        );
        let workspace = take(p, "workspace", Workspace::from_list(&self.workspace));
        if let (Some(pose), Some(ws)) = (&start_pose, &workspace) {
            take(
                p,
                "start_pose",
                crate::world::start_pose_problem(pose, ws).map_or(Ok(()), Err),
            );
        }
        let trajectory = take(
            p,
            "trajectory",
            Trajectory::parse(&self.trajectory, self.speed),
        );
        let (
            Some(scene),
            Some(lighting),
            Some(()),
            Some(tilt_deg),
            Some(offset_m),
            Some(start_pose),
            Some(hand_eye),
            Some(calibration),
            Some(workspace),
            Some(trajectory),
        ) = (
            scene,
            lighting,
            slice,
            tilt_deg,
            offset_m,
            start_pose,
            hand_eye,
            calibration,
            workspace,
            trajectory,
        )
        else {
            return Err(problems);
        };
        if !problems.is_empty() {
            return Err(problems); // a rule over several values (the start pose)
        }
        let mut config = WorldConfig::new(scene, self.seed, lighting);
        let defaults = EventConfig::for_lighting(lighting);
        config.events = EventConfig {
            threshold: self.threshold,
            threshold_sigma: self.threshold_sigma.unwrap_or(defaults.threshold_sigma),
            threshold_min: defaults.threshold_min.min(self.threshold),
            refractory_us: self.refractory_us,
            leak_hz: self.leak_hz.unwrap_or(defaults.leak_hz),
            shot_noise_hz: self.shot_noise_hz.unwrap_or(defaults.shot_noise_hz),
            cutoff_hz: self.cutoff_hz.unwrap_or(defaults.cutoff_hz),
        };
        // The declared ranges keep these valid; a failure here is a defect of the ranges.
        if let Err(message) = config.events.validate() {
            return Err(vec![ParamProblem::new("threshold", message)]);
        }
        config.mounting = MountingErrors { tilt_deg, offset_m };
        config.start_pose = start_pose;
        config.hand_eye = hand_eye;
        config.calibration = calibration;
        config.workspace = workspace;
        config.trajectory = trajectory;
        config.lambda_flow_px = self.lambda_flow_px;
        config.lambda_intensity = self.lambda_intensity;
        config.max_render_dt_us = self.max_render_dt_us;
        config.max_aperture = self.max_aperture;
        config.closing_time_s = self.closing_time_s;
        config.true_poses = self.true_poses;
        config.binning = self.binning;
        Ok(config)
    }

    /// A preset by name, or a scene file: a name ending in .yaml/.yml or naming something
    /// that exists, resolved against `base`.
    fn scene(&self, base: &Path) -> Result<SceneSpec, String> {
        let name = self.scene.as_str();
        let path = base.join(name);
        let is_file = name.ends_with(".yaml") || name.ends_with(".yml") || path.exists();
        if PRESETS.contains(&name) || !is_file {
            return SceneSpec::preset(name);
        }
        load_scene_file(&path).map_err(|e| format!("is not usable: {e}"))
    }
}

/// The value, or `None` with the problem noted against `param`.
fn take<T>(problems: &mut Vec<ParamProblem>, param: &str, result: Result<T, String>) -> Option<T> {
    result
        .map_err(|message| problems.push(ParamProblem::new(param, message)))
        .ok()
}

/// A list parameter of exactly N numbers, `what` naming them for the message.
fn fixed<const N: usize>(v: &[f64], what: &str) -> Result<[f64; N], String> {
    <[f64; N]>::try_from(v).map_err(|_| format!("must be {N} numbers {what}, got {}", v.len()))
}

/// Every problem of a graph's `sim.cell` parameters, before the run.
pub fn cell_problems(params: &CellParams, base: &Path) -> Vec<ParamProblem> {
    params.world_config(base).err().unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_files_resolve_against_the_graph_directory() {
        let dir = tempfile::tempdir().expect("temp dir");
        let text = "name: mine\nobjects:\n  - { shape: heptahedron, size: [0.12, 0.08, 0.09], pose: [0.7, 0.0, 20] }\n";
        std::fs::write(dir.path().join("scene.yaml"), text).expect("write");
        let mut params = CellParams::defaults();
        params.scene = "scene.yaml".into();
        let config = params.world_config(dir.path()).expect("config");
        assert_eq!(config.scene.name, "mine");
        assert_eq!(config.scene.objects.len(), 1);
        params.scene = "missing.yaml".into();
        let problems = params.world_config(dir.path()).unwrap_err();
        let missing = dir.path().join("missing.yaml");
        assert_eq!(
            problems,
            [ParamProblem::new(
                "scene",
                format!(
                    "is not usable: scene file {}: cannot read: No such file or directory (os error 2)",
                    missing.display()
                )
            )]
        );
    }

    #[test]
    fn every_problem_is_found_and_named_by_its_parameter() {
        let mut params = CellParams::defaults();
        params.tilt_deg = vec![1.0];
        params.lighting = "dim".into();
        params.slice_us = 3000;
        params.scene = "nowhere".into();
        let problems = params.world_config(Path::new(".")).unwrap_err();
        let found: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
        assert_eq!(
            found,
            [
                "parameter 'scene' unknown scene 'nowhere' (presets: three_boxes, sizes, shapes, single, cluttered, fixture)",
                "parameter 'lighting' unknown lighting 'dim' (known: normal, low)",
                "parameter 'slice_us' = 3000 must be a multiple of 2000 (the 500 Hz state period)",
                "parameter 'tilt_deg' must be 2 numbers (about x, about y), got 1",
            ]
        );
        assert!(cell_problems(&CellParams::defaults(), Path::new(".")).is_empty());
    }
}
